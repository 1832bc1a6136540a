//! The sequencer: runs a validated [`Procedure`] one sample at a time. A plain struct — no I/O,
//! no clocks, no allocation per sample — driven by the 1 kHz cycle (or the offline simulation).
//!
//! # One cycle
//! ```text
//! sample k (encoder, force) ─► events = sequencer.observe(k, view)      limits, triggers, phase
//!                              reference = sequencer.reference_at(t_k + lead·Ts)
//!                              u = law.step(measured − start, reference − start)
//! ```
//! `observe` first, so a step change at sample k already shapes u_k. Procedure time is
//! t_k = k·Ts with k counted from the procedure's start (k = 0 starts step 1).
//!
//! # What `observe` checks, in this order, at every sample
//! 1. samples in order (k increasing);
//! 2. the global limits: a sensor reading lost on more consecutive samples than
//!    `sensor_loss_samples`, force > `force_max_n`, position outside the travel window (global ∩
//!    the step's), measured velocity > `velocity_max_mm_s` (over [`VELOCITY_WINDOW_SAMPLES`]
//!    samples), elapsed time > `total_time_s`;
//! 3. the approach's own limits: travel (`max_distance_mm` from where it started, measured) and
//!    `timeout_s`;
//! 4. the step's triggers, in file order (an approach's `until` first): `record` reports and goes
//!    on, the first `next`, `complete` or `abort` decides;
//! 5. the end of a move, dwell or retract (its duration) → the next step, or completed.
//!
//! A step change hands over the reference *state*: the next step starts from the position,
//! velocity and acceleration the reference has at the switch instant ([`super::trajectory`]).
//!
//! # Abort
//! An abort (from a limit, a trigger or [`Sequencer::abort`]) holds the reference at the last
//! measured position; the runtime runs the on_abort actions (output 0, `#24`, hold) and, for a
//! retract, resets the law and calls [`Sequencer::begin_retract`], after which the reference is a
//! slow minimum-jerk move from the measured position back to the start. During it `observe`
//! still watches sensor loss, force, travel and velocity, and stops the retract if one trips.

use serde::Serialize;

use super::error::ValidationError;
use super::event::{AbortReason, Events, RuntimeAbort, Sensor, SequencerEvent};
use super::plan::{Interval, Plan, retract_duration_s};
use super::procedure::{
    Condition, MAX_DROP_WINDOW_MS, MAX_TRIGGERS_PER_STEP, MoveTarget, Procedure, RetractPace,
    RetractTarget, StepKind, Then,
};
use super::report::{PhaseSpan, ReportError, SurgeryReport};
use super::trajectory::{ApproachRamp, PhaseReference, QuinticMove};
use super::trigger::{ForceHistory, Observation, TriggerState};
use crate::control::{ReferenceSample, SamplePeriod};

/// Samples over which the measured velocity is taken for the runaway check: at 0.1 µm encoder
/// resolution one count per 5 ms is 0.02 mm/s, so quantisation cannot fake a runaway, and 5 ms is
/// short against the 50 ms the slider needs to move 0.5 mm at 10 mm/s.
pub const VELOCITY_WINDOW_SAMPLES: usize = 5;

/// What the sequencer reads from one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorView {
    /// Encoder position, absolute stage coordinates (mm).
    pub position_mm: f64,
    /// Contact force, compression positive (N).
    pub force_n: f64,
    /// The encoder sample of this cycle arrived and is valid.
    pub encoder_ok: bool,
    /// The force sample of this cycle arrived and is valid.
    pub force_ok: bool,
}

/// Where the on_abort handling stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AbortStage {
    /// Reference held at the measured position; waiting for the runtime.
    Holding,
    /// Retracting to the start.
    Retracting,
    /// Back at the start.
    Retracted,
    /// The retract was stopped by a limit or a second abort.
    RetractStopped,
}

