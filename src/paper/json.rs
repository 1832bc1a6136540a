//! `pum-bridge paper --json`: one object with the settings, the 24 runs, the convergence test,
//! the triangle bound, the open-loop friction (Fig. 5), the adaptive law (Fig. 7), the amplitude
//! sweeps (Figs. 12, 16), the surgery (Fig. 17) and, with `--out`, the figures written. Figures
//! that do not exist (a diverged run's e_rms, a wave that cannot be tracked) are `null`, never NaN
//! (which JSON cannot carry).

use std::collections::BTreeMap;

use serde::Serialize;

use crate::control::LawKind;
use crate::surgery::{Outcome, PhaseReport};

use super::adaptive_law::{ADAPTIVE_AMPLITUDE_MM, ADAPTIVE_FREQUENCY_HZ, AdaptiveRun};
use super::open_loop_friction::{FRICTION_DURATION_S, STILL_SAMPLES};
use super::published::{self, PAPER_SURGERY_E_MAX_MM, PAPER_SURGERY_E_RMS_MM};
use super::{FREQUENCIES_HZ, PaperReport, PaperWave, RunOutcome, SweepPoint};

/// The whole report.
#[derive(Debug, Serialize)]
pub struct PaperJson {
    /// `paper` or `stable`.
    pub gains: &'static str,
    /// What the gain set changes from Table 1, per controller.
    pub gain_deviations: BTreeMap<&'static str, &'static str>,
    /// Delay between sampling and actuation (samples).
    pub delay_samples: f64,
    /// `off`, `auto` or the samples the laws are told.
    pub compensation: String,
    /// The delay the laws compensate (samples).
    pub compensated_samples: f64,
    /// The plant of the 24 runs.
    pub plant: String,
    /// The model the laws are built on.
    pub law_plant: String,
    /// Loop rate (Hz).
    pub rate_hz: f64,
    /// Length of each run (s).
    pub duration_s: f64,
    /// Drive quantised to one SMO count.
    pub quantize_drive: bool,
    /// |e| that counts as diverged (mm).
    pub divergence_mm: f64,
    /// The 24 cells.
    pub runs: Vec<RunJson>,
    /// Sec. 4.3.
    pub convergence: Vec<ConvergenceJson>,
    /// Least e_max of triangles on (47) for a controller that tracks perfectly up to a corner, by
    /// amplitude reading and frequency.
    pub triangle_bound_mm: BTreeMap<&'static str, BTreeMap<String, Option<f64>>>,
    /// The same for a controller that may lag by a steady δ on the flanks (≈ half).
    pub triangle_lag_split_bound_mm: BTreeMap<&'static str, BTreeMap<String, Option<f64>>>,
    /// Fig. 5, one entry per drive amplitude.
    pub open_loop_friction: Vec<FrictionJson>,
    /// Fig. 5: how the breakaway was read, the model's levels, the growth with amplitude.
    pub open_loop_friction_summary: FrictionSummaryJson,
    /// Fig. 7.
    pub adaptive_law: AdaptiveLawJson,
    /// Figs. 12 and 16: sine then triangle, by amplitude, the laws in table order.
    pub amplitude_sweeps: Vec<SweepJson>,
    /// The paper's ITSMAIBC e_rms ranges of the sweeps, by wave.
    pub amplitude_sweep_paper_ranges: BTreeMap<&'static str, SweepRangeJson>,
    /// Fig. 17.
    pub surgery: SurgeryJson,
    /// The files `--out` wrote (plots and figures, SVG and PNG); absent without `--out`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub figures: Option<Vec<String>>,
    /// Wall time of the simulations (s).
    pub wall_time_s: f64,
    /// The tool, its build, the command line, the host and the start (set by the command).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub provenance: Option<crate::record::Provenance>,
}

/// One drive amplitude of Fig. 5.
#[derive(Debug, Serialize)]
pub struct FrictionJson {
    /// The sine's amplitude (V).
    pub amplitude_v: f64,
    /// Its frequency (Hz).
    pub frequency_hz: f64,
    /// Median breakaway towards +x after a stroke towards −x (V); `null` if it never stuck.
    pub breakaway_pos_v: Option<f64>,
    /// The same towards −x (a negative voltage).
    pub breakaway_neg_v: Option<f64>,
    /// The first breakaway, from rest with the hysteresis unloaded (V).
    pub first_breakaway_v: Option<f64>,
    /// breakaway_pos_v / |breakaway_neg_v|.
    pub asymmetry: Option<f64>,
    /// Breakaways in the medians, +x.
    pub breakaways_pos: usize,
    /// Breakaways in the medians, −x.
    pub breakaways_neg: usize,
    /// Lowest position reached, relative to the start (mm).
    pub stroke_min_mm: f64,
    /// Highest (mm).
    pub stroke_max_mm: f64,
    /// Where the slider ended, relative to the start (mm).
    pub end_mm: f64,
}

