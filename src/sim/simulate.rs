//! The closed loop, offline: sample → [`ClosedLoop::step`] → the plant applies u_k at t_k + d·Ts.

use pum_device_mock::plant::Plant;
use pum_device_mock::stage::DrivenStage;
use pum_protocols::can::units::counts_to_mm;
use pum_protocols::gcs::drive::volts_from_smo;

use super::{NominalStage, PlantModel, SimError, SimResult, SimRun, TraceRow};
use crate::control::{ClosedLoop, DelaySamples};
use crate::metrics::MetricsAccumulator;

/// What the loop needs from a simulated stage: move on in time, read the sensor, take a drive value.
pub(crate) trait Stage {
    /// Integrates up to `t_s`, switching to each scheduled drive value at its instant.
    fn advance_to(&mut self, t_s: f64);
    /// The position the loop measures (mm).
    fn measured_mm(&self) -> f64;
    /// The true position (mm).
    fn true_mm(&self) -> f64;
    /// Lets `volts` take effect at `at_s`.
    fn schedule(&mut self, at_s: f64, volts: f64) -> Result<(), SimError>;
}

impl Stage for DrivenStage {
    #[inline]
    fn advance_to(&mut self, t_s: f64) {
        DrivenStage::advance_to(self, t_s);
    }
    #[inline]
    fn measured_mm(&self) -> f64 {
        self.plant().encoder_mm()
    }
    #[inline]
    fn true_mm(&self) -> f64 {
        self.plant().state().x_mm
    }
    #[inline]
    fn schedule(&mut self, at_s: f64, volts: f64) -> Result<(), SimError> {
        DrivenStage::schedule(self, at_s, volts).map_err(SimError::Stage)
    }
}

/// A [`DrivenStage`] read in stage coordinates: the plant's x = 0 sits at `zero_mm`, and the
/// encoder is read as the mock's node sends it and the bridge decodes it.
struct StageCoordinates {
    stage: DrivenStage,
    zero_mm: f64,
    zero_counts: i32,
}

impl Stage for StageCoordinates {
    #[inline]
    fn advance_to(&mut self, t_s: f64) {
        self.stage.advance_to(t_s);
    }
    #[inline]
    fn measured_mm(&self) -> f64 {
        counts_to_mm(self.stage.plant().encoder_counts() + self.zero_counts)
    }
    #[inline]
    fn true_mm(&self) -> f64 {
        self.stage.plant().state().x_mm + self.zero_mm
    }
    #[inline]
    fn schedule(&mut self, at_s: f64, volts: f64) -> Result<(), SimError> {
        self.stage.schedule(at_s, volts).map_err(SimError::Stage)
    }
}

impl Stage for NominalStage {
    #[inline]
    fn advance_to(&mut self, t_s: f64) {
        NominalStage::advance_to(self, t_s);
    }
    #[inline]
    fn measured_mm(&self) -> f64 {
        self.position_mm()
    }
    #[inline]
    fn true_mm(&self) -> f64 {
        self.position_mm()
    }
    #[inline]
    fn schedule(&mut self, at_s: f64, volts: f64) -> Result<(), SimError> {
        NominalStage::schedule(self, at_s, volts).map_err(SimError::NominalStage)
    }
}

/// Runs `run`: builds its cycle and plant, simulates every sample, stops early on divergence.
///
/// Per sample k (t_k = k·Ts, as the control contract computes it): the plant is integrated to t_k
/// with the drive values due by then, the sensor is read, the cycle computes u_k, and u_k (quantised
/// to one SMO count unless the run says otherwise) is scheduled for t_k + d·Ts. With d = 0 this is
/// exactly `Plant::step(u_k)` per sample (tests/sim_equivalence.rs checks it bit for bit).
pub fn simulate(run: &SimRun) -> Result<SimResult, SimError> {
    let steps = validate(run)?;
    let config = run.effective_controller();
    let x0_mm = run.reference.sample(0.0).position_mm + run.initial_error_mm;
    let mut cycle = ClosedLoop::new(&config, run.reference.clone(), run.origin_mm)?;
    let description = format!(
        "{config}; plant {}; delay {} samples, compensation {}; drive {}",
        run.plant.name(),
        run.delay.samples(),
        run.compensation,
        if run.quantize_drive {
            "quantised to one SMO count"
        } else {
            "unquantised"
        }
    );
    let outcome = match &run.plant {
        PlantModel::Profile(profile) if run.stage_zero_mm != 0.0 => {
            let mut plant = Plant::new(profile.clone());
            let x0_plant_mm = x0_mm - run.stage_zero_mm;
            if x0_plant_mm != 0.0 {
                plant.set_position_mm(x0_plant_mm);
            }
            let resolution_mm = profile.encoder.resolution_um * 1e-3;
            let mut stage = StageCoordinates {
                stage: DrivenStage::new(plant),
                zero_mm: run.stage_zero_mm,
                // As the mock counts its start position.
                zero_counts: (run.stage_zero_mm / resolution_mm).round() as i32,
            };
            run_loop(run, steps, &mut cycle, &mut stage)?
        }
        PlantModel::Profile(profile) => {
            let mut plant = Plant::new(profile.clone());
            if x0_mm != 0.0 {
                plant.set_position_mm(x0_mm);
            }
            run_loop(run, steps, &mut cycle, &mut DrivenStage::new(plant))?
        }
        PlantModel::Nominal(plant) => run_loop(
            run,
            steps,
            &mut cycle,
            &mut NominalStage::new(*plant, x0_mm),
        )?,
    };
    Ok(SimResult {
        description,
        ..outcome
    })
}

