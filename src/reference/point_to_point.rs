//! Smooth point-to-point move: the minimum-jerk quintic, which starts and ends at rest with zero
//! acceleration, so a surgical approach or retract never asks the motor for a jump.
//!
//! With τ = t/D and Δ = b − a: x = a + Δ(10τ³ − 15τ⁴ + 6τ⁵), x' = Δ/D·30τ²(1 − τ)²,
//! x'' = Δ/D²·60τ(1 − τ)(1 − 2τ). Peaks: |x'| = 1.875|Δ|/D at τ = ½, |x''| = (10/√3)|Δ|/D² at
//! τ = ½ ∓ √3/6, |x'''| = 60|Δ|/D³ at the ends.

use super::{ReferenceError, ReferenceSample, finite, positive_duration};

/// Peak |x'| of the quintic per |Δ|/D.
const PEAK_VELOCITY_FACTOR: f64 = 1.875;
/// Peak |x''| of the quintic per |Δ|/D², 10/√3.
const PEAK_ACCELERATION_FACTOR: f64 = 5.773_502_691_896_258;

/// A minimum-jerk move from `from_mm` to `to_mm` in `duration_s`; at rest before and after.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointToPoint {
    from_mm: f64,
    to_mm: f64,
    duration_s: f64,
}

impl PointToPoint {
    /// The move; the duration must be positive and everything finite.
    pub fn new(from_mm: f64, to_mm: f64, duration_s: f64) -> Result<Self, ReferenceError> {
        finite("from_mm", from_mm)?;
        finite("to_mm", to_mm)?;
        positive_duration("duration_s", duration_s)?;
        Ok(Self {
            from_mm,
            to_mm,
            duration_s,
        })
    }

    /// Start position (mm).
    pub fn from_mm(&self) -> f64 {
        self.from_mm
    }

    /// End position (mm).
    pub fn to_mm(&self) -> f64 {
        self.to_mm
    }

    /// Duration of the move (s).
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// x_d, x_d', x_d'' at `t_s` (clamped to the move: `from` before 0, `to` after D, at rest).
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        let d = self.duration_s;
        if t_s <= 0.0 {
            return ReferenceSample {
                position_mm: self.from_mm,
                ..ReferenceSample::default()
            };
        }
        if t_s >= d {
            return ReferenceSample {
                position_mm: self.to_mm,
                ..ReferenceSample::default()
            };
        }
        let delta = self.to_mm - self.from_mm;
        let tau = t_s / d;
        let tau2 = tau * tau;
        let one_minus = 1.0 - tau;
        ReferenceSample {
            position_mm: self.from_mm + delta * tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau)),
            velocity_mm_s: delta / d * 30.0 * tau2 * one_minus * one_minus,
            acceleration_mm_s2: delta / (d * d) * 60.0 * tau * one_minus * (1.0 - 2.0 * tau),
        }
    }

    /// 1.875|Δ|/D (mm/s), reached half way.
    pub fn peak_velocity_mm_s(&self) -> f64 {
        PEAK_VELOCITY_FACTOR * (self.to_mm - self.from_mm).abs() / self.duration_s
    }

    /// (10/√3)|Δ|/D² (mm/s²).
    pub fn peak_acceleration_mm_s2(&self) -> f64 {
        PEAK_ACCELERATION_FACTOR * (self.to_mm - self.from_mm).abs()
            / (self.duration_s * self.duration_s)
    }

    /// The shortest duration that keeps the move within both limits (for planning a surgery step).
    pub fn shortest_duration_s(
        distance_mm: f64,
        max_velocity_mm_s: f64,
        max_acceleration_mm_s2: f64,
    ) -> f64 {
        let d = distance_mm.abs();
        (PEAK_VELOCITY_FACTOR * d / max_velocity_mm_s)
            .max((PEAK_ACCELERATION_FACTOR * d / max_acceleration_mm_s2).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peaks_are_the_sampled_maxima() {
        let m = PointToPoint::new(1.0, -2.0, 0.3).unwrap();
        let (mut v, mut a) = (0.0f64, 0.0f64);
        for i in 0..=30_000 {
            let s = m.sample(0.3 * i as f64 / 30_000.0);
            v = v.max(s.velocity_mm_s.abs());
            a = a.max(s.acceleration_mm_s2.abs());
        }
        assert!((v - m.peak_velocity_mm_s()).abs() < 1e-9 * v);
        assert!((a - m.peak_acceleration_mm_s2()).abs() < 1e-6 * a);
        let d = PointToPoint::shortest_duration_s(3.0, v, a);
        assert!((d - 0.3).abs() < 1e-6, "{d}");
        assert!(PointToPoint::new(0.0, 1.0, 0.0).is_err());
        assert!(PointToPoint::new(f64::NAN, 1.0, 1.0).is_err());
    }
}
