//! `soak.json`, as types: what a soak measured, and the lines it prints.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use super::memory::{MemoryFigures, WARM_UP_S};
use super::trace_timing::Percentiles;
use crate::runtime::realtime::RealtimeReport;

/// The whole soak.json.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct SoakReport {
    /// The motion asked for, s.
    pub duration_s: f64,
    /// The motion run, s (all segments).
    pub motion_s: f64,
    /// The soak's wall time, s.
    pub wall_s: f64,
    /// The control rate, Hz.
    pub rate_hz: f64,
    /// `sine`.
    pub wave: &'static str,
    /// Hz.
    pub frequency_hz: f64,
    /// mm.
    pub amplitude_mm: f64,
    /// The law.
    pub controller: &'static str,
    /// Cycles run (all segments).
    pub cycles: u64,
    /// One segment ran the whole soak.
    pub completed_in_one_segment: bool,
    /// Ctrl-C ended it.
    pub interrupted: bool,
    /// Missing samples in a row held per node.
    pub max_consecutive_misses_held: u32,
    /// Each segment (a run folder).
    pub segments: Vec<SegmentEntry>,
    /// The segments that stopped early.
    pub aborts: Aborts,
    /// Wake-ups that came late.
    pub missed_cycles: MissedCycles,
    /// Each SYNC against its absolute deadline k·Ts.
    pub sync_lateness_us: Percentiles,
    /// SYNC → drive written.
    pub latency_sync_to_written_us: Percentiles,
    /// SYNC → both samples in.
    pub latency_sync_to_samples_us: Percentiles,
    /// Both samples in → drive written: the part of SYNC → written the bridge controls (the
    /// bus and the nodes set the rest).
    pub bridge_added_us: Percentiles,
    /// Its two parts.
    pub bridge_added_parts_us: BridgeAddedParts,
    /// Late and missing samples.
    pub samples: SampleFigures,
    /// What the recorder dropped.
    pub recorder: RecorderFigures,
    /// Drive values the writer's queue refused.
    pub drives_refused: u64,
    /// The deepest queue behind a drive value.
    pub output_queue_depth_max: Option<usize>,
    /// The naive `thread::sleep` loop's p99 jitter before the first segment, µs.
    pub naive_sleep_jitter_us_p99: Option<u64>,
    /// The process's memory.
    pub memory: MemoryFigures,
    pub machine: Machine,
    /// What the first segment's realtime request got.
    pub realtime: Option<RealtimeReport>,
    /// The in-process mock.
    pub mock: MockFigures,
}

/// One segment of soak.json.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct SegmentEntry {
    /// Its run folder.
    pub folder: String,
    /// Seconds since the soak began when it started.
    pub started_s: f64,
    /// Cycles run.
    pub cycles: u64,
    /// It ran its whole length.
    pub completed: bool,
    /// The stop's kind (`sample_lost`, …, `did_not_start`).
    pub stop: Option<String>,
    /// Why it stopped, in one line.
    pub stop_line: Option<String>,
}

/// soak.json's `aborts`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Aborts {
    /// Segments that stopped early.
    pub count: usize,
    /// How many of each stop kind.
    pub by_kind: BTreeMap<String, u64>,
    /// The median motion before an abort, s.
    pub median_motion_s_before_an_abort: Option<f64>,
}

/// soak.json's `missed_cycles`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct MissedCycles {
    /// Wake-ups more than one period after their deadline.
    pub overruns: u64,
    /// What `overruns` counts.
    pub overruns_note: &'static str,
    /// SYNCs later than 100 µs after their deadline.
    pub sync_late_over_100us: usize,
    /// … 500 µs.
    pub sync_late_over_500us: usize,
    /// … 1 ms.
    pub sync_late_over_1000us: usize,
    /// The largest period jitter of a segment, µs.
    pub period_jitter_us_max: Option<u64>,
}

/// soak.json's `bridge_added_parts_us`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct BridgeAddedParts {
    /// Both samples in → the value handed to the serial link: the safety rules, the
    /// reference, the law.
    pub law: Percentiles,
    /// Handed over → the `write` returned: with write-through the `poll` and `write`
    /// syscalls of the cycle thread itself, else the writer thread's wake-up and write.
    pub write: Percentiles,
}