/// The sequencer's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Status {
    /// No sample observed yet.
    NotStarted,
    /// Step `step` runs.
    Running { step: usize },
    /// Every step is done.
    Completed,
    /// Aborted; on_abort at `stage`.
    Aborted {
        /// Where on_abort stands.
        stage: AbortStage,
    },
}

/// A phase of the timeline: a step, or the two phases of on_abort.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Step `i`.
    Step(usize),
    /// on_abort, reference held (drive 0).
    AbortHold,
    /// on_abort, retracting to the start.
    AbortRetract,
}

/// One phase of the timeline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PhaseRecord {
    /// Which.
    pub phase: Phase,
    /// Start (procedure time, s).
    pub start_s: f64,
    /// End (s); None while it runs.
    pub end_s: Option<f64>,
}

/// The contact: the first firing of an approach's `until`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ContactRecord {
    /// The approach step.
    pub step: usize,
    /// When (s).
    pub t_s: f64,
    /// Measured position (mm).
    pub position_mm: f64,
    /// Measured force (N).
    pub force_n: f64,
}

/// Why the sequencer cannot be built or cannot do what it was asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SequencerError {
    /// The procedure does not validate from this start position.
    #[error("the procedure does not hold from the start at {start_mm} mm: {source}")]
    Plan {
        /// The start position (mm).
        start_mm: f64,
        /// What is wrong.
        source: Box<ValidationError>,
    },
    /// A retract was asked for while the sequencer is not holding after an abort.
    #[error("no retract in state {status:?}: a retract follows an abort")]
    NotHolding {
        /// The state.
        status: Status,
    },
    /// The on_abort sequence has no retract.
    #[error("the procedure's on_abort has no retract")]
    NoRetract,
    /// The retract requires healthy sensors and a reading is lost.
    #[error(
        "retract refused: sensors not healthy (encoder lost {encoder_lost} samples, force lost {force_lost})"
    )]
    SensorsUnhealthy {
        /// Consecutive lost encoder samples.
        encoder_lost: u32,
        /// Consecutive lost force samples.
        force_lost: u32,
    },
    /// No valid encoder sample has been seen, so there is no position to retract from.
    #[error("retract refused: no valid encoder position has been observed")]
    NoPosition,
}

/// Runs a procedure sample by sample. See the module doc.
#[derive(Debug, Clone)]
pub struct Sequencer {
    procedure: Procedure,
    plan: Plan,
    start_mm: f64,
    ts_s: f64,
    status: Status,
    reference: PhaseReference,
    step_start_s: f64,
    step_start_mm: f64,
    step_end_s: Option<f64>,
    samples_in_step: usize,
    triggers: [TriggerState; MAX_TRIGGERS_PER_STEP],
    history: ForceHistory,
    /// Last valid positions with their k, newest at `positions_len − 1` (a short shift register).
    positions: [(u64, f64); VELOCITY_WINDOW_SAMPLES + 1],
    positions_len: usize,
    encoder_lost: u32,
    force_lost: u32,
    last_k: Option<u64>,
    last_t_s: f64,
    procedure_start_s: f64,
    last_position_mm: Option<f64>,
    last_force_n: Option<f64>,
    sample_encoder_ok: bool,
    sample_force_ok: bool,
    peak_force_n: f64,
    contact: Option<ContactRecord>,
    timeline: Vec<PhaseRecord>,
    aborted: Option<(Option<usize>, AbortReason)>,
    retract_stop: Option<AbortReason>,
    retract_end_s: f64,
}

