//! Reference trajectories x_d(t) with analytic x_d' and x_d'' (mm, mm/s, mm/s²).
//!
//! Each is a plain struct with `sample(&self, t_s) -> ReferenceSample`; [`Reference`] dispatches
//! over them without a trait object and without allocating, so the 1 kHz loop samples it freely
//! (a [`Sequence`] allocates its segment list once, when it is built).
//!
//! Phase convention of the paper's runs: periodic waves start at x_d(0) = offset going up
//! (sine A sin 2πft, triangle with slope +4Af). Where a wave has corners or jumps (triangle, step)
//! the derivatives given are those of the smooth pieces: the impulses are dropped (control.md).

pub mod constant_velocity;
pub mod point_to_point;
pub mod sequence;
pub mod sine;
pub mod step;
pub mod triangle;

pub use constant_velocity::ConstantVelocity;
pub use point_to_point::PointToPoint;
pub use sequence::{Segment, Sequence};
pub use sine::Sine;
pub use step::Step;
pub use triangle::Triangle;

/// The desired trajectory at one instant, with analytic derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReferenceSample {
    /// x_d (mm).
    pub position_mm: f64,
    /// x_d' (mm/s).
    pub velocity_mm_s: f64,
    /// x_d'' (mm/s²).
    pub acceleration_mm_s2: f64,
}

/// Errors of building a reference.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// A parameter is NaN or infinite.
    #[error("reference parameter `{parameter}` is not finite ({value})")]
    NotFinite { parameter: &'static str, value: f64 },
    /// A duration is zero or negative.
    #[error("reference duration `{parameter}` must be positive, got {value} s")]
    NonPositiveDuration { parameter: &'static str, value: f64 },
    /// A frequency is negative.
    #[error("reference frequency must not be negative, got {value} Hz")]
    NegativeFrequency { value: f64 },
}

pub(crate) fn finite(parameter: &'static str, value: f64) -> Result<(), ReferenceError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ReferenceError::NotFinite { parameter, value })
    }
}

pub(crate) fn positive_duration(parameter: &'static str, value: f64) -> Result<(), ReferenceError> {
    finite(parameter, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(ReferenceError::NonPositiveDuration { parameter, value })
    }
}

/// Any reference, dispatched by `match`.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// A sin(2πft + φ) + offset.
    Sine(Sine),
    /// Triangle wave, same phase convention as the sine.
    Triangle(Triangle),
    /// x0 + v t.
    ConstantVelocity(ConstantVelocity),
    /// Minimum-jerk move a → b.
    PointToPoint(PointToPoint),
    /// A step.
    Step(Step),
    /// Segments back to back.
    Sequence(Sequence),
}

impl Reference {
    /// x_d, x_d', x_d'' at `t_s` seconds from the reference's start.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        match self {
            Reference::Sine(r) => r.sample(t_s),
            Reference::Triangle(r) => r.sample(t_s),
            Reference::ConstantVelocity(r) => r.sample(t_s),
            Reference::PointToPoint(r) => r.sample(t_s),
            Reference::Step(r) => r.sample(t_s),
            Reference::Sequence(r) => r.sample(t_s),
        }
    }

    /// `sine`, `triangle`, `constant_velocity`, `point_to_point`, `step` or `sequence`.
    pub fn name(&self) -> &'static str {
        match self {
            Reference::Sine(_) => "sine",
            Reference::Triangle(_) => "triangle",
            Reference::ConstantVelocity(_) => "constant_velocity",
            Reference::PointToPoint(_) => "point_to_point",
            Reference::Step(_) => "step",
            Reference::Sequence(_) => "sequence",
        }
    }

    /// Checks every parameter (finite, non-negative frequency, positive durations).
    pub fn validate(&self) -> Result<(), ReferenceError> {
        match self {
            Reference::Sine(r) => r.validate(),
            Reference::Triangle(r) => r.validate(),
            Reference::ConstantVelocity(r) => r.validate(),
            Reference::PointToPoint(_) => Ok(()), // validated when built
            Reference::Step(r) => r.validate(),
            Reference::Sequence(_) => Ok(()), // validated segment by segment when built
        }
    }

    /// Supremum of |x_d'| over all time (mm/s); infinite where the position jumps (a step).
    pub fn peak_velocity_mm_s(&self) -> f64 {
        match self {
            Reference::Sine(r) => r.peak_velocity_mm_s(),
            Reference::Triangle(r) => r.peak_velocity_mm_s(),
            Reference::ConstantVelocity(r) => r.velocity_mm_s.abs(),
            Reference::PointToPoint(r) => r.peak_velocity_mm_s(),
            Reference::Step(r) => r.peak_velocity_mm_s(),
            Reference::Sequence(r) => r.peak_velocity_mm_s(),
        }
    }

    /// Supremum of |x_d''| over all time (mm/s²); infinite where the velocity jumps (triangle
    /// corners, a step, a velocity jump at a sequence joint), although `sample` drops those impulses.
    pub fn peak_acceleration_mm_s2(&self) -> f64 {
        match self {
            Reference::Sine(r) => r.peak_acceleration_mm_s2(),
            Reference::Triangle(r) => r.peak_acceleration_mm_s2(),
            Reference::ConstantVelocity(_) => 0.0,
            Reference::PointToPoint(r) => r.peak_acceleration_mm_s2(),
            Reference::Step(r) => r.peak_acceleration_mm_s2(),
            Reference::Sequence(r) => r.peak_acceleration_mm_s2(),
        }
    }
}

macro_rules! from_variant {
    ($($ty:ident),*) => {$(
        impl From<$ty> for Reference {
            fn from(r: $ty) -> Self {
                Reference::$ty(r)
            }
        }
    )*};
}
from_variant!(
    Sine,
    Triangle,
    ConstantVelocity,
    PointToPoint,
    Step,
    Sequence
);