/// Fig. 5 as a whole.
#[derive(Debug, Serialize)]
pub struct FrictionSummaryJson {
    /// The plant driven.
    pub plant: String,
    /// Length of each run (s).
    pub duration_s: f64,
    /// Unchanged counts for this many samples is standing still.
    pub still_samples: usize,
    /// The profile's static breakaway +x (V); `null` on the nominal plant.
    pub model_breakaway_pos_v: Option<f64>,
    /// The profile's static breakaway −x (negative, V).
    pub model_breakaway_neg_v: Option<f64>,
    /// The profile's hysteresis force at saturation (V).
    pub model_hysteresis_v: Option<f64>,
    /// d(breakaway_pos_v)/d(amplitude_v), least squares.
    pub growth_pos_v_per_v: Option<f64>,
    /// d|breakaway_neg_v|/d(amplitude_v).
    pub growth_neg_v_per_v: Option<f64>,
}

/// One side of Fig. 7.
#[derive(Debug, Serialize)]
pub struct AdaptiveJson {
    /// The law's configuration line.
    pub config: String,
    /// mm; `null` if diverged.
    pub e_rms_mm: Option<f64>,
    /// mm.
    pub e_max_mm: Option<f64>,
    /// Mean |Δu| (V per sample).
    pub mean_abs_du_v: Option<f64>,
    /// Mean |Δ²u| (V per sample²): the switching part of the drive.
    pub mean_abs_d2u_v: Option<f64>,
    /// √(mean σ²).
    pub sigma_rms: Option<f64>,
    /// Mean |Δσ|.
    pub mean_abs_dsigma: Option<f64>,
    /// Υ̂ at the end of the run (mm/s²; Υ̂/4940 volts of switching).
    pub switching_gain_end: Option<f64>,
}

/// Fig. 7.
#[derive(Debug, Serialize)]
pub struct AdaptiveLawJson {
    /// Hz.
    pub frequency_hz: f64,
    /// mm.
    pub amplitude_mm: f64,
    /// Υ̂ by (45).
    pub adaptive: AdaptiveJson,
    /// Υ = 20.
    pub fixed_gain_20: AdaptiveJson,
}

/// One point of a sweep.
#[derive(Debug, Serialize)]
pub struct SweepJson {
    /// `sine` or `triangle`.
    pub wave: &'static str,
    /// Hz.
    pub frequency_hz: f64,
    /// mm.
    pub amplitude_mm: f64,
    /// The law.
    pub controller: &'static str,
    /// `null` if diverged.
    pub e_rms_mm: Option<f64>,
    /// `null` if diverged.
    pub e_max_mm: Option<f64>,
    /// Over the window (up to the divergence, if any).
    pub saturated_fraction: Option<f64>,
    /// Mean |Δu| (V per sample).
    pub chatter_v_per_sample: Option<f64>,
    /// Stopped for divergence.
    pub diverged: bool,
    /// `chatter`, `saturated`, `diverged`.
    pub flags: Vec<&'static str>,
}

/// A published sweep range.
#[derive(Debug, Serialize)]
pub struct SweepRangeJson {
    /// Which figure.
    pub figure: &'static str,
    /// Whose figures.
    pub controller: &'static str,
    /// mm.
    pub e_rms_min_mm: f64,
    /// mm.
    pub e_rms_max_mm: f64,
}

/// Fig. 17.
#[derive(Debug, Serialize)]
pub struct SurgeryJson {
    /// The procedure's name.
    pub procedure: String,
    /// `completed` or `aborted`.
    pub outcome: Outcome,
    /// Why it aborted.
    pub abort_reason: Option<String>,
    /// The plant of the rig.
    pub plant: String,
    /// The law's configuration line.
    pub controller: String,
    /// Over every sample of the operation (mm).
    pub e_rms_mm: Option<f64>,
    /// Over every sample of the operation (mm).
    pub e_max_mm: Option<f64>,
    /// Fig. 17.
    pub paper_e_rms_mm: f64,
    /// Fig. 17.
    pub paper_e_max_mm: f64,
    /// Samples of the operation.
    pub samples: usize,
    /// When the contact trigger fired (s).
    pub contact_time_s: Option<f64>,
    /// The force then (N).
    pub force_at_trigger_n: Option<f64>,
    /// Largest force (N).
    pub peak_force_n: f64,
    /// When the membrane tore (s).
    pub torn_at_s: Option<f64>,
    /// Per phase.
    pub phases: Vec<PhaseReport>,
}