impl Sequencer {
    /// A sequencer for `procedure`, the run starting at `start_position_mm` (absolute, measured),
    /// at `sample_period`. The procedure is planned again from that start: a start that puts any
    /// reachable position outside a travel window is refused here, before any motion.
    pub fn new(
        procedure: Procedure,
        start_position_mm: f64,
        sample_period: SamplePeriod,
    ) -> Result<Self, SequencerError> {
        let plan = procedure
            .plan(start_position_mm)
            .map_err(|source| SequencerError::Plan {
                start_mm: start_position_mm,
                source: Box::new(source),
            })?;
        let ts_s = sample_period.seconds();
        let longest_window_ms = procedure
            .steps
            .iter()
            .flat_map(|s| s.all_triggers())
            .filter_map(|t| match t.condition {
                Condition::ForceDrop { within_ms, .. } => Some(within_ms),
                _ => None,
            })
            .fold(0.0, f64::max)
            .min(MAX_DROP_WINDOW_MS);
        let history = ForceHistory::new((longest_window_ms * 1e-3 / ts_s).ceil() as usize + 2);
        // Steps, then the abort hold and the retract: the timeline never grows past this.
        let timeline = Vec::with_capacity(procedure.steps.len() + 2);
        Ok(Self {
            plan,
            start_mm: start_position_mm,
            ts_s,
            status: Status::NotStarted,
            reference: PhaseReference::Hold {
                position_mm: start_position_mm,
            },
            step_start_s: 0.0,
            step_start_mm: start_position_mm,
            step_end_s: None,
            samples_in_step: 0,
            triggers: [TriggerState::default(); MAX_TRIGGERS_PER_STEP],
            history,
            positions: [(0, 0.0); VELOCITY_WINDOW_SAMPLES + 1],
            positions_len: 0,
            encoder_lost: 0,
            force_lost: 0,
            last_k: None,
            last_t_s: 0.0,
            procedure_start_s: 0.0,
            last_position_mm: None,
            last_force_n: None,
            sample_encoder_ok: false,
            sample_force_ok: false,
            peak_force_n: 0.0,
            contact: None,
            timeline,
            aborted: None,
            retract_stop: None,
            retract_end_s: 0.0,
            procedure,
        })
    }

    /// The procedure.
    pub fn procedure(&self) -> &Procedure {
        &self.procedure
    }

    /// The plan from the actual start.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Where the run started (mm).
    pub fn start_position_mm(&self) -> f64 {
        self.start_mm
    }

    /// The loop period (s).
    pub fn sample_period_s(&self) -> f64 {
        self.ts_s
    }

    /// Procedure time of sample `k` (s).
    pub fn time_of(&self, k: u64) -> f64 {
        k as f64 * self.ts_s
    }

    /// The state.
    pub fn status(&self) -> Status {
        self.status
    }

    /// The running step, if a step runs.
    pub fn current_step(&self) -> Option<usize> {
        match self.status {
            Status::Running { step } => Some(step),
            _ => None,
        }
    }

    /// Completed, retracted, or a stopped retract: nothing more will happen.
    pub fn is_finished(&self) -> bool {
        matches!(
            self.status,
            Status::Completed
                | Status::Aborted {
                    stage: AbortStage::Retracted | AbortStage::RetractStopped
                }
        )
    }

    /// The abort (the step then running, and why), if aborted.
    pub fn abort_reason(&self) -> Option<(Option<usize>, AbortReason)> {
        self.aborted
    }

    /// The contact record.
    pub fn contact(&self) -> Option<ContactRecord> {
        self.contact
    }

    /// Largest valid force observed (N).
    pub fn peak_force_n(&self) -> f64 {
        self.peak_force_n
    }

    /// The phases so far, in order.
    pub fn timeline(&self) -> &[PhaseRecord] {
        &self.timeline
    }

    /// The name of step `i`.
    pub fn step_name(&self, i: usize) -> &str {
        self.procedure.step_name(i)
    }

    /// The name of a phase in reports (`on_abort.hold`, `on_abort.retract` for on_abort).
    pub fn phase_name(&self, phase: Phase) -> &str {
        match phase {
            Phase::Step(i) => self.step_name(i),
            Phase::AbortHold => "on_abort.hold",
            Phase::AbortRetract => "on_abort.retract",
        }
    }

    /// The reason in words, with the procedure's own `reason` text for a trigger (allocates: for
    /// logs and reports, not for the cycle).
    pub fn describe(&self, reason: &AbortReason) -> String {
        self.procedure.describe_abort(reason)
    }

