//! One run into its run folder — what `track`, `surgery` and each experiment of `demo` do:
//! create the folder, start the recorder (so the setup's serial transcript and CAN frames are
//! recorded too), run, finish the recorder, read the trace back for the plots and the per-phase
//! figures, and write `report.md` and `report.json`. The folder is complete whether the run
//! completed, stopped on a fault, was interrupted, or could not start.

pub mod identify;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::record::messages::EventLevel;
use crate::record::trace_csv::TracePrecision;
use crate::record::{
    LiveFeed, RecordError, Recorder, RecorderConfig, RecorderStats, RunEvent, RunFolder,
    TraceColumns, read_trace,
};
use crate::record::{Provenance, UnixTime};
use crate::report::markdown::{provenance_section, run_section, surgery_section, write_markdown};
use crate::report::run_plots::write_run_plots;
use crate::report::run_report::{
    NotStartedEntry, RunEntry, RunReport, SimulatedFigures, run_entry, write_json,
};
use crate::report::surgery_figure::SurgeryMarks;
use crate::runtime::{MotionSpec, RunResult, RunSpec, RuntimeError, Wave};
use crate::sim::SimResult;
use crate::surgery::SurgeryReport;

/// What a job left behind.
#[derive(Debug)]
pub struct JobOutcome {
    pub folder: RunFolder,
    /// The run, if it started.
    pub result: Result<RunResult, RuntimeError>,
    /// What the recorder wrote.
    pub recorder: RecorderStats,
    /// The trace read back (None if it could not be read).
    pub trace: Option<TraceColumns>,
    /// The surgery report, for a surgery.
    pub surgery: Option<SurgeryReport>,
    /// The comparison with the in-process simulation, if one was given.
    pub simulated: Option<SimulatedFigures>,
    /// The run's entry of report.json.
    pub entry: RunEntry,
    /// The plots written (stems).
    pub plots: Vec<PathBuf>,
    /// The report.md section of the run.
    pub markdown: String,
    /// Problems writing the reports or plots (the run itself is unaffected).
    pub report_problems: Vec<String>,
}

impl JobOutcome {
    /// The exit status the CLI returns: 0 completed, 1 aborted or failed, 2 bad input, 3
    /// completed but the control was not well behaved (report/verdict.rs).
    pub fn exit_code(&self) -> u8 {
        if matches!(&self.result, Ok(r) if r.completed()) && self.record_lost().is_some() {
            // The motion completed (`--record-best-effort`), its record did not.
            return 1;
        }
        match &self.result {
            Ok(r) if r.completed() && r.verdict().well_behaved() => 0,
            Ok(r) if r.completed() => crate::metrics::verdict::EXIT_NOT_WELL_BEHAVED,
            Ok(_) => 1,
            Err(
                RuntimeError::BadParameter(_)
                | RuntimeError::RateTooHigh(_)
                | RuntimeError::Travel { .. }
                | RuntimeError::ProcedureTravel(_)
                | RuntimeError::Pace(_)
                | RuntimeError::Preflight(_)
                | RuntimeError::PreflightSimulation(_),
            ) => 2,
            Err(_) => 1,
        }
    }

    /// The one line for stderr when the run did not complete, or completed without its record.
    pub fn failure_line(&self) -> Option<String> {
        match &self.result {
            Ok(r) => r.abort_line().or_else(|| {
                self.record_lost()
                    .map(|what| format!("the run completed, but its record is incomplete: {what}"))
            }),
            Err(e) => Some(format!("the run could not start: {e}")),
        }
    }

    /// What of the run folder could not be written (the recorder's first error, or a report
    /// or plot), if anything.
    pub fn record_lost(&self) -> Option<String> {
        self.recorder
            .write_error
            .clone()
            .or_else(|| (!self.report_problems.is_empty()).then(|| self.report_problems.join("; ")))
    }
}

/// Compares the full stack's trace with an in-process simulation of the same run, count by
/// count and SMO value by SMO value; `shift_mm` is what to add to the simulation's positions to
/// get stage coordinates (0 for a simulation in stage coordinates, the start position for one
/// in plant coordinates).
pub fn compare_with_simulation(
    trace: &TraceColumns,
    shift_mm: f64,
    sim: &SimResult,
) -> SimulatedFigures {
    // The simulation covers the experiment (`--duration`); a track run's end (track_end.rs)
    // follows it in the trace and is not compared.
    let n = trace.len().min(sim.trace.len());
    let mut identical = trace.len() >= sim.trace.len();
    let mut max_diff: f64 = 0.0;
    for k in 0..n {
        let stack_counts = (trace.position_mm[k] * 1e4).round() as i64;
        let sim_counts = ((sim.trace[k].position_mm + shift_mm) * 1e4).round() as i64;
        if stack_counts != sim_counts || trace.smo[k] != sim.trace[k].smo {
            identical = false;
        }
        max_diff = max_diff.max((stack_counts - sim_counts).abs() as f64 * 1e-4);
    }
    let m = sim.metrics;
    SimulatedFigures {
        e_rms_mm: m.map_or(f64::NAN, |m| m.e_rms_mm),
        e_max_mm: m.map_or(f64::NAN, |m| m.e_max_mm),
        samples: m.map_or(0, |m| m.samples),
        diverged: sim.diverged(),
        identical_trace: Some(identical),
        max_position_difference_mm: Some(max_diff),
    }
}

