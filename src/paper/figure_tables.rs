//! The experiments of the paper's figures as text, after Tables 2 and 3: the open-loop friction
//! (Fig. 5), the adaptive law (Fig. 7), the amplitude sweeps (Figs. 12, 16) and the surgery
//! (Fig. 17), ours beside the paper's where the paper gives a number, and how far apart.

use std::fmt::Write;

use crate::control::LawKind;

use super::adaptive_law::{ADAPTIVE_AMPLITUDE_MM, ADAPTIVE_FREQUENCY_HZ, AdaptiveRun};
use super::amplitude_sweep::{SINE_AMPLITUDES_MM, SWEEP_FREQUENCY_HZ, TRIANGLE_AMPLITUDES_MM};
use super::open_loop_friction::{FRICTION_FREQUENCY_HZ, STILL_SAMPLES};
use super::published::{PAPER_SURGERY_E_MAX_MM, PAPER_SURGERY_E_RMS_MM, sweep_range};
use super::{PaperReport, PaperWave};

fn volts(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_owned(), |v| format!("{v:+.3}"))
}

fn mm(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_owned(), |v| format!("{v:.4}"))
}

/// `ours / theirs` as "×1.7" or "÷2.3" (how many times larger or smaller ours is).
pub fn ratio(ours: f64, theirs: f64) -> String {
    if !(ours > 0.0 && theirs > 0.0) {
        return "—".to_owned();
    }
    let r = ours / theirs;
    if r >= 1.0 {
        format!("×{r:.2}")
    } else {
        format!("÷{:.2}", 1.0 / r)
    }
}

/// All four sections.
pub fn render(out: &mut String, report: &PaperReport) {
    friction(out, report);
    adaptive(out, report);
    sweeps(out, report);
    surgery(out, report);
}

fn friction(out: &mut String, report: &PaperReport) {
    let f = &report.open_loop_friction;
    let _ = writeln!(
        out,
        "\nFig. 5. Open-loop friction: u = A sin 2π·{FRICTION_FREQUENCY_HZ}t on {}, breakaway \
         voltages read from the encoder (still for {STILL_SAMPLES} samples, then a count)",
        f.plant
    );
    let _ = writeln!(
        out,
        "{:<8}{:<12}{:<12}{:<12}{:<12}{:<10}stroke (mm)",
        "A (V)", "first (V)", "+x (V)", "−x (V)", "+x/|−x|", "n +/−"
    );
    for p in &f.points {
        let _ = writeln!(
            out,
            "{:<8}{:<12}{:<12}{:<12}{:<12}{:<10}{:+.3} … {:+.3}",
            p.amplitude_v,
            volts(p.first_breakaway_v),
            volts(p.breakaway_pos_v),
            volts(p.breakaway_neg_v),
            p.asymmetry
                .map_or_else(|| "—".to_owned(), |a| format!("{a:.2}")),
            format!("{}/{}", p.counts.0, p.counts.1),
            p.stroke_mm.0,
            p.stroke_mm.1
        );
    }
    let growth = |g: Option<f64>| g.map_or_else(|| "—".to_owned(), |g| format!("{g:+.3}"));
    let _ = writeln!(
        out,
        "growth with A (least squares): +x {} V/V, |−x| {} V/V",
        growth(f.growth_pos),
        growth(f.growth_neg)
    );
    match (f.model_breakaway_v, f.model_hysteresis_v) {
        (Some((pos, neg)), Some(h)) => {
            let _ = writeln!(
                out,
                "The plant's static breakaway is {pos:+.2} / {neg:+.2} V and its hysteresis force \
                 {h:.2} V: the first breakaway (from rest, hysteresis unloaded) sits at the static \
                 level plus what the drive gains within the sample the slider needs to move one \
                 count; after a reversal the hysteresis force helps, so +x and −x read ≈ {h:.2} V \
                 below the static levels. The paper's Fig. 5 (no numbers in the text) shows the \
                 breakaway growing with the amplitude; the plant's Karnopp friction has levels \
                 that do not depend on the amplitude, so ours grows only by that sampling lag."
            );
        }
        _ => {
            let _ = writeln!(out, "The plant has no friction: no breakaway to read.");
        }
    }
}