fn adaptive_json(r: &AdaptiveRun) -> AdaptiveJson {
    let f = r.figures;
    AdaptiveJson {
        config: r.run.effective_controller().to_string(),
        e_rms_mm: f.map(|f| f.e_rms_mm),
        e_max_mm: f.map(|f| f.e_max_mm),
        mean_abs_du_v: f.map(|f| f.mean_abs_du_v),
        mean_abs_d2u_v: f.map(|f| f.mean_abs_d2u_v),
        sigma_rms: f.map(|f| f.sigma_rms),
        mean_abs_dsigma: f.map(|f| f.mean_abs_dsigma),
        switching_gain_end: r.switching_gain_end,
    }
}

fn sweep_json(p: &SweepPoint) -> SweepJson {
    let any = p.partial_metrics;
    SweepJson {
        wave: p.spec.wave.name(),
        frequency_hz: p.spec.frequency_hz,
        amplitude_mm: p.spec.amplitude_mm,
        controller: p.spec.law.name(),
        e_rms_mm: p.metrics.map(|m| m.e_rms_mm),
        e_max_mm: p.metrics.map(|m| m.e_max_mm),
        saturated_fraction: any.map(|m| m.saturated_fraction),
        chatter_v_per_sample: any.map(|m| m.chatter_v_per_sample),
        diverged: p.diverged_at_s.is_some(),
        flags: p.flags.names(),
    }
}

/// One cell.
#[derive(Debug, Serialize)]
pub struct RunJson {
    /// `sine` or `triangle`.
    pub wave: &'static str,
    /// Hz.
    pub frequency_hz: f64,
    /// mm.
    pub amplitude_mm: f64,
    /// `itsmaibc`, `pid_eso`, `aibc_eso`, `pidsmc_eso`.
    pub controller: &'static str,
    /// The law's configuration line (gains, deviations, compensation).
    pub config: String,
    /// `null` if diverged.
    pub e_rms_mm: Option<f64>,
    /// `null` if diverged.
    pub e_max_mm: Option<f64>,
    /// Table 2/3.
    pub paper_e_rms_mm: Option<f64>,
    /// Table 2/3.
    pub paper_e_max_mm: Option<f64>,
    /// Over the window (up to the divergence, if any).
    pub saturated_fraction: Option<f64>,
    /// Mean |Δu| over the window (V per sample).
    pub chatter_v_per_sample: Option<f64>,
    /// Stopped for divergence.
    pub diverged: bool,
    /// When (s).
    pub diverged_at_s: Option<f64>,
    /// Start of the metrics window (s).
    pub window_start_s: f64,
    /// Samples in the window.
    pub window_samples: usize,
    /// `chatter`, `saturated`, `diverged`.
    pub flags: Vec<&'static str>,
}

/// One convergence run.
#[derive(Debug, Serialize)]
pub struct ConvergenceJson {
    /// mm.
    pub e0_mm: f64,
    /// First t after which |e| < 1 µm for good (s); `null` if never.
    pub settle_time_s: Option<f64>,
    /// T_s of (15) (s).
    pub bound_s: f64,
    /// max |e| over the second half of the run (mm).
    pub residual_mm: f64,
}

fn run_json(r: &RunOutcome) -> RunJson {
    let tracking = r.tracking_metrics();
    let any = r.result.metrics;
    RunJson {
        wave: r.spec.wave.name(),
        frequency_hz: r.spec.frequency_hz,
        amplitude_mm: r.spec.amplitude_mm,
        controller: r.spec.law.name(),
        config: r.run.effective_controller().to_string(),
        e_rms_mm: tracking.map(|m| m.e_rms_mm),
        e_max_mm: tracking.map(|m| m.e_max_mm),
        paper_e_rms_mm: r.published.map(|p| p.e_rms_mm),
        paper_e_max_mm: r.published.map(|p| p.e_max_mm),
        saturated_fraction: any.map(|m| m.saturated_fraction),
        chatter_v_per_sample: any.map(|m| m.chatter_v_per_sample),
        diverged: r.result.diverged(),
        diverged_at_s: r.result.diverged_at_s,
        window_start_s: r.run.window_start_s(),
        window_samples: any.map_or(0, |m| m.samples),
        flags: r.flags().names(),
    }
}

