//! The paper's Fig. 17: the ventilation-tube procedure (`scripts/vta-surgery.toml`: approach to
//! 0.03 N, myringotomy, tube insertion, dwell, retract) on the mock's membrane, in closed loop with
//! ITSMAIBC ([`crate::surgery::offline`]); e_max and e_rms of the whole operation beside the
//! paper's 0.1273 / 0.0290 mm.
//!
//! "The whole operation" is every sample from the start of the approach to the end of the
//! retract (the paper gives one pair of figures for its Fig. 17); the per-phase figures come with
//! it. The rig is [`OfflineRig::vta`] with the plant, delay and compensation of the options (the
//! membrane is part of the mock's plant profiles: on the nominal plant (47), which has none, the
//! procedure runs on m663 and says so).

use crate::control::ControllerConfig;
use crate::sim::PlantModel;
use crate::surgery::offline::{OfflineRig, OfflineRun, run_offline};
use crate::surgery::{Outcome, Procedure};

use super::{PaperError, PaperOptions};

/// The procedure as run, the run, and the figures of the whole operation.
#[derive(Debug, Clone)]
pub struct SurgeryExperiment {
    pub procedure: Procedure,
    /// The rig's plant (the options' profile, or m663 for the nominal plant).
    pub plant: String,
    /// The law's configuration line.
    pub controller: String,
    /// Every sample, event and the report.
    pub run: OfflineRun,
    /// √(mean e²) over every sample of the operation (mm).
    pub e_rms_mm: Option<f64>,
    /// max |e| over every sample (mm).
    pub e_max_mm: Option<f64>,
    /// Samples of the operation.
    pub samples: usize,
}

impl SurgeryExperiment {
    /// `completed` or `aborted`.
    pub fn outcome(&self) -> Outcome {
        self.run.report.outcome
    }
}

/// e_rms and e_max of `errors_mm` (mm); `None` when empty.
pub fn whole_operation_errors(errors_mm: &[f64]) -> Option<(f64, f64)> {
    if errors_mm.is_empty() {
        return None;
    }
    let sum_sq: f64 = errors_mm.iter().map(|e| e * e).sum();
    let max = errors_mm.iter().map(|e| e.abs()).fold(0.0, f64::max);
    Some(((sum_sq / errors_mm.len() as f64).sqrt(), max))
}

/// The offline rig for `options`.
pub fn surgery_rig(options: &PaperOptions) -> OfflineRig {
    let mut rig = OfflineRig::vta();
    if let PlantModel::Profile(profile) = &options.plant {
        rig.profile = profile.clone();
    }
    rig.controller = ControllerConfig {
        delay_compensation: options.compensation.resolve(options.delay),
        ..ControllerConfig::new(rig.controller.law, options.gains)
    };
    rig.apply_delay_samples = options.delay.samples();
    rig
}

/// Runs the ventilation-tube procedure on the rig of `options`.
pub fn run_surgery(options: &PaperOptions) -> Result<SurgeryExperiment, PaperError> {
    let procedure = Procedure::vta()?;
    let rig = surgery_rig(options);
    let run = run_offline(&procedure, &rig, |_, _, _| {})?;
    let errors: Vec<f64> = run.samples.iter().map(|s| s.error_mm).collect();
    let figures = whole_operation_errors(&errors);
    Ok(SurgeryExperiment {
        plant: rig.profile.name.clone(),
        controller: rig.controller.to_string(),
        procedure,
        samples: errors.len(),
        e_rms_mm: figures.map(|f| f.0),
        e_max_mm: figures.map(|f| f.1),
        run,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_operation_figures() {
        assert_eq!(whole_operation_errors(&[]), None);
        let (rms, max) = whole_operation_errors(&[0.003, -0.004]).unwrap();
        assert!((rms - (12.5e-6f64).sqrt()).abs() < 1e-15);
        assert_eq!(max, 0.004);
    }
}
