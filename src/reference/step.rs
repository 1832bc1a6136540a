//! A position step (for `track --wave step`): a test of the transient, never a surgical motion.

use super::{ReferenceError, ReferenceSample, finite};

/// `initial_mm` before `at_s`, `final_mm` from `at_s` on; x_d' = x_d'' = 0 (impulses dropped).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Position before the step (mm).
    pub initial_mm: f64,
    /// Position from the step on (mm).
    pub final_mm: f64,
    /// Instant of the step (s).
    pub at_s: f64,
}

impl Step {
    /// A step from `initial_mm` to `final_mm` at `at_s`.
    pub fn new(initial_mm: f64, final_mm: f64, at_s: f64) -> Self {
        Self {
            initial_mm,
            final_mm,
            at_s,
        }
    }

    /// x_d at `t_s`, derivatives zero.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        let position_mm = if t_s < self.at_s {
            self.initial_mm
        } else {
            self.final_mm
        };
        ReferenceSample {
            position_mm,
            velocity_mm_s: 0.0,
            acceleration_mm_s2: 0.0,
        }
    }

    /// Infinite if the step jumps at all.
    pub fn peak_velocity_mm_s(&self) -> f64 {
        if self.initial_mm == self.final_mm {
            0.0
        } else {
            f64::INFINITY
        }
    }

    /// Infinite if the step jumps at all.
    pub fn peak_acceleration_mm_s2(&self) -> f64 {
        self.peak_velocity_mm_s()
    }

    /// Every parameter finite.
    pub fn validate(&self) -> Result<(), ReferenceError> {
        finite("initial_mm", self.initial_mm)?;
        finite("final_mm", self.final_mm)?;
        finite("at_s", self.at_s)
    }
}