/// The report as its JSON object.
pub fn to_json(report: &PaperReport) -> PaperJson {
    let o = &report.options;
    let bounds = &report.triangle_bounds;
    let frequencies = |values: [Option<f64>; 3]| {
        FREQUENCIES_HZ
            .iter()
            .zip(values)
            .map(|(f, v)| (f.to_string(), v))
            .collect::<BTreeMap<_, _>>()
    };
    let rate_hz = report
        .runs
        .first()
        .map_or(1000.0, |r| r.run.controller.sample_period.rate_hz());
    PaperJson {
        gains: o.gains.name(),
        gain_deviations: LawKind::ALL
            .iter()
            .filter_map(|&law| o.gains.deviation(law).map(|d| (law.name(), d)))
            .collect(),
        delay_samples: o.delay.samples(),
        compensation: o.compensation.to_string(),
        compensated_samples: o.compensation.resolve(o.delay).samples(),
        plant: o.plant.name(),
        law_plant: o.law_plant.to_string(),
        rate_hz,
        duration_s: o.duration_s,
        quantize_drive: o.quantize_drive,
        divergence_mm: o.divergence_mm(),
        runs: report.runs.iter().map(run_json).collect(),
        convergence: report
            .convergence
            .iter()
            .map(|c| ConvergenceJson {
                e0_mm: c.e0_mm,
                settle_time_s: c.settle_time_s,
                bound_s: c.bound_s,
                residual_mm: c.residual_mm,
            })
            .collect(),
        triangle_bound_mm: BTreeMap::from([
            ("amplitude_2mm", frequencies(bounds.amplitude_2mm)),
            ("amplitude_1mm", frequencies(bounds.amplitude_1mm)),
        ]),
        triangle_lag_split_bound_mm: BTreeMap::from([
            ("amplitude_2mm", frequencies(bounds.lag_split_2mm)),
            ("amplitude_1mm", frequencies(bounds.lag_split_1mm)),
        ]),
        open_loop_friction: report
            .open_loop_friction
            .points
            .iter()
            .map(|p| FrictionJson {
                amplitude_v: p.amplitude_v,
                frequency_hz: p.frequency_hz,
                breakaway_pos_v: p.breakaway_pos_v,
                breakaway_neg_v: p.breakaway_neg_v,
                first_breakaway_v: p.first_breakaway_v,
                asymmetry: p.asymmetry,
                breakaways_pos: p.counts.0,
                breakaways_neg: p.counts.1,
                stroke_min_mm: p.stroke_mm.0,
                stroke_max_mm: p.stroke_mm.1,
                end_mm: p.end_mm,
            })
            .collect(),
        open_loop_friction_summary: {
            let f = &report.open_loop_friction;
            FrictionSummaryJson {
                plant: f.plant.clone(),
                duration_s: FRICTION_DURATION_S,
                still_samples: STILL_SAMPLES,
                model_breakaway_pos_v: f.model_breakaway_v.map(|m| m.0),
                model_breakaway_neg_v: f.model_breakaway_v.map(|m| m.1),
                model_hysteresis_v: f.model_hysteresis_v,
                growth_pos_v_per_v: f.growth_pos,
                growth_neg_v_per_v: f.growth_neg,
            }
        },
        adaptive_law: AdaptiveLawJson {
            frequency_hz: ADAPTIVE_FREQUENCY_HZ,
            amplitude_mm: ADAPTIVE_AMPLITUDE_MM,
            adaptive: adaptive_json(&report.adaptive_law.adaptive),
            fixed_gain_20: adaptive_json(&report.adaptive_law.fixed),
        },
        amplitude_sweeps: report.amplitude_sweeps.iter().map(sweep_json).collect(),
        amplitude_sweep_paper_ranges: PaperWave::ALL
            .iter()
            .map(|&w| {
                let r = published::sweep_range(w);
                (
                    w.name(),
                    SweepRangeJson {
                        figure: r.figure,
                        controller: LawKind::Itsmaibc.name(),
                        e_rms_min_mm: r.e_rms_min_mm,
                        e_rms_max_mm: r.e_rms_max_mm,
                    },
                )
            })
            .collect(),
        surgery: {
            let s = &report.surgery;
            let r = &s.run.report;
            SurgeryJson {
                procedure: r.procedure.clone(),
                outcome: r.outcome,
                abort_reason: r.abort_reason.clone(),
                plant: s.plant.clone(),
                controller: s.controller.clone(),
                e_rms_mm: s.e_rms_mm,
                e_max_mm: s.e_max_mm,
                paper_e_rms_mm: PAPER_SURGERY_E_RMS_MM,
                paper_e_max_mm: PAPER_SURGERY_E_MAX_MM,
                samples: s.samples,
                contact_time_s: r.contact_time_s,
                force_at_trigger_n: r.force_at_trigger_n,
                peak_force_n: r.peak_force_n,
                torn_at_s: s.run.torn_at_s,
                phases: r.phases.clone(),
            }
        },
        figures: None,
        wall_time_s: report.wall_time_s,
        provenance: None,
    }
}
