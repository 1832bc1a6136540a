//! `identify` into its run folder: the open-loop plan run through the cycle like any run
//! ([`super::run_to_folder`]: trace.csv, can.log, serial.log, report.md, report.json), then
//! the trace read back and identified (`crate::identify`), and beside the run's files:
//! `plant.toml` (the model, in the mock's profile schema), `identify.json`, the identification
//! section of `report.md`, and the plots of Fig. 4 and Fig. 5.

use std::path::PathBuf;

use super::{JobError, JobOutcome, Output, run_to_folder};
use crate::identify::{Identification, IdentifyError, Phase, Recording, gaps, identify};
use crate::record::{SampleStatus, TraceColumns};
use crate::report::identify_plots::write_identify_plots;
use crate::report::identify_report::{
    IdentifyFailureJson, IdentifyJson, IdentifyRunJson, identify_section,
};
use crate::runtime::{MotionKind, Pace, RunResult, RunSpec};

/// The plant file's name in the run folder.
pub const PLANT_FILE: &str = "plant.toml";

/// What `identify` left behind.
#[derive(Debug)]
pub struct IdentifyOutcome {
    /// The run.
    pub job: JobOutcome,
    /// The identification, or why there is none.
    pub identification: Result<Box<Identification>, IdentifyFailure>,
    /// The files written beside the run's (plant.toml, identify.json, plots).
    pub files: Vec<PathBuf>,
}

/// Why nothing was identified.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyFailure {
    /// The run did not start or did not complete its plan (the run's own reason).
    #[error("the identification run did not complete: {0}")]
    Run(String),
    /// The trace could not be read back.
    #[error("the trace could not be read back")]
    NoTrace,
    /// The estimator refused the data.
    #[error("identification: {0}")]
    Estimator(#[from] IdentifyError),
}

impl IdentifyOutcome {
    /// 0 identified; the run's own status when it could not start (2 for bad input) or failed;
    /// 1 when it ran but nothing could be identified.
    pub fn exit_code(&self) -> u8 {
        match (&self.identification, self.job.exit_code()) {
            (Ok(_), _) => 0,
            (Err(_), 0) => 1,
            (Err(_), code) => code,
        }
    }
}

/// The recording of an identification run, from its trace read back: the phases by their
/// names (identify/plan.rs; `stopped` and `settle` count as done), the drive as applied, the
/// encoder position. A sample that did not come in time was held by the cycle (the trace shows
/// the last value and `held`): for the fit it is interpolated between its neighbours, since a
/// held value reads as a stop of the slider for one sample and a double step the next.
/// On the wall clock (`real_time`), a cycle that slipped its deadlines left a gap in real time:
/// it is filled from the SYNC stamps ([`crate::identify::gaps`]).
pub fn recording_from_trace(trace: &TraceColumns, rate_hz: f64, real_time: bool) -> Recording {
    let mut recording = Recording::with_capacity(1.0 / rate_hz, trace.len());
    let fresh = |k: usize| trace.encoder_status[k] == SampleStatus::Ok;
    for k in 0..trace.len() {
        let phase = Phase::ALL
            .iter()
            .copied()
            .find(|p| p.name() == trace.phase[k])
            .unwrap_or(Phase::Done);
        let mut y = trace.position_mm[k];
        if !fresh(k) {
            let before = (0..k).rev().find(|&j| fresh(j));
            let after = (k + 1..trace.len()).find(|&j| fresh(j));
            if let (Some(a), Some(b)) = (before, after) {
                let w = (k - a) as f64 / (b - a) as f64;
                y = trace.position_mm[a] + w * (trace.position_mm[b] - trace.position_mm[a]);
            }
        }
        recording.push(phase, trace.u_volts[k], y);
    }
    let instants_s: Option<Vec<f64>> = trace
        .sync_unix_us
        .iter()
        .map(|t| t.map(|us| us as f64 * 1e-6))
        .collect();
    match instants_s {
        Some(instants) if real_time && instants.len() == recording.len() => {
            gaps::with_real_time(&recording, &instants)
        }
        _ => recording,
    }
}

fn run_json(r: &RunResult) -> IdentifyRunJson {
    let (reversals, stops, finished) = r.open_loop.map_or((0, 0, false), |o| {
        (o.guard_reversals, o.guard_stops, o.finished)
    });
    IdentifyRunJson {
        completed: r.completed() && finished,
        cycles: r.cycles,
        start_position_mm: r.start_position_mm,
        guard_reversals: reversals,
        guard_stops: stops,
        link: r.link.to_string(),
        pace: r.pace.to_string(),
    }
}

