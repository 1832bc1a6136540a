//! The sequencer in closed loop, offline: the mock's plant (m663 profile, membrane) driven through
//! [`DrivenStage`], the law ([`Controller`], ITSMAIBC by default) on the backward-difference
//! velocity, at the loop period — the cycle the runtime will run, without the transports.
//!
//! Per sample k: the stage is advanced to t_k; the encoder (0.1 µm) and the force (quantised to
//! 1 µN, as the CAN force node sends it) are read; the procedure's step ([`SurgeryStep::step`],
//! the one the 1 kHz runtime takes); the reference at t_k + lead·Ts; the law on positions relative to the start (its model (47) is linearised
//! there); the drive quantised to one SMO count and scheduled at t_k + delay. On an abort the
//! on_abort actions run as the runtime will run them: output 0 (and `#24`, which offline is the
//! same: the drive stays 0), hold, then — if allowed — the law is reset and the retract reference
//! is tracked back to the start.
//!
//! The plant's x is the stage position minus the start (the plant starts at rest at x = 0), so a
//! membrane given as [`MembraneParams`] has its `contact_mm` relative to the start.

use pum_device_mock::plant::{MembraneParams, Plant, PlantProfile};
use pum_device_mock::stage::{DrivenStage, StageError};
use pum_protocols::can::units::{micronewtons_to_n, n_to_micronewtons_saturating};

use super::event::SequencerEvent;
use super::procedure::{AbortAction, Procedure};
use super::report::{ReportError, SurgeryReport};
use super::sequencer::{SensorView, Sequencer, SequencerError, Status};
use super::step::SurgeryStep;
use crate::control::{ClosedLoop, ClosedLoopError, ControllerConfig, GainSet, LawKind};
use crate::reference::ReferenceSample;

/// The rig of an offline run.
#[derive(Debug, Clone)]
pub struct OfflineRig {
    /// The stage physics.
    pub profile: PlantProfile,
    /// The membrane, `contact_mm` relative to the start (None: free air).
    pub membrane: Option<MembraneParams>,
    /// The law, its gains, period and delay compensation.
    pub controller: ControllerConfig,
    /// Where the stage starts (absolute mm).
    pub start_mm: f64,
    /// Delay between sampling and the drive taking effect, in samples (lockstep emulation).
    pub apply_delay_samples: f64,
}

impl OfflineRig {
    /// The paper's rig as the mock emulates it: m663 plant, start at 9.0 mm, the PE film 1 mm
    /// ahead tearing at 0.12 N, ITSMAIBC (stable gains) at 1 kHz, no delay.
    pub fn vta() -> Self {
        Self {
            profile: PlantProfile::m663(),
            membrane: Some(MembraneParams::pe_film(1.0).tearing_at(0.12)),
            controller: ControllerConfig::new(LawKind::Itsmaibc, GainSet::Stable),
            start_mm: 9.0,
            apply_delay_samples: 0.0,
        }
    }

    /// The same rig with another membrane.
    pub fn with_membrane(mut self, membrane: Option<MembraneParams>) -> Self {
        self.membrane = membrane;
        self
    }

    /// The rig of `surgery --check --simulate`: [`vta`](Self::vta) from `start_mm` with
    /// `membrane`; given a plant (a plant file's simulation profile and nominal model), the
    /// stage runs that plant and the law is built on that model.
    pub fn for_check(
        start_mm: f64,
        membrane: MembraneParams,
        plant: Option<(PlantProfile, crate::control::NominalPlant)>,
    ) -> Self {
        let base = Self::vta();
        let (profile, controller) = match plant {
            Some((profile, nominal)) => (
                profile,
                ControllerConfig {
                    plant: nominal,
                    ..base.controller
                },
            ),
            None => (base.profile.clone(), base.controller),
        };
        OfflineRig {
            start_mm,
            profile,
            controller,
            ..base.with_membrane(Some(membrane))
        }
    }
}

/// One sample of an offline run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OfflineSample {
    /// Sample index.
    pub k: u64,
    /// t_k (s).
    pub t_s: f64,
    /// Encoder position, absolute (mm).
    pub position_mm: f64,
    /// The reference at t_k (absolute).
    pub reference: ReferenceSample,
    /// e_k = y_k − x_d(t_k) (mm).
    pub error_mm: f64,
    /// The force as the sensor sent it (1 µN steps) (N).
    pub force_n: f64,
    /// The plant's contact force (N).
    pub true_force_n: f64,
    /// What the sequencer was given (after `tamper`).
    pub view: SensorView,
    /// The drive value applied for this sample, after SMO quantisation (V).
    pub volts: f64,
    /// The step running after `observe` (None: aborted or done).
    pub step: Option<usize>,
}

