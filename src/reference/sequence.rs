//! Segments back to back, continuous in position: the base of a surgical procedure
//! (approach, hold, myringotomy, insertion, retract).
//!
//! Each segment runs its own reference on its local time τ = t − t_start and is shifted so that it
//! starts exactly where the previous one ended: x_d(t) = x_joint + x_seg(τ) − x_seg(0). Position is
//! therefore continuous at every joint by construction; velocity is continuous where the pieces
//! agree (a [`Sequence::move_to`] between holds is continuous to the second derivative).
//! Before t = 0 the sequence rests at its start, after its end at its end position.
//! Building allocates (the segment list); sampling never does.

use super::{
    ConstantVelocity, PointToPoint, Reference, ReferenceError, ReferenceSample, finite,
    positive_duration,
};

/// One segment: a reference run on local time for `duration_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    reference: Reference,
    duration_s: f64,
    start_s: f64,
    joint_mm: f64,
    origin_mm: f64,
}

impl Segment {
    /// The reference (unshifted) this segment runs.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Length (s).
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Start time within the sequence (s).
    pub fn start_s(&self) -> f64 {
        self.start_s
    }

    /// Position at the segment's start (mm).
    pub fn start_mm(&self) -> f64 {
        self.joint_mm
    }

    /// The segment's sample at local time `tau_s`, shifted to start at its joint.
    #[inline]
    fn sample_local(&self, tau_s: f64) -> ReferenceSample {
        let s = self.reference.sample(tau_s);
        ReferenceSample {
            position_mm: self.joint_mm + (s.position_mm - self.origin_mm),
            ..s
        }
    }

    /// Position at the segment's end (mm).
    pub fn end_mm(&self) -> f64 {
        self.sample_local(self.duration_s).position_mm
    }
}

/// Segments back to back from a start position.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    start_mm: f64,
    segments: Vec<Segment>,
}

impl Sequence {
    /// An empty sequence resting at `start_mm`.
    pub fn new(start_mm: f64) -> Result<Self, ReferenceError> {
        finite("start_mm", start_mm)?;
        Ok(Self {
            start_mm,
            segments: Vec::new(),
        })
    }

    /// Appends `reference` for `duration_s`, shifted to start where the sequence now ends.
    pub fn push(
        &mut self,
        reference: impl Into<Reference>,
        duration_s: f64,
    ) -> Result<&mut Self, ReferenceError> {
        let reference = reference.into();
        positive_duration("duration_s", duration_s)?;
        reference.validate()?;
        let start_s = self.duration_s();
        positive_duration("end of sequence", start_s + duration_s)?;
        let joint_mm = self.end_position_mm();
        let origin_mm = reference.sample(0.0).position_mm;
        self.segments.push(Segment {
            reference,
            duration_s,
            start_s,
            joint_mm,
            origin_mm,
        });
        Ok(self)
    }

    /// Appends a hold at the current end position.
    pub fn hold(&mut self, duration_s: f64) -> Result<&mut Self, ReferenceError> {
        let here = self.end_position_mm();
        self.push(ConstantVelocity::hold(here), duration_s)
    }

    /// Appends a minimum-jerk move from the current end position to `target_mm`.
    pub fn move_to(
        &mut self,
        target_mm: f64,
        duration_s: f64,
    ) -> Result<&mut Self, ReferenceError> {
        let here = self.end_position_mm();
        self.push(PointToPoint::new(here, target_mm, duration_s)?, duration_s)
    }

    /// Appends a ramp at `velocity_mm_s` from the current end position.
    pub fn ramp(
        &mut self,
        velocity_mm_s: f64,
        duration_s: f64,
    ) -> Result<&mut Self, ReferenceError> {
        let here = self.end_position_mm();
        self.push(ConstantVelocity::new(here, velocity_mm_s), duration_s)
    }

    /// The segments, in order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Start position (mm).
    pub fn start_position_mm(&self) -> f64 {
        self.start_mm
    }

    /// Position at the end of the last segment (the start if empty) (mm).
    pub fn end_position_mm(&self) -> f64 {
        self.segments.last().map_or(self.start_mm, Segment::end_mm)
    }