/// soak.json's `samples`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct SampleFigures {
    /// Samples that came after their cycle.
    pub late: u64,
    /// Cycles that closed without a sample.
    pub missing: u64,
    /// Of those, the encoder's.
    pub encoder_missing: u64,
    /// The force sensor's.
    pub force_missing: u64,
    /// The longest run of the encoder's misses.
    pub longest_miss_run_encoder: u64,
    /// The force sensor's.
    pub longest_miss_run_force: u64,
}

/// soak.json's `recorder`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct RecorderFigures {
    pub cycle_records_dropped: u64,
    /// CAN and serial log entries dropped.
    pub log_entries_dropped: u64,
}

/// soak.json's `machine`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Machine {
    /// /proc/loadavg before.
    pub loadavg_before: String,
    /// And after.
    pub loadavg_after: String,
    /// CPUs available.
    pub cpus: usize,
}

/// soak.json's `mock`.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct MockFigures {
    /// CAN frames the mock's transport lost.
    pub frames_lost: u64,
    /// The largest backlog of its emulated serial line, s.
    pub serial_max_backlog_s: f64,
}

impl SoakReport {
    /// Everything went: one segment, nothing dropped.
    pub fn ok(&self) -> bool {
        self.completed_in_one_segment
            && self.recorder.cycle_records_dropped == 0
            && self.recorder.log_entries_dropped == 0
    }

    /// The lines the soak prints.
    pub fn summary(&self) -> String {
        let opt = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.1}"));
        let opt_u = |v: Option<u64>| v.map_or("-".to_owned(), |v| v.to_string());
        let (m, s) = (&self.memory, &self.samples);
        let mut out = String::new();
        let _ = writeln!(
            out,
            "SYNC lateness p50/p99/p99.9/max {} µs; bridge-added (last sample in → SMO written) \
             p50/p99/p99.9/max {} µs (the law {} µs, the write {} µs)",
            self.sync_lateness_us.four(),
            self.bridge_added_us.four(),
            self.bridge_added_parts_us.law.four(),
            self.bridge_added_parts_us.write.four(),
        );
        let kinds: Vec<String> = self
            .aborts
            .by_kind
            .iter()
            .map(|(k, n)| format!("{k} {n}"))
            .collect();
        let _ = writeln!(
            out,
            "motion {:.1} s, {} cycles in {} segment(s), {} abort(s) {{{}}} (median {} s of motion \
             before one); overruns {}; SYNC late > 500 µs: {}",
            self.motion_s,
            self.cycles,
            self.segments.len(),
            self.aborts.count,
            kinds.join(", "),
            opt(self.aborts.median_motion_s_before_an_abort),
            self.missed_cycles.overruns,
            self.missed_cycles.sync_late_over_500us,
        );
        let _ = writeln!(
            out,
            "SYNC→written p50/p99/p99.9/max {} µs; SYNC→samples p50/p99/p99.9/max {} µs",
            self.latency_sync_to_written_us.four(),
            self.latency_sync_to_samples_us.four(),
        );
        let _ = writeln!(
            out,
            "samples late {} missing {} (longest run {} / {}); recorder dropped {}, log entries \
             dropped {}",
            s.late,
            s.missing,
            s.longest_miss_run_encoder,
            s.longest_miss_run_force,
            self.recorder.cycle_records_dropped,
            self.recorder.log_entries_dropped,
        );
        let _ = write!(
            out,
            "RSS {} kB more at the start of motion, then start {} kB, end {} kB, max {} kB, slope \
             {} kB/min over {} samples ({} kB/min after the first {WARM_UP_S} s, {} kB/min within \
             segments); load after: {}",
            opt_u(m.step_at_motion_start_kb),
            opt_u(m.start_kb),
            opt_u(m.end_kb),
            opt_u(m.max_kb),
            opt(m.slope_kb_per_min),
            m.samples_in_motion,
            opt(m.slope_after_warm_up_kb_per_min),
            opt(m.slope_within_segments_kb_per_min),
            self.machine.loadavg_after,
        );
        out
    }
}
