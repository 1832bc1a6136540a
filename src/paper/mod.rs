//! The paper's experiments in simulation (`pum-bridge paper`): Tables 2 and 3, the finite-time
//! convergence test of Sec. 4.3, the causal lower bound on triangle errors, and the experiments of
//! its figures: the open-loop friction (Fig. 5), the adaptive law against a fixed switching gain
//! (Fig. 7), the amplitude sweeps (Figs. 12 and 16) and the ventilation-tube surgery (Fig. 17).
//!
//! - [`run_paper`] runs the 24 cells of Tables 2 and 3 (sine and triangle × 1, 5, 10 Hz × four
//!   laws) on the mock's m663 plant at 1 kHz, in parallel, through [`crate::sim::simulate`]; then
//!   the convergence runs on the nominal plant (47) ([`convergence`]), the triangle bound
//!   ([`triangle_bound`]), [`open_loop_friction`], [`adaptive_law`], [`amplitude_sweep`] and
//!   [`surgery`].
//! - [`table::render`] prints the tables in the paper's layout with the paper's figures beside
//!   ours and every chatter, saturation and divergence flagged, then the other experiments;
//!   [`json::to_json`] is the machine-readable form; [`plots::write_plots`] draws tracking, error
//!   and drive per run, [`figures::write_figures`] the summary figures (the four laws overlaid per
//!   experiment, the sweeps, the adaptive law, the friction, the surgery).
//!
//! ```
//! use pum_bridge::control::GainSet;
//! use pum_bridge::paper::{PaperOptions, run_paper, table};
//!
//! let options = PaperOptions { duration_s: 0.3, ..PaperOptions::new(GainSet::Stable) };
//! let report = run_paper(&options)?;
//! assert_eq!(report.runs.len(), 24);
//! println!("{}", table::render(&report));
//! # Ok::<(), pum_bridge::paper::PaperError>(())
//! ```

pub mod adaptive_law;
pub mod amplitude_sweep;
pub mod convergence;
pub mod experiment;
pub mod figure_tables;
pub mod figures;
pub mod full_stack;
pub mod json;
pub mod open_loop_friction;
pub mod parallel;
pub mod plots;
pub mod published;
pub mod surgery;
pub mod table;
pub mod triangle_bound;

use std::time::Instant;

pub use adaptive_law::{AdaptiveLawComparison, AdaptiveRun, ChatterFigures};
pub use amplitude_sweep::SweepPoint;
pub use convergence::{ConvergenceResult, finite_time_bound_s, run_convergence};
pub use experiment::{PaperCell, PaperWave, RunFlags, RunOutcome};
pub use open_loop_friction::{FrictionPoint, OpenLoopFriction};
pub use published::{FREQUENCIES_HZ, PublishedErrors, published};
pub use surgery::SurgeryExperiment;
pub use triangle_bound::{triangle_error_bound_mm, triangle_lag_split_bound_mm};

use crate::control::{DelaySamples, GainSet, NominalPlant};
use crate::report::PlotError;
use crate::sim::{Compensation, DEFAULT_DIVERGENCE_MM, PlantModel, SimError, simulate};

/// Default length of each run (s): five periods of the slowest wave.
pub const DEFAULT_DURATION_S: f64 = 5.0;

/// Longest run the experiment set accepts (s): 24 traces of 120 000 rows are ≈ 230 MB.
pub const MAX_DURATION_S: f64 = 120.0;

/// The two readings of the paper's "amplitude 2 mm" for which the triangle bound is reported (mm).
pub const BOUND_AMPLITUDES_MM: [f64; 2] = [2.0, 1.0];

/// |e| at which a run of `amplitude_mm` counts as diverged: 1 mm, or half the amplitude for
/// larger waves.
pub fn divergence_limit_mm(amplitude_mm: f64) -> f64 {
    DEFAULT_DIVERGENCE_MM.max(0.5 * amplitude_mm)
}

