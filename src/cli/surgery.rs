//! `pum-bridge surgery --procedure FILE --check`: validates a surgical procedure and prints its
//! plan without touching hardware (`--json` for a machine-readable plan); `--simulate` also runs
//! it offline in closed loop on the mock's plant and membrane and prints the surgery report.
//!
//! Exit status: 0 for a valid file (and, with `--simulate`, a completed run); 1 when the
//! simulated run aborts; 2 with the message (file, line, key) for an invalid file.
//!
//! Live (`--procedure FILE --port PATH --can SPEC --out DIR`): the cycle runtime with the
//! sequencer as the reference source, its triggers and aborts evaluated on every sample, the
//! runtime's own safety on top, the on_abort sequence executed by
//! [`crate::surgery::AbortSequence`], and the run folder with the per-phase report. Exit 0
//! completed, 1 aborted or failed, 2 bad input.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use pum_device_mock::plant::MembraneParams;

use super::CliResult;
use crate::report::procedure_check::{
    CheckReport, SimulationReport, error_json, plan_text, rig_text, simulation_text,
};
use crate::surgery::offline::{OfflineRig, run_offline};
use crate::surgery::{Outcome, Procedure};

/// Arguments of `pum-bridge surgery`.
#[derive(Debug, Args)]
pub struct SurgeryArgs {
    /// The procedure file (TOML; `scripts/vta-surgery.toml` is the ventilation-tube procedure).
    #[arg(long, value_name = "FILE")]
    pub procedure: PathBuf,
    /// Validate the procedure and print its plan; touches no hardware.
    #[arg(long)]
    pub check: bool,
    /// With --check: print the plan (and the simulated report) as one JSON object on stdout.
    #[arg(long, requires = "check")]
    pub json: bool,
    /// With --check: also run the procedure offline on the mock's m663 plant with ITSMAIBC
    /// (stable gains) at 1 kHz, the membrane as given below, and print the surgery report.
    #[arg(long, requires = "check")]
    pub simulate: bool,
    /// With --simulate: where the membrane touches the tool (absolute mm), as `pum-mock
    /// --membrane-at`.
    #[arg(
        long = "membrane-at",
        alias = "membrane-contact-mm",
        default_value_t = 10.0,
        value_name = "MM",
        requires = "simulate"
    )]
    pub membrane_contact_mm: f64,
    /// With --simulate: the membrane's stiffness (N/mm).
    #[arg(long = "membrane-stiffness", alias = "membrane-stiffness-n-per-mm", default_value_t = MembraneParams::PE_FILM_STIFFNESS_N_PER_MM, value_name = "N_PER_MM", requires = "simulate")]
    pub membrane_stiffness_n_per_mm: f64,
    /// With --simulate: the force at which the membrane tears (N); `none`: it never tears.
    #[arg(long = "membrane-tear", alias = "tear-force-n", default_value = "0.12", value_name = "N|none", value_parser = parse_tear, requires = "simulate")]
    pub tear_force_n: TearForce,
    /// Live run: the C-867's serial port, e.g. /dev/ttyUSB0.
    #[arg(long, value_name = "PATH")]
    pub port: Option<PathBuf>,
    /// Live run: the RS-232 baud set on the box: the same as `--link rs232:BAUD`.
    #[arg(long, value_name = "BAUD", conflicts_with = "link")]
    pub baud: Option<u32>,
    /// Live run: the serial link, `usb` or `rs232:BAUD` [default: from the port: usb for PI's
    /// USB device (1a72:*) and a pty (pum-mock emulates usb), else rs232:115200].
    #[arg(long, value_name = "usb|rs232:BAUD")]
    pub link: Option<crate::gcs::SerialLink>,
    /// Live run: the CAN input, `socketcan:can0` or `slcan:/dev/ttyACM0`.
    #[arg(long, value_name = "SPEC")]
    pub can: Option<crate::can::CanSpec>,
    /// Live run: the sensor profile (TOML; scripts/sensors-cia.toml for CiA devices).
    #[arg(long, value_name = "FILE")]
    pub sensors: Option<PathBuf>,
    /// Live run: the control law (itsmaibc, pid_eso, aibc_eso, pidsmc_eso).
    #[arg(long, value_name = "LAW", default_value = "itsmaibc")]
    pub controller: crate::control::LawKind,
    /// Live run: the gain set, `paper`, `stable` or `auto` (designed for the rate and delay).
    #[arg(long, value_name = "paper|stable|auto", default_value = "stable")]
    pub gains: crate::control::GainSet,
    /// Live run: ITSMAIBC's switching gain Υ̂: `dead-zone` ((45) as printed: it only ever grows, and
    /// over minutes it winds up into chatter — README, "Long runs"), `leaky:RATE` (σ-modification,
    /// 1/s), `bounded:MAX` or `fixed:GAIN` (mm/s²).
    #[arg(long, default_value = "dead-zone", value_name = "KIND[:VALUE]")]
    pub adaptation: crate::control::Adaptation,
    /// Live run: `auto` (match the box), `realtime` (a real box) or `free` (a lockstep mock
    /// only).
    #[arg(long, value_name = "auto|realtime|free", default_value = "auto")]
    pub pace: crate::runtime::PaceRequest,
    /// Live run: delay compensation, `auto`, `off` or a number of samples.
    #[arg(long, value_name = "auto|off|SAMPLES", default_value = "auto")]
    pub compensate: crate::sim::Compensation,
    /// Live run: cycle rate, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 1000.0)]
    pub rate: f64,
    /// Live run: run even if the link budget refuses the rate.
    #[arg(long)]
    pub force_rate: bool,
    /// Live run: the chain's real-time settings.
    #[command(flatten)]
    pub realtime: super::realtime_args::RealtimeArgs,
    /// Live run: how long to measure the naive thread::sleep loop before a realtime run, s.
    #[arg(long, default_value_t = 2.0, value_name = "S")]
    pub naive_baseline_s: f64,
    /// Live run: missing samples in a row held per node before the run stops [default: 5
    /// in realtime pace, 1 in free pace; why: README, "Missed samples"].
    #[arg(long, value_name = "N")]
    pub max_consecutive_misses: Option<u32>,
    /// A plant file (`identify` writes one): the laws' model instead of (47); with --simulate
    /// also the simulated plant instead of the mock's m663.
    #[arg(long, value_name = "FILE")]
    pub plant: Option<PathBuf>,
    /// Live run: run even if the pre-flight simulation refuses it.
    #[arg(long)]
    pub no_preflight: bool,
    /// Live run: the run folder to write.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Live run: replace the folder of an earlier run at `--out` (a folder that holds no run
    /// is never deleted).
    #[arg(long)]
    pub overwrite: bool,
    /// Live run: the live view.
    #[command(flatten)]
    pub live: super::live_args::LiveArgs,
}

