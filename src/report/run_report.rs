//! `report.json` of a run folder, as types: `{"provenance", "time_base", "plant_file", "runs":
//! [...], "surgery": {...} | null}` ([`RunReport`]); `demo`'s top folder has the same `runs`
//! and its own `demo` section. The schema is `docs/schema/report.schema.json`, generated from
//! these types (`tests/report_schema.rs` checks it is current and that real output follows it).
//!
//! Each run entry carries the brief's fields (`wave`, `frequency_hz`, `amplitude_mm`,
//! `controller`, `gains`, `rate_hz`, `e_rms_mm`, `e_max_mm`, `samples`, `timing`,
//! `recorder_dropped`) and everything else that explains the run: the box and the bus as found,
//! the link budget, the compensation, the real-time settings, the stop, the shutdown.

use std::path::Path;

use schemars::JsonSchema;
use serde::Serialize;

use crate::can::{BusInfo, BusStats, SensorRxStats};
use crate::control::NominalPlant;
use crate::gcs::{BoxInfo, LinkBudget, RunLinkStats};
use crate::record::{Provenance, RecordOrigins};
use crate::runtime::preflight::PreflightReport;
use crate::runtime::realtime::RealtimeReport;
use crate::runtime::run_result::{EndPosition, OpenLoopRun, ShutdownReport};
use crate::runtime::run_settings::GainValues;
use crate::runtime::{CompensationReport, Pace, RunResult, RunTiming, StopReason};
use crate::surgery::SurgeryReport;

/// An in-process simulation of the same configuration, for the comparison columns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, JsonSchema)]
pub struct SimulatedFigures {
    /// e_rms (mm).
    pub e_rms_mm: f64,
    /// e_max (mm).
    pub e_max_mm: f64,
    /// Samples in the window.
    pub samples: usize,
    /// The simulation diverged.
    pub diverged: bool,
    /// Traces identical sample for sample (position and drive), if compared.
    pub identical_trace: Option<bool>,
    /// Largest |Δposition| between the traces (mm), if compared.
    pub max_position_difference_mm: Option<f64>,
}

/// The whole `report.json` of a run folder.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct RunReport {
    /// Who made the record, when, from what.
    pub provenance: Provenance,
    /// The Unix times that line the folder's files up (null when the recorder did not start).
    pub time_base: Option<RecordOrigins>,
    /// The `--plant` file the law was built on (null: the paper's nominal model).
    pub plant_file: Option<String>,
    /// The run (one entry; `demo`'s top report has one per experiment).
    pub runs: Vec<RunEntry>,
    /// The surgery's report, for a surgery.
    pub surgery: Option<SurgeryReport>,
}

/// `demo`'s top `report.json`: every experiment's entry, the surgery, and the demo's own
/// figures.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct DemoReport {
    /// Who made the record, when, from what.
    pub provenance: Provenance,
    /// Each experiment (named by its folder), the figures' runs, the surgery.
    pub runs: Vec<RunEntry>,
    /// The surgery's report.
    pub surgery: Option<SurgeryReport>,
    /// How the demo ran.
    pub demo: DemoFigures,
}

/// `demo`'s own figures.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct DemoFigures {
    /// `lockstep` or `realtime`.
    pub mock_mode: &'static str,
    /// The bridge's pace.
    pub pace: Pace,
    /// Each experiment's length, s.
    pub duration_s: f64,
    /// The demo's wall time, s.
    pub wall_time_s: f64,
    /// Runs made for the summary figures.
    pub figures_runs: usize,
    /// Their wall time, s.
    pub figures_runs_wall_time_s: f64,
    /// Drawing the summary figures, s.
    pub summary_figures_wall_time_s: f64,
    /// The gain set.
    pub gains: &'static str,
    /// The mock's apply delay, samples.
    pub apply_delay_samples: f64,
    /// How the experiments start.
    pub note: &'static str,
}

/// One run of `report.json`: it ran (a motion, completed or stopped), or it could not start.
#[derive(Debug, Clone, Serialize, JsonSchema)]
#[serde(untagged)]
pub enum RunEntry {
    /// The run started.
    Ran(Box<RanEntry>),
    /// It could not start: nothing moved.
    NotStarted(Box<NotStartedEntry>),
}

impl RunEntry {
    /// The entry under another name (demo's experiments are named by their folder).
    pub fn named(mut self, name: &str) -> RunEntry {
        match &mut self {
            RunEntry::Ran(r) => r.name = Some(name.to_owned()),
            RunEntry::NotStarted(n) => n.name = name.to_owned(),
        }
        self
    }

    /// The run that started, if it did.
    pub fn ran(&self) -> Option<&RanEntry> {
        match self {
            RunEntry::Ran(r) => Some(r),
            RunEntry::NotStarted(_) => None,
        }
    }
}

/// A run that could not start.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct NotStartedEntry {
    /// The run's title.
    pub name: String,
    /// Always false.
    pub completed: bool,
    /// Why it could not start.
    pub error: String,
    /// Always 0.
    pub recorder_dropped: u64,
    /// The pre-flight's prediction, when it is what refused the run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preflight: Option<PreflightReport>,
}

