//! x_d = offset + A sin(2πft + φ): the paper's continuous test wave (1, 5, 10 Hz).

use super::{ReferenceError, ReferenceSample, finite};
use std::f64::consts::PI;

/// A sine wave; with φ = 0 it starts at the offset going up, as the paper's runs do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sine {
    /// A, peak deviation from the offset (mm). The paper's "amplitude 2 mm" may mean ±2 or ±1 mm.
    pub amplitude_mm: f64,
    /// f (Hz).
    pub frequency_hz: f64,
    /// φ (rad).
    pub phase_rad: f64,
    /// Centre of the wave (mm).
    pub offset_mm: f64,
}

impl Sine {
    /// A sin(2πft), starting at 0 going up.
    pub fn new(amplitude_mm: f64, frequency_hz: f64) -> Self {
        Self {
            amplitude_mm,
            frequency_hz,
            phase_rad: 0.0,
            offset_mm: 0.0,
        }
    }

    /// x_d, x_d', x_d'' at `t_s`.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        let a = self.amplitude_mm;
        let w = 2.0 * PI * self.frequency_hz;
        let (s, c) = (w * t_s + self.phase_rad).sin_cos();
        ReferenceSample {
            position_mm: self.offset_mm + a * s,
            velocity_mm_s: a * w * c,
            acceleration_mm_s2: -a * w * w * s,
        }
    }

    /// A·2πf (mm/s).
    pub fn peak_velocity_mm_s(&self) -> f64 {
        (self.amplitude_mm * 2.0 * PI * self.frequency_hz).abs()
    }

    /// A·(2πf)² (mm/s²).
    pub fn peak_acceleration_mm_s2(&self) -> f64 {
        (self.amplitude_mm * (2.0 * PI * self.frequency_hz).powi(2)).abs()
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