    /// An event in words (allocates: for logs and reports, not for the cycle).
    pub fn describe_event(&self, event: &SequencerEvent) -> String {
        self.procedure.describe_event(event)
    }

    /// Both sensors delivered valid readings on the last sample.
    pub fn sensors_healthy(&self) -> bool {
        self.last_k.is_some() && self.encoder_lost == 0 && self.force_lost == 0
    }

    /// The reference at procedure time `t_s` (the law asks for t_k + lead·Ts). It is the current
    /// phase's reference; sampled past a move's end it rests at the end, past the approach's
    /// last sample it extrapolates at the approach velocity.
    #[inline]
    pub fn reference_at(&self, t_s: f64) -> ReferenceSample {
        self.reference.sample(t_s)
    }

    /// Evaluates sample `k` (taken at t_k = k·Ts): limits, triggers, the phase; returns what
    /// happened. Call once per cycle, before asking for the reference — also for a cycle whose
    /// samples did not arrive (with `encoder_ok` / `force_ok` false), so that the loss is
    /// counted: a cycle never observed is not a lost sample to the sequencer.
    pub fn observe(&mut self, k: u64, view: SensorView) -> Events {
        let mut events = Events::new();
        if self.is_finished() {
            return events;
        }
        let t = self.time_of(k);
        if let Some(last_k) = self.last_k
            && k <= last_k
        {
            let reason = AbortReason::SampleOutOfOrder { k, last_k };
            self.fault(self.last_t_s, reason, &mut events);
            return events;
        }
        self.take_sample(k, t, view);
        if self.status == Status::NotStarted {
            self.procedure_start_s = t;
            self.start_step(
                0,
                t,
                ReferenceSample {
                    position_mm: self.start_mm,
                    ..ReferenceSample::default()
                },
                &mut events,
            );
        }
        match self.status {
            Status::Running { step } => self.run_step(step, t, &mut events),
            Status::Aborted {
                stage: AbortStage::Retracting,
            } => self.run_retract(t, &mut events),
            _ => {}
        }
        events
    }

    /// Aborts from outside (serial error, `ERR?` ≠ 0, Ctrl-C, a sensor fault flag) at the last
    /// observed sample's time. During the on_abort retract it stops the retract. Returns the
    /// event, or None if there was nothing to abort (completed, already holding or finished).
    pub fn abort(&mut self, cause: RuntimeAbort) -> Option<SequencerEvent> {
        let mut events = Events::new();
        self.fault(self.last_t_s, AbortReason::Runtime { cause }, &mut events);
        events.iter().next()
    }

    /// Starts the on_abort retract at procedure time `t_s` from the last measured position back
    /// to the start, at the on_abort retract velocity (peak of a minimum-jerk move, stretched to
    /// the acceleration limit). The runtime resets the law first: its integrators wound up
    /// against whatever caused the abort.
    pub fn begin_retract(&mut self, t_s: f64) -> Result<SequencerEvent, SequencerError> {
        if self.status
            != (Status::Aborted {
                stage: AbortStage::Holding,
            })
        {
            return Err(SequencerError::NotHolding {
                status: self.status,
            });
        }
        let (velocity_mm_s, if_sensors_healthy) = self
            .procedure
            .on_abort
            .retract()
            .ok_or(SequencerError::NoRetract)?;
        if if_sensors_healthy && !self.sensors_healthy() {
            return Err(SequencerError::SensorsUnhealthy {
                encoder_lost: self.encoder_lost,
                force_lost: self.force_lost,
            });
        }
        let from_mm = self.last_position_mm.ok_or(SequencerError::NoPosition)?;
        let duration_s = retract_duration_s(
            self.start_mm - from_mm,
            velocity_mm_s,
            self.procedure.limits.acceleration_max_mm_s2,
        )
        .unwrap_or(self.ts_s)
        .max(self.ts_s);
        self.reference = PhaseReference::Quintic {
            t0_s: t_s,
            quintic: QuinticMove::new(from_mm, 0.0, 0.0, self.start_mm, duration_s),
        };
        self.retract_end_s = t_s + duration_s;
        self.status = Status::Aborted {
            stage: AbortStage::Retracting,
        };
        self.close_phase(t_s);
        self.timeline.push(PhaseRecord {
            phase: Phase::AbortRetract,
            start_s: t_s,
            end_s: None,
        });
        Ok(SequencerEvent::RetractStarted {
            t_s,
            from_mm,
            to_mm: self.start_mm,
            duration_s,
        })
    }

