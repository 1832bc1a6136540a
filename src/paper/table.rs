//! Tables 2 and 3 as text, in the paper's layout (rows: controller × e_rms/e_max; columns: 1, 5,
//! 10 Hz), ours beside the paper's, plus a drive row per controller so that a small error with a
//! chattering or saturated drive cannot pass for a good result.

use std::fmt::Write;

use crate::control::{LawKind, U_MAX_V};
use crate::sim::Compensation;

use super::convergence::{
    CONVERGENCE_AMPLITUDE_MM, CONVERGENCE_FREQUENCY_HZ, PAPER_REACHING_TIME_S, SETTLED_MM,
};
use super::experiment::{CHATTER_FLAG_V_PER_SAMPLE, SATURATED_FLAG_FRACTION};
use super::{FREQUENCIES_HZ, PaperReport, PaperWave, RunOutcome, published};

const LABEL_WIDTH: usize = 24;
const CELL_WIDTH: usize = 24;

/// The whole report as text: header, Tables 2 and 3, flags, convergence, triangle bound, then
/// the experiments of Figs. 5, 7, 12, 16 and 17 ([`super::figure_tables`]).
pub fn render(report: &PaperReport) -> String {
    let mut out = String::new();
    header(&mut out, report);
    for wave in PaperWave::ALL {
        table(&mut out, report, wave);
    }
    flagged(&mut out, report);
    convergence(&mut out, report);
    triangle_bound(&mut out, report);
    super::figure_tables::render(&mut out, report);
    let _ = writeln!(
        out,
        "\nwall time of the simulations: {:.2} s",
        report.wall_time_s
    );
    out
}

fn header(out: &mut String, report: &PaperReport) {
    let o = &report.options;
    let _ = writeln!(
        out,
        "pum-bridge paper: the experiments of Sec. 5.1 and 5.2 (Tables 2, 3) in simulation"
    );
    let _ = writeln!(
        out,
        "plant     {} at 1000 Hz, {} s per run, amplitude ±{} mm (the paper: \"2 mm\")",
        o.plant.name(),
        o.duration_s,
        o.amplitude_mm
    );
    if o.law_plant != crate::control::NominalPlant::PAPER {
        let _ = writeln!(out, "model     the laws are built on {}", o.law_plant);
    }
    let _ = write!(out, "gains     {}", o.gains);
    let deviations: Vec<String> = LawKind::ALL
        .iter()
        .filter_map(|&law| {
            o.gains
                .deviation(law)
                .map(|d| format!("{}: {d}", law.paper_label()))
        })
        .collect();
    if deviations.is_empty() {
        let _ = writeln!(out, " (Table 1 as printed)");
    } else {
        let _ = writeln!(out, " (Table 1 except {})", deviations.join("; "));
    }
    let told = o.compensation.resolve(o.delay).samples();
    let how = match o.compensation {
        Compensation::Off => "off: the laws do not know about it".to_owned(),
        Compensation::Auto => format!("auto: the laws compensate {told} samples"),
        Compensation::Samples(_) => format!("the laws are told {told} samples"),
    };
    let _ = writeln!(
        out,
        "delay     {} samples between sampling y_k and applying u_k; compensation {how} \
         (ITSMAIBC: one-step predictor, ESO laws: delay-aware observer)",
        o.delay.samples()
    );
    let _ = writeln!(
        out,
        "drive     {}",
        if o.quantize_drive {
            "quantised to one SMO count (10 V/32766 = 0.31 mV, as the paper's 16-bit DAC)"
        } else {
            "unquantised"
        }
    );
    let _ = writeln!(
        out,
        "figures   e = encoder y − x_d after the first reference period, mm: ours (paper's); \
         drive: % of samples at ±{U_MAX_V} V, mean |Δu| per sample"
    );
}

