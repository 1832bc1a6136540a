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

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use pum_device_mock::plant::MembraneParams;

use super::CliResult;
use crate::surgery::offline::{OfflineRig, OfflineRun, run_offline};
use crate::surgery::{
    AbortAction, Interval, Outcome, Plan, Procedure, ProcedureError, SequencerEvent, StepPlan,
    Then, Trigger,
};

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
    )?;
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
                println!("{}", error_json(&args, &e));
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
        let base = OfflineRig::vta();
        // A plant file: the law on its model, the simulation on its plant.
        let (profile, controller) = match &args.plant {
            Some(path) => {
                let file = crate::plant::PlantFile::from_path(path)?;
                let controller = crate::control::ControllerConfig {
                    plant: file.nominal,
                    ..base.controller
                };
                (file.simulation_profile(), controller)
            }
            None => (base.profile.clone(), base.controller),
        };
        let rig = OfflineRig {
            start_mm: procedure.start_mm,
            profile,
            controller,
            ..base.with_membrane(Some(membrane))
        };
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

/// What `surgery --check --json` prints.
#[derive(serde::Serialize)]
struct CheckReport<'a> {
    /// The procedure file.
    file: String,
    /// It validated.
    valid: bool,
    /// Its plan (valid files).
    #[serde(skip_serializing_if = "Option::is_none")]
    plan: Option<&'a crate::surgery::Plan>,
    /// What is wrong with it (invalid files).
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<CheckError>,
    /// The offline run (`--simulate`).
    #[serde(skip_serializing_if = "Option::is_none")]
    simulation: Option<SimulationReport<'a>>,
}

/// A procedure file's error: where and what.
#[derive(serde::Serialize)]
struct CheckError {
    line: Option<usize>,
    key: Option<String>,
    message: String,
}

/// The offline run of `--simulate`.
#[derive(serde::Serialize)]
struct SimulationReport<'a> {
    rig: String,
    membrane_torn_at_s: Option<f64>,
    events: &'a [crate::surgery::SequencerEvent],
    surgery: &'a crate::surgery::SurgeryReport,
}

fn error_json(args: &SurgeryArgs, e: &ProcedureError) -> String {
    let report = CheckReport {
        file: args.procedure.display().to_string(),
        valid: false,
        plan: None,
        error: Some(CheckError {
            line: e.line(),
            key: e.key().map(str::to_owned),
            message: e.to_string(),
        }),
        simulation: None,
    };
    serde_json::to_string(&report).unwrap_or_default()
}

/// `9.0000` or `9.0000…10.8000` (mm, 4 decimals: 0.1 µm).
fn mm(i: Interval) -> String {
    if (i.max - i.min).abs() < 5e-5 {
        format!("{:.4}", i.min)
    } else {
        format!("{:.4}…{:.4}", i.min, i.max)
    }
}

fn seconds(step: &StepPlan) -> String {
    let d = step.duration_s;
    if let Some(timeout) = step.timeout_s {
        format!("≤ {timeout:.3} (timeout)")
    } else if (d.max - d.min).abs() < 5e-7 {
        format!("{:.3}", d.max)
    } else {
        format!("{:.3}…{:.3}", d.min, d.max)
    }
}

fn trigger_line(t: &Trigger, until: bool) -> String {
    let label = match (until, t.then) {
        (true, _) => "until",
        (false, Then::Abort) => "abort",
        (false, Then::Record) => "record",
        (false, Then::Next) => "next",
        (false, Then::Complete) => "complete",
    };
    format!("      {label:<8} {t}\n")
}

fn action_text(a: &AbortAction) -> String {
    match *a {
        AbortAction::OutputZero => "output 0 V".to_owned(),
        AbortAction::StopAll => "#24 (stop all)".to_owned(),
        AbortAction::Hold { duration_s } => format!("hold {duration_s} s"),
        AbortAction::Retract {
            velocity_mm_s,
            if_sensors_healthy,
        } => format!(
            "retract to the start at {velocity_mm_s} mm/s{}",
            if if_sensors_healthy {
                " if the sensors are healthy"
            } else {
                ""
            }
        ),
    }
}