/// Runs `spec` (an `identify` motion) into `out` and identifies the stage from it.
pub fn identify_to_folder(
    spec: &RunSpec,
    out: Output<'_>,
    title: &str,
) -> Result<IdentifyOutcome, JobError> {
    debug_assert_eq!(spec.motion.kind(), MotionKind::Identify);
    let job = run_to_folder(spec, out, title, None, None)?;
    let dir = job.folder.dir().to_owned();
    let mut files = Vec::new();
    let identified = match (&job.result, &job.trace) {
        (Err(e), _) => Err(IdentifyFailure::Run(e.to_string())),
        (Ok(r), _) if !(r.completed() && r.open_loop.is_some_and(|o| o.finished)) => {
            Err(IdentifyFailure::Run(
                r.abort_line()
                    .unwrap_or_else(|| "the plan did not finish".into()),
            ))
        }
        (Ok(_), None) => Err(IdentifyFailure::NoTrace),
        (Ok(r), Some(trace)) => {
            let recording = recording_from_trace(trace, spec.rate_hz, r.pace == Pace::Realtime);
            identify(&recording, r.start_position_mm)
                .map(|id| (Box::new(id), recording, run_json(r)))
                .map_err(IdentifyFailure::from)
        }
    };
    let mut problems = Vec::new();
    let identification = match identified {
        Ok((id, recording, run)) => {
            let plant_path = dir.join(PLANT_FILE);
            let mut plant = id.plant.clone();
            plant.name = Some(format!("identified ({})", run.link));
            match std::fs::write(&plant_path, plant.to_toml()) {
                Ok(()) => files.push(plant_path),
                Err(e) => problems.push(format!("{PLANT_FILE}: {e}")),
            }
            let json = IdentifyJson::new(&id, run, PLANT_FILE);
            let plots = match write_identify_plots(&dir, &recording, &id) {
                Ok(stems) => {
                    for stem in &stems {
                        files.push(dir.join(format!("{stem}.svg")));
                        files.push(dir.join(format!("{stem}.png")));
                    }
                    stems
                }
                Err(e) => {
                    problems.push(format!("plots: {e}"));
                    Vec::new()
                }
            };
            write_json(&dir, &json, &mut files, &mut problems);
            append_report(&dir, &identify_section(&json, &plots), &mut problems);
            Ok(id)
        }
        Err(failure) => {
            let run = job
                .result
                .as_ref()
                .ok()
                .map(run_json)
                .unwrap_or(IdentifyRunJson {
                    completed: false,
                    cycles: 0,
                    start_position_mm: f64::NAN,
                    guard_reversals: 0,
                    guard_stops: 0,
                    link: spec.link.to_string(),
                    pace: spec.pace.to_string(),
                });
            let json = IdentifyFailureJson {
                error: failure.to_string(),
                run,
            };
            write_json(&dir, &json, &mut files, &mut problems);
            append_report(
                &dir,
                &format!(
                    "## Identification\n\n**Nothing identified**: {failure}. No plant.toml was written.\n"
                ),
                &mut problems,
            );
            Err(failure)
        }
    };
    let mut job = job;
    job.report_problems.extend(problems);
    Ok(IdentifyOutcome {
        job,
        identification,
        files,
    })
}

fn write_json(
    dir: &std::path::Path,
    value: &impl serde::Serialize,
    files: &mut Vec<PathBuf>,
    problems: &mut Vec<String>,
) {
    let path = dir.join("identify.json");
    let text = serde_json::to_string_pretty(value).map(|t| t + "\n");
    match text
        .map_err(std::io::Error::other)
        .and_then(|t| std::fs::write(&path, t))
    {
        Ok(()) => files.push(path),
        Err(e) => problems.push(format!("identify.json: {e}")),
    }
}

fn append_report(dir: &std::path::Path, section: &str, problems: &mut Vec<String>) {
    use std::io::Write as _;
    let path = dir.join("report.md");
    let result = std::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .and_then(|mut f| write!(f, "\n{section}"));
    if let Err(e) = result {
        problems.push(format!("report.md: {e}"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_held_sample_is_interpolated_and_phases_are_read_by_name() {
        let trace = TraceColumns {
            cycle: (0..5).collect(),
            position_mm: vec![1.0, 1.1, 1.1, 1.3, 1.4],
            u_volts: vec![0.0, 1.0, 1.0, 1.0, 0.0],
            phase: ["settle", "estimation", "estimation", "sweep", "stopped"]
                .map(String::from)
                .to_vec(),
            encoder_status: vec![
                SampleStatus::Ok,
                SampleStatus::Ok,
                SampleStatus::Held,
                SampleStatus::Ok,
                SampleStatus::Ok,
            ],
            ..TraceColumns::default()
        };
        let r = recording_from_trace(&trace, 1000.0, true);
        assert_eq!(r.sample_period_s, 1e-3);
        assert!((r.y_mm[2] - 1.2).abs() < 1e-12, "{:?}", r.y_mm);
        assert_eq!(r.y_mm[3], 1.3);
        assert_eq!(
            r.phase,
            vec![
                Phase::Settle,
                Phase::Estimation,
                Phase::Estimation,
                Phase::Sweep,
                Phase::Done
            ]
        );
    }
}
