//! The procedure as data: global limits, the steps with their triggers, the on_abort sequence.
//!
//! Plain values in the units their names carry; the file format is described in the module doc of
//! [`crate::surgery`]. A value built in code is checked by [`Procedure::plan`] (which the loader
//! and [`crate::surgery::Sequencer::new`] both call), so nothing reaches the motor unchecked.

use std::fmt;
use std::path::Path;

use serde::Serialize;

use super::error::ProcedureError;
use super::event::{AbortReason, SequencerEvent};
use super::load;

/// At most this many steps (the sequencer's phase timeline is sized once, when it is built).
pub const MAX_STEPS: usize = 32;
/// At most this many triggers per step, the approach's `until` included (evaluated from fixed
/// arrays, no allocation in the cycle).
pub const MAX_TRIGGERS_PER_STEP: usize = 8;
/// Longest force-drop window (ms): the sequencer keeps a ring of this many milliseconds of forces.
pub const MAX_DROP_WINDOW_MS: f64 = 1000.0;

/// A validated surgical procedure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Procedure {
    /// `[procedure] name`.
    pub name: String,
    /// `[procedure] description`.
    pub description: Option<String>,
    /// `[procedure] start_mm`: the stage position the procedure is planned from (absolute mm).
    /// The sequencer plans again from the position the run actually starts at.
    pub start_mm: f64,
    /// `[limits]`.
    pub limits: Limits,
    /// `[[steps]]`, in order.
    pub steps: Vec<ProcedureStep>,
    /// `[[on_abort]]`, in order (the default when the file has none: [`OnAbort::default`]).
    pub on_abort: OnAbort,
}

impl Procedure {
    /// The name of step `i` (`?` for no such step).
    pub fn step_name(&self, i: usize) -> &str {
        self.steps.get(i).map_or("?", |s| s.name.as_str())
    }

    /// An abort's reason in words, with the procedure's own `reason` text for a trigger
    /// (allocates: for logs and reports, not for the cycle).
    pub fn describe_abort(&self, reason: &AbortReason) -> String {
        match *reason {
            AbortReason::Trigger {
                step,
                trigger,
                trigger_kind,
            } => {
                let text = self
                    .steps
                    .get(step)
                    .and_then(|s| s.trigger(trigger))
                    .and_then(|t| t.reason.clone())
                    .unwrap_or_default();
                format!(
                    "{text} ({} trigger in step `{}`)",
                    trigger_kind.name(),
                    self.step_name(step)
                )
            }
            AbortReason::ApproachTravel { step, .. }
            | AbortReason::ApproachTimeout { step, .. } => {
                format!("{reason} (step `{}`)", self.step_name(step))
            }
            _ => reason.to_string(),
        }
    }

    /// A sequencer event in words, as report.md and the live view's `/events` give it
    /// (allocates: for logs and reports, not for the cycle).
    pub fn describe_event(&self, e: &SequencerEvent) -> String {
        use SequencerEvent as E;
        match *e {
            E::PhaseStarted { step, t_s } => {
                format!("{t_s:.3} s: step `{}` begins", self.step_name(step))
            }
            E::Triggered {
                step,
                trigger,
                then,
                t_s,
                force_n,
                position_mm,
                ..
            } => format!(
                "{t_s:.3} s: step `{}` trigger {} fired ({}) at {position_mm:.4} mm, {force_n:.6} N",
                self.step_name(step),
                trigger + 1,
                then.name()
            ),
            E::Aborted { t_s, reason, .. } => {
                format!("{t_s:.3} s: ABORT: {}", self.describe_abort(&reason))
            }
            E::Completed { t_s } => format!("{t_s:.3} s: completed"),
            E::RetractStarted {
                t_s,
                from_mm,
                to_mm,
                duration_s,
            } => format!(
                "{t_s:.3} s: on_abort retract from {from_mm:.4} to {to_mm:.4} mm in {duration_s:.3} s"
            ),
            E::RetractFinished { t_s } => format!("{t_s:.3} s: retract finished"),
        }
    }

    /// Loads and validates a procedure file; errors name the file, the line and the key.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ProcedureError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ProcedureError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// Parses and validates procedure text; `file` is only used in messages.
    pub fn from_toml_str(text: &str, file: impl AsRef<Path>) -> Result<Self, ProcedureError> {
        load::load(text, file.as_ref())
    }
}