fn adaptive_row(out: &mut String, r: &AdaptiveRun) {
    match r.figures {
        Some(f) => {
            let _ = writeln!(
                out,
                "{:<20}{:<10.5}{:<10.5}{:<12.4}{:<12.4}{:<10.4}{:<12.5}{}",
                r.label(),
                f.e_rms_mm,
                f.e_max_mm,
                f.mean_abs_du_v,
                f.mean_abs_d2u_v,
                f.sigma_rms,
                f.mean_abs_dsigma,
                r.switching_gain_end
                    .map_or_else(|| "—".to_owned(), |g| format!("{g:.1}"))
            );
        }
        None => {
            let _ = writeln!(out, "{:<20}diverged", r.label());
        }
    }
}

fn adaptive(out: &mut String, report: &PaperReport) {
    let a = &report.adaptive_law;
    let _ = writeln!(
        out,
        "\nFig. 7. The adaptive law: ITSMAIBC, {ADAPTIVE_FREQUENCY_HZ} Hz sine ±{ADAPTIVE_AMPLITUDE_MM} \
         mm, switching gain Υ̂ by (45) vs fixed Υ = 20 (Υ/4940 V of switching), {} s",
        report.options.duration_s
    );
    let _ = writeln!(
        out,
        "{:<20}{:<10}{:<10}{:<12}{:<12}{:<10}{:<12}Υ at the end",
        "switching gain", "e_rms", "e_max", "mean|Δu| V", "mean|Δ²u| V", "σ rms", "mean|Δσ|"
    );
    adaptive_row(out, &a.adaptive);
    adaptive_row(out, &a.fixed);
    if let (Some(ad), Some(fx)) = (a.adaptive.figures, a.fixed.figures) {
        let pct = |x: f64, y: f64| 100.0 * (x - y) / y;
        let verdict = if ad.e_rms_mm < fx.e_rms_mm && ad.mean_abs_d2u_v < fx.mean_abs_d2u_v {
            "the adaptive law tracks better and chatters less, as the paper says"
        } else if ad.e_rms_mm < fx.e_rms_mm {
            "the adaptive law tracks better but does not chatter less, unlike what the paper says"
        } else {
            "the adaptive law does not track better, unlike what the paper says"
        };
        let _ = writeln!(
            out,
            "adaptive vs fixed: e_rms {:+.1} %, mean|Δu| {:+.1} %, mean|Δ²u| {:+.1} %, σ rms \
             {:+.1} %: {verdict}. The margin is small because both switching terms are small: \
             Υ = 20 is 4 mV, and Υ̂ reaches {} mm/s² ({:.0} mV) by the end.",
            pct(ad.e_rms_mm, fx.e_rms_mm),
            pct(ad.mean_abs_du_v, fx.mean_abs_du_v),
            pct(ad.mean_abs_d2u_v, fx.mean_abs_d2u_v),
            pct(ad.sigma_rms, fx.sigma_rms),
            a.adaptive
                .switching_gain_end
                .map_or_else(|| "—".to_owned(), |g| format!("{g:.0}")),
            a.adaptive.switching_gain_end.unwrap_or(0.0) / 4.94
        );
    }
}

