//! `pum-bridge probe`: is everything there? (`crate::probe`.) Nothing moves.
//!
//! Exit status 0 only when the box and both sensors answer (and, with `--sensors`, the nodes'
//! configuration fits the profile); otherwise 1, with a message that says what is missing and
//! what to check.

use std::process::ExitCode;

use super::CliResult;
use super::link_args::PortArgs;
use crate::probe::{ProbeTarget, probe, table};

/// Arguments of `probe`.
#[derive(Debug, clap::Args)]
pub struct ProbeArgs {
    /// The box and the sensors (`--sensors`: the nodes are read over SDO as found —
    /// identity, device type, error register, TPDO1 — diagnosed against the profile,
    /// configured, then measured).
    #[command(flatten)]
    pub port: PortArgs,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// How long to measure the sensors at 1 kHz SYNC, s.
    #[arg(long, default_value_t = 1.0, value_name = "S", value_parser = positive_seconds)]
    pub measure_s: f64,
}

fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 && s <= 60.0 => Ok(s),
        _ => Err(format!(
            "{text:?} is not a duration in seconds between 0 and 60"
        )),
    }
}

/// Runs `probe`.
pub fn run(args: ProbeArgs) -> CliResult {
    let link = args.port.serial_link();
    let profile = args.port.sensor_profile()?;
    let report = probe(&ProbeTarget {
        port: &args.port.port,
        link,
        can: &args.port.can,
        profile: profile.as_ref(),
        measure_s: args.measure_s,
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", table(&report));
    }
    if report.ok {
        Ok(ExitCode::SUCCESS)
    } else {
        for problem in &report.problems {
            eprintln!("pum-bridge probe: {problem}");
        }
        Ok(ExitCode::from(1))
    }
}
