//! The soak, the long-run benchmark (not in CI): minutes of motion at 1 kHz on the wall clock
//! against the mock in its realtime mode, started in this process on a pty and an slcan pty and
//! connected by path exactly as `demo --realtime` does; a long ITSMAIBC sine through the same
//! code as `track` ([`job::run_to_folder`]). [`run`] writes one run folder per segment (below)
//! and returns the figures ([`SoakReport`], `soak.json`):
//!
//! - missed cycles: wake-ups more than a period after their deadline (the runtime's `overruns`),
//!   and the distribution of each SYNC's lateness against its absolute deadline k·Ts, from
//!   trace.csv (`sync_sent_us − k·Ts`);
//! - latency percentiles, SYNC → drive written and SYNC → both samples, p50 … p99.99 and max,
//!   from trace.csv (every cycle, exact); the bridge-added time (both samples in → drive
//!   written) and its two parts, the law and the write;
//! - late and missing samples per node and the longest run of misses in a row;
//! - recorder drops (cycle records, CAN and serial log entries);
//! - memory ([`memory`]): the process's VmRSS on a thread of its own; start, end and max over
//!   the motion, and the least-squares slope in kB/min. The mock runs in this process too (its
//!   truth buffer is off: `truth_capacity` 0), so the figure covers bridge and mock together.
//!
//! Segments. The run keeps every safety rule of `track`, so a machine that cannot hold the
//! 1 kHz loop aborts it, as it must. The soak then records the abort and starts the next segment
//! on a fresh mock, until the motion adds up to the duration: the figures cover the whole time,
//! the aborts are listed with their reasons, and memory is measured across segments (a leak per
//! run shows as well as a leak per cycle). A machine that holds real time runs one segment.
//!
//! Why a subcommand and not a criterion bench: it is one long run of the real stack with run
//! folders, not a repeated micro-measurement; it must run from the release binary a user has,
//! with the same options as `track`; and `cargo bench` would rebuild everything in its profile.

pub mod memory;
mod soak_report;
mod trace_timing;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use pum_device_mock::{MockConfig, Mode};

pub use soak_report::{
    Aborts, BridgeAddedParts, Machine, MissedCycles, MockFigures, RecorderFigures, SampleFigures,
    SegmentEntry, SoakReport,
};
pub use trace_timing::{Percentiles, TraceTiming};

use self::memory::{MemoryFigures, MemorySampler};
use crate::can::CanSpec;
use crate::control::{Adaptation, GainSet, LawKind};
use crate::gcs::SerialLink;
use crate::job;
use crate::record::LiveFeed;
use crate::runtime::realtime::{RealtimeReport, RealtimeRequest};
use crate::runtime::{
    MotionSpec, PaceRequest, RunSpec, RunTiming, SafetyConfig, TrackSpec, Wave, interrupt,
};
use crate::sim::Compensation;

/// What a soak runs.
#[derive(Debug, Clone)]
pub struct SoakConfig {
    /// The motion, s.
    pub duration_s: f64,
    /// The sine's frequency, Hz.
    pub frequency_hz: f64,
    /// Its amplitude around the start, mm.
    pub amplitude_mm: f64,
    /// The law, its gains and ITSMAIBC's adaptation.
    pub law: LawKind,
    /// The gain set.
    pub gains: GainSet,
    /// ITSMAIBC's switching-gain adaptation.
    pub adaptation: Adaptation,
    /// How often the RSS is read.
    pub rss_interval: Duration,
    /// Missing samples in a row held per node.
    pub max_consecutive_misses: u32,
    /// The chain's realtime request (`None`: the pace's default).
    pub realtime: Option<RealtimeRequest>,
    /// The in-process mock's `SCHED_FIFO` priority (`None`: the default scheduler).
    pub mock_rt_priority: Option<i32>,
}

