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

use super::CliResult;
use super::link_args::{ChainArgs, LawArgs, PortArgs, run_spec};
use super::membrane_args::MembraneArgs;
use crate::report::procedure_check::{
    CheckReport, SimulationReport, error_json, plan_text, rig_text, simulation_text,
};
use crate::surgery::offline::{OfflineRig, run_offline};
use crate::surgery::{Outcome, Procedure};

/// Arguments of `pum-bridge surgery`. The box's options are optional here (`--check` needs none);
/// one of them given, `--port` and `--can` must be.
#[derive(Debug, Args)]
#[command(
    override_usage = "pum-bridge surgery --procedure <FILE> --check [--json] [--simulate [--membrane-at MM ...]]\n       \
                      pum-bridge surgery --procedure <FILE> --port <PATH> --can <SPEC> --out <DIR> [OPTIONS]",
    mut_arg("port", |a| a.required(false)),
    mut_arg("can", |a| a.required(false)),
    mut_group("PortArgs", |g| g.requires_all(["port", "can"])),
)]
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
    #[command(flatten)]
    pub membrane: MembraneArgs,
    /// The box and the sensors: given, the procedure runs live (`--port` and `--can` together).
    #[command(flatten, next_help_heading = "Live run")]
    pub port: Option<PortArgs>,
    /// The law (`--plant` with `--simulate`: also the simulated plant instead of the mock's
    /// m663).
    #[command(flatten, next_help_heading = "Live run")]
    pub law: LawArgs,
    #[command(flatten, next_help_heading = "Live run")]
    pub chain: ChainArgs,
    /// The run folder to write.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace the folder of an earlier run at `--out` (a folder that holds no run
    /// is never deleted).
    #[arg(long)]
    pub overwrite: bool,
    /// The live view.
    #[command(flatten)]
    pub live: super::live_args::LiveArgs,
}

impl SurgeryArgs {
    /// The live-run arguments that were given, by name.
    fn live_arguments(&self) -> Vec<&'static str> {
        [
            ("--port", self.port.is_some()),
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
    let (Some(port), Some(out)) = (&args.port, &args.out) else {
        let missing: Vec<&str> = [
            ("--port, --can", args.port.is_none()),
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
    let title = format!(
        "surgery {} ({}, {} gains)",
        procedure.name, args.law.controller, args.law.gains
    );
    let motion = crate::runtime::MotionSpec::Surgery(Box::new(procedure));
    let spec = run_spec(port, &args.law, &args.chain, motion)?;
    let live = args.live.start()?;
    let outcome = crate::job::run_to_folder(
        &spec,
        crate::job::Output {
            dir: out,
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
        let membrane = args.membrane.relative_to(procedure.start_mm)?;
        // A plant file: the law on its model, the simulation on its plant.
        let plant = match &args.law.plant {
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
