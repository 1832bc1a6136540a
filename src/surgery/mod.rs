//! Force-triggered surgical procedures: the procedure file, its validation and plan, and the
//! sequencer that runs it one sample at a time (paper Section 5.3, the Ventilation Tube Applicator:
//! approach the ear drum until the contact force reaches 0.03 N, the myringotomy — an incision move
//! of about 0.35 s —, the tube insertion — about 0.138 s —, then retract).
//!
//! - [`Procedure`] ([`procedure`]): the procedure as data; [`Procedure::from_path`] loads a file,
//!   refusing anything doubtful with the file, line and key ([`ProcedureError`]).
//! - [`Plan`] ([`plan`]): every position, velocity and acceleration the reference can reach, in
//!   the worst case, checked against the limits before any motion (`pum-bridge surgery --check`).
//! - [`Sequencer`] ([`sequencer`]): per cycle `observe(k, view)` → [`Events`],
//!   `reference_at(t)` → the reference; `abort`, `begin_retract`; the phase timeline and the
//!   contact record, and [`SurgeryReport`] ([`report`]).
//! - [`SurgeryStep`] ([`step`]): one sample of a procedure — sensors to the sequencer, a runtime
//!   fault as an abort, on_abort advanced, the output decided — the step the 1 kHz cycle and the
//!   offline run both take.
//! - [`offline`]: the sequencer in closed loop with ITSMAIBC on the mock's plant and membrane.
//!
//! `pum-bridge surgery --procedure scripts/vta-surgery.toml --check [--json] [--simulate]`
//! validates a file, prints its plan and (with `--simulate`) runs it offline.
//!
//! # The cycle
//! ```
//! use pum_bridge::control::SamplePeriod;
//! use pum_bridge::surgery::{Procedure, SensorView, Sequencer, SequencerEvent, Status};
//!
//! let procedure = Procedure::from_toml_str(r#"
//!     [procedure]
//!     name = "forward and back"
//!     start_mm = 9.0
//!     [limits]
//!     travel_min_mm = 8.5
//!     travel_max_mm = 9.5
//!     force_max_n = 0.3
//!     velocity_max_mm_s = 10.0
//!     acceleration_max_mm_s2 = 500.0
//!     total_time_s = 1.0
//!     sensor_loss_samples = 1
//!     [[steps]]
//!     name = "forward"
//!     kind = "move"
//!     distance_mm = 0.2
//!     duration_s = 0.2
//!     [[steps]]
//!     name = "back"
//!     kind = "retract"
//!     to = "start"
//!     duration_s = 0.2
//! "#, "example.toml")?;
//! let mut sequencer = Sequencer::new(procedure, 9.0, SamplePeriod::DEFAULT)?;
//! let mut position_mm = 9.0;
//! for k in 0..1000 {
//!     let view = SensorView { position_mm, force_n: 0.0, encoder_ok: true, force_ok: true };
//!     for event in sequencer.observe(k, view) {
//!         if let SequencerEvent::Aborted { .. } = event {
//!             // the runtime: output 0, `#24`, hold, reset the law, begin_retract
//!         }
//!     }
//!     if sequencer.is_finished() {
//!         break;
//!     }
//!     // The law takes the reference at t_k + lead·Ts; a perfect stage stands in for it here.
//!     position_mm = sequencer.reference_at(sequencer.time_of(k)).position_mm;
//! }
//! assert_eq!(sequencer.status(), Status::Completed);
//! let phases: Vec<_> = sequencer.timeline().iter().map(|p| sequencer.phase_name(p.phase)).collect();
//! assert_eq!(phases, ["forward", "back"]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # The procedure file
//! Its schema (every key, its unit, what is refused) is `docs/procedure-file.md`;
//! `scripts/vta-surgery.toml` is the default ventilation-tube procedure.

pub mod abort_sequence;
pub mod error;
pub mod event;
mod load;
pub mod offline;
pub mod plan;
pub mod procedure;
pub mod report;
pub mod sequencer;
pub mod step;
mod table_reader;
pub mod trajectory;
mod trigger;

pub use abort_sequence::{AbortSequence, AbortStep};
pub use error::{Problem, ProcedureError, Scope, ValidationError};
pub use event::{AbortReason, Events, RuntimeAbort, Sensor, SequencerEvent};
pub use plan::{Interval, Plan, StepPlan};
pub use procedure::{
    AbortAction, Approach, Condition, Dwell, Limits, Move, MoveTarget, OnAbort, PositionTarget,
    Procedure, ProcedureStep, Retract, RetractPace, RetractTarget, StepKind, Then, Trigger,
    TriggerKind,
};
pub use report::{Outcome, PhaseReport, PhaseSpan, ReportError, SurgeryReport, phase_errors};
pub use sequencer::{
    AbortStage, ContactRecord, Phase, PhaseRecord, SensorView, Sequencer, SequencerError, Status,
};
pub use step::{StepDecision, SurgeryStep};

/// `scripts/vta-surgery.toml`, compiled in so that `demo` and `paper` run from any directory.
pub const VTA_PROCEDURE_TOML: &str = include_str!("../../scripts/vta-surgery.toml");

/// Where [`VTA_PROCEDURE_TOML`] comes from (for messages).
pub const VTA_PROCEDURE_PATH: &str = "scripts/vta-surgery.toml";

impl Procedure {
    /// The default ventilation-tube procedure ([`VTA_PROCEDURE_TOML`]).
    pub fn vta() -> Result<Procedure, ProcedureError> {
        Procedure::from_toml_str(VTA_PROCEDURE_TOML, VTA_PROCEDURE_PATH)
    }

    /// The force at which the first approach step ends (its `until = force_above`), N.
    pub fn contact_threshold_n(&self) -> Option<f64> {
        self.steps.iter().find_map(|s| match &s.kind {
            StepKind::Approach(a) => match a.until.condition {
                Condition::ForceAbove { force_above_n, .. } => Some(force_above_n),
                _ => None,
            },
            _ => None,
        })
    }
}