/// `--membrane-tear`: a force, or no tear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TearForce(pub Option<f64>);

fn parse_tear(text: &str) -> Result<TearForce, String> {
    if text.trim().eq_ignore_ascii_case("none") {
        return Ok(TearForce(None));
    }
    match text.trim().parse::<f64>() {
        Ok(f) if f.is_finite() && f > 0.0 => Ok(TearForce(Some(f))),
        _ => Err(format!("`{text}` is not a positive force in N (or `none`)")),
    }
}

impl SurgeryArgs {
    /// The live-run arguments that were given, by name.
    fn live_arguments(&self) -> Vec<&'static str> {
        [
            ("--port", self.port.is_some()),
            ("--baud", self.baud.is_some()),
            ("--link", self.link.is_some()),
            ("--can", self.can.is_some()),
            ("--sensors", self.sensors.is_some()),
            ("--out", self.out.is_some()),
            ("--live", self.live.live.is_some()),
        ]
        .into_iter()
        .filter_map(|(name, given)| given.then_some(name))
        .collect()
    }
}

/// The live run: the procedure through the cycle runtime, into the run folder.
fn run_live(args: SurgeryArgs) -> CliResult {
    let (Some(port), Some(can), Some(out)) =
        (args.port.clone(), args.can.clone(), args.out.clone())
    else {
        let missing: Vec<&str> = [
            ("--port", args.port.is_none()),
            ("--can", args.can.is_none()),
            ("--out", args.out.is_none()),
        ]
        .into_iter()
        .filter_map(|(n, m)| m.then_some(n))
        .collect();
        return Err(format!("a live run needs {}", missing.join(", ")).into());
    };
    if let Err(e) = crate::runtime::interrupt::install_handler() {
        log::warn!("{e}");
    }
    let procedure = Procedure::from_path(&args.procedure)?;
    let link = super::track::LinkArgs {
        port,
        baud: args.baud,
        link: args.link,
        can,
        sensors: args.sensors.clone(),
        controller: args.controller,
        gains: args.gains,
        adaptation: args.adaptation,
        rate: args.rate,
        compensate: args.compensate,
        pace: args.pace,
        force_rate: args.force_rate,
        realtime: args.realtime.clone(),
        naive_baseline_s: args.naive_baseline_s,
        max_consecutive_misses: args.max_consecutive_misses,
        plant: args.plant.clone(),
        no_preflight: args.no_preflight,
    };
    let title = format!(
        "surgery {} ({}, {} gains)",
        procedure.name, args.controller, args.gains
    );
    let spec = link.spec(crate::runtime::MotionSpec::Surgery(Box::new(procedure)))?;
    let live = args.live.start()?;
    let outcome = crate::job::run_to_folder(
        &spec,
        crate::job::Output {
            dir: &out,
            overwrite: args.overwrite,
            live: live.feed(),
        },
        &title,
        None,
        None,
    )
    .map_err(super::job_error)?;
    super::track::finish(&outcome)
}

