//! What the sequencer reports from a sample: phase changes, triggers, aborts, the end.
//!
//! Events are `Copy` and carry indices (the step, the trigger in evaluation order) rather than
//! names, so producing them never allocates; [`super::Sequencer::step_name`] and
//! [`super::Sequencer::describe`] turn them into text for logs and reports.

use std::fmt;

use serde::Serialize;

use super::procedure::{MAX_TRIGGERS_PER_STEP, Then, TriggerKind};

/// A sensor of the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Sensor {
    /// The linear encoder (CAN TPDO 0x181).
    Encoder,
    /// The force sensor (CAN TPDO 0x182).
    Force,
}

impl fmt::Display for Sensor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Sensor::Encoder => "encoder",
            Sensor::Force => "force sensor",
        })
    }
}

/// Why the runtime aborts on its own (passed to [`super::Sequencer::abort`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RuntimeAbort {
    /// The serial link failed (write error, port closed).
    SerialError,
    /// `ERR?` answered a code other than 0.
    ControllerError {
        /// The GCS error code.
        code: i32,
    },
    /// Ctrl-C.
    Interrupted,
    /// A sensor node raised its fault flag.
    SensorFault {
        /// Which.
        sensor: Sensor,
    },
    /// The cycle missed its deadline too often.
    Overrun,
    /// The host failed: a panic in the bridge, or the run's record could not be written.
    HostFault,
    /// The law's drive chattered between the rails.
    Chatter,
}

/// Why a procedure was aborted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum AbortReason {
    /// The measured force exceeded `force_max_n`.
    ForceLimit {
        /// The force measured (N).
        force_n: f64,
        /// The limit (N).
        limit_n: f64,
    },
    /// The measured position left the travel window (global, or the step's).
    TravelLimit {
        /// The position measured (mm).
        position_mm: f64,
        /// The window's lower limit (mm).
        min_mm: f64,
        /// The window's upper limit (mm).
        max_mm: f64,
    },
    /// The measured velocity exceeded `velocity_max_mm_s` (a runaway).
    VelocityLimit {
        /// The velocity measured (mm/s).
        velocity_mm_s: f64,
        /// The limit (mm/s).
        limit_mm_s: f64,
    },
    /// A sensor reading was lost on more consecutive samples than `sensor_loss_samples`.
    SensorLoss {
        /// Which.
        sensor: Sensor,
        /// Consecutive samples lost.
        samples: u32,
        tolerance: u32,
    },
    /// The approach travelled `max_distance_mm` without its trigger (no contact within travel).
    ApproachTravel {
        step: usize,
        /// Position measured (mm).
        position_mm: f64,
        /// The approach's travel limit (mm).
        limit_mm: f64,
    },
    /// The approach ran `timeout_s` without its trigger.
    ApproachTimeout {
        step: usize,
        /// Time in the step (s).
        elapsed_s: f64,
        /// The timeout (s).
        timeout_s: f64,
    },
    /// The procedure ran longer than `total_time_s`.
    TotalTime {
        /// Time since the start (s).
        elapsed_s: f64,
        /// The limit (s).
        limit_s: f64,
    },
    /// A trigger with `then = "abort"` fired; its `reason` is in the procedure.
    Trigger {
        step: usize,
        /// The trigger, in evaluation order (0 = an approach's `until`).
        trigger: usize,
        /// Its kind.
        trigger_kind: TriggerKind,
    },
    /// Samples arrived out of order (a runtime fault).
    SampleOutOfOrder {
        /// The sample index given.
        k: u64,
        /// The last one observed.
        last_k: u64,
    },
    /// The runtime aborted.
    Runtime {
        /// Why.
        cause: RuntimeAbort,
    },
}

impl AbortReason {
    /// Whether the abort is about a lost sensor reading (limit or trigger).
    pub fn is_sensor_loss(&self) -> bool {
        matches!(
            self,
            AbortReason::SensorLoss { .. }
                | AbortReason::Trigger {
                    trigger_kind: TriggerKind::SensorLoss,
                    ..
                }
        )
    }
}