    /// The report of the run, with the phase errors computed from the trace `t_s`, `error_mm`
    /// (e = y − x_d at each sample).
    pub fn report(&self, t_s: &[f64], error_mm: &[f64]) -> Result<SurgeryReport, ReportError> {
        let outcome = match self.status {
            Status::Completed => super::report::Outcome::Completed,
            Status::Aborted { .. } => super::report::Outcome::Aborted,
            status => return Err(ReportError::NotFinished { status }),
        };
        let spans: Vec<PhaseSpan<'_>> = self
            .timeline
            .iter()
            .map(|p| PhaseSpan {
                name: self.phase_name(p.phase),
                start_s: p.start_s,
                end_s: p.end_s,
            })
            .collect();
        let phases = super::report::phase_errors(&spans, t_s, error_mm)?;
        let mut abort_reason = self.aborted.map(|(_, r)| self.describe(&r));
        if let (Some(text), Some(stop)) = (abort_reason.as_mut(), self.retract_stop) {
            text.push_str(&format!(
                "; the retract was stopped: {}",
                self.describe(&stop)
            ));
        }
        Ok(SurgeryReport {
            procedure: self.procedure.name.clone(),
            outcome,
            abort_reason,
            contact_time_s: self.contact.map(|c| c.t_s),
            contact_position_mm: self.contact.map(|c| c.position_mm),
            force_at_trigger_n: self.contact.map(|c| c.force_n),
            peak_force_n: self.peak_force_n,
            phases,
        })
    }

    // ---- one sample ----

    fn take_sample(&mut self, k: u64, t: f64, view: SensorView) {
        self.last_k = Some(k);
        self.last_t_s = t;
        let encoder_ok = view.encoder_ok && view.position_mm.is_finite();
        let force_ok = view.force_ok && view.force_n.is_finite();
        self.sample_encoder_ok = encoder_ok;
        self.sample_force_ok = force_ok;
        if encoder_ok {
            self.encoder_lost = 0;
            self.last_position_mm = Some(view.position_mm);
            if self.positions_len == self.positions.len() {
                self.positions.rotate_left(1);
                self.positions_len -= 1;
            }
            self.positions[self.positions_len] = (k, view.position_mm);
            self.positions_len += 1;
        } else {
            self.encoder_lost = self.encoder_lost.saturating_add(1);
            // A gap breaks the velocity window.
            self.positions_len = 0;
        }
        if force_ok {
            self.force_lost = 0;
            self.last_force_n = Some(view.force_n);
            self.peak_force_n = self.peak_force_n.max(view.force_n);
        } else {
            self.force_lost = self.force_lost.saturating_add(1);
        }
        self.history.push(self.last_force_n.unwrap_or(0.0));
    }

    /// Measured velocity over the window, if the window is full and without gaps (mm/s).
    fn measured_velocity_mm_s(&self) -> Option<f64> {
        if self.positions_len < self.positions.len() {
            return None;
        }
        let (k0, x0) = self.positions[0];
        let (k1, x1) = self.positions[self.positions_len - 1];
        Some((x1 - x0) / ((k1 - k0) as f64 * self.ts_s))
    }