/// Global limits, checked before the run (against the plan) and at every sample of it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Limits {
    /// Lowest stage position allowed (absolute mm).
    pub travel_min_mm: f64,
    /// Highest stage position allowed (absolute mm).
    pub travel_max_mm: f64,
    /// Largest contact force allowed (N, compression positive).
    pub force_max_n: f64,
    /// Largest |velocity| allowed, of the reference (planned) and of the measured motion (mm/s).
    pub velocity_max_mm_s: f64,
    /// Largest |acceleration| of the reference (mm/s²).
    pub acceleration_max_mm_s2: f64,
    /// The whole procedure, on_abort excluded, must end within this (s).
    pub total_time_s: f64,
    /// Consecutive samples a lost encoder or force reading may be bridged (the last value held);
    /// one more aborts. DESIGN.md: "holds the last value once; repeated loss stops the motor" → 1.
    pub sensor_loss_samples: u32,
}

/// One step of the procedure.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ProcedureStep {
    /// Unique name (phase name in reports).
    pub name: String,
    /// What the step does.
    #[serde(flatten)]
    pub kind: StepKind,
    /// A tighter lower travel limit for this step (absolute mm).
    pub travel_min_mm: Option<f64>,
    /// A tighter upper travel limit for this step (absolute mm).
    pub travel_max_mm: Option<f64>,
    /// Conditions checked at every sample of the step, in order.
    pub triggers: Vec<Trigger>,
}

impl ProcedureStep {
    /// The approach's `until` (if any) followed by the step's triggers: the order they are
    /// evaluated in.
    pub fn all_triggers(&self) -> impl Iterator<Item = &Trigger> {
        let until = match &self.kind {
            StepKind::Approach(a) => Some(&a.until),
            _ => None,
        };
        until.into_iter().chain(self.triggers.iter())
    }

    /// Number of triggers evaluated, the `until` included.
    pub fn trigger_count(&self) -> usize {
        self.triggers.len() + usize::from(matches!(self.kind, StepKind::Approach(_)))
    }

    /// The `index`-th trigger in evaluation order (0 is the approach's `until`).
    pub fn trigger(&self, index: usize) -> Option<&Trigger> {
        self.all_triggers().nth(index)
    }
}

/// The step kinds.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepKind {
    /// Forward at constant velocity until a trigger, within a travel limit and a timeout.
    Approach(Approach),
    /// A smooth (minimum-jerk) move over a duration.
    Move(Move),
    /// Standing still for a duration.
    Dwell(Dwell),
    /// Back to the start position or by a distance, at a velocity or over a duration.
    Retract(Retract),
}

impl StepKind {
    /// `approach`, `move`, `dwell` or `retract`.
    pub fn name(&self) -> &'static str {
        match self {
            StepKind::Approach(_) => "approach",
            StepKind::Move(_) => "move",
            StepKind::Dwell(_) => "dwell",
            StepKind::Retract(_) => "retract",
        }
    }
}

/// `kind = "approach"`: forward (+x, towards the membrane) at constant velocity until `until`.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Approach {
    /// The constant approach velocity, forward (mm/s).
    pub velocity_mm_s: f64,
    /// The velocity ramps up to `velocity_mm_s` smoothly over this (s), so the start does not kick.
    pub ramp_s: f64,
    /// Travel limit: the approach aborts when the tool is this far from where the step started.
    pub max_distance_mm: f64,
    /// The approach aborts when it has run this long without its trigger (s).
    pub timeout_s: f64,
    /// The trigger that ends the approach (contact).
    pub until: Trigger,
}

impl Approach {
    /// Default of `ramp_s` (s): reaches 1 mm/s with a peak acceleration of 18.75 mm/s², a few mV
    /// of drive through T = 4940 mm/s²/V, and costs 50 µm of travel at 1 mm/s.
    pub const DEFAULT_RAMP_S: f64 = 0.1;
}

/// `kind = "move"`: a minimum-jerk move, relative (`distance_mm`) or absolute (`to_mm`).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Move {
    /// Where the move goes.
    pub target: MoveTarget,
    /// How long it takes (s).
    pub duration_s: f64,
}

/// Where a move goes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum MoveTarget {
    /// `distance_mm`: this far from where the step starts (+ forward).
    By {
        /// Signed distance (mm).
        distance_mm: f64,
    },
    /// `to_mm`: to this absolute stage position.
    To {
        /// Absolute position (mm).
        position_mm: f64,
    },
}

/// `kind = "dwell"`: stand still.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Dwell {
    /// How long (s).
    pub duration_s: f64,
}

/// `kind = "retract"`: back out.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Retract {
    /// Where to.
    pub target: RetractTarget,
    /// How fast.
    pub pace: RetractPace,
}