impl fmt::Display for AbortReason {
    /// The reason without the procedure's own words (see [`super::Sequencer::describe`]).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            AbortReason::ForceLimit { force_n, limit_n } => {
                write!(f, "force {force_n:.6} N above the limit {limit_n} N")
            }
            AbortReason::TravelLimit {
                position_mm,
                min_mm,
                max_mm,
            } => write!(
                f,
                "position {position_mm:.4} mm outside the travel window {min_mm}…{max_mm} mm"
            ),
            AbortReason::VelocityLimit {
                velocity_mm_s,
                limit_mm_s,
            } => write!(
                f,
                "velocity {velocity_mm_s:.3} mm/s above the limit {limit_mm_s} mm/s"
            ),
            AbortReason::SensorLoss {
                sensor,
                samples,
                tolerance,
            } => write!(
                f,
                "{sensor} reading lost on {samples} consecutive samples (tolerance {tolerance})"
            ),
            AbortReason::ApproachTravel {
                position_mm,
                limit_mm,
                ..
            } => write!(
                f,
                "no contact within the approach's travel: at {position_mm:.4} mm, limit {limit_mm:.4} mm"
            ),
            AbortReason::ApproachTimeout {
                elapsed_s,
                timeout_s,
                ..
            } => write!(
                f,
                "no contact within the approach's timeout: {elapsed_s:.3} s of {timeout_s} s"
            ),
            AbortReason::TotalTime { elapsed_s, limit_s } => write!(
                f,
                "procedure ran {elapsed_s:.3} s, beyond total_time_s = {limit_s} s"
            ),
            AbortReason::Trigger {
                step,
                trigger,
                trigger_kind,
            } => write!(
                f,
                "trigger {} ({}) of step {} fired",
                trigger + 1,
                trigger_kind.name(),
                step + 1
            ),
            AbortReason::SampleOutOfOrder { k, last_k } => {
                write!(f, "sample {k} observed after sample {last_k}")
            }
            AbortReason::Runtime { cause } => match cause {
                RuntimeAbort::SerialError => f.write_str("serial link error"),
                RuntimeAbort::ControllerError { code } => {
                    write!(f, "the controller reported error {code}")
                }
                RuntimeAbort::Interrupted => f.write_str("interrupted (Ctrl-C)"),
                RuntimeAbort::SensorFault { sensor } => write!(f, "{sensor} fault flag"),
                RuntimeAbort::Overrun => f.write_str("the cycle missed its deadlines"),
                RuntimeAbort::HostFault => f.write_str("a fault of the host (panic, record)"),
                RuntimeAbort::Chatter => f.write_str("the control chattered"),
            },
        }
    }
}

/// Something that happened at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum SequencerEvent {
    /// A step began (procedure time of its start: a natural end hands over at the exact instant).
    PhaseStarted {
        step: usize,
        /// When (s).
        t_s: f64,
    },
    /// A trigger fired on this sample.
    Triggered {
        step: usize,
        /// The trigger, in evaluation order (0 = an approach's `until`).
        trigger: usize,
        /// Its kind.
        trigger_kind: TriggerKind,
        /// What it means.
        then: Then,
        /// When (s).
        t_s: f64,
        /// The force of the sample (N; the last valid one if this sample's was lost).
        force_n: f64,
        /// The position of the sample (mm; the last valid one if this sample's was lost).
        position_mm: f64,
    },
    /// The procedure was aborted: the runtime now runs on_abort (output 0, `#24`, …).
    Aborted {
        /// The step running then (None: during the on_abort retract).
        step: Option<usize>,
        /// When (s).
        t_s: f64,
        /// Why.
        reason: AbortReason,
    },
    /// Every step is done.
    Completed {
        /// When (s).
        t_s: f64,
    },
    /// The on_abort retract began.
    RetractStarted {
        /// When (s).
        t_s: f64,
        /// From (measured position, mm).
        from_mm: f64,
        /// To (the start, mm).
        to_mm: f64,
        /// How long it takes (s).
        duration_s: f64,
    },
    /// The on_abort retract reached the start.
    RetractFinished {
        /// When (s).
        t_s: f64,
    },
}

/// Most events one sample can produce: every trigger of a step, a phase change, an end.
pub const MAX_EVENTS_PER_SAMPLE: usize = MAX_TRIGGERS_PER_STEP + 3;

/// The events of one sample, in order, in a fixed array.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Events {
    items: [Option<SequencerEvent>; MAX_EVENTS_PER_SAMPLE],
    len: usize,
}

impl Events {
    pub(crate) fn new() -> Self {
        Self {
            items: [None; MAX_EVENTS_PER_SAMPLE],
            len: 0,
        }
    }

    pub(crate) fn push(&mut self, event: SequencerEvent) {
        // The sequencer produces at most MAX_EVENTS_PER_SAMPLE per sample by construction (each
        // trigger fires once, then at most a phase change and an end).
        debug_assert!(
            self.len < MAX_EVENTS_PER_SAMPLE,
            "event overflow: {event:?}"
        );
        if self.len < MAX_EVENTS_PER_SAMPLE {
            self.items[self.len] = Some(event);
            self.len += 1;
        }
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.len
    }

    /// None happened.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The events, in order.
    pub fn iter(&self) -> impl Iterator<Item = SequencerEvent> + '_ {
        self.items[..self.len].iter().flatten().copied()
    }
}

impl IntoIterator for Events {
    type Item = SequencerEvent;
    type IntoIter = std::iter::Flatten<
        std::iter::Take<std::array::IntoIter<Option<SequencerEvent>, MAX_EVENTS_PER_SAMPLE>>,
    >;

    fn into_iter(self) -> Self::IntoIter {
        self.items.into_iter().take(self.len).flatten()
    }
}