    /// The first global limit this sample violates, within travel `window`.
    fn limit_violation(&self, window: Interval) -> Option<AbortReason> {
        let limits = &self.procedure.limits;
        let tolerance = limits.sensor_loss_samples;
        if self.encoder_lost > tolerance {
            return Some(AbortReason::SensorLoss {
                sensor: Sensor::Encoder,
                samples: self.encoder_lost,
                tolerance,
            });
        }
        if self.force_lost > tolerance {
            return Some(AbortReason::SensorLoss {
                sensor: Sensor::Force,
                samples: self.force_lost,
                tolerance,
            });
        }
        if self.sample_force_ok
            && let Some(force_n) = self.last_force_n
            && force_n > limits.force_max_n
        {
            return Some(AbortReason::ForceLimit {
                force_n,
                limit_n: limits.force_max_n,
            });
        }
        if self.sample_encoder_ok
            && let Some(position_mm) = self.last_position_mm
            && !(window.min..=window.max).contains(&position_mm)
        {
            return Some(AbortReason::TravelLimit {
                position_mm,
                min_mm: window.min,
                max_mm: window.max,
            });
        }
        if let Some(velocity_mm_s) = self.measured_velocity_mm_s()
            && velocity_mm_s.abs() > limits.velocity_max_mm_s
        {
            return Some(AbortReason::VelocityLimit {
                velocity_mm_s,
                limit_mm_s: limits.velocity_max_mm_s,
            });
        }
        None
    }

    fn run_step(&mut self, i: usize, t: f64, events: &mut Events) {
        self.samples_in_step += 1;
        let window = self.plan.steps[i].travel_window_mm;
        if let Some(reason) = self.limit_violation(window) {
            self.abort_now(Some(i), t, reason, events);
            return;
        }
        let limits = self.procedure.limits;
        let elapsed_s = t - self.procedure_start_s;
        if elapsed_s > limits.total_time_s + 1e-9 {
            let reason = AbortReason::TotalTime {
                elapsed_s,
                limit_s: limits.total_time_s,
            };
            self.abort_now(Some(i), t, reason, events);
            return;
        }
        let time_in_step_s = t - self.step_start_s;
        if let StepKind::Approach(a) = &self.procedure.steps[i].kind {
            let limit_mm = self.step_start_mm + a.max_distance_mm;
            if self.sample_encoder_ok
                && let Some(position_mm) = self.last_position_mm
                && position_mm >= limit_mm
            {
                let reason = AbortReason::ApproachTravel {
                    step: i,
                    position_mm,
                    limit_mm,
                };
                self.abort_now(Some(i), t, reason, events);
                return;
            }
            if time_in_step_s >= a.timeout_s - 1e-9 {
                let reason = AbortReason::ApproachTimeout {
                    step: i,
                    elapsed_s: time_in_step_s,
                    timeout_s: a.timeout_s,
                };
                self.abort_now(Some(i), t, reason, events);
                return;
            }
        }
        let observation = Observation {
            time_in_step_s,
            samples_in_step: self.samples_in_step,
            position_mm: self.last_position_mm.filter(|_| self.sample_encoder_ok),
            force_n: self.last_force_n.filter(|_| self.sample_force_ok),
            lost_samples: self.encoder_lost.max(self.force_lost),
            history: &self.history,
            sample_period_s: self.ts_s,
        };
        let step = &self.procedure.steps[i];
        let is_approach = matches!(step.kind, StepKind::Approach(_));
        let mut decision = None;
        for (n, trigger) in step.all_triggers().enumerate() {
            let state = &mut self.triggers[n];
            if state.fired || !state.check(&trigger.condition, &observation) {
                continue;
            }
            state.fired = true;
            let force_n = self.last_force_n.unwrap_or(0.0);
            let position_mm = self.last_position_mm.unwrap_or(self.step_start_mm);
            events.push(SequencerEvent::Triggered {
                step: i,
                trigger: n,
                trigger_kind: trigger.condition.kind(),
                then: trigger.then,
                t_s: t,
                force_n,
                position_mm,
            });
            if is_approach && n == 0 && self.contact.is_none() {
                self.contact = Some(ContactRecord {
                    step: i,
                    t_s: t,
                    position_mm,
                    force_n,
                });
            }
            if trigger.then != Then::Record {
                decision = Some((n, trigger.then, trigger.condition.kind()));
                break;
            }
        }
        match decision {
            Some((_, Then::Next, _)) => self.advance(i, t, events),
            Some((_, Then::Complete, _)) => self.complete(t, events),
            Some((n, Then::Abort, trigger_kind)) => {
                let reason = AbortReason::Trigger {
                    step: i,
                    trigger: n,
                    trigger_kind,
                };
                self.abort_now(Some(i), t, reason, events);
            }
            Some((_, Then::Record, _)) | None => {
                if let Some(end_s) = self.step_end_s
                    && t >= end_s - 1e-9
                {
                    self.advance(i, end_s, events);
                }
            }
        }
    }

