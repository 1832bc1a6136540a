//! The on_abort execution: what happens after the sequencer reports [`SequencerEvent::Aborted`],
//! sample by sample, as a small state machine shared by the offline loop ([`super::offline`]) and
//! the 1 kHz runtime (`crate::runtime`), so the two cannot differ.
//!
//! The procedure's `[[on_abort]]` actions run in file order, starting on the sample of the abort:
//! `output_zero` and `stop_all` take no time (the caller drives 0 V and, live, writes `#24`),
//! `hold` keeps the drive at 0 for its duration, and `retract` asks the sequencer for the
//! retract reference ([`Sequencer::begin_retract`]); if the sequencer agrees, the law drives
//! again (the caller resets it first: its integrators wound up against whatever caused the
//! abort), otherwise the drive stays 0 and the sequence is over. A second abort (a limit trips
//! during the retract) starts the sequence again from its first action.
//!
//! No allocation: the caller gets each executed step through a closure.

use super::event::SequencerEvent;
use super::procedure::AbortAction;
use super::sequencer::{Sequencer, SequencerError};

/// Sample times carry rounding from k·Ts: a hold that ends "at" a sample ends on it.
const EDGE_S: f64 = 1e-9;

/// One step the sequence executed on a sample.
#[derive(Debug, Clone, PartialEq)]
pub enum AbortStep {
    /// An action began at `t_s` (for `retract`, followed by one of the two below).
    Action {
        /// When (procedure time, s).
        t_s: f64,
        /// Which.
        action: AbortAction,
    },
    /// The sequencer began the retract: reset the law, let the drive through again.
    RetractStarted(SequencerEvent),
    /// The sequencer refused the retract (sensors not healthy, no retract, ...): drive 0, done.
    RetractRefused(SequencerError),
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    /// No abort: the law drives the procedure.
    Idle,
    /// Action `next` is due at `wait_until_s`; the drive is 0 meanwhile.
    Running { next: usize, wait_until_s: f64 },
    /// The retract runs: the law drives the retract reference.
    Retracting,
    /// Nothing more to do: drive 0.
    Off,
}

/// Where the on_abort execution stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AbortSequence {
    state: State,
}

impl Default for AbortSequence {
    fn default() -> Self {
        Self::new()
    }
}

impl AbortSequence {
    /// No abort yet.
    pub fn new() -> Self {
        Self { state: State::Idle }
    }

    /// The sequencer aborted on the sample at `t_s`: the first action is due on it.
    pub fn start(&mut self, t_s: f64) {
        self.state = State::Running {
            next: 0,
            wait_until_s: t_s,
        };
    }

    /// Runs every action due at `t_s`, in order, reporting each through `on_step`.
    pub fn advance(
        &mut self,
        t_s: f64,
        actions: &[AbortAction],
        sequencer: &mut Sequencer,
        mut on_step: impl FnMut(AbortStep),
    ) {
        while let State::Running { next, wait_until_s } = self.state {
            if t_s < wait_until_s - EDGE_S {
                return;
            }
            let Some(&action) = actions.get(next) else {
                self.state = State::Off;
                return;
            };
            on_step(AbortStep::Action { t_s, action });
            self.state = State::Running {
                next: next + 1,
                wait_until_s: t_s,
            };
            match action {
                AbortAction::OutputZero | AbortAction::StopAll => {}
                AbortAction::Hold { duration_s } => {
                    self.state = State::Running {
                        next: next + 1,
                        wait_until_s: t_s + duration_s,
                    };
                }
                AbortAction::Retract { .. } => match sequencer.begin_retract(t_s) {
                    Ok(event) => {
                        self.state = State::Retracting;
                        on_step(AbortStep::RetractStarted(event));
                    }
                    Err(e) => {
                        self.state = State::Off;
                        on_step(AbortStep::RetractRefused(e));
                    }
                },
            }
        }
    }