/// A run that started.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct RanEntry {
    /// The experiment's name (demo: its folder), null for a single run.
    pub name: Option<String>,
    /// `sine`, `triangle`, `step`, `surgery`, `identify` or `open_loop`.
    pub wave: &'static str,
    /// The wave's frequency, Hz.
    pub frequency_hz: Option<f64>,
    /// Its amplitude, mm.
    pub amplitude_mm: Option<f64>,
    /// The law: `itsmaibc`, `pid_eso`, `aibc_eso`, `pidsmc_eso`.
    pub controller: &'static str,
    /// The gain set: `paper`, `stable`, `auto`.
    pub gains: &'static str,
    /// The law, its gains and adaptation in words.
    pub controller_description: String,
    /// The gains' values.
    pub gain_values: GainValues,
    /// The nominal plant the law was built on.
    pub plant: NominalPlant,
    /// The control rate, Hz.
    pub rate_hz: f64,
    /// `realtime` or `free`.
    pub pace: Pace,
    /// RMS tracking error over the experiment, mm.
    pub e_rms_mm: Option<f64>,
    /// Largest |error| over the experiment, mm.
    pub e_max_mm: Option<f64>,
    /// Share of the experiment's samples at the ±10 V rails.
    pub saturated_fraction: Option<f64>,
    /// Mean |Δu| per sample, V.
    pub chatter_v_per_sample: Option<f64>,
    /// Samples in the metrics window.
    pub samples: usize,
    /// Where the metrics window starts, s.
    pub metrics_window_start_s: Option<f64>,
    /// The cycle's timing figures.
    pub timing: RunTiming,
    /// Cycle records the recorder dropped.
    pub recorder_dropped: u64,
    /// CAN and serial log entries the recorder dropped.
    pub log_entries_dropped: u64,
    /// The run ran its whole plan.
    pub completed: bool,
    /// Why it stopped, in one line.
    pub abort_reason: Option<String>,
    /// The stop, if it stopped early.
    pub stop: Option<StopEntry>,
    /// Whether the control was well behaved.
    pub verdict: VerdictEntry,
    /// Where the stage was at the end.
    pub end: Option<EndPosition>,
    /// Cycles run.
    pub cycles: u64,
    /// Cycles planned (experiment, end and settle).
    pub planned_cycles: u64,
    /// Of those, the experiment's.
    pub experiment_cycles: u64,
    /// The motion's wall time, s.
    pub wall_time_s: f64,
    /// The position the run started at, mm.
    pub start_position_mm: f64,
    /// The position window enforced, mm.
    pub window_mm: [f64; 2],
    /// The delay compensation.
    pub compensation: CompensationReport,
    /// The pre-flight's prediction.
    pub preflight: Option<PreflightReport>,
    /// An open-loop run's guard (identify).
    pub open_loop: Option<OpenLoopRun>,
    /// The box as found.
    #[serde(rename = "box")]
    pub box_info: BoxInfo,
    /// The bus as found.
    pub bus: BusInfo,
    /// The serial link: `usb` or `rs232:BAUD`.
    pub link: String,
    /// Its byte budget at the rate.
    pub link_budget: LinkBudget,
    /// What the realtime request got.
    pub realtime: RealtimeReport,
    /// How the motor was stopped.
    pub shutdown: ShutdownReport,
    /// The run link's counters.
    pub serial: RunLinkStats,
    /// The CAN receive thread's counters.
    pub can_rx: Option<SensorRxStats>,
    /// The CAN transport's counters.
    pub can_transport: Option<BusStats>,
    /// The in-process simulation of the same configuration, if made.
    pub simulation: Option<SimulationEntry>,
    /// The paper's figures for the same experiment, if it has them.
    pub paper: Option<PaperFigures>,
    /// An open-loop voltage sine's parameters.
    pub open_loop_drive: Option<OpenLoopDrive>,
    /// trace.csv's rows.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trace_rows: Option<u64>,
    /// The mock's ground truth (demo's surgery).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mock_truth: Option<MockTruth>,
}

/// A run's stop.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct StopEntry {
    /// Its kind (`sample_lost`, `interrupted`, …).
    pub kind: &'static str,
    /// In words.
    pub text: String,
    /// The cycle it happened in.
    pub cycle: u64,
    /// Its time, s.
    pub t_s: f64,
    /// The first cycle that wrote 0 V after it.
    pub zero_drive_cycle: Option<u64>,
    /// Cycles from the stop to that zero.
    pub cycles_to_zero_drive: Option<u64>,
}

/// A run's verdict (report/verdict.rs).
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct VerdictEntry {
    /// No flag.
    pub well_behaved: bool,
    /// The flags: `saturated`, `chatter`, `diverged`, `samples_held`.
    pub flags: Vec<&'static str>,
    /// In words.
    pub text: String,
    /// Cycles that ran on a held sample.
    pub held_cycles: u64,
}

/// The simulation beside the run.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct SimulationEntry {
    /// The simulation's figures.
    #[serde(flatten)]
    pub figures: SimulatedFigures,
    /// |measured − simulated| / simulated, e_rms.
    pub e_rms_relative_difference: Option<f64>,
    /// The same for e_max.
    pub e_max_relative_difference: Option<f64>,
}