/// Why the experiments could not be run or written.
#[derive(Debug, thiserror::Error)]
pub enum PaperError {
    /// The amplitude is NaN, infinite, zero or negative.
    #[error("amplitude {amplitude_mm} mm must be a positive finite number")]
    Amplitude {
        /// The amplitude given (mm).
        amplitude_mm: f64,
    },
    /// The duration is NaN, infinite, zero, negative or longer than [`MAX_DURATION_S`].
    #[error(
        "duration {duration_s} s must be a positive finite number of at most {MAX_DURATION_S} s"
    )]
    Duration {
        /// The duration given (s).
        duration_s: f64,
    },
    /// A run was refused by the simulation.
    #[error("{spec}: {source}")]
    Sim {
        /// Which run.
        spec: String,
        /// Why.
        source: SimError,
    },
    /// A plot could not be written.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The built-in ventilation-tube procedure was refused (a broken build).
    #[error(transparent)]
    Procedure(#[from] crate::surgery::ProcedureError),
    /// The ventilation-tube procedure could not be run offline.
    #[error("surgery (Fig. 17): {0}")]
    Surgery(#[from] crate::surgery::offline::OfflineError),
    /// The JSON could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// How the experiments run.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperOptions {
    /// Table 1 as printed or with the minimal stabilising fixes.
    pub gains: GainSet,
    /// The plant applies each drive value this many samples after its sample.
    pub delay: DelaySamples,
    /// What the laws are told about the delay.
    pub compensation: Compensation,
    /// Amplitude of every wave, peak deviation (mm).
    pub amplitude_mm: f64,
    /// Length of each run (s).
    pub duration_s: f64,
    /// Quantise the drive to one SMO count (default; the paper's rig had a 16-bit DAC).
    pub quantize_drive: bool,
    /// The plant of the 24 runs (default: the mock's m663).
    pub plant: PlantModel,
    /// The model the laws are built on (default: (47); `--plant FILE` gives its own). The
    /// triangle bound is computed on it.
    pub law_plant: NominalPlant,
}

impl PaperOptions {
    /// `gains`, no delay, auto compensation, 2 mm, 5 s, quantised drive, m663.
    pub fn new(gains: GainSet) -> Self {
        Self {
            gains,
            delay: DelaySamples::ZERO,
            compensation: Compensation::Auto,
            amplitude_mm: published::PAPER_AMPLITUDE_MM,
            duration_s: DEFAULT_DURATION_S,
            quantize_drive: true,
            plant: PlantModel::m663(),
            law_plant: NominalPlant::PAPER,
        }
    }

    /// Amplitude positive and finite, duration in (0, [`MAX_DURATION_S`]].
    pub fn validate(&self) -> Result<(), PaperError> {
        if !(self.amplitude_mm.is_finite() && self.amplitude_mm > 0.0) {
            return Err(PaperError::Amplitude {
                amplitude_mm: self.amplitude_mm,
            });
        }
        if !(self.duration_s > 0.0 && self.duration_s <= MAX_DURATION_S) {
            return Err(PaperError::Duration {
                duration_s: self.duration_s,
            });
        }
        Ok(())
    }

    /// |e| at which a run of Tables 2 and 3 counts as diverged ([`divergence_limit_mm`]).
    pub fn divergence_mm(&self) -> f64 {
        divergence_limit_mm(self.amplitude_mm)
    }
}

/// The triangle bounds for both amplitude readings at 1, 5, 10 Hz (mm; `None`: not trackable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleBounds {
    /// ±2 mm, perfect tracking up to the corner.
    pub amplitude_2mm: [Option<f64>; 3],
    /// ±1 mm, perfect tracking up to the corner.
    pub amplitude_1mm: [Option<f64>; 3],
    /// ±2 mm, best steady lag on the flanks.
    pub lag_split_2mm: [Option<f64>; 3],
    /// ±1 mm, best steady lag on the flanks.
    pub lag_split_1mm: [Option<f64>; 3],
}