fn sweeps(out: &mut String, report: &PaperReport) {
    for (wave, amplitudes, figure) in [
        (PaperWave::Sine, &SINE_AMPLITUDES_MM[..], 12),
        (PaperWave::Triangle, &TRIANGLE_AMPLITUDES_MM[..], 16),
    ] {
        let range = sweep_range(wave);
        let _ = writeln!(
            out,
            "\nFig. {figure}. e_rms (mm) of a {SWEEP_FREQUENCY_HZ} Hz {wave} against its amplitude; \
             the paper's ITSMAIBC: {:.4}–{:.4} mm",
            range.e_rms_min_mm, range.e_rms_max_mm
        );
        let mut line = format!("{:<15}", "A (mm)");
        for a in amplitudes {
            let _ = write!(line, "{:<10}", a);
        }
        let _ = writeln!(out, "{}", line.trim_end());
        for law in LawKind::ALL {
            let mut line = format!("{:<15}", law.paper_label());
            for &a in amplitudes {
                let cell = report
                    .amplitude_sweeps
                    .iter()
                    .find(|p| p.spec.wave == wave && p.spec.law == law && p.spec.amplitude_mm == a)
                    .map_or_else(
                        || "—".to_owned(),
                        |p| match p.metrics {
                            Some(m) => format!(
                                "{:.4}{}",
                                m.e_rms_mm,
                                if p.flags.chatter || p.flags.saturated {
                                    "*"
                                } else {
                                    ""
                                }
                            ),
                            None => "diverged".to_owned(),
                        },
                    );
                let _ = write!(line, "{cell:<10}");
            }
            let _ = writeln!(out, "{}", line.trim_end());
        }
        let ours: Vec<f64> = report
            .amplitude_sweeps
            .iter()
            .filter(|p| p.spec.wave == wave && p.spec.law == LawKind::Itsmaibc)
            .filter_map(|p| p.metrics.map(|m| m.e_rms_mm))
            .collect();
        if let (Some(lo), Some(hi)) = (
            ours.iter().copied().reduce(f64::min),
            ours.iter().copied().reduce(f64::max),
        ) {
            let _ = writeln!(
                out,
                "ITSMAIBC: ours {lo:.4}–{hi:.4} mm against the paper's {:.4}–{:.4} (low end {}, \
                 high end {}); * chatter or saturation (see the JSON's flags)",
                range.e_rms_min_mm,
                range.e_rms_max_mm,
                ratio(lo, range.e_rms_min_mm),
                ratio(hi, range.e_rms_max_mm),
            );
        }
    }
}

fn surgery(out: &mut String, report: &PaperReport) {
    let s = &report.surgery;
    let r = &s.run.report;
    let _ = writeln!(
        out,
        "\nFig. 17. The ventilation-tube procedure ({}) offline on {} with the mock's membrane, \
         {}: {:?}{}",
        r.procedure,
        s.plant,
        s.controller,
        r.outcome,
        r.abort_reason
            .as_deref()
            .map(|a| format!(" ({a})"))
            .unwrap_or_default()
    );
    let _ = writeln!(
        out,
        "{:<18}{:<12}{:<12}{:<10}e_max",
        "phase", "from (s)", "to (s)", "e_rms"
    );
    for p in &r.phases {
        let _ = writeln!(
            out,
            "{:<18}{:<12.3}{:<12}{:<10}{}",
            p.name,
            p.start_s,
            p.end_s
                .map_or_else(|| "—".to_owned(), |e| format!("{e:.3}")),
            mm(p.e_rms_mm),
            mm(p.e_max_mm)
        );
    }
    let _ = writeln!(
        out,
        "{:<18}{:<12.3}{:<12.3}{:<10}{:<10}(paper: {PAPER_SURGERY_E_RMS_MM:.4} / \
         {PAPER_SURGERY_E_MAX_MM:.4} mm; ours {} / {})",
        "whole operation",
        0.0,
        s.run.samples.last().map_or(0.0, |x| x.t_s),
        mm(s.e_rms_mm),
        mm(s.e_max_mm),
        s.e_rms_mm
            .map_or_else(|| "—".to_owned(), |e| ratio(e, PAPER_SURGERY_E_RMS_MM)),
        s.e_max_mm
            .map_or_else(|| "—".to_owned(), |e| ratio(e, PAPER_SURGERY_E_MAX_MM)),
    );
    let _ = writeln!(
        out,
        "contact at {} s with {} N (trigger 0.03 N), peak force {:.4} N{}",
        r.contact_time_s
            .map_or_else(|| "—".to_owned(), |t| format!("{t:.3}")),
        r.force_at_trigger_n
            .map_or_else(|| "—".to_owned(), |f| format!("{f:.4}")),
        r.peak_force_n,
        s.run
            .torn_at_s
            .map(|t| format!(", the membrane tore at {t:.3} s"))
            .unwrap_or_default()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratios_read_both_ways() {
        assert_eq!(ratio(2.0, 1.0), "×2.00");
        assert_eq!(ratio(0.5, 1.0), "÷2.00");
        assert_eq!(ratio(0.0, 1.0), "—");
    }
}
