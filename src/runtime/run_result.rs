//! What a run did: the setup it found, the figures, the stop, the shutdown — everything the
//! report is written from.

use serde::Serialize;

use super::realtime::RealtimeReport;
use super::{Pace, RunTiming, StopReason, Wave};
use crate::can::{BusInfo, BusStats, SensorRxStats};
use crate::control::{ControllerConfig, SineDrive};
use crate::gcs::{BoxInfo, DriverStats, LinkBudget, RunLinkStats, SerialLink};
use crate::metrics::{RunMetrics, Verdict};
use crate::surgery::{AbortAction, Sequencer, SequencerError, SequencerEvent};

/// Where and why the run stopped early.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopRecord {
    /// Why.
    pub reason: StopReason,
    /// The cycle that detected it.
    pub cycle: u64,
    /// Its time (s).
    pub t_s: f64,
    /// The cycle whose output was the zero drive (the motor stopped).
    pub zero_cycle: Option<u64>,
}

/// Where the stage was at the end of the run, as the encoder read it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
pub struct EndPosition {
    /// The last valid encoder reading (mm).
    pub position_mm: f64,
    /// Its cycle.
    pub cycle: u64,
    /// How many cycles after the zero drive's cycle it was read (None: no zero drive was
    /// written under the cycle's watch, e.g. the line closed).
    pub cycles_after_zero: Option<u64>,
}

/// How the delay was compensated, and why.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct CompensationReport {
    /// What was asked: `auto`, `off` or a number.
    pub requested: String,
    /// The delay the law compensates (samples).
    pub applied_samples: f64,
    /// Why that number.
    pub note: String,
}

/// The surgery part of a run, for the report.
#[derive(Debug, Clone)]
pub struct SurgeryRun {
    /// The sequencer at the end (timeline, contact, status).
    pub sequencer: Sequencer,
    /// Every event, in order (up to the buffer's capacity).
    pub events: Vec<SequencerEvent>,
    /// Events that did not fit the buffer (none expected).
    pub events_dropped: u64,
    /// The on_abort actions executed, with their time (s).
    pub actions: Vec<(f64, AbortAction)>,
    /// Why the on_abort retract was refused, if it was.
    pub retract_refused: Option<SequencerError>,
}

/// What the shutdown did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ShutdownReport {
    /// One line per step: done, or why not.
    pub steps: Vec<String>,
    /// `#24` went out.
    pub emergency_stop_written: bool,
    /// The last `ERR?` answer, if the box answered.
    pub final_error_code: Option<i32>,
}

/// How an open-loop plan (`identify`, an open-loop drive) went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct OpenLoopRun {
    /// Every step of the plan ran.
    pub finished: bool,
    /// Pulses the window guard reversed.
    pub guard_reversals: u64,
    /// Sweeps the window guard stopped at the window's edge.
    pub guard_stops: u64,
}

