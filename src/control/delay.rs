//! The delay between sampling y_k and u_k taking effect at the motor, and the history of inputs
//! committed but not yet (fully) applied.
//!
//! With a delay of d = n + f samples (n whole, 0 ≤ f < 1), u_j acts from t_j + d·Ts on, so over
//! [t_k, t_k + Ts) the motor sees u_{k−n−1} for f·Ts and then u_{k−n} for (1 − f)·Ts. On this
//! system the delay is physical: an `SMO` write takes 1.13 ms on RS-232 at 115200 baud and USB adds
//! up to a 1 ms frame (control.md); a full sample of it makes every literal law unstable.

use super::{ControlError, SamplePeriod};

/// Longest delay the laws compensate, in samples.
pub const MAX_DELAY_SAMPLES: f64 = 8.0;

/// Inputs kept: at least ⌊MAX⌋ + 2 past values (the ESO's fractional average needs u_{k−n−1}),
/// rounded up to a power of two so the ring index is a mask, not a division.
const HISTORY_LEN: usize = (MAX_DELAY_SAMPLES as usize + 2).next_power_of_two();

/// A validated delay in samples, 0 ≤ d ≤ [`MAX_DELAY_SAMPLES`]; fractions allowed (0.25, 1.5, …).
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
pub struct DelaySamples(f64);

impl DelaySamples {
    /// No delay: the law's output acts at the instant of its sample.
    pub const ZERO: DelaySamples = DelaySamples(0.0);
    /// One full sample: the case of the goldens `*_d1`.
    pub const ONE: DelaySamples = DelaySamples(1.0);

    /// A delay of `samples` sample periods.
    pub fn new(samples: f64) -> Result<Self, ControlError> {
        if samples.is_finite() && (0.0..=MAX_DELAY_SAMPLES).contains(&samples) {
            Ok(DelaySamples(samples))
        } else {
            Err(ControlError::InvalidDelay {
                samples,
                max: MAX_DELAY_SAMPLES,
            })
        }
    }

    /// A delay of `delay_s` seconds on a loop of period `sample_period` (e.g. 1.13 ms at 1 kHz).
    pub fn from_seconds(delay_s: f64, sample_period: SamplePeriod) -> Result<Self, ControlError> {
        Self::new(delay_s / sample_period.seconds())
    }

    /// d in samples.
    #[inline]
    pub fn samples(self) -> f64 {
        self.0
    }

    /// n = ⌊d⌋.
    #[inline]
    pub fn whole(self) -> usize {
        self.0.floor() as usize
    }

    /// f = d − ⌊d⌋.
    #[inline]
    pub fn fraction(self) -> f64 {
        self.0 - self.0.floor()
    }

    /// True for d = 0.
    #[inline]
    pub fn is_zero(self) -> bool {
        self.0 == 0.0
    }
}

/// The last few committed (saturated) inputs, newest first; zero before the first step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommittedInputs {
    ring: [f64; HISTORY_LEN],
    newest: usize,
}

impl Default for CommittedInputs {
    fn default() -> Self {
        Self::new()
    }
}

impl CommittedInputs {
    /// Empty history: every past input reads 0 V (the motor was at rest before the run).
    pub const fn new() -> Self {
        Self {
            ring: [0.0; HISTORY_LEN],
            newest: 0,
        }
    }

    /// Records the input just committed.
    #[inline]
    pub fn push(&mut self, u_volts: f64) {
        self.newest = (self.newest + 1) % HISTORY_LEN;
        self.ring[self.newest] = u_volts;
    }

    /// The `age`-th most recent input (0 = the last one pushed).
    #[inline]
    pub fn latest(&self, age: usize) -> f64 {
        debug_assert!(age < HISTORY_LEN);
        self.ring[(self.newest + HISTORY_LEN - age) % HISTORY_LEN]
    }

    /// The mean input the motor sees over [t_k, t_k + Ts) when u_k has just been pushed and the
    /// delay is `delay`: f·u_{k−n−1} + (1 − f)·u_{k−n} (exactly u_{k−n} for a whole delay).
    #[inline]
    pub fn applied_over_current_period(&self, delay: DelaySamples) -> f64 {
        let n = delay.whole();
        let f = delay.fraction();
        if f == 0.0 {
            self.latest(n)
        } else {
            f * self.latest(n + 1) + (1.0 - f) * self.latest(n)
        }
    }

    /// Forgets everything (all past inputs 0 V).
    pub fn reset(&mut self) {
        *self = Self::new();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_parts() {
        let d = DelaySamples::new(1.5).unwrap();
        assert_eq!((d.whole(), d.fraction()), (1, 0.5));
        let d = DelaySamples::new(0.25).unwrap();
        assert_eq!((d.whole(), d.fraction()), (0, 0.25));
        assert!(DelaySamples::new(-0.1).is_err());
        assert!(DelaySamples::new(8.5).is_err());
        assert!(DelaySamples::new(f64::NAN).is_err());
        let d = DelaySamples::from_seconds(1.13e-3, SamplePeriod::DEFAULT).unwrap();
        assert!((d.samples() - 1.13).abs() < 1e-12);
    }

    #[test]
    fn history_and_applied_input() {
        let mut h = CommittedInputs::new();
        for u in 1..=12 {
            h.push(u as f64);
        }
        assert_eq!(h.latest(0), 12.0);
        assert_eq!(h.latest(3), 9.0);
        assert_eq!(h.applied_over_current_period(DelaySamples::ZERO), 12.0);
        assert_eq!(h.applied_over_current_period(DelaySamples::ONE), 11.0);
        let quarter = DelaySamples::new(0.25).unwrap();
        assert_eq!(
            h.applied_over_current_period(quarter),
            0.25 * 11.0 + 0.75 * 12.0
        );
        h.reset();
        assert_eq!(h.latest(1), 0.0);
    }
}
