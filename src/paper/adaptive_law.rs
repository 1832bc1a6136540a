//! The paper's Fig. 7: ITSMAIBC tracking a 5 Hz, 2 mm sine with the adaptive switching gain of
//! (45) against a fixed switching gain Υ = 20, compared by e_rms, e_max and the chatter of the
//! drive u and of the sliding variable σ.
//!
//! The paper says the adaptive law tracks better and chatters less. What decides it here: Υ̂
//! enters u as Υ̂/T volts (T = 4940 mm/s² per volt), so the fixed gain 20 is 4 mV of switching,
//! and Υ̂ under (45) starts at 0 and grows by γ k1 Ts |z| per sample (control.md). Chatter is
//! reported two ways: the mean |Δu| the issue asks for, which a smooth 5 Hz, 2 mm sine already
//! makes ≈ 0.1 V per sample, and the mean |Δ²u| (the second difference), which a smooth drive
//! keeps near zero and a switching term does not; the same two for σ.
//!
//! σ = σ1 = k1 e + k2 ∫|e|^α sgn e (9) is recorded from the law in the simulation; for a trace of
//! the full stack it is recomputed from the measured error with [`sigma_from_errors`], which is
//! the law's σ1 exactly when the law is not compensating a delay (it then runs on the predicted
//! state instead). A test checks the two agree.

use serde::Serialize;

use crate::control::{Adaptation, ControllerConfig, ItsmaibcGains, LawKind};
use crate::sim::{SimError, SimResult, SimRun, simulate};

use super::experiment::{PaperCell, PaperWave};
use super::published::PAPER_FIXED_SWITCHING_GAIN;
use super::{PaperOptions, parallel::parallel_map};

/// The frequency of the comparison (Hz).
pub const ADAPTIVE_FREQUENCY_HZ: f64 = 5.0;

/// Its amplitude (mm).
pub const ADAPTIVE_AMPLITUDE_MM: f64 = 2.0;

/// The two switching gains compared: (45) as printed, and the paper's fixed gain.
pub const COMPARED: [Adaptation; 2] = [
    Adaptation::DeadZone,
    Adaptation::Fixed(PAPER_FIXED_SWITCHING_GAIN),
];

/// The figures of Fig. 7 over a run's metrics window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChatterFigures {
    /// √(mean e²) (mm).
    pub e_rms_mm: f64,
    /// max |e| (mm).
    pub e_max_mm: f64,
    /// Mean |u_k − u_{k−1}| (V per sample).
    pub mean_abs_du_v: f64,
    /// Mean |u_k − 2u_{k−1} + u_{k−2}| (V per sample²): the switching part of the drive.
    pub mean_abs_d2u_v: f64,
    /// √(mean σ²) (mm/s: σ = k1 e + k2 ∫|e|^α sgn e with k1 in 1/s, as (9) is written).
    pub sigma_rms: f64,
    /// Mean |σ_k − σ_{k−1}|.
    pub mean_abs_dsigma: f64,
    /// Samples in the window.
    pub samples: usize,
}

/// The figures of the samples from `window_start_s` on (differences use the samples before it);
/// `None` if fewer than two samples lie in the window or the columns differ in length.
pub fn chatter_figures(
    t_s: &[f64],
    error_mm: &[f64],
    u_volts: &[f64],
    sigma: &[f64],
    window_start_s: f64,
) -> Option<ChatterFigures> {
    let n = t_s.len();
    if error_mm.len() != n || u_volts.len() != n || sigma.len() != n {
        return None;
    }
    let first = t_s
        .partition_point(|&t| t < window_start_s - crate::metrics::run_metrics::WINDOW_TOLERANCE_S)
        .max(2);
    if n < first + 2 {
        return None;
    }
    let window = first..n;
    let count = window.len() as f64;
    let mean = |f: &dyn Fn(usize) -> f64| window.clone().map(f).sum::<f64>() / count;
    Some(ChatterFigures {
        e_rms_mm: mean(&|k| error_mm[k] * error_mm[k]).sqrt(),
        e_max_mm: window
            .clone()
            .map(|k| error_mm[k].abs())
            .fold(0.0, f64::max),
        mean_abs_du_v: mean(&|k| (u_volts[k] - u_volts[k - 1]).abs()),
        mean_abs_d2u_v: mean(&|k| (u_volts[k] - 2.0 * u_volts[k - 1] + u_volts[k - 2]).abs()),
        sigma_rms: mean(&|k| sigma[k] * sigma[k]).sqrt(),
        mean_abs_dsigma: mean(&|k| (sigma[k] - sigma[k - 1]).abs()),
        samples: window.len(),
    })
}

/// σ1_k = k1 e_k + k2 I_k with I_k = Ts Σ_{j<k} |e_j|^α sgn e_j, from the measured errors (the
/// law's σ1 when it runs on the measured state).
pub fn sigma_from_errors(error_mm: &[f64], gains: &ItsmaibcGains, ts_s: f64) -> Vec<f64> {
    let mut integral = 0.0;
    error_mm
        .iter()
        .map(|&e| {
            let sigma = gains.k1 * e + gains.k2 * integral;
            let sign = if e > 0.0 {
                1.0
            } else if e < 0.0 {
                -1.0
            } else {
                0.0
            };
            integral += ts_s * e.abs().powf(gains.alpha) * sign;
            sigma
        })
        .collect()
}