/// Why a soak could not go on.
#[derive(Debug, thiserror::Error)]
pub enum SoakError {
    /// The soak's folder or the memory sampler.
    #[error("{what}: {source}")]
    Io {
        /// What was being done.
        what: String,
        /// The error.
        source: std::io::Error,
    },
    /// The in-process mock did not start.
    #[error("the mock: {0}")]
    Mock(#[from] pum_device_mock::MockError),
    /// The mock's CAN spec did not parse (a bug).
    #[error("the mock's CAN: {0}")]
    Can(#[from] crate::can::CanError),
    /// A segment's run folder could not be made.
    #[error(transparent)]
    Job(#[from] job::JobError),
    /// A segment's trace did not read back.
    #[error("{0}")]
    Trace(String),
}

/// The in-process mock's `SCHED_FIFO` priority: below the bridge's chain (80, 79, 78), so that the
/// emulated hardware is not starved by the host, and never ahead of the loop it serves.
pub const MOCK_RT_PRIORITY: i32 = 70;

/// Segments that cannot even start in a row before the soak gives up (a mock that does not
/// start, a box that does not answer its setup: not a timing problem any more).
const MAX_FAILED_STARTS: usize = 3;

/// The control rate of a soak, Hz.
const RATE_HZ: f64 = 1000.0;

/// What one segment did.
#[derive(Debug)]
struct Segment {
    dir: PathBuf,
    cycles: u64,
    started_s: f64,
    completed: bool,
    stop_kind: Option<String>,
    stop_line: Option<String>,
    /// The runtime's timing figures (None if the run did not start).
    timing: Option<RunTiming>,
    log_entries_dropped: u64,
    realtime: Option<RealtimeReport>,
}

/// Runs the soak into `out` (one folder per segment), printing a line per segment; the
/// figures are read from the traces once the motion is over.
pub fn run(
    config: &SoakConfig,
    out: &Path,
    live: Option<&LiveFeed>,
) -> Result<SoakReport, SoakError> {
    let io = |what: String| move |source| SoakError::Io { what, source };
    std::fs::create_dir_all(out).map_err(io(out.display().to_string()))?;
    let period_s = 1.0 / RATE_HZ;
    let load_before = loadavg();
    let title = format!(
        "soak: {} s sine {} Hz {} mm, {} at 1 kHz realtime",
        config.duration_s, config.frequency_hz, config.amplitude_mm, config.law
    );
    println!(
        "{title}; load before: {load_before}; folder {}",
        out.display()
    );
    let soak_started = Instant::now();
    let sampler =
        MemorySampler::start(config.rss_interval).map_err(io("the memory sampler".into()))?;
    let guard = crate::runtime::output_guard::this_binary().map_err(io(
        "cannot find this binary to start the output guard from".into(),
    ))?;
    let mut segments: Vec<Segment> = Vec::new();
    let mut motion_s = 0.0;
    let mut failed_starts = 0;
    let mut mock = MockFigures {
        frames_lost: 0,
        serial_max_backlog_s: 0.0,
    };
    // Less than one cycle left is nothing to run.
    while config.duration_s - motion_s >= period_s && interrupt::interrupts() == 0 {
        let index = segments.len();
        let dir = out.join(format!("segment-{index:03}"));
        let started_s = soak_started.elapsed().as_secs_f64();
        sampler.watch(index, dir.join("trace.csv"));
        let handle = pum_device_mock::start(MockConfig {
            mode: Mode::Realtime,
            // One truth sample per SYNC would grow the process by 64 B per cycle (38 MB in ten
            // minutes): memory that is the test rig's, not the bridge's.
            truth_capacity: 0,
            rt_priority: config.mock_rt_priority,
            ..MockConfig::default()
        })?;
        let can: CanSpec = handle.can_spec().parse()?;
        let spec = RunSpec {
            port: handle.serial_path().to_owned(),
            link: SerialLink::Usb,
            can,
            sensors: None,
            rate_hz: RATE_HZ,
            pace: PaceRequest::Realtime,
            compensate: Compensation::Auto,
            force_rate: false,
            realtime: config.realtime,
            law: config.law,
            gains: config.gains,
            plant: None,
            no_preflight: false,
            adaptation: config.adaptation,
            motion: MotionSpec::Track(TrackSpec {
                wave: Wave::Sine,
                amplitude_mm: config.amplitude_mm,
                frequency_hz: config.frequency_hz,
                duration_s: config.duration_s - motion_s,
            }),
            safety: SafetyConfig {
                max_consecutive_misses: Some(config.max_consecutive_misses),
                ..SafetyConfig::default()
            },
            naive_baseline: Duration::from_secs(if index == 0 { 2 } else { 0 }),
            heartbeat_wait: Duration::from_secs(1),
            guard: Some(guard.clone()),
            record_best_effort: false,
        };
        let outcome = job::run_to_folder(
            &spec,
            job::Output::new(&dir).live(live),
            &format!("{title}, segment {index}"),
            None,
            None,
        );
        let stats = handle.shutdown();
        mock.frames_lost += stats.can_frames_lost;
        mock.serial_max_backlog_s = mock.serial_max_backlog_s.max(stats.serial_max_backlog_s);
        let outcome = outcome?;
        for p in &outcome.report_problems {
            log::warn!("{p}");
        }
        let segment = match &outcome.result {
            Ok(r) => Segment {
                dir,
                cycles: r.cycles,
                started_s,
                completed: r.completed(),
                stop_kind: r.stop.map(|s| s.reason.kind().to_owned()),
                stop_line: r.abort_line(),
                timing: Some(r.timing.clone()),
                log_entries_dropped: r.log_entries_dropped,
                realtime: Some(r.realtime.clone()),
            },
            Err(e) => Segment {
                dir,
                cycles: 0,
                started_s,
                completed: false,
                stop_kind: Some("did_not_start".into()),
                stop_line: Some(format!("the run could not start: {e}")),
                timing: None,
                log_entries_dropped: 0,
                realtime: None,
            },
        };
        drop(outcome);
        failed_starts = if segment.cycles == 0 {
            failed_starts + 1
        } else {
            0
        };
        motion_s += segment.cycles as f64 * period_s;
        println!(
            "segment {index}: {} cycles, {}; motion so far {motion_s:.1} of {} s",
            segment.cycles,
            segment.stop_line.as_deref().unwrap_or("completed"),
            config.duration_s
        );
        segments.push(segment);
        if failed_starts >= MAX_FAILED_STARTS {
            log::error!("{MAX_FAILED_STARTS} segments in a row could not start; the soak ends");
            break;
        }
    }
    let memory = sampler.finish();

    // The traces are read only now: their columns would be the soak's own memory growth.
    let mut trace = TraceTiming::default();
    let mut sync_late_over = [0usize; 3];
    for s in segments.iter().filter(|s| s.cycles > 0) {
        let t = TraceTiming::read(&s.dir.join("trace.csv"), period_s * 1e6)
            .map_err(SoakError::Trace)?;
        for (n, us) in sync_late_over.iter_mut().zip([100, 500, 1000]) {
            *n += t.sync_late_us.iter().filter(|&&v| v > us).count();
        }
        trace.extend(t);
    }
    let timings = || segments.iter().filter_map(|s| s.timing.as_ref());
    let aborted: Vec<&Segment> = segments.iter().filter(|s| !s.completed).collect();
    let mut by_kind: std::collections::BTreeMap<String, u64> = Default::default();
    for s in &aborted {
        *by_kind
            .entry(s.stop_kind.clone().unwrap_or_else(|| "unknown".into()))
            .or_default() += 1;
    }
    let mut between: Vec<f64> = aborted
        .iter()
        .filter(|s| s.cycles > 0)
        .map(|s| s.cycles as f64 * period_s)
        .collect();
    between.sort_by(f64::total_cmp);
    Ok(SoakReport {
        duration_s: config.duration_s,
        motion_s,
        wall_s: soak_started.elapsed().as_secs_f64(),
        rate_hz: RATE_HZ,
        wave: "sine",
        frequency_hz: config.frequency_hz,
        amplitude_mm: config.amplitude_mm,
        controller: config.law.name(),
        cycles: segments.iter().map(|s| s.cycles).sum(),
        completed_in_one_segment: segments.len() == 1 && segments[0].completed,
        interrupted: interrupt::interrupts() > 0,
        max_consecutive_misses_held: config.max_consecutive_misses,
        aborts: Aborts {
            count: aborted.len(),
            by_kind,
            median_motion_s_before_an_abort: between.get(between.len() / 2).copied(),
        },
        missed_cycles: MissedCycles {
            overruns: timings().map(|t| t.overruns).sum(),
            overruns_note: "wake-ups more than one period after their deadline",
            sync_late_over_100us: sync_late_over[0],
            sync_late_over_500us: sync_late_over[1],
            sync_late_over_1000us: sync_late_over[2],
            period_jitter_us_max: timings().filter_map(|t| t.period_jitter_us_max).max(),
        },
        sync_lateness_us: Percentiles::of(&mut trace.sync_late_us),
        latency_sync_to_written_us: Percentiles::of(&mut trace.latency_us),
        latency_sync_to_samples_us: Percentiles::of(&mut trace.samples_in_us),
        bridge_added_us: Percentiles::of(&mut trace.bridge_added_us),
        bridge_added_parts_us: BridgeAddedParts {
            law: Percentiles::of(&mut trace.law_us),
            write: Percentiles::of(&mut trace.write_us),
        },
        samples: SampleFigures {
            late: timings().map(|t| t.late_samples).sum(),
            missing: timings().map(|t| t.missing_samples).sum(),
            encoder_missing: timings().map(|t| t.encoder.counts.missing).sum(),
            force_missing: timings().map(|t| t.force.counts.missing).sum(),
            longest_miss_run_encoder: trace.longest_miss_run[0],
            longest_miss_run_force: trace.longest_miss_run[1],
        },
        recorder: RecorderFigures {
            cycle_records_dropped: timings().map(|t| t.recorder_dropped).sum(),
            log_entries_dropped: segments.iter().map(|s| s.log_entries_dropped).sum(),
        },
        drives_refused: timings().map(|t| t.drives_refused).sum(),
        output_queue_depth_max: timings().map(|t| t.output_queue_depth_max).max(),
        naive_sleep_jitter_us_p99: segments
            .first()
            .and_then(|s| s.timing.as_ref())
            .and_then(|t| t.naive_sleep_jitter_us_p99),
        memory: MemoryFigures::of(&memory, config.rss_interval.as_secs_f64()),
        machine: Machine {
            loadavg_before: load_before,
            loadavg_after: loadavg(),
            cpus: std::thread::available_parallelism().map_or(0, |n| n.get()),
        },
        realtime: segments.first().and_then(|s| s.realtime.clone()),
        mock,
        segments: segments
            .iter()
            .map(|s| SegmentEntry {
                folder: s.dir.display().to_string(),
                started_s: s.started_s,
                cycles: s.cycles,
                completed: s.completed,
                stop: s.stop_kind.clone(),
                stop_line: s.stop_line.clone(),
            })
            .collect(),
    })
}

/// The first stop of the soak's segments, for the one line on stderr.
pub fn first_abort(report: &SoakReport) -> Option<&SegmentEntry> {
    report.segments.iter().find(|s| !s.completed)
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.trim().to_owned())
        .unwrap_or_else(|e| format!("unreadable: {e}"))
}
