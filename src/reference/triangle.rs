//! Triangle wave: the paper's discontinuous-derivative test (1, 5, 10 Hz). Its harmonics need
//! bandwidth: with 10 V on (47) no causal controller gets e_max below ≈ 0.061 mm at 5 Hz or
//! 0.234 mm at 10 Hz at ±2 mm (control.md).

use super::{ReferenceError, ReferenceSample, finite};
use std::f64::consts::PI;

/// A triangle wave: with φ = 0 it starts at the offset going up with slope 4Af, peaks at
/// t = 1/(4f), like A sin 2πft. x_d'' = 0: the corner impulses are dropped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    /// A, peak deviation from the offset (mm).
    pub amplitude_mm: f64,
    /// f (Hz).
    pub frequency_hz: f64,
    /// φ (rad), same meaning as for the sine (2π = one period).
    pub phase_rad: f64,
    /// Centre of the wave (mm).
    pub offset_mm: f64,
}

impl Triangle {
    /// Starts at 0 going up.
    pub fn new(amplitude_mm: f64, frequency_hz: f64) -> Self {
        Self {
            amplitude_mm,
            frequency_hz,
            phase_rad: 0.0,
            offset_mm: 0.0,
        }
    }

    /// x_d, x_d' (right derivative at a corner), x_d'' = 0 at `t_s`.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        let a = self.amplitude_mm;
        let p = (self.frequency_hz * t_s + self.phase_rad / (2.0 * PI)).rem_euclid(1.0);
        let slope = 4.0 * a * self.frequency_hz;
        let (position, velocity) = if p < 0.25 {
            (4.0 * a * p, slope)
        } else if p < 0.75 {
            (a * (2.0 - 4.0 * p), -slope)
        } else {
            (a * (4.0 * p - 4.0), slope)
        };
        ReferenceSample {
            position_mm: self.offset_mm + position,
            velocity_mm_s: velocity,
            acceleration_mm_s2: 0.0,
        }
    }

    /// 4Af (mm/s).
    pub fn peak_velocity_mm_s(&self) -> f64 {
        (4.0 * self.amplitude_mm * self.frequency_hz).abs()
    }

    /// Infinite at the corners (unless the wave is flat), although `sample` gives 0.
    pub fn peak_acceleration_mm_s2(&self) -> f64 {
        if self.amplitude_mm == 0.0 || self.frequency_hz == 0.0 {
            0.0
        } else {
            f64::INFINITY
        }
    }

    /// Every parameter finite, f ≥ 0.
    pub fn validate(&self) -> Result<(), ReferenceError> {
        finite("amplitude_mm", self.amplitude_mm)?;
        finite("frequency_hz", self.frequency_hz)?;
        finite("phase_rad", self.phase_rad)?;
        finite("offset_mm", self.offset_mm)?;
        if self.frequency_hz < 0.0 {
            return Err(ReferenceError::NegativeFrequency {
                value: self.frequency_hz,
            });
        }
        Ok(())
    }
}
