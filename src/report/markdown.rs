//! `report.md` of a run folder: what ran, on what, the figures, the abort reason, the plots.

use std::fmt::Write as _;
use std::path::Path;

use super::run_report::SimulatedFigures;
use crate::record::{Provenance, RecordOrigins};
use crate::runtime::{Pace, RunResult};
use crate::surgery::SurgeryReport;

fn opt_us(v: Option<u64>) -> String {
    v.map_or("-".to_owned(), |v| v.to_string())
}

fn opt_f(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_owned(), |v| format!("{v:.digits$}"))
}

/// The sections of one run (`heading` is `#` for a run's own report, `##` inside the demo's).
/// `plot_dir` is where the plots are, relative to the report (`.` or the run's sub-folder).
pub fn run_section(
    heading: &str,
    title: &str,
    result: &RunResult,
    simulated: Option<&SimulatedFigures>,
    plots: &[std::path::PathBuf],
    plot_dir: &str,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{heading} {title}\n");
    match result.abort_line() {
        Some(line) => {
            let _ = writeln!(s, "**ABORTED** — {line}\n");
        }
        None if result.kind == crate::runtime::MotionKind::Identify => {
            let _ = writeln!(
                s,
                "Completed in {} cycles: the open-loop plan of `identify` (at most {}).\n",
                result.cycles, result.planned_cycles
            );
        }
        None if result.open_loop_drive.is_some() => {
            let _ = writeln!(
                s,
                "Completed: {} of {} cycles of open-loop drive (no law), then 0 V.\n",
                result.cycles, result.planned_cycles
            );
        }
        None if result.wave.is_none() => {
            let _ = writeln!(
                s,
                "Completed in {} cycles (the procedure's worst case allows {}).\n",
                result.cycles, result.planned_cycles
            );
        }
        None => {
            let _ = writeln!(
                s,
                "Completed: {} cycles ({} of the experiment, whose figures these are, then \
                 {} of the end: to rest, back to the start at {:.4} mm, a {:.1} s hold; then 0 V, \
                 watched for {} cycles).\n",
                result.cycles,
                result.experiment_cycles,
                result.planned_cycles - result.experiment_cycles,
                result.start_position_mm,
                crate::runtime::track_end::END_HOLD_S,
                result.cycles.saturating_sub(result.planned_cycles),
            );
        }
    }
    let _ = writeln!(
        s,
        "**Verdict**: {}.\n",
        result
            .verdict()
            .describe(result.metrics, result.held_fraction())
    );
    if let Some(end) = result.end {
        let _ = writeln!(
            s,
            "Ended at {:.4} mm (the encoder at cycle {}{}).\n",
            end.position_mm,
            end.cycle,
            match end.cycles_after_zero {
                Some(n) => format!(", {n} cycles after the zero drive's cycle"),
                None => ", no zero drive written under the cycle's watch".to_owned(),
            }
        );
    }
    let b = &result.box_info;
    let _ = writeln!(s, "| what | value |\n|---|---|");
    let mut row = |k: &str, v: String| {
        let _ = writeln!(s, "| {k} | {v} |");
    };
    row(
        "box",
        format!(
            "{} {} (serial {}, firmware {}), GCS {}, on {}",
            b.vendor, b.model, b.serial_number, b.firmware, b.syntax_version, b.port
        ),
    );
    row(
        "stage",
        format!(
            "{} on axis {}, travel {}…{} mm (TMN?/TMX?), max output (0x9) {}, referenced {}",
            b.stage, b.axis, b.travel.min_mm, b.travel.max_mm, b.max_motor_output, b.referenced
        ),
    );
    row(
        "sensors",
        match &result.bus.sensors {
            Some(setup) => format!(
                "{} ({}); {}",
                result.bus.spec,
                result.bus.backend,
                setup.summary()
            ),
            None => format!(
                "{} ({}), encoder node 1 (TPDO 0x181), force node 2 (TPDO 0x182)",
                result.bus.spec, result.bus.backend
            ),
        },
    );
    row("link", result.budget.summary());
    row(
        "rate, pace",
        format!(
            "{} Hz, {} pace{}",
            result.rate_hz,
            result.pace,
            if result.pace == Pace::Free {
                " (lockstep mock: deterministic, not real time)"
            } else {
                ""
            }
        ),
    );
    let identify = result.kind == crate::runtime::MotionKind::Identify;
    match (identify, result.open_loop_drive) {
        (true, _) => row(
            "drive",
            "open loop: the identification plan (src/identify/plan.rs), no law".to_owned(),
        ),
        (false, Some(d)) => row(
            "drive",
            format!(
                "open loop, u = {} sin(2π·{}·t) V, quantised to SMO counts; no law",
                d.amplitude_v, d.frequency_hz
            ),
        ),
        (false, None) => row("controller", result.controller.to_string()),
    }
    if result.open_loop.is_none() {
        row(
            "delay compensation",
            format!(
                "{:.3} samples — {}",
                result.compensation.applied_samples, result.compensation.note
            ),
        );
    }
    if let (Some(w), Some(a), Some(f)) = (result.wave, result.amplitude_mm, result.frequency_hz) {
        row(
            "reference",
            format!(
                "{w}, {a} mm, {f} Hz around the start at {:.4} mm (the law's origin)",
                result.start_position_mm
            ),
        );
    } else if result.open_loop_drive.is_some() {
        row(
            "start",
            format!(
                "{:.4} mm (the trace's reference column; its error column is the displacement \
                 from it)",
                result.start_position_mm
            ),
        );
    } else {
        row(
            "start",
            format!(
                "{:.4} mm ({})",
                result.start_position_mm,
                if identify {
                    "the plan's centre"
                } else {
                    "the law's origin"
                }
            ),
        );
    }
    match &result.surgery {
        Some(run) => {
            let limits = run.sequencer.procedure().limits;
            row(
                "position window",
                format!(
                    "{:.4}…{:.4} mm, the procedure's limits (outside: its on_abort); the stage's \
                     travel {:.4}…{:.4} mm behind it (outside: stop)",
                    limits.travel_min_mm,
                    limits.travel_max_mm,
                    result.window_mm.0,
                    result.window_mm.1
                ),
            );
        }
        None => row(
            "position window",
            format!(
                "{:.4}…{:.4} mm (outside: stop)",
                result.window_mm.0, result.window_mm.1
            ),
        ),
    }
    row(
        "real-time settings",
        if result.realtime.notes.is_empty() {
            "none asked".to_owned()
        } else {
            result.realtime.notes.join("; ")
        },
    );
    let _ = writeln!(s);
    if let (Some(m), true) = (result.metrics, result.open_loop_drive.is_some()) {
        let _ = writeln!(
            s,
            "Open loop: displacement from the start up to {:.4} mm; drive saturated {:.1} % of \
             the time, mean |Δu| {:.3} V per sample.\n",
            m.e_max_mm,
            m.saturated_fraction * 100.0,
            m.chatter_v_per_sample
        );
    } else if let Some(m) = result.metrics {
        let _ = writeln!(
            s,
            "Tracking over t ≥ {:.3} s ({} samples): **e_rms {:.6} mm, e_max {:.6} mm**; drive \
             saturated {:.1} % of the time, mean |Δu| {:.3} V per sample.\n",
            m.window_start_s,
            m.samples,
            m.e_rms_mm,
            m.e_max_mm,
            m.saturated_fraction * 100.0,
            m.chatter_v_per_sample
        );
    }
    if let Some(sim) = simulated
        && let Some(m) = result.metrics
    {
        let _ = writeln!(
            s,
            "In-process simulation of the same configuration (`sim::simulate`, same plant, law \
             and delay): e_rms {:.6} mm, e_max {:.6} mm ({:+.3} % / {:+.3} %){}.\n",
            sim.e_rms_mm,
            sim.e_max_mm,
            (m.e_rms_mm / sim.e_rms_mm - 1.0) * 100.0,
            (m.e_max_mm / sim.e_max_mm - 1.0) * 100.0,
            match sim.identical_trace {
                Some(true) => "; the traces are identical sample for sample".to_owned(),
                Some(false) => format!(
                    "; the traces differ by up to {} mm",
                    opt_f(sim.max_position_difference_mm, 7)
                ),
                None => String::new(),
            }
        );
    }
    let t = &result.timing;
    let _ = writeln!(s, "Timing ({}):\n", t.note);
    let _ = writeln!(s, "| figure | p50 | p99 | max |\n|---|---|---|---|");
    let _ = writeln!(
        s,
        "| period error (jitter), µs | {} | {} | {} |",
        opt_us(t.period_jitter_us_p50),
        opt_us(t.period_jitter_us_p99),
        opt_us(t.period_jitter_us_max)
    );
    let _ = writeln!(
        s,
        "| SYNC → drive written, µs | {} | {} | {} |",
        opt_us(t.latency_us_p50),
        opt_us(t.latency_us_p99),
        opt_us(t.latency_us_max)
    );
    let _ = writeln!(
        s,
        "| SYNC → both samples, µs | {} | {} | {} |",
        opt_us(t.samples_in_us_p50),
        opt_us(t.samples_in_us_p99),
        opt_us(t.samples_in_us_max)
    );
    if t.naive_sleep_jitter_us_p99.is_some() {
        let _ = writeln!(
            s,
            "| naive `thread::sleep` loop period error, µs (before the run) | {} | {} | - |",
            opt_us(t.naive_sleep_jitter_us_p50),
            opt_us(t.naive_sleep_jitter_us_p99)
        );
    }
    let _ = writeln!(
        s,
        "\nSamples late / missing: encoder {} / {}, force {} / {}. Serial {:.2} B per cycle \
         (the link carries {:.2}); output queue depth max {}; drives refused {}; recorder \
         dropped {} (must be 0); CAN bus load {:.1} %; overruns {} (the deadlines slipped \
         {:.1} ms in all).{}{}\n",
        t.encoder.counts.late,
        t.encoder.counts.missing,
        t.force.counts.late,
        t.force.counts.missing,
        t.serial_bytes_per_cycle,
        t.serial_budget_bytes_per_cycle,
        t.output_queue_depth_max,
        t.drives_refused,
        t.recorder_dropped,
        t.can_bus_load_percent,
        t.overruns,
        t.slipped_ms,
        t.jitter_ratio_vs_naive
            .map(|r| format!(" Jitter p99 vs the naive loop: ×{r:.3}."))
            .unwrap_or_default(),
        t.effective_delay_samples
            .map(|d| format!(
                " Effective delay (SYNC → written p50 + link transfer): {d:.3} samples (link \
                 budget expects {:.3}).",
                t.expected_delay_samples
            ))
            .unwrap_or_default(),
    );
    let _ = writeln!(s, "Shutdown: {}.\n", result.shutdown.steps.join("; "));
    for stem in plots {
        let name = stem
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let _ = writeln!(s, "![{name}]({plot_dir}/{name}.svg)\n");
    }
    s
}