    /// Total length (s).
    pub fn duration_s(&self) -> f64 {
        self.segments
            .last()
            .map_or(0.0, |s| s.start_s + s.duration_s)
    }

    /// The segment running at `t_s` and the local time in it; `None` before 0 and from the end on.
    /// At a joint the later segment is the one running.
    #[inline]
    pub fn segment_at(&self, t_s: f64) -> Option<(usize, f64)> {
        let inside = t_s >= 0.0 && t_s < self.duration_s(); // false for NaN too
        if !inside {
            return None;
        }
        let index = self
            .segments
            .partition_point(|s| s.start_s <= t_s)
            .saturating_sub(1);
        Some((index, t_s - self.segments[index].start_s))
    }

    /// x_d, x_d', x_d'' at `t_s` seconds from the sequence's start.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        match self.segment_at(t_s) {
            Some((index, tau_s)) => self.segments[index].sample_local(tau_s),
            None => {
                let position_mm = if t_s < 0.0 {
                    self.start_mm
                } else {
                    self.end_position_mm()
                };
                ReferenceSample {
                    position_mm,
                    ..ReferenceSample::default()
                }
            }
        }
    }

    /// Largest peak velocity of the segments (mm/s).
    pub fn peak_velocity_mm_s(&self) -> f64 {
        self.segments
            .iter()
            .map(|s| s.reference.peak_velocity_mm_s())
            .fold(0.0, f64::max)
    }

    /// Largest peak acceleration of the segments, infinite if the velocity jumps at a joint or at
    /// either end (mm/s²).
    pub fn peak_acceleration_mm_s2(&self) -> f64 {
        let mut velocity_before = 0.0;
        let mut peak = 0.0f64;
        for s in &self.segments {
            let start = s.sample_local(0.0).velocity_mm_s;
            if (start - velocity_before).abs() > 1e-9 {
                return f64::INFINITY;
            }
            peak = peak.max(s.reference.peak_acceleration_mm_s2());
            velocity_before = s.sample_local(s.duration_s).velocity_mm_s;
        }
        if velocity_before.abs() > 1e-9 {
            f64::INFINITY
        } else {
            peak
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::Sine;

    #[test]
    fn builds_a_procedure_like_sequence() {
        let mut s = Sequence::new(0.5).unwrap();
        s.move_to(2.0, 0.4)
            .unwrap()
            .hold(0.1)
            .unwrap()
            .ramp(-1.0, 0.35)
            .unwrap()
            .move_to(0.5, 0.3)
            .unwrap();
        assert_eq!(s.segments().len(), 4);
        assert!((s.duration_s() - 1.15).abs() < 1e-12);
        assert!((s.end_position_mm() - 0.5).abs() < 1e-12);
        assert_eq!(s.sample(-1.0).position_mm, 0.5);
        assert_eq!(s.sample(10.0).position_mm, 0.5);
        assert_eq!(s.segment_at(0.45).map(|(i, _)| i), Some(1));
        assert_eq!(s.segment_at(0.4).map(|(i, _)| i), Some(1));
        // The ramp starts and ends with a velocity jump.
        assert_eq!(s.peak_acceleration_mm_s2(), f64::INFINITY);
        let mut smooth = Sequence::new(0.0).unwrap();
        smooth
            .move_to(1.0, 0.5)
            .unwrap()
            .hold(0.2)
            .unwrap()
            .move_to(0.0, 0.5)
            .unwrap();
        assert!(smooth.peak_acceleration_mm_s2().is_finite());
        assert!((smooth.peak_velocity_mm_s() - 3.75).abs() < 1e-12);
    }

    #[test]
    fn a_sine_segment_is_shifted_to_the_joint() {
        let mut s = Sequence::new(1.0).unwrap();
        let sine = Sine {
            phase_rad: 1.0,
            ..Sine::new(0.2, 5.0)
        };
        s.push(sine, 0.3).unwrap();
        assert_eq!(s.sample(0.0).position_mm, 1.0);
        assert!(s.push(Sine::new(1.0, 1.0), 0.0).is_err());
        assert!(s.push(Sine::new(f64::NAN, 1.0), 1.0).is_err());
    }
}
