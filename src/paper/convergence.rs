//! The finite-time convergence test of Sec. 4.3: ITSMAIBC (Table 1) on the nominal plant (47),
//! 1 Hz sine, initial errors e₀ = 0.05, 0.1, 0.2 mm.
//!
//! During sliding (σ' = 0) the error obeys ė = −(k2/k1)|e|^α sgn e (12) and V = e²/2 satisfies
//! V' + ρV^η ≤ 0 (14) with ρ = 2^((α+1)/2)·k2/k1 and η = (α+1)/2, so it reaches zero within
//! T_s ≤ V₀^(1−η)/(ρ(1−η)) (15): 0.0137, 0.0158, 0.0181 s for the three e₀ (the paper's figures).
//! (15) covers the sliding phase only; the paper adds a reaching time T_r = 0.038 s read from its
//! Fig. 6 (σ' = 0) and observes the error converge in about 0.043 s.
//!
//! We measure the settle time from t = 0: the first sample after which |e| stays below 1 µm to the
//! end of the run. 1 µm is 6× the 0.1–0.3 µm limit cycle ITSMAIBC keeps even on the noise-free
//! plant (control.md), so "settled" is well defined. Assumptions the paper leaves open: the plant
//! starts at rest at x_d(0) + e₀ (so ė₀ = −x_d'(0) and σ'(0) ≠ 0: the run includes a reaching
//! phase), the sine has the experiments' 2 mm amplitude, there is no delay and the drive is not
//! quantised (a simulation "considering a clear expression").

use crate::control::{ControllerConfig, GainSet, ItsmaibcGains, LawKind};
use crate::reference::Sine;
use crate::sim::{PlantModel, SimError, SimResult, SimRun, simulate};

/// The paper's three initial errors (mm).
pub const INITIAL_ERRORS_MM: [f64; 3] = [0.05, 0.1, 0.2];

/// |e| below this, for good, counts as converged (mm).
pub const SETTLED_MM: f64 = 1e-3;

/// Length of each convergence run: one period of the 1 Hz sine (s).
pub const CONVERGENCE_RUN_S: f64 = 1.0;

/// Amplitude of the convergence sine (mm): the experiments' 2 mm (the paper does not say).
pub const CONVERGENCE_AMPLITUDE_MM: f64 = 2.0;

/// Frequency of the convergence sine (Hz).
pub const CONVERGENCE_FREQUENCY_HZ: f64 = 1.0;

/// The paper's reaching time, read from its Fig. 6 (s).
pub const PAPER_REACHING_TIME_S: f64 = 0.038;

/// T_s of (15) for an initial error `e0_mm` with `gains`: V₀^(1−η)/(ρ(1−η)), V₀ = e₀²/2.
pub fn finite_time_bound_s(e0_mm: f64, gains: &ItsmaibcGains) -> f64 {
    let eta = (gains.alpha + 1.0) / 2.0;
    let rho = 2f64.powf(eta) * gains.k2 / gains.k1;
    let v0 = e0_mm * e0_mm / 2.0;
    v0.powf(1.0 - eta) / (rho * (1.0 - eta))
}

/// One convergence run.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvergenceResult {
    /// e₀ (mm).
    pub e0_mm: f64,
    /// First t after which |e| < 1 µm to the end of the run (s); `None` if it never settles.
    pub settle_time_s: Option<f64>,
    /// T_s of (15) (s).
    pub bound_s: f64,
    /// max |e| over the second half of the run: the residual limit cycle (mm).
    pub residual_mm: f64,
    /// The run itself (for plots).
    pub result: SimResult,
}

/// The run for `e0_mm`, as [`run_convergence`] simulates it.
pub fn convergence_run(e0_mm: f64) -> SimRun {
    let config = ControllerConfig::new(LawKind::Itsmaibc, GainSet::Paper);
    let sine = Sine::new(CONVERGENCE_AMPLITUDE_MM, CONVERGENCE_FREQUENCY_HZ);
    SimRun {
        plant: PlantModel::nominal(),
        quantize_drive: false,
        initial_error_mm: e0_mm,
        ..SimRun::new(config, sine.into(), CONVERGENCE_RUN_S)
    }
}

/// Simulates the convergence test for `e0_mm` and measures its settle time.
pub fn run_convergence(e0_mm: f64) -> Result<ConvergenceResult, SimError> {
    let run = convergence_run(e0_mm);
    let result = simulate(&run)?;
    let trace = &result.trace;
    // Diverged or not, the settle time is read from what was simulated.
    let last_outside = trace
        .iter()
        .rposition(|r| r.error_mm.is_nan() || r.error_mm.abs() >= SETTLED_MM);
    let settle_time_s = match last_outside {
        None => trace.first().map(|r| r.t_s),
        Some(i) if i + 1 < trace.len() && !result.diverged() => Some(trace[i + 1].t_s),
        Some(_) => None,
    };
    let residual_mm = trace[trace.len() / 2..]
        .iter()
        .map(|r| r.error_mm.abs())
        .fold(0.0, f64::max);
    Ok(ConvergenceResult {
        e0_mm,
        settle_time_s,
        bound_s: finite_time_bound_s(e0_mm, &run.controller.gains.itsmaibc()),
        residual_mm,
        result,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bound_15_gives_the_papers_figures() {
        let gains = ItsmaibcGains::TABLE1;
        let bounds = INITIAL_ERRORS_MM.map(|e0| finite_time_bound_s(e0, &gains));
        for (bound, paper) in bounds.iter().zip([0.0137, 0.0158, 0.0181]) {
            assert!(
                (bound - paper).abs() < 5e-5,
                "{bound} vs the paper's {paper}"
            );
        }
    }
}
