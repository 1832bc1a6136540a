//! `pum-bridge probe`: is everything there? (`crate::probe`.) Nothing moves.
//!
//! Exit status 0 only when the box and both sensors answer (and, with `--sensors`, the nodes'
//! configuration fits the profile); otherwise 1, with a message that says what is missing and
//! what to check.

use std::path::PathBuf;
use std::process::ExitCode;

use super::CliResult;
use crate::can::{CanSpec, SensorProfile};
use crate::gcs::SerialLink;
use crate::probe::{ProbeTarget, probe, table};

/// Arguments of `probe`.
#[derive(Debug, clap::Args)]
pub struct ProbeArgs {
    /// The C-867's serial port (/dev/ttyUSB0, /dev/ttyS0, a pty or a symlink to one).
    #[arg(long, value_name = "PATH")]
    pub port: PathBuf,
    /// The RS-232 baud set on the box: the same as `--link rs232:BAUD`.
    #[arg(long, conflicts_with = "link", value_name = "BAUD")]
    pub baud: Option<u32>,
    /// The link: `usb` for the C-867.160's USB port, or `rs232:BAUD` [default: from the port:
    /// usb for PI's USB device (1a72:*) and a pty (pum-mock emulates usb), else rs232:115200].
    #[arg(long, value_name = "usb|rs232:BAUD")]
    pub link: Option<SerialLink>,
    /// Where the sensor nodes are: `socketcan:IFACE` or `slcan:PATH[@BAUD]`.
    #[arg(long, value_name = "SPEC")]
    pub can: CanSpec,
    /// The sensor profile (TOML): the nodes are read over SDO as found (identity, device type,
    /// error register, TPDO1), diagnosed against it, configured, then measured.
    #[arg(long, value_name = "FILE")]
    pub sensors: Option<PathBuf>,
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
    let link = super::track::link_of(args.link, args.baud, &args.port);
    let profile = match &args.sensors {
        Some(path) => Some(SensorProfile::from_path(path)?),
        None => None,
    };
    let report = probe(&ProbeTarget {
        port: &args.port,
        link,
        can: &args.can,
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
