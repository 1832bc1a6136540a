//! x_d = x0 + v t: a ramp (an approach at constant speed, a hold with v = 0).

use super::{ReferenceError, ReferenceSample, finite};

/// A ramp from `start_mm` at `velocity_mm_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConstantVelocity {
    /// x_d(0) (mm).
    pub start_mm: f64,
    /// x_d' (mm/s).
    pub velocity_mm_s: f64,
}

impl ConstantVelocity {
    /// A ramp.
    pub fn new(start_mm: f64, velocity_mm_s: f64) -> Self {
        Self {
            start_mm,
            velocity_mm_s,
        }
    }

    /// Standing still at `position_mm`.
    pub fn hold(position_mm: f64) -> Self {
        Self {
            start_mm: position_mm,
            velocity_mm_s: 0.0,
        }
    }

    /// x_d, x_d', x_d'' = 0 at `t_s`.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        ReferenceSample {
            position_mm: self.start_mm + self.velocity_mm_s * t_s,
            velocity_mm_s: self.velocity_mm_s,
            acceleration_mm_s2: 0.0,
        }
    }

    /// Both parameters finite.
    pub fn validate(&self) -> Result<(), ReferenceError> {
        finite("start_mm", self.start_mm)?;
        finite("velocity_mm_s", self.velocity_mm_s)
    }
}
