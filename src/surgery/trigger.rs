//! Evaluating a step's triggers on one sample: debounce counters, the force-drop window over a
//! fixed ring of recent forces, position goals resolved when the step starts.
//!
//! No allocation after [`ForceHistory::new`]: the ring is sized once for the longest drop window
//! of the procedure, the per-trigger states live in a fixed array of the sequencer.

use super::procedure::{Condition, PositionTarget};

/// The recent forces (N), newest last, in a fixed ring. A lost force sample is pushed as the last
/// valid value held, so that the ring stays aligned with the samples.
#[derive(Debug, Clone)]
pub(crate) struct ForceHistory {
    values: Vec<f64>,
    head: usize,
    len: usize,
}

impl ForceHistory {
    /// A ring of `capacity` samples (at least 1).
    pub(crate) fn new(capacity: usize) -> Self {
        Self {
            values: vec![0.0; capacity.max(1)],
            head: 0,
            len: 0,
        }
    }

    /// Appends the newest force, dropping the oldest when full.
    #[inline]
    pub(crate) fn push(&mut self, force_n: f64) {
        let capacity = self.values.len();
        self.values[(self.head + self.len) % capacity] = force_n;
        if self.len < capacity {
            self.len += 1;
        } else {
            self.head = (self.head + 1) % capacity;
        }
    }

    /// The largest of the newest `n` forces (fewer if the ring holds fewer).
    #[inline]
    pub(crate) fn peak_of_last(&self, n: usize) -> f64 {
        let n = n.min(self.len);
        let capacity = self.values.len();
        (0..n)
            .map(|i| self.values[(self.head + self.len - 1 - i) % capacity])
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// What one sample shows the triggers of the running step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Observation<'a> {
    /// Time since the step started (s).
    pub(crate) time_in_step_s: f64,
    /// Samples of this step so far, this one included.
    pub(crate) samples_in_step: usize,
    /// The position, if the encoder reading of this sample is valid (mm).
    pub(crate) position_mm: Option<f64>,
    /// The force, if the force reading of this sample is valid (N).
    pub(crate) force_n: Option<f64>,
    /// Consecutive lost samples so far, the worse of the two sensors.
    pub(crate) lost_samples: u32,
    /// The recent forces.
    pub(crate) history: &'a ForceHistory,
    /// The loop period (s).
    pub(crate) sample_period_s: f64,
}

/// The state of one trigger during one run of its step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct TriggerState {
    /// Consecutive samples the condition held.
    debounce: u32,
    /// It fired in this run of the step (each trigger fires once per step).
    pub(crate) fired: bool,
    /// `position_reached`: the goal (mm) and the direction it is approached from (+1, −1, 0).
    goal: Option<(f64, f64)>,
}

impl TriggerState {
    /// Armed for a step that starts with its reference at `step_start_mm`.
    pub(crate) fn arm(condition: &Condition, step_start_mm: f64) -> Self {
        let goal = match *condition {
            Condition::PositionReached { target } => {
                let goal = match target {
                    PositionTarget::Absolute { position_mm } => position_mm,
                    PositionTarget::Relative { distance_mm } => step_start_mm + distance_mm,
                };
                let direction = if goal > step_start_mm {
                    1.0
                } else if goal < step_start_mm {
                    -1.0
                } else {
                    0.0
                };
                Some((goal, direction))
            }
            _ => None,
        };
        Self {
            debounce: 0,
            fired: false,
            goal,
        }
    }

    /// Whether `condition` holds on this sample (debounce counted). A lost reading neither counts
    /// towards a debounce nor resets it.
    #[inline]
    pub(crate) fn check(&mut self, condition: &Condition, obs: &Observation<'_>) -> bool {
        match *condition {
            Condition::ForceAbove {
                force_above_n,
                debounce_samples,
            } => self.debounced(obs.force_n.map(|f| f >= force_above_n), debounce_samples),
            Condition::ForceBelow {
                force_below_n,
                debounce_samples,
            } => self.debounced(obs.force_n.map(|f| f <= force_below_n), debounce_samples),
            Condition::ForceDrop {
                drop_percent,
                within_ms,
                from_at_least_n,
            } => {
                let Some(force_n) = obs.force_n else {
                    return false;
                };
                // A window of Y ms spans the samples from t − Y to t: ⌊Y/Ts⌋ + 1 of them.
                let window = (within_ms * 1e-3 / obs.sample_period_s + 1e-9).floor() as usize + 1;
                let peak = obs.history.peak_of_last(window.min(obs.samples_in_step));
                peak >= from_at_least_n && force_n < peak * (1.0 - drop_percent / 100.0)
            }
            Condition::PositionReached { .. } => match (self.goal, obs.position_mm) {
                (Some((goal, direction)), Some(position)) => (position - goal) * direction >= 0.0,
                _ => false,
            },
            Condition::Timeout { after_s } => obs.time_in_step_s >= after_s - 1e-9,
            Condition::SensorLoss { tolerance_samples } => obs.lost_samples > tolerance_samples,
        }
    }