fn table(out: &mut String, report: &PaperReport, wave: PaperWave) {
    let (number, kind) = match wave {
        PaperWave::Sine => (2, "sinusoidal"),
        PaperWave::Triangle => (3, "triangular"),
    };
    let _ = writeln!(
        out,
        "\nTable {number}. Statistical results of tracking errors of {kind} waves (mm)"
    );
    let mut line = format!("{:<LABEL_WIDTH$}", "");
    for f in FREQUENCIES_HZ {
        let _ = write!(line, "{:<CELL_WIDTH$}", format!("{f} Hz"));
    }
    let _ = writeln!(out, "{}", line.trim_end());
    for law in LawKind::ALL {
        let label = law.paper_label();
        let cells = |row: Row| -> String {
            FREQUENCIES_HZ
                .iter()
                .map(|&f| {
                    let cell = report
                        .run(wave, f, law)
                        .map_or_else(|| "not run".to_owned(), |r| cell(r, row));
                    format!("{cell:<CELL_WIDTH$}")
                })
                .collect::<String>()
        };
        let rows = [
            (label, "e_rms", Row::Rms),
            ("", "e_max", Row::Max),
            ("", "drive", Row::Drive),
        ];
        for (name, what, row) in rows {
            let text = format!("{:<LABEL_WIDTH$}", format!("{name:<15}{what}")) + &cells(row);
            let _ = writeln!(out, "{}", text.trim_end());
        }
    }
}

#[derive(Clone, Copy)]
enum Row {
    Rms,
    Max,
    Drive,
}

fn cell(run: &RunOutcome, row: Row) -> String {
    let flags = run.flags();
    let mark = if flags.chatter || flags.saturated {
        "*"
    } else {
        ""
    };
    let paper = run.published;
    if let (Some(t_s), Row::Rms) = (run.result.diverged_at_s, row) {
        return format!("diverged at t = {t_s:.3} s");
    }
    match row {
        Row::Rms | Row::Max => {
            let ours = run.tracking_metrics().map(|m| match row {
                Row::Rms => m.e_rms_mm,
                _ => m.e_max_mm,
            });
            let theirs = paper.map(|p| match row {
                Row::Rms => p.e_rms_mm,
                _ => p.e_max_mm,
            });
            let ours = match ours {
                Some(v) => format!("{v:.4}{mark}"),
                None if run.result.diverged() => "—".to_owned(),
                None => "no window".to_owned(),
            };
            match theirs {
                Some(p) => format!("{ours:<8} ({p:.4})"),
                None => ours,
            }
        }
        Row::Drive => match run.result.metrics {
            Some(m) => format!(
                "{:.1}%, {:.2} V{mark}",
                100.0 * m.saturated_fraction,
                m.chatter_v_per_sample
            ),
            None => "—".to_owned(),
        },
    }
}

fn flagged(out: &mut String, report: &PaperReport) {
    let flagged: Vec<&RunOutcome> = report.runs.iter().filter(|r| r.flags().any()).collect();
    if flagged.is_empty() {
        let _ = writeln!(
            out,
            "\nNo run chatters (mean |Δu| > {CHATTER_FLAG_V_PER_SAMPLE} V/sample), saturates \
             (> {:.0}% of samples at ±{U_MAX_V} V) or diverges.",
            100.0 * SATURATED_FLAG_FRACTION
        );
        return;
    }
    let _ = writeln!(
        out,
        "\n* Flagged runs (chatter: mean |Δu| > {CHATTER_FLAG_V_PER_SAMPLE} V/sample; saturated: \
         > {:.0}% of samples at ±{U_MAX_V} V; diverged: |e| > {} mm). A small e_rms beside a \
         flag is not a working loop: look at the drive plot.",
        100.0 * SATURATED_FLAG_FRACTION,
        report.options.divergence_mm()
    );
    for r in flagged {
        let mut what = r.flags().names().join(", ");
        if let Some(t_s) = r.result.diverged_at_s {
            let _ = write!(what, " at t = {t_s:.3} s");
        }
        let drive = match r.result.metrics {
            Some(m) => format!(
                "mean |Δu| {:.2} V/sample, {:.1}% of samples at ±{U_MAX_V} V",
                m.chatter_v_per_sample,
                100.0 * m.saturated_fraction
            ),
            None => "diverged before the metrics window".to_owned(),
        };
        let _ = writeln!(
            out,
            "  {:<13} {:<8} {:>4} Hz: {what}; {drive}",
            r.spec.law.paper_label(),
            r.spec.wave.name(),
            r.spec.frequency_hz
        );
    }
}