/// Where the record came from and how its files' times line up: report.md's first table.
/// `run`: the box, plant and gains of the run, when it started.
pub fn provenance_section(
    p: &Provenance,
    origins: Option<&RecordOrigins>,
    run: Option<&RunResult>,
    plant_file: Option<&Path>,
) -> String {
    let mut s = String::from("| record | value |\n|---|---|\n");
    let mut row = |k: &str, v: String| {
        let _ = writeln!(s, "| {k} | {v} |");
    };
    row(
        "tool",
        format!("{} {} (git {})", p.tool, p.version, p.git_revision),
    );
    row(
        "command",
        format!("`{}`", p.shell_line().replace('|', "\\|")),
    );
    row("host", p.host.clone());
    row("started (UTC)", p.started.utc.clone());
    if let Some(r) = run {
        let b = &r.box_info;
        row(
            "box",
            format!(
                "{} {}, serial {}, firmware {}",
                b.vendor, b.model, b.serial_number, b.firmware
            ),
        );
        if r.open_loop.is_none() {
            row(
                "plant, gains",
                format!(
                    "{} — {}; gains `{}`",
                    r.controller.plant,
                    plant_file.map_or("the paper's nominal model".to_owned(), |f| {
                        format!("from {}", f.display())
                    }),
                    r.controller.gains.name()
                ),
            );
        }
    }
    if let Some(o) = origins {
        row(
            "serial.log's 0 s",
            format!(
                "{} (unix_ns {})",
                o.serial_log_origin.utc, o.serial_log_origin.unix_ns
            ),
        );
        row(
            "cycle 0 (trace.csv's *_us)",
            o.cycle0
                .as_ref()
                .map_or("the motion did not start".to_owned(), |c| {
                    format!("{} (unix_ns {})", c.utc, c.unix_ns)
                }),
        );
        row(
            "can.log, trace.csv sync_unix_us, run.mcap",
            "Unix time already (trace.md: how the files line up)".to_owned(),
        );
    }
    s.push('\n');
    s
}

