//! `pum-bridge soak`: the long-run benchmark (not in CI; the soak itself is `crate::soak`).
//! It writes one run folder per segment and `soak.json` beside them, and prints the figures.
//! `scripts/soak.sh` builds the release binary, warns when the machine is busy, and runs it;
//! `scripts/rt-bench.sh` runs cyclictest before it for the machine's own figures.
//!
//! Exit status: 0 when one segment covered the whole soak with nothing dropped, 1 otherwise
//! (the figures are written either way), 2 for bad input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use clap::Args;

use super::CliResult;
use crate::control::{GainSet, LawKind};
use crate::runtime::interrupt;
use crate::soak::{MOCK_RT_PRIORITY, SoakConfig, first_abort};

/// Arguments of `pum-bridge soak`.
#[derive(Debug, Args)]
pub struct SoakArgs {
    /// How long the motion runs, s (the soak is 600).
    #[arg(long, default_value_t = 600.0, value_name = "S")]
    pub duration: f64,
    /// The run folder (default `runs/soak-<unix seconds>/`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// The sine's frequency, Hz.
    #[arg(long, default_value_t = 1.0, value_name = "HZ")]
    pub freq: f64,
    /// The sine's amplitude around the start (9 mm), mm.
    #[arg(long, default_value_t = 2.0, value_name = "MM")]
    pub amp: f64,
    /// The control law.
    #[arg(long, default_value = "itsmaibc", value_name = "LAW")]
    pub controller: LawKind,
    /// The gain set: `paper`, `stable` or `auto` (designed for the rate and the delay).
    #[arg(long, default_value = "stable", value_name = "paper|stable|auto")]
    pub gains: GainSet,
    /// ITSMAIBC's switching gain Υ̂: `leaky:RATE` (σ-modification, 1/s), `dead-zone` ((45) as
    /// printed: it only grows and winds up into chatter within minutes, so the pre-flight refuses
    /// a soak with it; README, "Long runs"), `bounded:MAX` or `fixed:GAIN` (mm/s²).
    #[arg(long, default_value = "leaky:1", value_name = "KIND[:VALUE]")]
    pub adaptation: crate::control::Adaptation,
    /// How often the process's RSS is read, s.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub rss_interval_s: f64,
    /// Missing samples in a row held per node before the run stops (why 5: README.md, `soak`).
    //
    // 5, as every realtime run (runtime::REALTIME_MISSES_HELD). Not more: the law runs blind on a held value, and a 20 s trial with 100 ran the
    // slider into the hard stop after a 50 ms stall of the machine (3 held samples already kick
    // ITSMAIBC to 10 V).
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub max_consecutive_misses: u32,
    /// The chain's real-time settings (default: SCHED_FIFO 80 down, memory locked).
    #[command(flatten)]
    pub realtime: super::realtime_args::RealtimeArgs,
    /// SCHED_FIFO priority of the mock's threads, below the bridge's chain (none with --no-rt).
    #[arg(long, default_value_t = MOCK_RT_PRIORITY, value_name = "N", value_parser = clap::value_parser!(i32).range(1..=99))]
    pub mock_rt_priority: i32,
    /// The live view: every segment, one after the other.
    #[command(flatten)]
    pub live: super::live_args::LiveArgs,
}

/// Runs the soak.
pub fn run(args: SoakArgs) -> CliResult {
    if !(args.duration.is_finite() && args.duration >= 1.0) {
        return Err(format!("--duration {}: expected at least 1 s", args.duration).into());
    }
    if !(args.rss_interval_s.is_finite() && (0.1..=600.0).contains(&args.rss_interval_s)) {
        return Err(format!(
            "--rss-interval-s {}: expected 0.1…600 s",
            args.rss_interval_s
        )
        .into());
    }
    if let Err(e) = interrupt::install_handler() {
        log::warn!("{e}");
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(format!("soak-{}", unix_seconds())));
    let config = SoakConfig {
        duration_s: args.duration,
        frequency_hz: args.freq,
        amplitude_mm: args.amp,
        law: args.controller,
        gains: args.gains,
        adaptation: args.adaptation,
        rss_interval: Duration::from_secs_f64(args.rss_interval_s),
        max_consecutive_misses: args.max_consecutive_misses,
        realtime: args.realtime.request(),
        mock_rt_priority: (!args.realtime.no_rt).then_some(args.mock_rt_priority),
    };
    let live = args.live.start()?;
    let report = match crate::soak::run(&config, &out, live.feed()) {
        Ok(report) => report,
        Err(e) => {
            // Not bad input: the soak could not go on (exit 1, as a failed run).
            eprintln!("pum-bridge soak: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    let path = out.join("soak.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)? + "\n")?;
    println!("{}", report.summary());
    println!("soak.json: {}", path.display());
    if let Some(s) = first_abort(&report) {
        eprintln!(
            "pum-bridge: the 1 kHz loop did not hold for the whole soak: {} abort(s); the first: \
             {}",
            report.aborts.count,
            s.stop_line.as_deref().unwrap_or("?")
        );
    }
    Ok(ExitCode::from(if report.ok() { 0 } else { 1 }))
}

fn unix_seconds() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}