/// Why a job did not run.
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The spec is wrong (checked before anything was created: no folder was made).
    #[error("{0}")]
    BadInput(RuntimeError),
    /// The planned run's record would not fit where it goes (checked before anything moves).
    #[error(transparent)]
    Space(#[from] crate::record::space::SpaceError),
    /// The run folder could not be made, or the recorder could not start.
    #[error(transparent)]
    Record(#[from] RecordError),
}

impl JobError {
    /// The user can mend it (the spec, the planned record's size, an existing folder); the
    /// rest is the machine (the disk, a thread).
    pub fn is_bad_input(&self) -> bool {
        match self {
            JobError::BadInput(_) | JobError::Space(_) => true,
            JobError::Record(e) => matches!(
                e,
                RecordError::FolderNotEmpty { .. } | RecordError::NotARunFolder { .. }
            ),
        }
    }
}

/// Where a job writes: the folder, whether an earlier run's folder there may be replaced, and
/// the live view, if one is on.
#[derive(Debug, Clone, Copy)]
pub struct Output<'a> {
    /// The run folder.
    pub dir: &'a Path,
    /// `--overwrite`: replace an earlier run's folder (never any other folder).
    pub overwrite: bool,
    /// `--live`: the server's feed, which the recorder publishes the run to.
    pub live: Option<&'a LiveFeed>,
}

impl<'a> Output<'a> {
    /// A new folder at `dir` (an empty or absent one).
    pub fn new(dir: &'a Path) -> Self {
        Output {
            dir,
            overwrite: false,
            live: None,
        }
    }

    /// The same, published live to `live` too (if it is `Some`).
    pub fn live(self, live: Option<&'a LiveFeed>) -> Self {
        Output { live, ..self }
    }
}