/// The paper's figures of an experiment.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct PaperFigures {
    /// mm.
    pub e_rms_mm: f64,
    /// mm.
    pub e_max_mm: f64,
}

/// An open-loop voltage sine.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct OpenLoopDrive {
    /// V.
    pub amplitude_v: f64,
    /// Hz.
    pub frequency_hz: f64,
}

/// What the mock knew and the bridge measured.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct MockTruth {
    /// When the true force crossed 0.03 N, s after the first truth sample.
    pub force_crossed_0_03_n_at_s: Option<f64>,
}

/// One run's entry of `report.json`. `folder` is the run's folder relative to the report.
pub fn run_entry(
    result: &RunResult,
    folder: Option<&str>,
    simulated: Option<&SimulatedFigures>,
    published: Option<(f64, f64)>,
) -> RunEntry {
    let m = result.metrics;
    let stop = result.stop.map(|s| StopEntry {
        kind: s.reason.kind(),
        text: s.reason.describe(result.node_ids).to_string(),
        cycle: s.cycle,
        t_s: s.t_s,
        zero_drive_cycle: s.zero_cycle,
        cycles_to_zero_drive: s.zero_cycle.map(|z| z.saturating_sub(s.cycle)),
    });
    let wave = match (result.wave, result.kind) {
        (Some(w), _) => w.name(),
        (None, crate::runtime::MotionKind::Identify) => "identify",
        (None, crate::runtime::MotionKind::OpenLoop) => "open_loop",
        (None, _) => "surgery",
    };
    let simulation = simulated.map(|s| SimulationEntry {
        figures: *s,
        e_rms_relative_difference: m.map(|m| relative(m.e_rms_mm, s.e_rms_mm)),
        e_max_relative_difference: m.map(|m| relative(m.e_max_mm, s.e_max_mm)),
    });
    let verdict = result.verdict();
    RunEntry::Ran(Box::new(RanEntry {
        name: folder.map(str::to_owned),
        wave,
        frequency_hz: result.frequency_hz,
        amplitude_mm: result.amplitude_mm,
        controller: result.controller.law.name(),
        gains: result.controller.gains.name(),
        controller_description: result.controller.to_string(),
        gain_values: GainValues::of(&result.controller),
        plant: result.controller.plant,
        rate_hz: result.rate_hz,
        pace: result.pace,
        e_rms_mm: m.map(|m| m.e_rms_mm),
        e_max_mm: m.map(|m| m.e_max_mm),
        saturated_fraction: m.map(|m| m.saturated_fraction),
        chatter_v_per_sample: m.map(|m| m.chatter_v_per_sample),
        samples: m.map_or(0, |m| m.samples),
        metrics_window_start_s: m.map(|m| m.window_start_s),
        timing: result.timing.clone(),
        recorder_dropped: result.timing.recorder_dropped,
        log_entries_dropped: result.log_entries_dropped,
        completed: result.completed(),
        abort_reason: result.abort_line(),
        stop,
        verdict: VerdictEntry {
            well_behaved: verdict.well_behaved(),
            flags: verdict.names(),
            text: verdict.describe(result.metrics, result.held_fraction()),
            held_cycles: result.held_cycles,
        },
        end: result.end,
        cycles: result.cycles,
        planned_cycles: result.planned_cycles,
        experiment_cycles: result.experiment_cycles,
        wall_time_s: result.wall_time_s,
        start_position_mm: result.start_position_mm,
        window_mm: [result.window_mm.0, result.window_mm.1],
        compensation: result.compensation.clone(),
        preflight: result.preflight.clone(),
        open_loop: result.open_loop,
        box_info: result.box_info.clone(),
        bus: result.bus.clone(),
        link: result.link.to_string(),
        link_budget: result.budget.clone(),
        realtime: result.realtime.clone(),
        shutdown: result.shutdown.clone(),
        serial: result.link_stats,
        can_rx: result.rx_stats,
        can_transport: result.bus_stats,
        simulation,
        paper: published.map(|(e_rms_mm, e_max_mm)| PaperFigures { e_rms_mm, e_max_mm }),
        open_loop_drive: result.open_loop_drive.map(|d| OpenLoopDrive {
            amplitude_v: d.amplitude_v,
            frequency_hz: d.frequency_hz,
        }),
        trace_rows: None,
        mock_truth: None,
    }))
}

/// |a − b| / |b| (0 when both are 0).
pub fn relative(a: f64, b: f64) -> f64 {
    if a == b { 0.0 } else { (a - b).abs() / b.abs() }
}

/// Writes `value` to `path`, pretty-printed.
pub fn write_json(path: &Path, value: &impl Serialize) -> std::io::Result<()> {
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    crate::record::atomic_file::write_atomically(path, (text + "\n").as_bytes())
}

/// True when the run stopped because of Ctrl-C.
pub fn interrupted(result: &RunResult) -> bool {
    result
        .stop
        .is_some_and(|s| s.reason == StopReason::Interrupted)
}
