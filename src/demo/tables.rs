//! The demo's tables (report.md's comparison of the full stack, the simulation and the paper)
//! and the run spec of one experiment.

use std::fmt::Write as _;
use std::time::Duration;

use super::Done;
use crate::can::CanSpec;
use crate::control::{Adaptation, GainSet};
use crate::gcs::SerialLink;
use crate::paper::published;
use crate::report::run_report::relative;
use crate::runtime::{MotionSpec, Pace, RunSpec, SafetyConfig};
use crate::sim::Compensation;

pub(crate) fn demo_spec(
    mock: &pum_device_mock::MockHandle,
    pace: Pace,
    compensate: Compensation,
    motion: MotionSpec,
    law: crate::control::LawKind,
    plant: Option<crate::plant::PlantFile>,
) -> Result<RunSpec, super::DemoError> {
    let can: CanSpec = mock.can_spec().parse()?;
    Ok(RunSpec {
        port: mock.serial_path().to_owned(),
        link: SerialLink::Usb,
        can,
        sensors: None,
        rate_hz: 1000.0,
        pace: pace.into(),
        compensate,
        force_rate: false,
        // Realtime pace against the realtime mock gets the live default; free pace none.
        realtime: None,
        law,
        gains: GainSet::Stable,
        plant,
        // The demo reproduces the paper's experiments, the ones that saturate or chatter
        // included (triangle 10 Hz is beyond the stage: the causal bound); the pre-flight's
        // prediction is reported (`overridden`), and the run verdict flags what it predicted.
        no_preflight: true,
        adaptation: Adaptation::DeadZone,
        motion,
        safety: SafetyConfig::default(),
        naive_baseline: Duration::from_millis(500),
        heartbeat_wait: Duration::from_secs(1),
        guard: Some(crate::runtime::output_guard::this_binary().map_err(super::DemoError::Guard)?),
        record_best_effort: false,
    })
}

/// (e_rms, e_max) of one source, mm.
type Figures = Option<(f64, f64)>;

/// The full stack's, the simulation's and the paper's figures of a cell, and a note.
fn cell_figures(d: &Done) -> (Figures, Figures, Figures, String) {
    let stack = d
        .outcome
        .result
        .as_ref()
        .ok()
        .and_then(|r| r.metrics)
        .map(|m| (m.e_rms_mm, m.e_max_mm));
    let sim = d.outcome.simulated.map(|s| (s.e_rms_mm, s.e_max_mm));
    let paper =
        published(d.cell.wave, d.cell.law, d.cell.frequency_hz).map(|p| (p.e_rms_mm, p.e_max_mm));
    let note = match (&d.outcome.result, d.outcome.simulated) {
        (Ok(r), _) if !r.completed() => "ABORTED".to_owned(),
        (Err(_), _) => "FAILED".to_owned(),
        (_, Some(s)) if s.identical_trace == Some(true) => "identical".to_owned(),
        (_, Some(s)) => match (stack, Some((s.e_rms_mm, s.e_max_mm))) {
            (Some(a), Some(b)) => format!(
                "Δ {:.2}%/{:.2}%",
                relative(a.0, b.0) * 100.0,
                relative(a.1, b.1) * 100.0
            ),
            _ => String::new(),
        },
        _ => String::new(),
    };
    (stack, sim, paper, note)
}

/// `ok`, or the verdict's flags (report/verdict.rs); `-` when the run did not complete.
fn verdict_cell(d: &Done) -> String {
    match &d.outcome.result {
        Ok(r) if r.completed() => {
            let v = r.verdict();
            if v.well_behaved() {
                "ok".to_owned()
            } else {
                v.names().join(", ")
            }
        }
        _ => "-".to_owned(),
    }
}

fn mm(v: Option<(f64, f64)>) -> (String, String) {
    match v {
        Some((a, b)) => (format!("{a:.5}"), format!("{b:.5}")),
        None => ("-".into(), "-".into()),
    }
}

/// The error columns both tables show for a cell, as text: stack e_rms and e_max, simulation
/// e_rms and e_max, the paper's two, and the stack-vs-simulation note.
fn error_cells(d: &Done) -> [String; 7] {
    let (stack, sim, paper, note) = cell_figures(d);
    let (a, b) = mm(stack);
    let (c, e) = mm(sim);
    let (p, q) = paper.map_or(("-".into(), "-".into()), |(x, y)| {
        (format!("{x:.4}"), format!("{y:.4}"))
    });
    [a, b, c, e, p, q, note]
}

/// The terminal table: full stack, simulation, paper, per cell.
pub(crate) fn comparison_table(done: &[Done]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<26} {:>10} {:>10}  {:>10} {:>10}  {:>8} {:>8}  {:<12} verdict",
        "experiment (stable gains)",
        "stack rms",
        "stack max",
        "sim rms",
        "sim max",
        "paper rms",
        "paper max",
        "stack vs sim",
    );
    for d in done {
        let [a, b, c, e, p, q, note] = error_cells(d);
        let _ = writeln!(
            s,
            "{:<26} {a:>10} {b:>10}  {c:>10} {e:>10}  {p:>8} {q:>8}  {note:<12} {}",
            d.cell.stem(),
            verdict_cell(d)
        );
    }
    s
}

/// The same table in markdown.
pub(crate) fn markdown_table(done: &[Done]) -> String {
    let mut s = String::from(
        "| experiment | stack e_rms mm | stack e_max mm | sim e_rms mm | sim e_max mm | paper e_rms | paper e_max | stack vs sim | verdict | saturated | mean \\|Δu\\| V | jitter p99 µs | latency p50 µs |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for d in done {
        let [a, b, c, e, p, q, note] = error_cells(d);
        let result = d.outcome.result.as_ref().ok();
        // Saturation and chatter beside the errors: a law chattering at ±10 V can show small
        // errors (control.md on AIBC+ESO), so the table must not show the errors alone.
        let (sat, chatter) =
            result
                .and_then(|r| r.metrics)
                .map_or(("-".to_owned(), "-".to_owned()), |m| {
                    (
                        format!("{:.1} %", m.saturated_fraction * 100.0),
                        format!("{:.3}", m.chatter_v_per_sample),
                    )
                });
        // In free pace the period is not a real-time figure: no jitter to show.
        let (j, l) = result.map_or(("-".into(), "-".into()), |r| {
            (
                if r.timing.real_time {
                    r.timing
                        .period_jitter_us_p99
                        .map_or("-".into(), |v| v.to_string())
                } else {
                    "free pace".into()
                },
                r.timing
                    .latency_us_p50
                    .map_or("-".into(), |v| v.to_string()),
            )
        });
        let _ = writeln!(
            s,
            "| [{n}]({n}/report.md) | {a} | {b} | {c} | {e} | {p} | {q} | {note} | {v} | {sat} | {chatter} | {j} | {l} |",
            n = d.cell.stem(),
            v = verdict_cell(d)
        );
    }
    s.push_str(
        "\nThe paper's figures are from the real rig (dSPACE at 1 kHz); its ITSMAIBC triangle \
         figures lie below the causal bound of a ±2 mm triangle (see `pum-bridge paper`).\n\n",
    );
    s
}