/// Checks the procedure (and simulates it), or refuses a live run.
pub fn run(args: SurgeryArgs) -> CliResult {
    let live = args.live_arguments();
    if !args.check {
        if live.is_empty() {
            return Err(
                "nothing to do: --check validates the procedure and prints its plan \
                        (a live run takes --port, --can and --out)"
                    .into(),
            );
        }
        return run_live(args);
    }
    if !live.is_empty() {
        log::warn!("{} ignored: --check touches no hardware", live.join(", "));
    }
    let procedure = match Procedure::from_path(&args.procedure) {
        Ok(p) => p,
        Err(e) => {
            if args.json {
                println!("{}", error_json(&args.procedure, &e));
            }
            return Err(e.into());
        }
    };
    let plan = procedure.plan(procedure.start_mm)?;
    let simulated = if args.simulate {
        let membrane = MembraneParams {
            contact_mm: args.membrane_contact_mm - procedure.start_mm,
            stiffness_n_per_mm: args.membrane_stiffness_n_per_mm,
            tear_force_n: args.tear_force_n.0,
            ..MembraneParams::pe_film(0.0)
        };
        membrane.validate()?;
        // A plant file: the law on its model, the simulation on its plant.
        let plant = match &args.plant {
            Some(path) => {
                let file = crate::plant::PlantFile::from_path(path)?;
                Some((file.simulation_profile(), file.nominal))
            }
            None => None,
        };
        let rig = OfflineRig::for_check(procedure.start_mm, membrane, plant);
        Some((rig.clone(), run_offline(&procedure, &rig, |_, _, _| {})?))
    } else {
        None
    };
    if args.json {
        let out = CheckReport {
            file: args.procedure.display().to_string(),
            valid: true,
            plan: Some(&plan),
            error: None,
            simulation: simulated.as_ref().map(|(rig, run)| SimulationReport {
                rig: rig_text(rig),
                membrane_torn_at_s: run.torn_at_s,
                events: &run.events,
                surgery: &run.report,
            }),
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print!("{}", plan_text(&args.procedure, &procedure, &plan));
        if let Some((rig, run)) = &simulated {
            print!("{}", simulation_text(rig, run));
        }
    }
    Ok(match simulated {
        Some((_, run)) if run.report.outcome == Outcome::Aborted => ExitCode::from(1),
        _ => ExitCode::SUCCESS,
    })
}