fn validate(run: &SimRun) -> Result<u64, SimError> {
    let ts_s = run.controller.sample_period.seconds();
    if !(run.duration_s.is_finite() && run.duration_s >= ts_s) {
        return Err(SimError::Duration {
            duration_s: run.duration_s,
            sample_period_s: ts_s,
        });
    }
    let steps = (run.duration_s / ts_s).round();
    if steps > MAX_STEPS_F64 {
        return Err(SimError::TooLong {
            duration_s: run.duration_s,
            steps,
            max: super::MAX_STEPS,
        });
    }
    if run.controller.delay_compensation != DelaySamples::ZERO {
        return Err(SimError::CompensationInConfig {
            samples: run.controller.delay_compensation.samples(),
        });
    }
    for (parameter, value) in [
        ("initial_error_mm", run.initial_error_mm),
        ("origin_mm", run.origin_mm),
        ("stage_zero_mm", run.stage_zero_mm),
    ] {
        if !value.is_finite() {
            return Err(SimError::NotFinite { parameter, value });
        }
    }
    if run.divergence_mm.is_nan() || run.divergence_mm <= 0.0 {
        return Err(SimError::DivergenceLimit {
            divergence_mm: run.divergence_mm,
        });
    }
    if let Some(start) = run.metrics_window_start_s
        && !start.is_finite()
    {
        return Err(SimError::NotFinite {
            parameter: "metrics_window_start_s",
            value: start,
        });
    }
    Ok(steps as u64)
}

const MAX_STEPS_F64: f64 = super::MAX_STEPS as f64;

fn run_loop(
    run: &SimRun,
    steps: u64,
    cycle: &mut ClosedLoop,
    stage: &mut impl Stage,
) -> Result<SimResult, SimError> {
    let ts_s = cycle.sample_period_s();
    let delay_s = run.delay.samples() * ts_s;
    let mut trace = Vec::with_capacity(steps as usize);
    let mut metrics = MetricsAccumulator::new(
        run.window_start_s(),
        volts_from_smo(cycle.drive_bound_smo()),
    );
    let mut diverged_at_s = None;
    for k in 0..steps {
        let t_s = k as f64 * ts_s;
        stage.advance_to(t_s);
        let out = cycle.step(k, stage.measured_mm());
        let u_applied_volts = if run.quantize_drive {
            out.u_applied_volts
        } else {
            out.u_volts
        };
        stage.schedule(t_s + delay_s, u_applied_volts)?;
        let sliding = cycle
            .controller()
            .itsmaibc()
            .map(|law| (law.signals().sigma1, law.state().upsilon));
        let row = TraceRow {
            t_s,
            reference_mm: out.reference.position_mm,
            reference_velocity_mm_s: out.reference.velocity_mm_s,
            position_mm: out.position_mm,
            true_position_mm: stage.true_mm(),
            error_mm: out.error_mm,
            velocity_mm_s: out.velocity_mm_s,
            u_volts: out.u_volts,
            smo: out.smo,
            u_applied_volts,
            sigma: sliding.map(|(sigma, _)| sigma),
            switching_gain: sliding.map(|(_, upsilon)| upsilon),
        };
        trace.push(row);
        metrics.push((&row).into());
        if out.error_mm.is_nan() || out.error_mm.abs() > run.divergence_mm {
            diverged_at_s = Some(t_s);
            break;
        }
    }
    Ok(SimResult {
        trace,
        metrics: metrics.finish(),
        diverged_at_s,
        description: String::new(),
    })
}