    /// The law drives this sample (no abort, or the retract runs); otherwise the drive is 0.
    pub fn law_drives(&self) -> bool {
        matches!(self.state, State::Idle | State::Retracting)
    }

    /// An abort happened (the sequence runs, retracts or is over).
    pub fn is_started(&self) -> bool {
        self.state != State::Idle
    }

    /// Nothing more will happen: every action ran and no retract drives.
    pub fn is_off(&self) -> bool {
        self.state == State::Off
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::SamplePeriod;
    use crate::surgery::{Procedure, RuntimeAbort, SensorView};

    const PROCEDURE: &str = r#"
        [procedure]
        name = "forward"
        start_mm = 9.0
        [limits]
        travel_min_mm = 8.5
        travel_max_mm = 9.5
        force_max_n = 0.3
        velocity_max_mm_s = 10.0
        acceleration_max_mm_s2 = 500.0
        total_time_s = 1.0
        sensor_loss_samples = 1
        [[steps]]
        name = "forward"
        kind = "move"
        distance_mm = 0.2
        duration_s = 0.2
        [[on_abort]]
        action = "output_zero"
        [[on_abort]]
        action = "stop_all"
        [[on_abort]]
        action = "hold"
        duration_s = 0.01
        [[on_abort]]
        action = "retract"
        velocity_mm_s = 0.5
    "#;

    fn view(encoder_ok: bool) -> SensorView {
        SensorView {
            position_mm: 9.05,
            force_n: 0.0,
            encoder_ok,
            force_ok: true,
        }
    }

    fn aborted(sensors_ok: bool) -> (Sequencer, Vec<AbortAction>) {
        let procedure = Procedure::from_toml_str(PROCEDURE, "test.toml").unwrap();
        let actions = procedure.on_abort.actions.clone();
        let mut sequencer = Sequencer::new(procedure, 9.0, SamplePeriod::DEFAULT).unwrap();
        sequencer.observe(0, view(true));
        sequencer.observe(1, view(sensors_ok));
        assert!(sequencer.abort(RuntimeAbort::Interrupted).is_some());
        (sequencer, actions)
    }

    #[test]
    fn actions_run_in_order_the_hold_waits_and_the_retract_hands_back_to_the_law() {
        let (mut sequencer, actions) = aborted(true);
        let mut seq = AbortSequence::new();
        assert!(seq.law_drives() && !seq.is_started());
        seq.start(0.001);
        let mut steps = Vec::new();
        seq.advance(0.001, &actions, &mut sequencer, |s| steps.push(s));
        let names: Vec<_> = steps
            .iter()
            .map(|s| match s {
                AbortStep::Action { action, .. } => format!("{action:?}"),
                other => format!("{other:?}"),
            })
            .collect();
        assert_eq!(
            names,
            ["OutputZero", "StopAll", "Hold { duration_s: 0.01 }"]
        );
        assert!(!seq.law_drives(), "the drive is 0 while holding");
        steps.clear();
        seq.advance(0.006, &actions, &mut sequencer, |s| steps.push(s));
        assert!(steps.is_empty(), "the hold lasts 10 ms");
        seq.advance(0.011, &actions, &mut sequencer, |s| steps.push(s));
        assert!(
            matches!(steps[1], AbortStep::RetractStarted(_)),
            "{steps:?}"
        );
        assert!(seq.law_drives() && !seq.is_off());
    }

    #[test]
    fn a_refused_retract_leaves_the_drive_at_zero() {
        let (mut sequencer, actions) = aborted(false);
        let mut seq = AbortSequence::new();
        seq.start(0.001);
        let mut refused = None;
        for t_s in [0.001, 0.011] {
            seq.advance(t_s, &actions, &mut sequencer, |s| {
                if let AbortStep::RetractRefused(e) = s {
                    refused = Some(e);
                }
            });
        }
        assert!(
            matches!(refused, Some(SequencerError::SensorsUnhealthy { .. })),
            "{refused:?}"
        );
        assert!(seq.is_off() && !seq.law_drives());
    }
}