/// Runs `spec` into `out` and writes the folder's reports. The spec is checked first
/// ([`crate::runtime::setup::validate`]): bad input leaves no folder behind. `simulation`: an in-process
/// simulation of the same configuration to compare with, and the shift of its positions to
/// stage coordinates (see [`compare_with_simulation`]); `published`: the paper's
/// (e_rms, e_max) for the same cell.
pub fn run_to_folder(
    spec: &RunSpec,
    out: Output<'_>,
    title: &str,
    simulation: Option<(&SimResult, f64)>,
    published: Option<(f64, f64)>,
) -> Result<JobOutcome, JobError> {
    crate::runtime::setup::validate(spec).map_err(JobError::BadInput)?;
    crate::record::space::check(
        out.dir,
        crate::record::space::PlannedRecord::for_cycles(spec.cycles_upper_bound()),
    )?;
    let folder = RunFolder::create(out.dir, out.overwrite)?;
    let config = RecorderConfig {
        title: title.to_owned(),
        procedure: match &spec.motion {
            MotionSpec::Surgery(p) => Some(p.clone()),
            MotionSpec::Track(_) | MotionSpec::Identify(_) | MotionSpec::OpenLoop(_) => None,
        },
        live: out.live.cloned(),
        node_ids: crate::can::NodeIds::of(spec.sensors.as_deref()),
        precision: spec
            .sensors
            .as_deref()
            .map_or_else(TracePrecision::default, TracePrecision::of),
        ..RecorderConfig::new(spec.can.candump_iface(), spec.phase_names())
    };
    let (recorder, links) = Recorder::start(&folder, config)?;
    let result = crate::runtime::run(spec, &links);
    // The run's last line on `/events`: how it ended.
    let _ = links.events.try_send(match &result {
        Ok(r) => match r.abort_line() {
            Some(line) => RunEvent::line(EventLevel::Error, "abort", line),
            None => RunEvent::line(
                EventLevel::Info,
                "end",
                format!(
                    "the run completed: {}",
                    r.verdict().describe(r.metrics, r.held_fraction())
                ),
            ),
        },
        Err(e) => RunEvent::line(
            EventLevel::Error,
            "abort",
            format!("the run could not start: {e}"),
        ),
    });
    drop(links);
    let recorder_stats = recorder.finish()?;
    let mut problems = Vec::new();
    if let Some(e) = &recorder_stats.write_error {
        problems.push(format!("recording: {e}"));
    }
    let trace = match read_trace(&folder.trace()) {
        Ok(t) => Some(t),
        Err(e) => {
            problems.push(e.to_string());
            None
        }
    };
    let mut surgery = None;
    let mut simulated = None;
    let mut plots = Vec::new();
    let mut markdown = String::new();
    let entry = match &result {
        Ok(r) => {
            if let (Some(run), Some(t)) = (&r.surgery, &trace) {
                match run.sequencer.report(&t.t_s, &t.error_mm) {
                    Ok(report) => surgery = Some(report),
                    Err(e) => problems.push(format!("surgery report: {e}")),
                }
            }
            if let (Some((sim, shift_mm)), Some(t)) = (simulation, &trace) {
                simulated = Some(compare_with_simulation(t, shift_mm, sim));
            }
            if let Some(t) = trace.as_ref().filter(|t| !t.is_empty()) {
                // The last two periods of the experiment, and the end after them.
                let end_s = r.planned_cycles.saturating_sub(r.experiment_cycles) as f64 / r.rate_hz;
                let two_periods_s = match (r.wave, r.frequency_hz) {
                    (Some(Wave::Sine | Wave::Triangle), Some(f)) if f > 0.0 => {
                        Some(2.0 / f + end_s)
                    }
                    _ => None,
                };
                let marks = match &spec.motion {
                    MotionSpec::Surgery(procedure) if r.surgery.is_some() => Some(SurgeryMarks {
                        contact: surgery
                            .as_ref()
                            .and_then(|s| s.contact_time_s.zip(s.force_at_trigger_n)),
                        trigger_n: procedure.contact_threshold_n(),
                        abort_n: Some(procedure.limits.force_max_n),
                    }),
                    _ => None,
                };
                match write_run_plots(&folder, title, t, marks, two_periods_s) {
                    Ok(p) => plots = p,
                    Err(e) => problems.push(format!("plots: {e}")),
                }
            }
            markdown = run_section("##", title, r, simulated.as_ref(), &plots, ".");
            if let (Some(report), Some(run)) = (&surgery, &r.surgery) {
                let events: Vec<String> = run
                    .events
                    .iter()
                    .map(|e| run.sequencer.describe_event(e))
                    .collect();
                markdown.push_str(&surgery_section("###", report, &events));
            }
            let mut entry = run_entry(r, None, simulated.as_ref(), published);
            if let RunEntry::Ran(ran) = &mut entry {
                ran.trace_rows = Some(recorder_stats.trace_rows);
            }
            entry
        }
        Err(e) => {
            let _ = writeln!(
                markdown,
                "## {title}\n\n**The run could not start**: {e}\n\nNothing moved. The serial \
                 transcript and the CAN log of the attempt are in this folder.\n"
            );
            RunEntry::NotStarted(Box::new(NotStartedEntry {
                name: title.to_owned(),
                completed: false,
                error: e.to_string(),
                recorder_dropped: 0,
                preflight: match e {
                    RuntimeError::Preflight(report) => Some((**report).clone()),
                    _ => None,
                },
            }))
        }
    };
    if !problems.is_empty() {
        let _ = writeln!(markdown, "Report problems: {}\n", problems.join("; "));
    }
    let provenance = Provenance::of_this_process(
        recorder_stats
            .origins
            .as_ref()
            .map_or_else(|| UnixTime::from_ns(0), |o| o.serial_log_origin.clone()),
    );
    let plant_file = spec.plant.as_ref().and_then(|p| p.path.as_deref());
    let report = RunReport {
        provenance: provenance.clone(),
        time_base: recorder_stats.origins.clone(),
        plant_file: plant_file.map(|p| p.display().to_string()),
        runs: vec![entry.clone()],
        surgery: surgery.clone(),
    };
    let mut top = format!("# pum-bridge run: {title}\n\n");
    top.push_str(&provenance_section(
        &provenance,
        recorder_stats.origins.as_ref(),
        result.as_ref().ok(),
        plant_file,
    ));
    top.push_str(&markdown.replacen(&format!("## {title}\n\n"), "", 1));
    if let Err(e) = write_json(&folder.report_json(), &report) {
        problems.push(format!("report.json: {e}"));
    }
    if let Err(e) = write_markdown(&folder.report_md(), &top) {
        problems.push(format!("report.md: {e}"));
    }
    Ok(JobOutcome {
        folder,
        result,
        recorder: recorder_stats,
        trace,
        surgery,
        simulated,
        entry,
        plots,
        markdown,
        report_problems: problems,
    })
}
