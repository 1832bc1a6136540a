//! `pum-bridge track`: one tracking experiment on the real stack — connect, check the limits,
//! switch the servo off, track a sine, triangle or step around the start position at the cycle
//! rate, stop cleanly, write the run folder.
//!
//! Exit status: 0 completed, 1 aborted or failed (the reason on stderr, in report.md and
//! report.json), 2 bad arguments (or a rate the link cannot carry without `--force-rate`, or a
//! motion that does not fit the travel).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use super::CliResult;
use super::live_args::LiveArgs;
use crate::job;
use crate::runtime::{MotionSpec, TrackSpec, Wave, interrupt};

use super::link_args::{ChainArgs, LawArgs, PortArgs, run_spec};

/// Arguments of `pum-bridge track`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    #[command(flatten)]
    pub port: PortArgs,
    #[command(flatten)]
    pub law: LawArgs,
    #[command(flatten)]
    pub chain: ChainArgs,
    /// sine, triangle or step (a step of +AMP at half the period).
    #[arg(long, default_value = "sine", value_name = "sine|triangle|step")]
    pub wave: Wave,
    /// The wave's frequency, Hz.
    #[arg(long, default_value_t = 5.0, value_name = "HZ")]
    pub freq: f64,
    /// The wave's amplitude around the start position, mm.
    #[arg(long, default_value_t = 2.0, value_name = "MM")]
    pub amp: f64,
    /// How long, s.
    #[arg(long, default_value_t = 5.0, value_name = "S")]
    pub duration: f64,
    /// The run folder to write (must not exist or be empty).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the folder of an earlier run at `--out` (a folder that holds no run is never
    /// deleted).
    #[arg(long)]
    pub overwrite: bool,
    /// Go on when the run folder cannot be written (disk full): by default the motor stops.
    #[arg(long)]
    pub record_best_effort: bool,
    /// The live view.
    #[command(flatten)]
    pub live: LiveArgs,
}

/// Runs `track`.
pub fn run(args: TrackArgs) -> CliResult {
    if let Err(e) = interrupt::install_handler() {
        log::warn!("{e}");
    }
    let motion = MotionSpec::Track(TrackSpec {
        wave: args.wave,
        amplitude_mm: args.amp,
        frequency_hz: args.freq,
        duration_s: args.duration,
    });
    let mut spec = run_spec(&args.port, &args.law, &args.chain, motion)?;
    spec.record_best_effort = args.record_best_effort;
    let title = format!(
        "track {} {} Hz {} mm, {} ({} gains)",
        args.wave, args.freq, args.amp, spec.law, spec.gains
    );
    let live = args.live.start()?;
    let outcome = job::run_to_folder(
        &spec,
        job::Output {
            dir: &args.out,
            overwrite: args.overwrite,
            live: live.feed(),
        },
        &title,
        None,
        None,
    )
    .map_err(super::job_error)?;
    finish(&outcome)
}

/// Prints the outcome and returns the exit status (shared with `surgery`).
pub fn finish(outcome: &job::JobOutcome) -> CliResult {
    for p in &outcome.report_problems {
        log::warn!("{p}");
    }
    let mut summary = Vec::new();
    if let Ok(r) = &outcome.result {
        if r.completed() {
            summary.push(format!(
                "verdict: {}",
                r.verdict().describe(r.metrics, r.held_fraction())
            ));
        }
        if let Some(end) = r.end {
            summary.push(format!("ended at {:.4} mm", end.position_mm));
        }
        if let Some(m) = r.metrics {
            let us = |v: Option<u64>| v.map_or("-".into(), |v| v.to_string());
            summary.push(format!(
                "e_rms {:.6} mm, e_max {:.6} mm over {} samples; jitter p99 {} µs, SYNC→written \
                 p50/p99 {}/{} µs, bridge-added p50/p99 {}/{} µs",
                m.e_rms_mm,
                m.e_max_mm,
                m.samples,
                us(r.timing.period_jitter_us_p99),
                us(r.timing.latency_us_p50),
                us(r.timing.latency_us_p99),
                us(r.timing.bridge_added_us_p50),
                us(r.timing.bridge_added_us_p99),
            ));
        }
        if let Some(s) = &outcome.surgery {
            summary.push(format!(
                "surgery {}: {:?}{}",
                s.procedure,
                s.outcome,
                s.abort_reason
                    .as_deref()
                    .map(|a| format!(" — {a}"))
                    .unwrap_or_default()
            ));
        }
    }
    summary.push(format!("run folder: {}", outcome.folder.dir().display()));
    for line in &summary {
        println!("{line}");
    }
    if outcome.record_lost().is_some() {
        // The folder may not hold the reports: the summary goes to stderr too.
        for line in &summary {
            eprintln!("pum-bridge: {line}");
        }
    }
    if let Some(line) = outcome.failure_line() {
        eprintln!("pum-bridge: {line}");
    } else if outcome.exit_code() == crate::metrics::verdict::EXIT_NOT_WELL_BEHAVED {
        eprintln!(
            "pum-bridge: the run completed, but the control was not well behaved (exit {})",
            crate::metrics::verdict::EXIT_NOT_WELL_BEHAVED
        );
    }
    Ok(ExitCode::from(outcome.exit_code()))
}