/// The surgery section.
pub fn surgery_section(heading: &str, r: &SurgeryReport, events: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{heading} Surgery: {}\n", r.procedure);
    let _ = writeln!(
        s,
        "Outcome: **{}**{}\n",
        match r.outcome {
            crate::surgery::Outcome::Completed => "completed",
            crate::surgery::Outcome::Aborted => "ABORTED",
        },
        r.abort_reason
            .as_deref()
            .map(|a| format!(" — {a}"))
            .unwrap_or_default()
    );
    if let (Some(t), Some(x), Some(f)) = (
        r.contact_time_s,
        r.contact_position_mm,
        r.force_at_trigger_n,
    ) {
        let _ = writeln!(
            s,
            "Contact: {t:.3} s at {x:.4} mm, {f:.6} N. Peak force {:.6} N.\n",
            r.peak_force_n
        );
    } else {
        let _ = writeln!(s, "No contact. Peak force {:.6} N.\n", r.peak_force_n);
    }
    let _ = writeln!(
        s,
        "| phase | start s | end s | e_rms mm | e_max mm |\n|---|---|---|---|---|"
    );
    for p in &r.phases {
        let _ = writeln!(
            s,
            "| {} | {:.3} | {} | {} | {} |",
            p.name,
            p.start_s,
            opt_f(p.end_s, 3),
            opt_f(p.e_rms_mm, 6),
            opt_f(p.e_max_mm, 6)
        );
    }
    if !events.is_empty() {
        let _ = writeln!(s, "\nEvents:\n");
        for e in events {
            let _ = writeln!(s, "- {e}");
        }
    }
    let _ = writeln!(s);
    s
}

/// Writes `text` to `path`.
pub fn write_markdown(path: &Path, text: &str) -> std::io::Result<()> {
    crate::record::atomic_file::write_atomically(path, text.as_bytes())
}