fn convergence(out: &mut String, report: &PaperReport) {
    let _ = writeln!(
        out,
        "\nFinite-time convergence (Sec. 4.3): ITSMAIBC, Table 1, on the nominal plant (47); \
         {CONVERGENCE_FREQUENCY_HZ} Hz sine ±{CONVERGENCE_AMPLITUDE_MM} mm; the plant starts at \
         rest at x_d(0) + e0; no delay, drive unquantised"
    );
    let _ = writeln!(
        out,
        "{:<10}{:<26}{:<20}{:<32}limit cycle (µm)",
        "e0 (mm)",
        format!("settle, |e| < {} µm (s)", SETTLED_MM * 1e3),
        "T_s of (15) (s)",
        format!("T_r + T_s, T_r = {PAPER_REACHING_TIME_S} s (s)"),
    );
    for c in &report.convergence {
        let settle = c
            .settle_time_s
            .map_or_else(|| "does not settle".to_owned(), |t| format!("{t:.3}"));
        let _ = writeln!(
            out,
            "{:<10}{:<26}{:<20}{:<32}{:.2}",
            c.e0_mm,
            settle,
            format!("{:.4}", c.bound_s),
            format!("{:.4}", PAPER_REACHING_TIME_S + c.bound_s),
            c.residual_mm * 1e3
        );
    }
    let _ = writeln!(
        out,
        "(15) bounds the sliding phase only; our settle time counts from t = 0 and includes the \
         reaching phase (σ'(0) ≠ 0). The paper observes ≈ 0.043 s for all three."
    );
}

fn triangle_bound(out: &mut String, report: &PaperReport) {
    let b = &report.triangle_bounds;
    let _ = writeln!(
        out,
        "\nLower bounds on triangle e_max with |u| ≤ {U_MAX_V} V on (47), no preview of the \
         reference, mm. \"tracks\": perfect tracking up to a corner, then full reverse drive until \
         the slider moves at the new slope; \"lags\": the same after the best steady lag δ on the \
         flanks (max |e| = δ = the overshoot)"
    );
    let mut line = format!("{:<LABEL_WIDTH$}", "");
    for f in FREQUENCIES_HZ {
        let _ = write!(line, "{:<12}", format!("{f} Hz"));
    }
    let _ = writeln!(out, "{}", line.trim_end());
    let row = |label: &str, values: [Option<f64>; 3]| {
        let mut line = format!("{label:<LABEL_WIDTH$}");
        for v in values {
            let text = v.map_or_else(|| "untrackable".to_owned(), |v| format!("{v:.4}"));
            let _ = write!(line, "{text:<12}");
        }
        line.trim_end().to_owned()
    };
    let _ = writeln!(out, "{}", row("±2 mm, tracks", b.amplitude_2mm));
    let _ = writeln!(out, "{}", row("±2 mm, lags", b.lag_split_2mm));
    let _ = writeln!(out, "{}", row("±1 mm, tracks", b.amplitude_1mm));
    let _ = writeln!(out, "{}", row("±1 mm, lags", b.lag_split_1mm));
    let paper_best = FREQUENCIES_HZ.map(|f| {
        LawKind::ALL
            .iter()
            .filter_map(|&law| published(PaperWave::Triangle, law, f).map(|p| p.e_max_mm))
            .reduce(f64::min)
    });
    let _ = writeln!(out, "{}", row("paper, best e_max", paper_best));
    let ours_best = FREQUENCIES_HZ.map(|f| {
        LawKind::ALL
            .iter()
            .filter_map(|&law| report.run(PaperWave::Triangle, f, law)?.tracking_metrics())
            .map(|m| m.e_max_mm)
            .reduce(f64::min)
    });
    let _ = writeln!(
        out,
        "{}",
        row(
            &format!("ours, best (±{} mm)", report.options.amplitude_mm),
            ours_best
        )
    );
    let below = |bound: [Option<f64>; 3]| -> Vec<String> {
        FREQUENCIES_HZ
            .iter()
            .zip(paper_best.iter().zip(bound))
            .filter_map(|(f, (p, bound))| match (p, bound) {
                (Some(p), Some(bound)) if *p < bound => Some(format!("{f} Hz")),
                _ => None,
            })
            .collect()
    };
    let (tracks, lags) = (below(b.amplitude_2mm), below(b.lag_split_2mm));
    if !tracks.is_empty() {
        let _ = writeln!(
            out,
            "The paper's best triangle e_max at {} is below the ±2 mm bound of a controller that \
             tracks up to the corner, which fits a ±1 mm reading of its \"amplitude 2 mm\"{}.",
            tracks.join(" and "),
            if lags.is_empty() {
                "; it is above the lag bound, so a controller lagging on the flanks could reach it at \
                 ±2 mm (at the price of an e_rms near δ): suggested, not proven"
            } else {
                ", and even below the lag bound: at ±2 mm no causal controller gets there"
            }
        );
    }
}
