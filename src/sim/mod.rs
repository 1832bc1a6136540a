//! Closed-loop simulation: a law from `crate::control` on a simulated plant, cycle by cycle,
//! through the same [`ClosedLoop`](crate::control::ClosedLoop) the 1 kHz runtime uses.
//!
//! - [`SimRun`] says what to run: controller, reference, duration, the delay between sampling
//!   and actuation (the plant applies u_k at t_k + d·Ts, through the mock's `DrivenStage`), how the
//!   law compensates it ([`Compensation`]), whether the drive is quantised to one SMO count (default:
//!   yes, the paper's rig had a 16-bit DAC), the plant ([`PlantModel`]: the mock's m663 physics or
//!   the exact nominal (47)), and the start (initial error).
//! - [`simulate`] runs it and returns a [`SimResult`]: the trace, the figures over the window after
//!   the first reference period ([`crate::metrics::RunMetrics`]), and where it diverged, if it did.
//!
//! ```
//! use pum_bridge::control::{ControllerConfig, GainSet, LawKind};
//! use pum_bridge::reference::Sine;
//! use pum_bridge::sim::{SimRun, simulate};
//!
//! let config = ControllerConfig::new(LawKind::Itsmaibc, GainSet::Paper);
//! let result = simulate(&SimRun::new(config, Sine::new(2.0, 5.0).into(), 0.5))?;
//! let m = result.metrics.unwrap();
//! assert!(!result.diverged() && m.e_max_mm < 0.05, "{m:?}");
//! # Ok::<(), pum_bridge::sim::SimError>(())
//! ```

pub mod nominal_plant;
pub mod run;
mod simulate;
pub mod trace;

pub use nominal_plant::{NominalStage, NominalStageError};
pub use run::{
    Compensation, DEFAULT_DIVERGENCE_MM, MAX_STEPS, PlantModel, SimRun, reference_period_s,
};
pub(crate) use simulate::Stage;
pub use simulate::simulate;
pub use trace::{SimResult, TraceRow};

use crate::control::{ClosedLoopError, ControlError};

/// Why a run could not be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The duration is not finite or shorter than one sample.
    #[error(
        "duration {duration_s} s must be a finite number of at least one sample ({sample_period_s} s)"
    )]
    Duration {
        /// The duration asked for (s).
        duration_s: f64,
        /// The loop period (s).
        sample_period_s: f64,
    },
    /// The run would need more samples than [`MAX_STEPS`].
    #[error("duration {duration_s} s is {steps} samples, more than the {max} simulated")]
    TooLong {
        /// The duration asked for (s).
        duration_s: f64,
        /// Samples it needs.
        steps: f64,
        /// The limit.
        max: u64,
    },
    /// The controller config carries its own delay compensation; a run sets it from `compensation`.
    #[error(
        "the controller config compensates {samples} samples of delay; set SimRun::compensation instead"
    )]
    CompensationInConfig {
        /// The config's delay compensation (samples).
        samples: f64,
    },
    /// A start parameter is NaN or infinite.
    #[error("`{parameter}` must be finite, got {value}")]
    NotFinite {
        /// Which one.
        parameter: &'static str,
        /// Its value.
        value: f64,
    },
    /// The divergence limit is not a positive number of mm.
    #[error("divergence limit {divergence_mm} mm must be positive")]
    DivergenceLimit {
        /// The limit given.
        divergence_mm: f64,
    },
    /// A compensation that is neither `auto`, `off` nor a number.
    #[error("unknown delay compensation `{text}` (expected auto, off or a number of samples)")]
    UnknownCompensation {
        /// What was given.
        text: String,
    },
    /// A delay or law parameter refused by the control module.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// The cycle refused its reference or origin.
    #[error(transparent)]
    ClosedLoop(#[from] ClosedLoopError),
    /// The m663 stage refused a drive instant (a delay longer than its queue).
    #[error("stage: {0}")]
    Stage(pum_device_mock::stage::StageError),
    /// The nominal stage refused a drive instant.
    #[error("nominal stage: {0}")]
    NominalStage(NominalStageError),
}
