//! Identification of the stage (`pum-bridge identify`), as the paper's Section 4.1 does it:
//! the linear part x'' + b x' + k x = T u (m = 1, the structure of (47)) and the input delay
//! from a multi-frequency square wave, the friction per direction from slow voltage sweeps
//! (Fig. 5). Pure: no I/O, no clocks; the runtime records, this module fits.
//!
//! - [`plan`]: the open-loop experiment and its guard ([`OpenLoopDrive`]);
//! - [`offline`]: the experiment on one of the mock's plants, in-process;
//! - [`signals`], [`filtered`]: zero-phase smoothing and differentiation;
//! - [`hysteresis`], [`heat`]: the paper's f_h (Bouc-Wen) and f_ed (frictional heat) states,
//!   driven by the measured path;
//! - [`linear_fit`]: equation-error least squares, the search of the delay, the hysteresis
//!   width and the thermal time constant;
//! - [`friction_fit`]: the breakaway levels from the sweeps;
//! - [`compare`]: MATLAB-`compare` fit of the simulated model;
//! - [`identify`]: all of it, into a [`PlantFile`] and its figures.

pub mod compare;
pub mod error;
pub mod filtered;
pub mod friction_fit;
pub mod gaps;
pub mod heat;
pub mod hysteresis;
pub mod linear_fit;
pub mod offline;
pub mod plan;
pub mod signals;

pub use error::IdentifyError;
pub use friction_fit::{Breakaway, Sweep};
pub use linear_fit::LinearFit;
pub use plan::{DEFAULT_SQUARE_PERIODS, Drive, IdentifyPlan, OpenLoopDrive, Phase};

use std::ops::Range;

use pum_device_mock::plant::{Friction, Heat, Hysteresis};

use crate::control::NominalPlant;
use crate::plant::{
    DEFAULT_STRIBECK_VELOCITY_MM_S, IdentificationSummary, MeasuredDelay, PlantFile,
};

/// The Bouc-Wen shape parameter A the model assumes (the paper's f_h with n = 1, A = 1).
const BOUC_WEN_A: f64 = 1.0;

/// A segment of the recording and the model's simulated position over it.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentFit {
    /// The samples.
    pub range: Range<usize>,
    /// ŷ (mm, absolute).
    pub y_hat: Vec<f64>,
    /// The MATLAB-`compare` fit (%).
    pub fit_percent: f64,
}

/// Everything the identification found.
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// The model as a plant file (nominal, friction, hysteresis, delay, fit).
    pub plant: PlantFile,
    /// The equation-error fit.
    pub linear: LinearFit,
    /// The sweeps.
    pub breakaway: Breakaway,
    /// The estimation segment.
    pub estimation: SegmentFit,
    /// The validation segment.
    pub validation: SegmentFit,
}

impl Identification {
    /// The fit on the estimation data (%).
    pub fn fit_percent(&self) -> f64 {
        self.estimation.fit_percent
    }

    /// The fit on the validation segment (%).
    pub fn validation_fit_percent(&self) -> f64 {
        self.validation.fit_percent
    }
}

