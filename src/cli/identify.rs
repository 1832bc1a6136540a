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
use super::link_args::{ChainArgs, LawArgs, PortArgs, run_spec};
use crate::identify::IdentifyPlan;
use crate::job;
use crate::job::identify::{PLANT_FILE, identify_to_folder};
use crate::runtime::{MotionSpec, interrupt};

/// Arguments of `pum-bridge identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    #[command(flatten)]
    pub port: PortArgs,
    #[command(flatten)]
    pub chain: ChainArgs,
    /// Half-width of the travel window around the start the plan keeps to (mm); the run stops
    /// 1 mm beyond it.
    #[arg(long, default_value_t = 1.5, value_name = "MM")]
    pub window_mm: f64,
    /// Amplitude of the square wave (V); its pulses range from 0.5 to 1.4 times it.
    #[arg(long, default_value_t = 3.0, value_name = "V")]
    pub square_v: f64,
    /// Periods of each frequency of the estimation's square wave (40, 20, 10, 5 Hz: 0.375 s per
    /// period of all four). The estimation should last several thermal time constants of the
    /// motor, so the fit sees its heat settle.
    #[arg(long, default_value_t = crate::identify::DEFAULT_SQUARE_PERIODS, value_name = "N")]
    pub square_periods: u32,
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
        square_periods: args.square_periods,
        sweep_amplitudes_v: args.sweep_v.clone(),
        ..IdentifyPlan::new(args.chain.rate)
    };
    plan.validate()?;
    let spec = run_spec(
        &args.port,
        &LawArgs::open_loop(),
        &args.chain,
        MotionSpec::Identify(Box::new(plan)),
    )?;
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
