//! `surgery --check`'s output: the plan of a procedure as text, its offline run as text, and
//! both as `--json` ([`CheckReport`]).

use std::fmt::Write as _;

use crate::surgery::offline::{OfflineRig, OfflineRun};
use crate::surgery::{
    AbortAction, Interval, Outcome, Plan, Procedure, ProcedureError, SequencerEvent, StepPlan,
    Then, Trigger,
};

/// What `surgery --check --json` prints.
#[derive(serde::Serialize)]
pub struct CheckReport<'a> {
    /// The procedure file.
    pub file: String,
    /// It validated.
    pub valid: bool,
    /// Its plan (valid files).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plan: Option<&'a crate::surgery::Plan>,
    /// What is wrong with it (invalid files).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<CheckError>,
    /// The offline run (`--simulate`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub simulation: Option<SimulationReport<'a>>,
}

/// A procedure file's error: where and what.
#[derive(serde::Serialize)]
pub struct CheckError {
    pub line: Option<usize>,
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

/// The offline run of `--simulate`.
#[derive(serde::Serialize)]
pub struct SimulationReport<'a> {
    /// The plant, membrane and law, in words.
    pub rig: String,
    /// When the membrane tore, s.
    pub membrane_torn_at_s: Option<f64>,
    /// The sequencer's events.
    pub events: &'a [crate::surgery::SequencerEvent],
    /// The surgery report.
    pub surgery: &'a crate::surgery::SurgeryReport,
}

/// `--json`'s answer for an invalid file: where and what.
pub fn error_json(file: &std::path::Path, e: &ProcedureError) -> String {
    let report = CheckReport {
        file: file.display().to_string(),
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

pub fn rig_text(rig: &OfflineRig) -> String {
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