    fn run_retract(&mut self, t: f64, events: &mut Events) {
        let limits = self.procedure.limits;
        let window = Interval {
            min: limits.travel_min_mm,
            max: limits.travel_max_mm,
        };
        if let Some(reason) = self.limit_violation(window) {
            self.retract_stop = Some(reason);
            self.stop_retract(t, reason, events);
            return;
        }
        if t >= self.retract_end_s - 1e-9 {
            self.status = Status::Aborted {
                stage: AbortStage::Retracted,
            };
            self.reference = PhaseReference::Hold {
                position_mm: self.start_mm,
            };
            self.close_phase(self.retract_end_s);
            events.push(SequencerEvent::RetractFinished { t_s: t });
        }
    }

    // ---- phase changes ----

    /// Starts step `i` at `t0` with the reference in state `entry`.
    fn start_step(&mut self, i: usize, t0: f64, entry: ReferenceSample, events: &mut Events) {
        let step = &self.procedure.steps[i];
        let (x, v, a) = (
            entry.position_mm,
            entry.velocity_mm_s,
            entry.acceleration_mm_s2,
        );
        let limits = self.procedure.limits;
        let (reference, duration_s) = match &step.kind {
            StepKind::Approach(approach) => (
                PhaseReference::Ramp {
                    t0_s: t0,
                    ramp: ApproachRamp::new(x, v, approach.velocity_mm_s, approach.ramp_s),
                },
                None,
            ),
            StepKind::Move(m) => {
                let target = match m.target {
                    MoveTarget::By { distance_mm } => x + distance_mm,
                    MoveTarget::To { position_mm } => position_mm,
                };
                (
                    quintic(t0, x, v, a, target, m.duration_s),
                    Some(m.duration_s),
                )
            }
            StepKind::Dwell(d) => (
                // At rest this is a hold; entered moving it brakes over the dwell (trajectory.rs).
                quintic(t0, x, v, a, x + v * d.duration_s / 2.0, d.duration_s),
                Some(d.duration_s),
            ),
            StepKind::Retract(r) => {
                let target = match r.target {
                    RetractTarget::Start => self.start_mm,
                    RetractTarget::By { distance_mm } => x - distance_mm,
                };
                let duration_s = match r.pace {
                    RetractPace::Velocity { velocity_mm_s } => {
                        retract_duration_s(target - x, velocity_mm_s, limits.acceleration_max_mm_s2)
                            .unwrap_or(self.ts_s)
                    }
                    RetractPace::Duration { duration_s } => duration_s,
                }
                .max(self.ts_s);
                (quintic(t0, x, v, a, target, duration_s), Some(duration_s))
            }
        };
        for (n, trigger) in step.all_triggers().enumerate() {
            self.triggers[n] = TriggerState::arm(&trigger.condition, x);
        }
        self.reference = reference;
        self.status = Status::Running { step: i };
        self.step_start_s = t0;
        self.step_start_mm = x;
        self.step_end_s = duration_s.map(|d| t0 + d);
        self.samples_in_step = 0;
        self.timeline.push(PhaseRecord {
            phase: Phase::Step(i),
            start_s: t0,
            end_s: None,
        });
        events.push(SequencerEvent::PhaseStarted { step: i, t_s: t0 });
    }