/// Everything a run did.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The box as found.
    pub box_info: BoxInfo,
    pub bus: BusInfo,
    /// The sensors' node ids (the abort line names a node by its id).
    pub node_ids: crate::can::NodeIds,
    /// The link to the box.
    pub link: SerialLink,
    /// Its budget at the rate.
    pub budget: LinkBudget,
    /// The rate (Hz).
    pub rate_hz: f64,
    pub pace: Pace,
    /// The law as it ran (period, ESO bandwidth, compensation).
    pub controller: ControllerConfig,
    /// The compensation and why.
    pub compensation: CompensationReport,
    /// What the pre-flight simulation predicted (None: not made).
    pub preflight: Option<super::preflight::PreflightReport>,
    /// SCHED_FIFO / mlockall / timer slack notes.
    pub realtime: RealtimeReport,
    /// The wave (None for surgery and open loop).
    pub wave: Option<Wave>,
    /// Its amplitude (mm).
    pub amplitude_mm: Option<f64>,
    /// Its frequency (Hz).
    pub frequency_hz: Option<f64>,
    /// The voltage waveform of an open-loop run (no law ran).
    pub open_loop_drive: Option<SineDrive>,
    /// Where the run started (the law's origin) (mm).
    pub start_position_mm: f64,
    /// The run's position window (mm).
    pub window_mm: (f64, f64),
    /// Cycles planned.
    pub planned_cycles: u64,
    /// The cycles of the experiment: `track`'s `--duration` (the planned cycles less the end's,
    /// track_end.rs), which the metrics cover; a surgery's planned cycles.
    pub experiment_cycles: u64,
    /// Cycles run.
    pub cycles: u64,
    /// Wall time of the motion (s).
    pub wall_time_s: f64,
    /// e_rms, e_max, saturation, chatter over the window after the first reference period.
    pub metrics: Option<RunMetrics>,
    /// Timing figures.
    pub timing: RunTiming,
    /// The stop, if the run did not complete.
    pub stop: Option<StopRecord>,
    /// The CAN transport's error text, if it failed.
    pub bus_error_detail: Option<String>,
    /// The surgery, if it was one.
    pub surgery: Option<SurgeryRun>,
    /// How the open-loop plan went (`identify`, an open-loop drive).
    pub open_loop: Option<OpenLoopRun>,
    /// What kind of motion it was.
    pub kind: super::MotionKind,
    pub shutdown: ShutdownReport,
    /// Run-link counters.
    pub link_stats: RunLinkStats,
    /// Driver counters (setup and shutdown).
    pub driver_stats: DriverStats,
    /// CAN rx counters.
    pub rx_stats: Option<SensorRxStats>,
    /// Transport counters.
    pub bus_stats: Option<BusStats>,
    /// Log entries the recorder's CAN and serial channels refused.
    pub log_entries_dropped: u64,
    /// Where the stage ended: for a completed run read after the settle (the zero drive
    /// written, its delay passed, a few samples more).
    pub end: Option<EndPosition>,
    /// Cycles that ran on a held sample (one or both samples missing).
    pub held_cycles: u64,
    /// What a panic during the run said (the cycle thread's, or an I/O thread's).
    pub panic: Option<String>,
    /// The recorder's first write error: the file and the OS error.
    pub record_error: Option<String>,
}

impl RunResult {
    /// The share of the cycles that ran on a held sample.
    pub fn held_fraction(&self) -> f64 {
        self.held_cycles as f64 / self.cycles.max(1) as f64
    }

    /// The verdict on the control (report/verdict.rs).
    pub fn verdict(&self) -> Verdict {
        let diverged = self
            .stop
            .is_some_and(|s| matches!(s.reason, StopReason::PositionOutsideLimits { .. }));
        Verdict::assess(self.metrics, diverged, self.held_fraction())
    }

    /// True when the run did everything it was asked and nothing stopped it.
    pub fn completed(&self) -> bool {
        self.stop.is_none()
    }

    /// True when the box answered `ERR?` after the shutdown's `SMO 1 0`: it executes commands,
    /// so the zero output (and `#24`) before it took effect.
    pub fn stop_confirmed(&self) -> bool {
        self.shutdown.final_error_code.is_some()
    }

    /// The one line for stderr and the reports: why the run stopped (None: completed).
    pub fn abort_line(&self) -> Option<String> {
        let stop = self.stop?;
        let surgery_reason = self.surgery.as_ref().and_then(|s| {
            s.sequencer
                .abort_reason()
                .map(|(_, r)| s.sequencer.describe(&r))
        });
        let what = match (stop.reason, surgery_reason) {
            (StopReason::ProcedureAborted, Some(text)) => format!("the procedure aborted: {text}"),
            (reason, _) => reason.describe(self.node_ids).to_string(),
        };
        let record = match stop.reason {
            StopReason::RecordWriteFailed => self.record_error.as_deref(),
            _ => None,
        };
        let detail = [
            self.bus_error_detail.as_deref(),
            self.panic.as_deref(),
            record,
        ]
        .into_iter()
        .flatten()
        .map(|d| format!(" ({d})"))
        .collect::<String>();
        let zero = match (stop.zero_cycle, self.stop_confirmed()) {
            (Some(z), true) => format!("; output 0 at cycle {z}"),
            (None, true) => String::new(),
            // A silent box or a dead line: the zero and `#24` may never have reached the motor
            // (the C-867 holds its last open-loop output), and the operator must know.
            (_, false) => "; the box did not answer after the output reset (SMO 1 0, #24): the \
                           motor may still be driven — switch the C-867 off"
                .to_owned(),
        };
        Some(format!(
            "aborted at cycle {} (t = {:.3} s): {what}{detail}{zero}",
            stop.cycle, stop.t_s
        ))
    }
}