    fn debounced(&mut self, holds: Option<bool>, samples: u32) -> bool {
        match holds {
            Some(true) => self.debounce += 1,
            Some(false) => self.debounce = 0,
            None => {}
        }
        self.debounce >= samples
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(
        history: &ForceHistory,
        force_n: Option<f64>,
        samples_in_step: usize,
    ) -> Observation<'_> {
        Observation {
            time_in_step_s: 0.0,
            samples_in_step,
            position_mm: Some(0.0),
            force_n,
            lost_samples: 0,
            history,
            sample_period_s: 1e-3,
        }
    }

    #[test]
    fn ring_keeps_the_newest() {
        let mut h = ForceHistory::new(3);
        assert_eq!(h.peak_of_last(3), f64::NEG_INFINITY);
        for f in [1.0, 5.0, 2.0, 3.0] {
            h.push(f);
        }
        assert_eq!(h.peak_of_last(1), 3.0);
        assert_eq!(h.peak_of_last(3), 5.0);
        assert_eq!(h.peak_of_last(2), 3.0);
        assert_eq!(h.peak_of_last(10), 5.0);
    }

    #[test]
    fn debounce_needs_consecutive_samples_and_skips_lost_ones() {
        let c = Condition::ForceAbove {
            force_above_n: 0.03,
            debounce_samples: 3,
        };
        let h = ForceHistory::new(1);
        let mut s = TriggerState::arm(&c, 0.0);
        let sequence = [
            (Some(0.031), false),
            (Some(0.032), false),
            (Some(0.029), false), // resets
            (Some(0.030), false),
            (None, false), // lost: neither counts nor resets
            (Some(0.033), false),
            (Some(0.034), true),
        ];
        for (i, (force, expected)) in sequence.into_iter().enumerate() {
            assert_eq!(s.check(&c, &obs(&h, force, i + 1)), expected, "sample {i}");
        }
    }

    #[test]
    fn a_tear_is_a_drop_within_the_window_from_a_real_force() {
        let c = Condition::ForceDrop {
            drop_percent: 50.0,
            within_ms: 5.0,
            from_at_least_n: 0.01,
        };
        let mut h = ForceHistory::new(64);
        let mut s = TriggerState::arm(&c, 0.0);
        // Rising to 0.12 N, then the tear: 0.12 → 0.05 within 3 ms.
        let forces = [0.10, 0.11, 0.12, 0.09, 0.07, 0.05];
        let mut fired_at = None;
        for (i, f) in forces.into_iter().enumerate() {
            h.push(f);
            if s.check(&c, &obs(&h, Some(f), i + 1)) && fired_at.is_none() {
                fired_at = Some(i);
            }
        }
        assert_eq!(
            fired_at,
            Some(5),
            "0.05 < 0.5 × 0.12 first at the last sample"
        );
        // A slow fall over more than the window is no tear.
        let mut h = ForceHistory::new(64);
        let mut s = TriggerState::arm(&c, 0.0);
        for i in 0..40 {
            let f = 0.12 - 0.002 * i as f64;
            h.push(f);
            assert!(!s.check(&c, &obs(&h, Some(f), i + 1)), "sample {i}");
        }
        // Drops near zero are below `from_at_least_n`.
        let mut h = ForceHistory::new(64);
        let mut s = TriggerState::arm(&c, 0.0);
        for (i, f) in [0.008, 0.001].into_iter().enumerate() {
            h.push(f);
            assert!(!s.check(&c, &obs(&h, Some(f), i + 1)));
        }
        // The window does not reach back before the step's start.
        let mut h = ForceHistory::new(64);
        let mut s = TriggerState::arm(&c, 0.0);
        h.push(0.12);
        h.push(0.05);
        assert!(!s.check(&c, &obs(&h, Some(0.05), 1)));
    }

    #[test]
    fn position_goals_are_approached_from_the_start_side() {
        let h = ForceHistory::new(1);
        let c = Condition::PositionReached {
            target: PositionTarget::Relative { distance_mm: -0.5 },
        };
        let mut s = TriggerState::arm(&c, 10.0);
        let at = |x: f64| Observation {
            position_mm: Some(x),
            ..obs(&h, None, 1)
        };
        assert!(!s.check(&c, &at(9.6)));
        assert!(s.check(&c, &at(9.5)));
        assert!(!s.check(
            &c,
            &Observation {
                position_mm: None,
                ..at(9.0)
            }
        ));
    }

    #[test]
    fn timeout_and_sensor_loss() {
        let h = ForceHistory::new(1);
        let t = Condition::Timeout { after_s: 0.2 };
        let mut s = TriggerState::arm(&t, 0.0);
        let o = |time_in_step_s, lost_samples| Observation {
            time_in_step_s,
            lost_samples,
            ..obs(&h, None, 1)
        };
        assert!(!s.check(&t, &o(0.199, 0)));
        assert!(s.check(&t, &o(0.2, 0)));
        let l = Condition::SensorLoss {
            tolerance_samples: 1,
        };
        assert!(!s.check(&l, &o(0.0, 1)));
        assert!(s.check(&l, &o(0.0, 2)));
    }
}