    /// Step `i` ends at `t_switch`: the next starts from the reference state there.
    fn advance(&mut self, i: usize, t_switch: f64, events: &mut Events) {
        let entry = self.reference.sample(t_switch);
        self.close_phase(t_switch);
        if i + 1 < self.procedure.steps.len() {
            self.start_step(i + 1, t_switch, entry, events);
        } else {
            self.finish(t_switch, entry, events);
        }
    }

    /// A `complete` trigger: the procedure ends now.
    fn complete(&mut self, t: f64, events: &mut Events) {
        let entry = self.reference.sample(t);
        self.close_phase(t);
        self.finish(t, entry, events);
    }

    fn finish(&mut self, t: f64, entry: ReferenceSample, events: &mut Events) {
        let v = entry.velocity_mm_s;
        self.reference = if v == 0.0 && entry.acceleration_mm_s2 == 0.0 {
            PhaseReference::Hold {
                position_mm: entry.position_mm,
            }
        } else {
            // Brake at the acceleration limit: a quintic from v to rest over T peaks at 1.5·v/T.
            let brake_s =
                (1.5 * v.abs() / self.procedure.limits.acceleration_max_mm_s2).max(self.ts_s);
            quintic(
                t,
                entry.position_mm,
                v,
                entry.acceleration_mm_s2,
                entry.position_mm + v * brake_s / 2.0,
                brake_s,
            )
        };
        self.status = Status::Completed;
        self.step_end_s = None;
        events.push(SequencerEvent::Completed { t_s: t });
    }

    /// Abort while a step runs (or before the first).
    fn abort_now(&mut self, step: Option<usize>, t: f64, reason: AbortReason, events: &mut Events) {
        self.close_phase(t);
        self.aborted = Some((step, reason));
        self.status = Status::Aborted {
            stage: AbortStage::Holding,
        };
        self.reference = PhaseReference::Hold {
            position_mm: self
                .last_position_mm
                .unwrap_or_else(|| self.reference.sample(t).position_mm),
        };
        self.step_end_s = None;
        self.timeline.push(PhaseRecord {
            phase: Phase::AbortHold,
            start_s: t,
            end_s: None,
        });
        events.push(SequencerEvent::Aborted {
            step,
            t_s: t,
            reason,
        });
    }

    /// A fault from outside the step logic (runtime abort, samples out of order).
    fn fault(&mut self, t: f64, reason: AbortReason, events: &mut Events) {
        match self.status {
            Status::NotStarted | Status::Running { .. } => {
                self.abort_now(self.current_step(), t, reason, events);
            }
            Status::Aborted {
                stage: AbortStage::Retracting,
            } => {
                self.retract_stop = Some(reason);
                self.stop_retract(t, reason, events);
            }
            _ => {}
        }
    }

    fn stop_retract(&mut self, t: f64, reason: AbortReason, events: &mut Events) {
        self.status = Status::Aborted {
            stage: AbortStage::RetractStopped,
        };
        self.reference = PhaseReference::Hold {
            position_mm: self
                .last_position_mm
                .unwrap_or_else(|| self.reference.sample(t).position_mm),
        };
        self.close_phase(t);
        events.push(SequencerEvent::Aborted {
            step: None,
            t_s: t,
            reason,
        });
    }

    fn close_phase(&mut self, t: f64) {
        if let Some(last) = self.timeline.last_mut()
            && last.end_s.is_none()
        {
            last.end_s = Some(t);
        }
    }
}

fn quintic(t0_s: f64, x: f64, v: f64, a: f64, target_mm: f64, duration_s: f64) -> PhaseReference {
    PhaseReference::Quintic {
        t0_s,
        quintic: QuinticMove::new(x, v, a, target_mm, duration_s),
    }
}