/// The plan as text: the limits, one block per step, the totals.
pub fn plan_text(file: &std::path::Path, procedure: &Procedure, plan: &Plan) -> String {
    let l = &plan.limits;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "procedure \"{}\" ({}): valid",
        plan.procedure,
        file.display()
    );
    if let Some(d) = &procedure.description {
        let _ = writeln!(s, "  {d}");
    }
    let samples = if l.sensor_loss_samples == 1 {
        "sample"
    } else {
        "samples"
    };
    let _ = writeln!(
        s,
        "start {:.4} mm; limits: travel {:.4}…{:.4} mm, force ≤ {} N, velocity ≤ {} mm/s, \
         acceleration ≤ {} mm/s², total time ≤ {} s, sensor loss ≤ {} {samples}",
        plan.start_mm,
        l.travel_min_mm,
        l.travel_max_mm,
        l.force_max_n,
        l.velocity_max_mm_s,
        l.acceleration_max_mm_s2,
        l.total_time_s,
        l.sensor_loss_samples,
    );
    let _ = writeln!(
        s,
        "\n {:>2}  {:<16} {:<9} {:<19} {:<19} {:<17} {:<20} {:>11} {:>12}",
        "#",
        "step",
        "kind",
        "start mm",
        "end mm",
        "distance mm",
        "duration s",
        "peak v mm/s",
        "peak a mm/s²"
    );
    for (i, step) in plan.steps.iter().enumerate() {
        let _ = writeln!(
            s,
            " {:>2}  {:<16} {:<9} {:<19} {:<19} {:<17} {:<20} {:>11.3} {:>12.2}",
            i + 1,
            step.name,
            step.kind,
            mm(step.start_mm),
            mm(step.end_mm),
            mm(step.distance_mm),
            seconds(step),
            step.peak_velocity_mm_s,
            step.peak_acceleration_mm_s2,
        );
        if step.entry_velocity_mm_s.max != 0.0 || step.entry_velocity_mm_s.min != 0.0 {
            let v = step.entry_velocity_mm_s;
            let _ = writeln!(
                s,
                "      entered at {}…{} mm/s: the previous step's velocity is blended out",
                v.min, v.max
            );
        }
        let is_approach = step.travel_limit_mm.is_some();
        for (n, t) in step.triggers.iter().enumerate() {
            s.push_str(&trigger_line(t, is_approach && n == 0));
        }
        for t in &step.aborts {
            s.push_str(&trigger_line(t, false));
        }
        if let (Some(limit), Some(timeout)) = (step.travel_limit_mm, step.timeout_s) {
            let reach = step
                .reference_at_travel_limit_s
                .map(|t| format!("; the reference reaches it at {t:.3} s"))
                .unwrap_or_default();
            let _ = writeln!(
                s,
                "      abort    no contact by the travel limit {limit:.4} mm ({:.4} mm{reach}) or by {timeout} s",
                step.distance_mm.max
            );
        }
        let w = step.travel_window_mm;
        if w.min != l.travel_min_mm || w.max != l.travel_max_mm {
            let _ = writeln!(s, "      window   {:.4}…{:.4} mm", w.min, w.max);
        }
    }
    let _ = writeln!(
        s,
        "\ntotals: worst-case duration {:.3} s of total_time_s {} s; reachable {} mm inside \
         {:.4}…{:.4} mm; peak velocity {:.3} mm/s; peak acceleration {:.2} mm/s²",
        plan.worst_case_duration_s,
        l.total_time_s,
        mm(plan.reachable_mm),
        l.travel_min_mm,
        l.travel_max_mm,
        plan.peak_velocity_mm_s,
        plan.peak_acceleration_mm_s2,
    );
    let _ = writeln!(
        s,
        "at every sample: force > {} N, position outside the window, measured velocity > {} mm/s, \
         a reading lost on more than {} {samples}, or more than {} s → abort",
        l.force_max_n, l.velocity_max_mm_s, l.sensor_loss_samples, l.total_time_s
    );
    let _ = writeln!(
        s,
        "on abort: {}",
        plan.on_abort
            .iter()
            .map(action_text)
            .collect::<Vec<_>>()
            .join(" → ")
    );
    s
}

fn rig_text(rig: &OfflineRig) -> String {
    let membrane = match rig.membrane {
        Some(m) => format!(
            "membrane at {:.3} mm, {} N/mm, {}",
            rig.start_mm + m.contact_mm,
            m.stiffness_n_per_mm,
            m.tear_force_n
                .map_or("never tears".to_owned(), |f| format!("tears at {f} N"))
        ),
        None => "no membrane".to_owned(),
    };
    format!(
        "the mock's {} plant, {membrane}; {}",
        rig.profile.name, rig.controller
    )
}

/// The offline run as text: outcome, contact, tear, and the phase table.
pub fn simulation_text(rig: &OfflineRig, run: &OfflineRun) -> String {
    let r = &run.report;
    let mut s = String::new();
    let _ = writeln!(s, "\noffline run on {}:", rig_text(rig));
    let outcome = match r.outcome {
        Outcome::Completed => "completed".to_owned(),
        Outcome::Aborted => format!(
            "ABORTED: {}",
            r.abort_reason.as_deref().unwrap_or("(no reason)")
        ),
    };
    let _ = writeln!(s, "  outcome: {outcome}");
    if let (Some(t), Some(x), Some(f)) = (
        r.contact_time_s,
        r.contact_position_mm,
        r.force_at_trigger_n,
    ) {
        let _ = writeln!(s, "  contact: {t:.3} s at {x:.4} mm, {f:.6} N");
    }
    if let Some(t) = run.torn_at_s {
        let phase = run
            .sequencer
            .timeline()
            .iter()
            .find(|p| p.start_s <= t && p.end_s.is_none_or(|e| t < e))
            .map(|p| run.sequencer.phase_name(p.phase).to_owned())
            .unwrap_or_else(|| "?".into());
        let _ = writeln!(s, "  membrane tore at {t:.4} s (in {phase})");
    }
    let _ = writeln!(s, "  peak force {:.6} N", r.peak_force_n);
    for e in &run.events {
        if let SequencerEvent::Triggered {
            step,
            trigger,
            then,
            t_s,
            force_n,
            position_mm,
            ..
        } = e
        {
            let _ = writeln!(
                s,
                "  {t_s:.3} s  {} trigger {}: {} at {position_mm:.4} mm, {force_n:.6} N",
                run.sequencer.step_name(*step),
                trigger + 1,
                then.name()
            );
        }
    }
    let _ = writeln!(
        s,
        "  {:<18} {:>8} {:>8} {:>11} {:>11}",
        "phase", "start s", "end s", "e_rms mm", "e_max mm"
    );
    for p in &r.phases {
        let opt =
            |v: Option<f64>, digits: usize| v.map_or("-".to_owned(), |v| format!("{v:.digits$}"));
        let _ = writeln!(
            s,
            "  {:<18} {:>8.3} {:>8} {:>11} {:>11}",
            p.name,
            p.start_s,
            opt(p.end_s, 3),
            opt(p.e_rms_mm, 6),
            opt(p.e_max_mm, 6)
        );
    }
    s
}