/// Where a retract goes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RetractTarget {
    /// `to = "start"`: the position the run started at.
    Start,
    /// `distance_mm`: this far back (−x) from where the step starts.
    By {
        /// Positive distance backwards (mm).
        distance_mm: f64,
    },
}

/// How fast a retract goes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum RetractPace {
    /// `velocity_mm_s`: a minimum-jerk move whose peak velocity is this (the duration follows from
    /// the distance, and is stretched if needed to keep the acceleration limit).
    Velocity {
        /// Peak velocity (mm/s).
        velocity_mm_s: f64,
    },
    /// `duration_s`: a minimum-jerk move over this duration.
    Duration {
        /// Duration (s).
        duration_s: f64,
    },
}

/// A condition checked at every sample of a step, and what it means when it holds.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Trigger {
    /// The condition.
    #[serde(flatten)]
    pub condition: Condition,
    /// What happens when it holds.
    pub then: Then,
    /// Why (required for `abort`; reported with the event).
    pub reason: Option<String>,
}

/// Trigger conditions (`kind` in the file).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Condition {
    /// The force reaches `force_above_n` (F ≥ threshold) on `debounce_samples` consecutive samples.
    ForceAbove {
        /// Threshold (N).
        force_above_n: f64,
        /// Consecutive samples required (≥ 1).
        debounce_samples: u32,
    },
    /// The force falls to `force_below_n` (F ≤ threshold) on `debounce_samples` consecutive samples.
    ForceBelow {
        /// Threshold (N).
        force_below_n: f64,
        /// Consecutive samples required (≥ 1).
        debounce_samples: u32,
    },
    /// A tear: the force falls by more than `drop_percent` of the highest force of the last
    /// `within_ms`, that highest force being at least `from_at_least_n` (so that quantisation
    /// and noise near zero do not count as a drop). The window never reaches back before the
    /// step's start.
    ForceDrop {
        /// Fall, in percent of the window's peak (0 < x < 100).
        drop_percent: f64,
        /// Window length (ms).
        within_ms: f64,
        /// The peak must be at least this (N).
        from_at_least_n: f64,
    },
    /// The measured position reaches a position, coming from the side the step started on.
    PositionReached {
        /// The position.
        target: PositionTarget,
    },
    /// The step has run `after_s`.
    Timeout {
        /// Time in the step (s).
        after_s: f64,
    },
    /// The encoder or the force reading has been lost on more than `tolerance_samples`
    /// consecutive samples (tighter than the global `sensor_loss_samples`).
    SensorLoss {
        /// Lost samples bridged before it fires (0 = the first loss fires).
        tolerance_samples: u32,
    },
}

impl Condition {
    /// The `kind` word.
    pub fn kind(&self) -> TriggerKind {
        match self {
            Condition::ForceAbove { .. } => TriggerKind::ForceAbove,
            Condition::ForceBelow { .. } => TriggerKind::ForceBelow,
            Condition::ForceDrop { .. } => TriggerKind::ForceDrop,
            Condition::PositionReached { .. } => TriggerKind::PositionReached,
            Condition::Timeout { .. } => TriggerKind::Timeout,
            Condition::SensorLoss { .. } => TriggerKind::SensorLoss,
        }
    }
}

/// The trigger kinds, without their parameters (for events and abort reasons).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TriggerKind {
    /// `force_above`.
    ForceAbove,
    /// `force_below`.
    ForceBelow,
    /// `force_drop`.
    ForceDrop,
    /// `position_reached`.
    PositionReached,
    /// `timeout`.
    Timeout,
    /// `sensor_loss`.
    SensorLoss,
}

impl TriggerKind {
    /// The word in the file.
    pub fn name(self) -> &'static str {
        match self {
            TriggerKind::ForceAbove => "force_above",
            TriggerKind::ForceBelow => "force_below",
            TriggerKind::ForceDrop => "force_drop",
            TriggerKind::PositionReached => "position_reached",
            TriggerKind::Timeout => "timeout",
            TriggerKind::SensorLoss => "sensor_loss",
        }
    }
}

/// The position of a `position_reached` trigger.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PositionTarget {
    /// `position_mm`: absolute stage position.
    Absolute {
        /// mm.
        position_mm: f64,
    },
    /// `distance_mm`: signed distance from where the step started.
    Relative {
        /// mm.
        distance_mm: f64,
    },
}

/// What a trigger means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Then {
    /// Go on with the next step (from the current reference position and velocity).
    Next,
    /// Abort the procedure (on_abort runs).
    Abort,
    /// The procedure is done: the reference brakes to rest and the run ends as completed.
    Complete,
    /// Only report the event; the step goes on (each trigger reports once per step).
    Record,
}