/// The result of an offline run.
#[derive(Debug, Clone)]
pub struct OfflineRun {
    /// Every sample.
    pub samples: Vec<OfflineSample>,
    /// Every event, in order.
    pub events: Vec<SequencerEvent>,
    /// The on_abort actions executed, with their time (s).
    pub actions: Vec<(f64, AbortAction)>,
    /// Why a retract asked for by on_abort was refused, if it was.
    pub retract_refused: Option<SequencerError>,
    /// When the membrane tore (plant time = procedure time, s).
    pub torn_at_s: Option<f64>,
    /// The sequencer at the end (timeline, contact, status).
    pub sequencer: Sequencer,
    /// The surgery report.
    pub report: SurgeryReport,
}

/// Why an offline run could not be made.
#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    /// The sequencer refused the procedure at this start.
    #[error(transparent)]
    Sequencer(#[from] SequencerError),
    /// The law could not be set up (a non-finite start position).
    #[error("law: {0}")]
    Law(#[from] ClosedLoopError),
    /// The stage refused a drive value.
    #[error("stage: {0}")]
    Stage(#[from] StageError),
    /// The report could not be built.
    #[error("report: {0}")]
    Report(#[from] ReportError),
    /// The run did not finish within the time it was given.
    #[error("the run did not finish within {limit_s:.3} s (status {status:?})")]
    DidNotFinish {
        /// The time given (s).
        limit_s: f64,
        /// The sequencer's state then.
        status: Status,
    },
}

/// Runs `procedure` on `rig` to its end. `tamper` may change what the sequencer sees at each
/// sample (sensor loss, a stuck reading) — the law still gets the encoder as the runtime would
/// (the last valid position when a reading is lost).
pub fn run_offline(
    procedure: &Procedure,
    rig: &OfflineRig,
    mut tamper: impl FnMut(u64, &Sequencer, &mut SensorView),
) -> Result<OfflineRun, OfflineError> {
    let config = rig.controller;
    let ts = config.sample_period;
    let ts_s = ts.seconds();
    let mut surgery = SurgeryStep::new(procedure, rig.start_mm, ts)?;
    let mut plant = Plant::new(rig.profile.clone());
    plant.set_membrane(rig.membrane);
    let mut stage = DrivenStage::new(plant);
    let mut cycle = ClosedLoop::with_external_reference(&config, rig.start_mm)?;
    // Long enough for the worst case of every step and of on_abort, plus a second.
    let limit_s = surgery.worst_case_duration_s(procedure);
    let max_k = (limit_s / ts_s).ceil() as u64;

    let mut samples = Vec::with_capacity(max_k as usize + 1);
    let mut law_position_mm = rig.start_mm;
    for k in 0..=max_k {
        let t_s = surgery.time_of(k);
        stage.advance_to(t_s);
        let position_mm = rig.start_mm + stage.plant().encoder_mm();
        let true_force_n = stage.plant().force_n();
        let force_n = micronewtons_to_n(n_to_micronewtons_saturating(true_force_n));
        let mut view = SensorView {
            position_mm,
            force_n,
            encoder_ok: true,
            force_ok: true,
        };
        tamper(k, &surgery.sequencer, &mut view);
        // The step the runtime takes (step.rs); output 0 and `#24` are the same offline: the
        // drive stays 0.
        let decision = surgery.step(k, view, None);
        if decision.retract_began {
            cycle.reset();
        }
        if view.encoder_ok {
            law_position_mm = view.position_mm;
        }
        let volts = if decision.law_drives {
            let (t_error_s, t_law_s) = cycle.reference_instants(k);
            let out = cycle.step_with(
                k,
                law_position_mm,
                surgery.reference_at(t_error_s),
                surgery.reference_at(t_law_s),
            );
            out.u_applied_volts
        } else {
            0.0
        };
        stage.schedule(t_s + rig.apply_delay_samples * ts_s, volts)?;
        let reference = surgery.reference_at(t_s);
        samples.push(OfflineSample {
            k,
            t_s,
            position_mm,
            reference,
            error_mm: position_mm - reference.position_mm,
            force_n,
            true_force_n,
            view,
            volts,
            step: surgery.sequencer.current_step(),
        });
        if surgery.is_over() {
            break;
        }
    }
    if !surgery.is_over() {
        return Err(OfflineError::DidNotFinish {
            limit_s,
            status: surgery.sequencer.status(),
        });
    }
    let SurgeryStep {
        sequencer,
        events,
        executed: actions,
        retract_refused,
        ..
    } = surgery;
    let t: Vec<f64> = samples.iter().map(|s| s.t_s).collect();
    let e: Vec<f64> = samples.iter().map(|s| s.error_mm).collect();
    let report = sequencer.report(&t, &e)?;
    Ok(OfflineRun {
        torn_at_s: stage.plant().state().torn_at_s,
        samples,
        events,
        actions,
        retract_refused,
        sequencer,
        report,
    })
}