/// One of the two runs.
#[derive(Debug, Clone)]
pub struct AdaptiveRun {
    /// Which switching gain.
    pub adaptation: Adaptation,
    /// The run as simulated.
    pub run: SimRun,
    /// Its trace (with σ and Υ̂ per sample).
    pub result: SimResult,
    /// Fig. 7's figures over the metrics window (`None` if the run diverged).
    pub figures: Option<ChatterFigures>,
    /// Υ̂ at the end of the run (mm/s²).
    pub switching_gain_end: Option<f64>,
}

impl AdaptiveRun {
    /// `adaptive Υ by (45)` or `fixed Υ = 20`.
    pub fn label(&self) -> String {
        adaptation_label(self.adaptation)
    }
}

/// The legend text of a switching gain.
pub fn adaptation_label(adaptation: Adaptation) -> String {
    match adaptation {
        // No combining hat: the figures' font does not place it.
        Adaptation::DeadZone => "adaptive Υ by (45)".to_owned(),
        Adaptation::Fixed(g) => format!("fixed Υ = {g}"),
        other => other.to_string(),
    }
}

/// The comparison: both runs.
#[derive(Debug, Clone)]
pub struct AdaptiveLawComparison {
    /// Υ̂ by (45).
    pub adaptive: AdaptiveRun,
    /// Υ = 20.
    pub fixed: AdaptiveRun,
}

/// The simulated run of ITSMAIBC with `adaptation` under `options` (gains, delay, compensation,
/// quantisation, plant), 5 Hz, 2 mm.
pub fn adaptive_sim_run(options: &PaperOptions, adaptation: Adaptation) -> SimRun {
    let spec = PaperCell {
        wave: PaperWave::Sine,
        frequency_hz: ADAPTIVE_FREQUENCY_HZ,
        amplitude_mm: ADAPTIVE_AMPLITUDE_MM,
        law: LawKind::Itsmaibc,
    };
    let run = spec.sim_run(options);
    SimRun {
        controller: ControllerConfig {
            adaptation,
            ..run.controller
        },
        ..run
    }
}

/// Fig. 7's figures of a simulated run.
pub fn figures_of(run: &SimRun, result: &SimResult) -> Option<ChatterFigures> {
    if result.diverged() {
        return None;
    }
    let column =
        |f: fn(&crate::sim::TraceRow) -> f64| -> Vec<f64> { result.trace.iter().map(f).collect() };
    chatter_figures(
        &column(|r| r.t_s),
        &column(|r| r.error_mm),
        &column(|r| r.u_applied_volts),
        &column(|r| r.sigma.unwrap_or(f64::NAN)),
        run.window_start_s(),
    )
}

/// Runs both (in parallel).
pub fn run_adaptive_law(options: &PaperOptions) -> Result<AdaptiveLawComparison, SimError> {
    let mut runs = parallel_map(&COMPARED, |&adaptation| {
        let run = adaptive_sim_run(options, adaptation);
        let result = simulate(&run)?;
        Ok::<_, SimError>(AdaptiveRun {
            adaptation,
            figures: figures_of(&run, &result),
            switching_gain_end: result.trace.last().and_then(|r| r.switching_gain),
            run,
            result,
        })
    })
    .into_iter();
    let (Some(adaptive), Some(fixed)) = (runs.next(), runs.next()) else {
        unreachable!("two adaptations compared");
    };
    Ok(AdaptiveLawComparison {
        adaptive: adaptive?,
        fixed: fixed?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::GainSet;

    #[test]
    fn sigma_from_the_errors_is_the_laws_sigma_without_delay() {
        let options = PaperOptions {
            duration_s: 0.4,
            ..PaperOptions::new(GainSet::Stable)
        };
        let run = adaptive_sim_run(&options, Adaptation::DeadZone);
        let result = simulate(&run).unwrap();
        let errors: Vec<f64> = result.trace.iter().map(|r| r.error_mm).collect();
        let sigma = sigma_from_errors(&errors, &ItsmaibcGains::TABLE1, 1e-3);
        for (row, s) in result.trace.iter().zip(&sigma) {
            let law = row.sigma.unwrap();
            assert!((law - s).abs() <= 1e-9 * (1.0 + law.abs()), "{law} vs {s}");
        }
        assert!(sigma.iter().any(|s| s.abs() > 1e-3), "σ is not trivially 0");
    }

    #[test]
    fn chatter_figures_see_switching_and_not_a_smooth_ramp() {
        let n = 1000;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let smooth: Vec<f64> = t.iter().map(|t| 2.0 * t).collect();
        let switching: Vec<f64> = (0..n)
            .map(|k| 2.0 * t[k] + if k % 2 == 0 { 0.01 } else { -0.01 })
            .collect();
        let e = vec![0.001; n];
        let a = chatter_figures(&t, &e, &smooth, &e, 0.2).unwrap();
        let b = chatter_figures(&t, &e, &switching, &e, 0.2).unwrap();
        assert!((a.mean_abs_du_v - 0.002).abs() < 1e-12, "{a:?}");
        assert!(a.mean_abs_d2u_v < 1e-12, "{a:?}");
        assert!((b.mean_abs_d2u_v - 0.04).abs() < 1e-9, "{b:?}");
        assert_eq!(a.samples, 800);
        assert!((a.e_rms_mm - 0.001).abs() < 1e-15 && a.e_max_mm == 0.001);
        assert!(chatter_figures(&t, &e, &smooth[..10], &e, 0.2).is_none());
    }
}