impl Then {
    /// The word in the file.
    pub fn name(self) -> &'static str {
        match self {
            Then::Next => "next",
            Then::Abort => "abort",
            Then::Complete => "complete",
            Then::Record => "record",
        }
    }
}

/// What the runtime does after an abort, in order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OnAbort {
    pub actions: Vec<AbortAction>,
}

impl OnAbort {
    /// Retract velocity of the default on_abort (mm/s): half the approach speed of the default
    /// procedure, slow enough that a stuck-then-released slider cannot overshoot far.
    pub const DEFAULT_RETRACT_VELOCITY_MM_S: f64 = 0.5;
    /// Settle time of the default on_abort (s): the slider coasts to rest within a few ms after
    /// the drive is cut (b_n = 248 /s, plus friction), so 0.2 s is ample.
    pub const DEFAULT_HOLD_S: f64 = 0.2;

    /// The retract action, if any (always last).
    pub fn retract(&self) -> Option<(f64, bool)> {
        match self.actions.last() {
            Some(AbortAction::Retract {
                velocity_mm_s,
                if_sensors_healthy,
            }) => Some((*velocity_mm_s, *if_sensors_healthy)),
            _ => None,
        }
    }
}

impl Default for OnAbort {
    /// Output 0, `#24`, settle, then a slow retract to the start if the sensors are healthy.
    fn default() -> Self {
        OnAbort {
            actions: vec![
                AbortAction::OutputZero,
                AbortAction::StopAll,
                AbortAction::Hold {
                    duration_s: Self::DEFAULT_HOLD_S,
                },
                AbortAction::Retract {
                    velocity_mm_s: Self::DEFAULT_RETRACT_VELOCITY_MM_S,
                    if_sensors_healthy: true,
                },
            ],
        }
    }
}

/// One action of the on_abort sequence, executed by the runtime.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "action", rename_all = "snake_case")]
pub enum AbortAction {
    /// Drive 0 V at once (`SMO 1 0`).
    OutputZero,
    /// Stop all (`#24`, byte 0x18; leaves error 10 on the box).
    StopAll,
    /// Wait with the drive at 0 V (s).
    Hold {
        /// How long (s).
        duration_s: f64,
    },
    /// Back to the start position at `velocity_mm_s` (peak of a minimum-jerk move), from the
    /// measured position; skipped if `if_sensors_healthy` and a sensor is not.
    Retract {
        /// Peak velocity (mm/s).
        velocity_mm_s: f64,
        /// Only when encoder and force readings are valid.
        if_sensors_healthy: bool,
    },
}

impl AbortAction {
    /// The word in the file.
    pub fn name(&self) -> &'static str {
        match self {
            AbortAction::OutputZero => "output_zero",
            AbortAction::StopAll => "stop_all",
            AbortAction::Hold { .. } => "hold",
            AbortAction::Retract { .. } => "retract",
        }
    }
}

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let samples = |n: u32| if n == 1 { "sample" } else { "samples" };
        match *self {
            Condition::ForceAbove {
                force_above_n,
                debounce_samples,
            } => write!(
                f,
                "force ≥ {force_above_n} N on {debounce_samples} {}",
                samples(debounce_samples)
            ),
            Condition::ForceBelow {
                force_below_n,
                debounce_samples,
            } => write!(
                f,
                "force ≤ {force_below_n} N on {debounce_samples} {}",
                samples(debounce_samples)
            ),
            Condition::ForceDrop {
                drop_percent,
                within_ms,
                from_at_least_n,
            } => write!(
                f,
                "force drops > {drop_percent} % within {within_ms} ms from ≥ {from_at_least_n} N"
            ),
            Condition::PositionReached {
                target: PositionTarget::Absolute { position_mm },
            } => write!(f, "position reaches {position_mm} mm"),
            Condition::PositionReached {
                target: PositionTarget::Relative { distance_mm },
            } => write!(f, "position reaches step start {distance_mm:+} mm"),
            Condition::Timeout { after_s } => write!(f, "{after_s} s in the step"),
            Condition::SensorLoss { tolerance_samples } => write!(
                f,
                "a sensor reading lost on more than {tolerance_samples} {}",
                samples(tolerance_samples)
            ),
        }
    }
}

impl fmt::Display for Trigger {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} → {}", self.condition, self.then.name())?;
        if let Some(reason) = &self.reason {
            write!(f, " \"{reason}\"")?;
        }
        Ok(())
    }
}
