//! What the recorder gets besides the cycle records, the CAN frames and the transcript: the
//! events of the run, for `/events` and `/run` (run.mcap and the live view).
//!
//! The cycle thread sends only the heap-free variants ([`RunEvent::MotionStarted`],
//! [`RunEvent::Fault`], [`RunEvent::Sequencer`]) with `try_send`, as it sends its records; the
//! words are made on the recorder's side. The setup and the job send the others, which own
//! their text.

use std::time::Instant;

use super::messages::EventLevel;
use crate::stop_reason::StopReason;
use crate::surgery::SequencerEvent;

/// One event of a run.
#[derive(Debug, Clone)]
pub enum RunEvent {
    /// Deadline 0 of the cycles: their µs stamps count from this instant.
    MotionStarted {
        /// The instant.
        at: Instant,
    },
    /// A fault the cycle saw: the first of the run, or a new kind during an on_abort.
    Fault {
        /// When the cycle saw it.
        at: Instant,
        cycle: u64,
        /// t of the cycle (s).
        t_s: f64,
        /// What.
        reason: StopReason,
    },
    /// An event of the surgery's sequencer (a trigger, an abort, the end, the retract).
    Sequencer {
        /// When the cycle saw it.
        at: Instant,
        cycle: u64,
        /// What.
        event: SequencerEvent,
    },
    /// The run's settings (`/run`), once, before the motion: `runtime::run_settings`'s, as
    /// the setup serialized them (the recorder writes them as they are).
    Settings {
        /// When.
        at: Instant,
        /// What (a JSON object).
        settings: Box<serde_json::Value>,
    },
    /// A line from outside the cycle: the abort line, "could not start", the end of the run.
    Line {
        /// When.
        at: Instant,
        /// How much it matters.
        level: EventLevel,
        /// The kind (`abort`, `end`).
        name: &'static str,
        /// The line.
        text: String,
    },
}

impl RunEvent {
    /// A line of `name` at `level`, now.
    pub fn line(level: EventLevel, name: &'static str, text: impl Into<String>) -> RunEvent {
        RunEvent::Line {
            at: Instant::now(),
            level,
            name,
            text: text.into(),
        }
    }
}
