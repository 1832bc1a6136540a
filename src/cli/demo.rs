//! `pum-bridge demo`: the main job, with no hardware and no setup (`crate::demo`). Exit status
//! 0 when every experiment and the procedure completed, 1 otherwise (the folder holds what ran),
//! 2 for bad options.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;

use super::CliResult;
use crate::control::DelaySamples;
use crate::demo::{DemoConfig, run as run_demo};
use crate::runtime::interrupt;

/// Arguments of `pum-bridge demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The run folder (default `runs/<UTC timestamp>/`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace the folder of an earlier demo at `--out` (a folder that holds no run is never
    /// deleted).
    #[arg(long)]
    pub overwrite: bool,
    /// The mock in its realtime mode and the bridge in realtime pace (wall-clock deadlines);
    /// default: lockstep mock, free pace (deterministic, faster than real time).
    #[arg(long)]
    pub realtime: bool,
    /// A short run for tests: two experiments of 1 s and the procedure.
    #[arg(long, hide = true)]
    pub quick: bool,
    /// Only the experiments whose name contains this (e.g. `sine_5hz`).
    #[arg(long, hide = true, value_name = "TEXT")]
    pub only: Option<String>,
    /// Length of each experiment, s.
    #[arg(long, hide = true, default_value_t = crate::paper::DEFAULT_DURATION_S, value_name = "S")]
    pub duration: f64,
    /// Skip the procedure.
    #[arg(long, hide = true)]
    pub no_surgery: bool,
    /// Lockstep: the mock applies each drive value this many samples after its sample; the
    /// bridge compensates exactly that (`--compensate SAMPLES`) and the simulation runs the same
    /// delay, compensated.
    #[arg(long, default_value_t = 0.0, value_name = "SAMPLES")]
    pub apply_delay: f64,
    /// The live view: every experiment and the procedure, one after the other.
    #[command(flatten)]
    pub live: super::live_args::LiveArgs,
    /// A plant file (`identify` writes one, or a mock profile): the laws — on the full stack and
    /// in the simulation beside it — are built on its model instead of (47). The mock stays m663.
    #[arg(long, value_name = "FILE")]
    pub plant: Option<PathBuf>,
}
/// Runs the demo.
pub fn run(args: DemoArgs) -> CliResult {
    if let Err(e) = interrupt::install_handler() {
        log::warn!("{e}");
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(utc_timestamp()));
    let plant = args
        .plant
        .as_ref()
        .map(crate::plant::PlantFile::from_path)
        .transpose()?;
    let duration_s = if args.quick { 1.0 } else { args.duration };
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 120.0) {
        return Err(format!("--duration {duration_s}: expected 0…120 s").into());
    }
    if !(args.apply_delay.is_finite()
        && (0.0..=crate::control::MAX_DELAY_SAMPLES).contains(&args.apply_delay))
    {
        return Err(format!(
            "--apply-delay {}: expected 0…{} samples",
            args.apply_delay,
            crate::control::MAX_DELAY_SAMPLES
        )
        .into());
    }
    let delay = DelaySamples::new(args.apply_delay)
        .map_err(|e| format!("--apply-delay {}: {e}", args.apply_delay))?;
    if args.realtime && !delay.is_zero() {
        return Err("--apply-delay is a lockstep setting; it cannot go with --realtime".into());
    }
    let config = DemoConfig {
        out,
        overwrite: args.overwrite,
        realtime: args.realtime,
        quick: args.quick,
        only: args.only.clone(),
        duration_s,
        with_surgery: !args.no_surgery,
        delay,
        plant,
    };
    let top = crate::record::RunFolder::create(&config.out, config.overwrite)?;
    let live = args.live.start()?;
    let outcome = run_demo(&config, top, live.feed()).map_err(super::CliError::failed)?;
    if outcome.interrupted {
        eprintln!("pum-bridge: the demo was interrupted (Ctrl-C); the run folder holds what ran");
        return Ok(ExitCode::from(1));
    }
    if !outcome.failed.is_empty() || outcome.surgery_failed {
        for f in &outcome.failed {
            eprintln!("pum-bridge: {f}");
        }
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// `20261214-031500`: the UTC time now, for the default folder's name.
fn utc_timestamp() -> String {
    jiff::Timestamp::now().strftime("%Y%m%d-%H%M%S").to_string()
}