/// Identifies the stage from `recording`, made around `centre_mm` (where the run started).
pub fn identify(recording: &Recording, centre_mm: f64) -> Result<Identification, IdentifyError> {
    let n = recording.len();
    if recording.u_v.len() != n || recording.y_mm.len() != n || recording.filled.len() != n {
        return Err(IdentifyError::Ragged {
            u: recording.u_v.len(),
            y: recording.y_mm.len(),
            phase: n,
        });
    }
    let ts = recording.sample_period_s;
    let segment = |phase: Phase| {
        recording
            .runs(phase)
            .into_iter()
            .max_by_key(|r| r.len())
            .ok_or(IdentifyError::MissingPhase {
                phase: phase.name(),
            })
    };
    let estimation = segment(Phase::Estimation)?;
    let validation = segment(Phase::Validation)?;
    let filtered = filtered::Filtered::new(&recording.y_mm, ts);
    // A row's smoothed derivatives reach one kernel half-width, its delayed drive up to the
    // longest delay searched (and one sample of its interpolation) back: none of them may
    // touch a filled gap.
    let reach = (filtered::kernel_half_width_s(ts) / ts).ceil() as usize
        + linear_fit::MAX_DELAY_SAMPLES.ceil() as usize
        + 1;
    let near_gap = gaps::near_filled(recording, reach);
    let rows: Vec<usize> = estimation.clone().filter(|&k| !near_gap[k]).collect();
    let linear = linear_fit::fit(&recording.u_v, &recording.y_mm, &filtered, &rows, centre_mm)?;
    if !(linear.damping_per_s > 0.0
        && linear.force_constant > 0.0
        && linear.stiffness_per_s2 >= 0.0)
    {
        return Err(IdentifyError::NotPhysical {
            damping_per_s: linear.damping_per_s,
            stiffness_per_s2: linear.stiffness_per_s2,
            force_constant: linear.force_constant,
        });
    }
    let breakaway = friction_fit::fit(recording, &filtered.raw_v, &linear, centre_mm)?;
    // Levels of the model: a sliding level above the breakaway (the heat bias can lift F₊ a
    // little) is capped there, where a Karnopp model needs it.
    let friction = Friction {
        breakaway_pos_v: breakaway.pos_v.max(0.0),
        breakaway_neg_v: breakaway.neg_v.max(0.0),
        sliding_pos_v: linear.sliding_pos_v.clamp(0.0, breakaway.pos_v.max(0.0)),
        sliding_neg_v: linear.sliding_neg_v.clamp(0.0, breakaway.neg_v.max(0.0)),
        stribeck_velocity_mm_s: DEFAULT_STRIBECK_VELOCITY_MM_S,
        viscous_ratio: 0.0,
    };
    let hysteresis = (linear.hysteresis_v > 0.0).then_some(Hysteresis {
        bouc_wen_a: BOUC_WEN_A,
        width_mm: linear.hysteresis_width_mm,
        force_v: linear.hysteresis_v,
    });
    let heat = (linear.heat_time_constant_s > 0.0).then_some(Heat {
        time_constant_s: linear.heat_time_constant_s,
        velocity_scale_mm_s: heat::VELOCITY_SCALE_MM_S,
        bias_v: linear.heat_bias_v,
        force_constant_loss: linear.heat_loss,
    });
    let mut plant = PlantFile {
        hysteresis,
        heat,
        friction: Some(friction),
        delay: Some(MeasuredDelay {
            samples: linear.delay_samples,
            rate_hz: 1.0 / ts,
        }),
        ..PlantFile::linear(NominalPlant {
            mass: 1.0,
            damping: linear.damping_per_s,
            stiffness: linear.stiffness_per_s2,
            force_constant: linear.force_constant,
        })
    };
    let profile = plant.simulation_profile();
    let fit_segment = |range: Range<usize>| {
        let y_hat = compare::simulate_segment(
            &profile,
            recording,
            &filtered.raw_v,
            range.clone(),
            linear.delay_samples,
            centre_mm,
        );
        let fit_percent = compare::fit_percent(&recording.y_mm[range.clone()], &y_hat);
        SegmentFit {
            range,
            y_hat,
            fit_percent,
        }
    };
    let estimation = fit_segment(estimation);
    let validation = fit_segment(validation);
    plant.identification = Some(IdentificationSummary {
        fit_percent: estimation.fit_percent,
        validation_fit_percent: validation.fit_percent,
        samples: (estimation.range.len() + validation.range.len()) as u64,
    });
    Ok(Identification {
        plant,
        linear,
        breakaway,
        estimation,
        validation,
    })
}

/// What an identification run recorded, one entry per cycle k: the phase, the drive commanded
/// (as applied: quantised to one SMO count) and the encoder position sampled at t_k before it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// Loop period (s).
    pub sample_period_s: f64,
    /// Phase of cycle k.
    pub phase: Vec<Phase>,
    /// u_k (V).
    pub u_v: Vec<f64>,
    /// y_k (mm).
    pub y_mm: Vec<f64>,
    /// Sample k was not taken: a gap in real time filled in ([`gaps`]); left out of the fit.
    pub filled: Vec<bool>,
}

impl Recording {
    /// An empty recording with room for `cycles`.
    pub fn with_capacity(sample_period_s: f64, cycles: usize) -> Self {
        Self {
            sample_period_s,
            phase: Vec::with_capacity(cycles),
            u_v: Vec::with_capacity(cycles),
            y_mm: Vec::with_capacity(cycles),
            filled: Vec::with_capacity(cycles),
        }
    }

    /// Appends cycle k.
    pub fn push(&mut self, phase: Phase, u_v: f64, y_mm: f64) {
        self.phase.push(phase);
        self.u_v.push(u_v);
        self.y_mm.push(y_mm);
        self.filled.push(false);
    }

    /// Appends a sample the cycle did not take ([`gaps::with_real_time`]).
    pub fn push_filled(&mut self, phase: Phase, u_v: f64, y_mm: f64) {
        self.push(phase, u_v, y_mm);
        *self.filled.last_mut().expect("just pushed") = true;
    }

    /// Cycles recorded.
    pub fn len(&self) -> usize {
        self.phase.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.phase.is_empty()
    }

    /// The contiguous runs of `phase`, as index ranges.
    pub fn runs(&self, phase: Phase) -> Vec<std::ops::Range<usize>> {
        let mut runs = Vec::new();
        let mut k = 0;
        while k < self.len() {
            if self.phase[k] != phase {
                k += 1;
                continue;
            }
            let start = k;
            while k < self.len() && self.phase[k] == phase {
                k += 1;
            }
            runs.push(start..k);
        }
        runs
    }
}
