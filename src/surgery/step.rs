//! One sample of a procedure, as the live 1 kHz cycle (`crate::runtime`) and the offline run
//! ([`super::offline`]) both take it, so that the two cannot differ: the sensors go to the
//! sequencer (its triggers, limits and aborts), a fault the runtime found goes in as an abort,
//! the on_abort sequence is advanced, and the step says what the output does — the law drives
//! the reference or the drive is 0, `#24` is due, the law must be reset for a retract — and in
//! which phase the sample lies. The caller applies it: the runtime with its own stop rules on top
//! (a fault that allows no retract keeps the drive at 0 whatever the step says), the offline run
//! on the simulated stage.
//!
//! No allocation after [`SurgeryStep::new`]: the events and the executed actions go into buffers
//! made there, and what does not fit is counted.

use super::abort_sequence::{AbortSequence, AbortStep};
use super::event::{RuntimeAbort, SequencerEvent};
use super::procedure::{AbortAction, Procedure};
use super::sequencer::{AbortStage, Phase, SensorView, Sequencer, SequencerError, Status};
use crate::control::SamplePeriod;
use crate::reference::ReferenceSample;

/// Events kept per run (phase starts, triggers, aborts: a procedure has a few dozen).
pub const EVENT_CAPACITY: usize = 1024;
/// on_abort actions kept per run.
pub const ACTION_CAPACITY: usize = 64;

/// What one sample decided for the output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepDecision {
    /// The law drives the sequencer's reference (else the drive is 0 V).
    pub law_drives: bool,
    /// A retract began on this sample: reset the law first (its integrators wound up against
    /// whatever caused the abort), and let drive values through again after `#24`.
    pub retract_began: bool,
    /// on_abort's `stop_all` ran on this sample: `#24` is due (once the zero is out).
    pub stop_all: bool,
    /// The on_abort sequence is running (the procedure was aborted, now or earlier).
    pub aborted: bool,
    /// The phase the sample lies in (`None`: the procedure is over).
    pub phase: Option<Phase>,
}

/// The procedure's state across samples: the sequencer, the on_abort execution, their logs.
#[derive(Debug, Clone)]
pub struct SurgeryStep {
    /// The sequencer (timeline, contact, status).
    pub sequencer: Sequencer,
    on_abort: AbortSequence,
    actions: Vec<AbortAction>,
    /// Every event, in order (up to [`EVENT_CAPACITY`]).
    pub events: Vec<SequencerEvent>,
    /// Events that did not fit.
    pub events_dropped: u64,
    /// The on_abort actions executed, with their time (s) (up to [`ACTION_CAPACITY`]).
    pub executed: Vec<(f64, AbortAction)>,
    /// Why a retract asked for by on_abort was refused, if it was.
    pub retract_refused: Option<SequencerError>,
}

impl SurgeryStep {
    /// The procedure from `start_mm` at `period` (this allocates; [`step`](Self::step) does not).
    pub fn new(
        procedure: &Procedure,
        start_mm: f64,
        period: SamplePeriod,
    ) -> Result<SurgeryStep, SequencerError> {
        Ok(SurgeryStep {
            sequencer: Sequencer::new(procedure.clone(), start_mm, period)?,
            on_abort: AbortSequence::new(),
            actions: procedure.on_abort.actions.clone(),
            events: Vec::with_capacity(EVENT_CAPACITY),
            events_dropped: 0,
            executed: Vec::with_capacity(ACTION_CAPACITY),
            retract_refused: None,
        })
    }

    /// Sample k: the sensors as read, and a fault the runtime found since the last sample
    /// (`None` offline).
    #[inline]
    pub fn step(
        &mut self,
        k: u64,
        sensors: SensorView,
        runtime_fault: Option<RuntimeAbort>,
    ) -> StepDecision {
        let t_s = self.sequencer.time_of(k);
        let SurgeryStep {
            sequencer,
            on_abort,
            actions,
            events,
            events_dropped,
            executed,
            retract_refused,
        } = self;
        let mut log = |event: SequencerEvent| {
            if events.len() < events.capacity() {
                events.push(event);
            } else {
                *events_dropped += 1;
            }
        };
        for event in sequencer.observe(k, sensors) {
            log(event);
            if matches!(event, SequencerEvent::Aborted { .. }) {
                on_abort.start(t_s);
            }
        }
        if let Some(cause) = runtime_fault
            && let Some(event) = sequencer.abort(cause)
        {
            log(event);
            if matches!(event, SequencerEvent::Aborted { .. }) {
                on_abort.start(t_s);
            }
        }
        let mut stop_all = false;
        let mut retract_began = false;
        on_abort.advance(t_s, actions, sequencer, |step| match step {
            AbortStep::Action { t_s, action } => {
                if executed.len() < executed.capacity() {
                    executed.push((t_s, action));
                }
                stop_all |= action == AbortAction::StopAll;
            }
            AbortStep::RetractStarted(event) => {
                log(event);
                retract_began = true;
            }
            AbortStep::RetractRefused(e) => *retract_refused = Some(e),
        });
        let law_drives = on_abort.law_drives()
            && matches!(
                sequencer.status(),
                Status::Running { .. }
                    | Status::Aborted {
                        stage: AbortStage::Retracting
                    }
            );
        let phase = match sequencer.timeline().last() {
            Some(p) if p.end_s.is_none() => Some(p.phase),
            _ => None,
        };
        StepDecision {
            law_drives,
            retract_began,
            stop_all,
            aborted: on_abort.is_started(),
            phase,
        }
    }

    /// How long the run can last at most (s): every step's worst case, the on_abort sequence's,
    /// and a second.
    pub fn worst_case_duration_s(&self, procedure: &Procedure) -> f64 {
        self.sequencer.plan().worst_case_duration_s + procedure.on_abort_worst_case_s() + 1.0
    }

    /// The reference at `t_s` (procedure time).
    #[inline]
    pub fn reference_at(&self, t_s: f64) -> ReferenceSample {
        self.sequencer.reference_at(t_s)
    }

    /// The procedure time of sample k (s).
    #[inline]
    pub fn time_of(&self, k: u64) -> f64 {
        self.sequencer.time_of(k)
    }

    /// Nothing more will move: the procedure finished, or the on_abort sequence is over.
    #[inline]
    pub fn is_over(&self) -> bool {
        self.sequencer.is_finished() || self.on_abort.is_off()
    }

    /// The procedure finished (not aborted).
    pub fn is_finished(&self) -> bool {
        self.sequencer.is_finished()
    }
}
