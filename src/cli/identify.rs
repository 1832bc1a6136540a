//! `pum-bridge identify`: commissioning a stage. Open loop (`SVO 1 0`, `SMO`), the paper's
//! multi-frequency square wave kept inside a window around the start, then slow voltage sweeps
//! both ways (src/identify/plan.rs), under every safety rule of `track`; then the fit of the
//! paper's model (src/identify/). Writes the run folder (trace.csv, can.log, serial.log,
//! report.md, report.json), `plant.toml`, `identify.json` and the plots of Fig. 4 and Fig. 5.
//!
//! Exit status: 0 identified, 1 the run or the fit failed (the reason on stderr and in
//! identify.json), 2 bad input.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use super::CliResult;
use super::track::LinkArgs;
use crate::can::CanSpec;
use crate::control::{GainSet, LawKind};
use crate::gcs::SerialLink;
use crate::identify::IdentifyPlan;
use crate::job;
use crate::job::identify::{PLANT_FILE, identify_to_folder};
use crate::runtime::{MotionSpec, PaceRequest, interrupt};
use crate::sim::Compensation;

/// Arguments of `pum-bridge identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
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
    /// A sensor profile (TOML) for off-the-shelf CANopen nodes, as on `track`
    /// (scripts/sensors-cia.toml). Default: the bridge's own catalogue.
    #[arg(long, value_name = "FILE")]
    pub sensors: Option<PathBuf>,
    /// Cycle rate, Hz: identify at the rate the stage will run at (the delay is measured in
    /// its samples).
    #[arg(long, default_value_t = 1000.0, value_name = "HZ")]
    pub rate: f64,
    /// `auto` (match the box), `realtime` or `free` (a lockstep mock only).
    #[arg(long, default_value = "auto", value_name = "auto|realtime|free")]
    pub pace: PaceRequest,
    /// Run even if the link budget says the link cannot carry the rate.
    #[arg(long)]
    pub force_rate: bool,
    /// The chain's real-time settings.
    #[command(flatten)]
    pub realtime: super::realtime_args::RealtimeArgs,
    /// How long to measure the naive thread::sleep loop before a realtime run, s.
    #[arg(long, default_value_t = 2.0, value_name = "S")]
    pub naive_baseline_s: f64,
    /// Missing samples in a row held per node before the run stops [default: 5 in realtime
    /// pace, 1 in free pace; why: README, "Missed samples"].
    #[arg(long, value_name = "N")]
    pub max_consecutive_misses: Option<u32>,
    /// Half-width of the travel window around the start the plan keeps to (mm); the run stops
    /// 1 mm beyond it.
    #[arg(long, default_value_t = 1.5, value_name = "MM")]
    pub window_mm: f64,
    /// Amplitude of the square wave (V); its pulses range from 0.5 to 1.4 times it.
    #[arg(long, default_value_t = 3.0, value_name = "V")]
    pub square_v: f64,
    /// Peak voltages of the slow sweeps (V), comma-separated.
    #[arg(
        long,
        default_value = "1,2,3",
        value_name = "V,V,…",
        value_delimiter = ','
    )]
    pub sweep_v: Vec<f64>,
    /// The run folder to write (must not exist or be empty).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the folder of an earlier run at `--out`.
    #[arg(long)]
    pub overwrite: bool,
    /// The live view.
    #[command(flatten)]
    pub live: super::live_args::LiveArgs,
}

/// Runs `identify`.
pub fn run(args: IdentifyArgs) -> CliResult {
    if let Err(e) = interrupt::install_handler() {
        log::warn!("{e}");
    }
    let plan = IdentifyPlan {
        window_mm: args.window_mm,
        square_v: args.square_v,
        sweep_amplitudes_v: args.sweep_v.clone(),
        ..IdentifyPlan::new(args.rate)
    };
    plan.validate()?;
    // No law runs: the link options are `track`'s, the law's are placeholders.
    let link = LinkArgs {
        port: args.port,
        baud: args.baud,
        link: args.link,
        can: args.can,
        sensors: args.sensors,
        controller: LawKind::Itsmaibc,
        gains: GainSet::Stable,
        adaptation: crate::control::Adaptation::DeadZone,
        rate: args.rate,
        compensate: Compensation::Off,
        pace: args.pace,
        force_rate: args.force_rate,
        realtime: args.realtime,
        naive_baseline_s: args.naive_baseline_s,
        max_consecutive_misses: args.max_consecutive_misses,
        plant: None,
        no_preflight: false,
    };
    let spec = link.spec(MotionSpec::Identify(Box::new(plan)))?;
    let title = format!("identify at {} Hz over {}", spec.rate_hz, spec.link);
    let live = args.live.start()?;
    let outcome = identify_to_folder(
        &spec,
        job::Output {
            dir: &args.out,
            overwrite: args.overwrite,
            live: live.feed(),
        },
        &title,
    )
    .map_err(super::job_error)?;
    for p in &outcome.job.report_problems {
        log::warn!("{p}");
    }
    match &outcome.identification {
        Ok(id) => {
            let n = id.plant.nominal;
            println!(
                "model x'' + {:.2} x' + {:.2} x = {:.1} u, delay {:.3} samples; fit {:.2} % \
                 (validation {:.2} %); breakaway +{:.3} / −{:.3} V",
                n.damping,
                n.stiffness,
                n.force_constant,
                id.linear.delay_samples,
                id.fit_percent(),
                id.validation_fit_percent(),
                id.breakaway.pos_v,
                id.breakaway.neg_v
            );
            println!(
                "plant file: {}",
                outcome.job.folder.dir().join(PLANT_FILE).display()
            );
        }
        Err(e) => eprintln!("pum-bridge: {e}"),
    }
    println!("run folder: {}", outcome.job.folder.dir().display());
    Ok(ExitCode::from(outcome.exit_code()))
}