/// Everything `pum-bridge paper` computed.
#[derive(Debug, Clone)]
pub struct PaperReport {
    /// How it ran.
    pub options: PaperOptions,
    /// The 24 cells, in [`PaperCell::paper_set`] order.
    pub runs: Vec<RunOutcome>,
    /// The convergence test, one per e₀.
    pub convergence: Vec<ConvergenceResult>,
    /// The causal triangle bound.
    pub triangle_bounds: TriangleBounds,
    /// Fig. 5.
    pub open_loop_friction: OpenLoopFriction,
    /// Fig. 7.
    pub adaptive_law: AdaptiveLawComparison,
    /// Figs. 12 and 16, in [`amplitude_sweep::sweep_specs`] order.
    pub amplitude_sweeps: Vec<SweepPoint>,
    /// Fig. 17.
    pub surgery: SurgeryExperiment,
    /// Wall time of the simulations (s).
    pub wall_time_s: f64,
}

impl PaperReport {
    /// The cell for `wave`, `frequency_hz`, `law`.
    pub fn run(
        &self,
        wave: PaperWave,
        frequency_hz: f64,
        law: crate::control::LawKind,
    ) -> Option<&RunOutcome> {
        self.runs.iter().find(|r| {
            r.spec.wave == wave && r.spec.frequency_hz == frequency_hz && r.spec.law == law
        })
    }
}

/// Runs the 24 cells, the convergence test, the triangle bound and the experiments of Figs. 5, 7,
/// 12, 16 and 17.
pub fn run_paper(options: &PaperOptions) -> Result<PaperReport, PaperError> {
    options.validate()?;
    let started = Instant::now();
    let specs = PaperCell::paper_set(options.amplitude_mm);
    let results = parallel::parallel_map(&specs, |spec| {
        let run = spec.sim_run(options);
        simulate(&run).map(|result| (run, result))
    });
    let mut runs = Vec::with_capacity(specs.len());
    for (spec, result) in specs.into_iter().zip(results) {
        let (run, result) = result.map_err(|source| PaperError::Sim {
            spec: spec.stem(),
            source,
        })?;
        runs.push(RunOutcome {
            spec,
            run,
            result,
            published: published(spec.wave, spec.law, spec.frequency_hz),
        });
    }
    let convergence =
        parallel::parallel_map(&convergence::INITIAL_ERRORS_MM, |&e0| run_convergence(e0))
            .into_iter()
            .zip(convergence::INITIAL_ERRORS_MM)
            .map(|(r, e0)| {
                r.map_err(|source| PaperError::Sim {
                    spec: format!("convergence e0 = {e0} mm"),
                    source,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
    let bounds = |bound: fn(NominalPlant, f64, f64) -> Option<f64>, a| {
        FREQUENCIES_HZ.map(|f| bound(options.law_plant, a, f))
    };
    let [two, one] = BOUND_AMPLITUDES_MM;
    let sim_error = |what: &str| {
        let what = what.to_owned();
        move |source| PaperError::Sim { spec: what, source }
    };
    let open_loop_friction = open_loop_friction::run_open_loop_friction(options)
        .map_err(sim_error("open-loop friction (Fig. 5)"))?;
    let adaptive_law =
        adaptive_law::run_adaptive_law(options).map_err(sim_error("adaptive law (Fig. 7)"))?;
    let amplitude_sweeps =
        amplitude_sweep::run_sweeps(options).map_err(|(spec, source)| PaperError::Sim {
            spec: format!("sweep {} mm {}", spec.amplitude_mm, spec.stem()),
            source,
        })?;
    let surgery = surgery::run_surgery(options)?;
    Ok(PaperReport {
        options: options.clone(),
        runs,
        convergence,
        triangle_bounds: TriangleBounds {
            amplitude_2mm: bounds(triangle_error_bound_mm, two),
            amplitude_1mm: bounds(triangle_error_bound_mm, one),
            lag_split_2mm: bounds(triangle_lag_split_bound_mm, two),
            lag_split_1mm: bounds(triangle_lag_split_bound_mm, one),
        },
        open_loop_friction,
        adaptive_law,
        amplitude_sweeps,
        surgery,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}
