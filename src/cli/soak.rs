//! `pum-bridge soak`: the long-run benchmark (not in CI). Ten minutes (by default) of motion at
//! 1 kHz on the wall clock against the mock in its realtime mode, started in this process on a
//! pty and an slcan pty and connected by path exactly as `demo --realtime` does; a long ITSMAIBC
//! sine through the same code as `track` ([`job::run_to_folder`]). It writes one run folder per
//! segment (below), `soak.json` beside them, and prints the figures:
//!
//! - missed cycles: wake-ups more than a period after their deadline (the runtime's `overruns`),
//!   and the distribution of each SYNC's lateness against its absolute deadline k·Ts, from
//!   trace.csv (`sync_sent_us − k·Ts`);
//! - latency percentiles, SYNC → drive written and SYNC → both samples, p50 … p99.99 and max,
//!   from trace.csv (every cycle, exact);
//! - late and missing samples per node and the longest run of misses in a row;
//! - recorder drops (cycle records, CAN and serial log entries);
//! - memory: the process's VmRSS read from `/proc/self/status` every `--rss-interval-s` on a
//!   thread of its own (never in the cycle); start, end and max over the motion, and the
//!   least-squares slope in kB/min. The mock runs in this process too (its truth buffer is off:
//!   `truth_capacity` 0), so the figure covers bridge and mock together.
//!
//! Segments. The run keeps every safety rule of `track`, so a machine that cannot hold the
//! 1 kHz loop (on the shared 2-core VM this project is built on, the whole VM stalls for 6–26 ms
//! every few seconds, and `--max-consecutive-misses` samples in a row go missing) aborts it, as
//! it must. The soak then records the abort and starts the next segment on a fresh mock, until
//! the motion adds up to `--duration`: the figures cover the whole time, the aborts are listed
//! with their reasons, and memory is measured across segments (a leak per run shows as well as
//! a leak per cycle). A machine that holds real time runs one segment.
//!
//! Why a subcommand and not a criterion bench: it is one long run of the real stack with run
//! folders, not a repeated micro-measurement; it must run from the release binary a user has,
//! with the same options as `track`; and `cargo bench` would rebuild everything in its profile.
//! `scripts/soak.sh` builds the release binary, warns when the machine is busy, and runs it.
//!
//! Exit status: 0 when one segment covered the whole soak with nothing dropped, 1 otherwise
//! (the figures are written either way), 2 for bad input.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use clap::Args;
use pum_device_mock::{MockConfig, Mode};
use serde_json::{Value, json};

use super::CliResult;
use crate::can::CanSpec;
use crate::control::{GainSet, LawKind};
use crate::gcs::SerialLink;
use crate::record::SampleStatus;
use crate::runtime::{
    MotionSpec, PaceRequest, RunSpec, SafetyConfig, TrackSpec, Wave, interrupt, job,
};
use crate::sim::Compensation;

/// Arguments of `pum-bridge soak`.
#[derive(Debug, Args)]
pub struct SoakArgs {
    /// How long the motion runs, s (the soak is 600).
    #[arg(long, default_value_t = 600.0, value_name = "S")]
    pub duration: f64,
    /// The run folder (default `runs/soak-<unix seconds>/`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// The sine's frequency, Hz.
    #[arg(long, default_value_t = 1.0, value_name = "HZ")]
    pub freq: f64,
    /// The sine's amplitude around the start (9 mm), mm.
    #[arg(long, default_value_t = 2.0, value_name = "MM")]
    pub amp: f64,
    /// The control law.
    #[arg(long, default_value = "itsmaibc", value_name = "LAW")]
    pub controller: LawKind,
    /// The gain set: `paper`, `stable` or `auto` (designed for the rate and the delay).
    #[arg(long, default_value = "stable", value_name = "paper|stable|auto")]
    pub gains: GainSet,
    /// ITSMAIBC's switching gain Υ̂: `leaky:RATE` (σ-modification, 1/s), `dead-zone` ((45) as
    /// printed: it only grows and winds up into chatter within minutes, so the pre-flight refuses
    /// a soak with it; README, "Long runs"), `bounded:MAX` or `fixed:GAIN` (mm/s²).
    #[arg(long, default_value = "leaky:1", value_name = "KIND[:VALUE]")]
    pub adaptation: crate::control::Adaptation,
    /// How often the process's RSS is read, s.
    #[arg(long, default_value_t = 1.0, value_name = "S")]
    pub rss_interval_s: f64,
    /// Missing samples in a row held per node before the run stops (why 5: README.md, `soak`).
    //
    // 5, as every realtime run (runtime::REALTIME_MISSES_HELD). Not more: the law runs blind on a held value, and a 20 s trial with 100 ran the
    // slider into the hard stop after a 50 ms stall of the machine (3 held samples already kick
    // ITSMAIBC to 10 V).
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub max_consecutive_misses: u32,
    /// The chain's real-time settings (default: SCHED_FIFO 80 down, memory locked).
    #[command(flatten)]
    pub realtime: super::realtime_args::RealtimeArgs,
    /// SCHED_FIFO priority of the mock's threads, below the bridge's chain (none with --no-rt).
    #[arg(long, default_value_t = MOCK_RT_PRIORITY, value_name = "N", value_parser = clap::value_parser!(i32).range(1..=99))]
    pub mock_rt_priority: i32,
    /// The live view: every segment, one after the other.
    #[command(flatten)]
    pub live: super::live_args::LiveArgs,
}

/// The in-process mock's `SCHED_FIFO` priority: below the bridge's chain (80, 79, 78), so that the
/// emulated hardware is not starved by the host, and never ahead of the loop it serves.
pub const MOCK_RT_PRIORITY: i32 = 70;

/// One reading of the process's memory.
#[derive(Debug, Clone, Copy, PartialEq)]
struct MemorySample {
    /// Seconds since the soak began.
    t_s: f64,
    /// VmRSS, kB.
    rss_kb: u64,
    /// VmHWM (peak RSS so far), kB.
    hwm_kb: u64,
    /// The segment running then (its index), if any.
    segment: Option<usize>,
    /// Size of that segment's trace.csv then: it grows while the motion runs.
    trace_bytes: u64,
}

/// `VmRSS` and `VmHWM` of this process, kB.
fn read_rss_kb() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|rest| rest.trim().trim_end_matches("kB").trim().parse().ok())
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// The segment whose trace the sampler watches.
type CurrentSegment = Arc<Mutex<Option<(usize, PathBuf)>>>;

/// The sampler thread: reads the RSS every `every` until told to stop.
struct MemorySampler {
    stop: Arc<AtomicBool>,
    current: CurrentSegment,
    thread: JoinHandle<Vec<MemorySample>>,
}

impl MemorySampler {
    fn start(every: Duration) -> std::io::Result<MemorySampler> {
        let stop = Arc::new(AtomicBool::new(false));
        let current: CurrentSegment = Arc::new(Mutex::new(None));
        let (flag, watched) = (stop.clone(), current.clone());
        let started = Instant::now();
        let thread = std::thread::Builder::new()
            .name("soak-rss".into())
            .spawn(move || {
                // Allocated once, here: an hour at 1 s is 3600 samples.
                let mut samples = Vec::with_capacity(4096);
                let mut next = Instant::now();
                while !flag.load(Ordering::Relaxed) {
                    if Instant::now() >= next {
                        let segment = watched.lock().map_or(None, |c| c.clone());
                        if let Some((rss_kb, hwm_kb)) = read_rss_kb() {
                            samples.push(MemorySample {
                                t_s: started.elapsed().as_secs_f64(),
                                rss_kb,
                                hwm_kb,
                                segment: segment.as_ref().map(|(i, _)| *i),
                                trace_bytes: segment
                                    .and_then(|(_, trace)| std::fs::metadata(trace).ok())
                                    .map_or(0, |m| m.len()),
                            });
                        }
                        next += every;
                    }
                    std::thread::sleep(Duration::from_millis(50));
                }
                samples
            })?;
        Ok(MemorySampler {
            stop,
            current,
            thread,
        })
    }

    /// From now on the samples belong to segment `index`, whose trace is `trace`.
    fn watch(&self, index: usize, trace: PathBuf) {
        if let Ok(mut c) = self.current.lock() {
            *c = Some((index, trace));
        }
    }

    fn finish(self) -> Vec<MemorySample> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap_or_default()
    }
}

/// The samples taken while a motion ran: its segment's trace.csv grew over the interval before
/// the sample and over the one before that (the recorder flushes every 200 ms, so it grows
/// between any two samples of a motion; the setup, the reports and the trace read back after it
/// are left out). The first sample of a motion is left out too: its interval holds the start of
/// the motion, where the realtime settings are applied, and `mlockall` makes every page the
/// process has mapped resident at once (measured: 19.4 → 57.9 MB in that one interval, thread
/// stacks and allocator arenas; flat after). That step is [`lock_step_kb`], not growth. So is
/// the last: its interval holds the end (the settle, the reports, the plots of the whole trace:
/// 59 → 127 MB in the last second of a 600 s soak).
fn motion_samples(samples: &[MemorySample]) -> Vec<MemorySample> {
    samples
        .windows(4)
        .filter(|w| {
            trace_grew(&w[0], &w[1]) && trace_grew(&w[1], &w[2]) && trace_grew(&w[2], &w[3])
        })
        .map(|w| w[2])
        .collect()
}

/// Between samples `a` and `b` the same segment's trace, already written (its header at
/// least), grew: a motion ran over that interval.
fn trace_grew(a: &MemorySample, b: &MemorySample) -> bool {
    b.segment.is_some()
        && b.segment == a.segment
        && a.trace_bytes > 0
        && b.trace_bytes > a.trace_bytes
}

/// The largest rise of the RSS over an interval in which a motion started (its trace grew
/// there and had not over the interval before), kB: under `--lock-memory` the whole mapped set
/// becomes resident there. `None` when no motion started between two samples.
fn lock_step_kb(samples: &[MemorySample]) -> Option<u64> {
    samples
        .windows(3)
        .filter(|w| {
            w[2].segment.is_some()
                && w[2].segment == w[1].segment
                && w[2].trace_bytes > w[1].trace_bytes
                && !trace_grew(&w[0], &w[1])
        })
        .map(|w| w[2].rss_kb.saturating_sub(w[1].rss_kb))
        .max()
}

/// The first stretch of the soak whose RSS growth is the bounded channels being touched the
/// first time round (their rings are allocated up front, paged in as they fill: 16 384 cycle
/// records in 16 s, 65 536 serial transcript entries in ≈ 65 s at one per cycle), s.
const WARM_UP_S: f64 = 120.0;

/// Least-squares slope of RSS over time, kB per minute.
fn slope_kb_per_min(samples: &[MemorySample]) -> Option<f64> {
    if samples.len() < 2 {
        return None;
    }
    let n = samples.len() as f64;
    let mean_t = samples.iter().map(|s| s.t_s).sum::<f64>() / n;
    let mean_r = samples.iter().map(|s| s.rss_kb as f64).sum::<f64>() / n;
    let (mut num, mut den) = (0.0, 0.0);
    for s in samples {
        num += (s.t_s - mean_t) * (s.rss_kb as f64 - mean_r);
        den += (s.t_s - mean_t).powi(2);
    }
    (den > 0.0).then(|| num / den * 60.0)
}

/// The median of the least-squares RSS slopes of the segments with at least three motion
/// samples, kB per minute: growth while running, without what a segment's setup and teardown
/// leave behind (the allocator keeps freed rings for the next run) and without the odd segment
/// in which the allocator hands memory back (measured: one segment of eight fell by 9 MB).
fn slope_within_segments_kb_per_min(samples: &[MemorySample]) -> Option<f64> {
    let mut groups: std::collections::BTreeMap<usize, Vec<MemorySample>> = Default::default();
    for s in samples {
        if let Some(seg) = s.segment {
            groups.entry(seg).or_default().push(*s);
        }
    }
    let mut slopes: Vec<f64> = groups
        .values()
        .filter(|g| g.len() >= 3)
        .filter_map(|g| slope_kb_per_min(g))
        .collect();
    slopes.sort_by(f64::total_cmp);
    let n = slopes.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(slopes[n / 2]),
        _ => Some(0.5 * (slopes[n / 2 - 1] + slopes[n / 2])),
    }
}

/// Exact percentiles of whole microseconds (sorts `values`).
fn percentiles(values: &mut [u64]) -> Value {
    if values.is_empty() {
        return json!({"count": 0});
    }
    values.sort_unstable();
    let at =
        |q: f64| values[((q * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1];
    json!({
        "count": values.len(),
        "p50_us": at(0.5),
        "p99_us": at(0.99),
        "p99_9_us": at(0.999),
        "p99_99_us": at(0.9999),
        "max_us": values[values.len() - 1],
        "mean_us": values.iter().sum::<u64>() as f64 / values.len() as f64,
    })
}

/// What the soak reads from trace.csv, per cycle.
#[derive(Debug, Default)]
struct TraceTiming {
    /// SYNC sent − its deadline k·Ts, µs.
    sync_late_us: Vec<u64>,
    /// SYNC → drive written, µs.
    latency_us: Vec<u64>,
    /// SYNC → both samples in, µs.
    samples_in_us: Vec<u64>,
    /// Both samples in → drive written: what the bridge adds, µs.
    bridge_added_us: Vec<u64>,
    /// Longest run of consecutive cycles without the node's sample (encoder, force).
    longest_miss_run: [u64; 2],
}

fn trace_timing(path: &Path, period_us: f64) -> Result<TraceTiming, String> {
    let mut reader =
        csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let header = reader.headers().map_err(|e| e.to_string())?.clone();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| format!("{}: no column {name}", path.display()))
    };
    let (cycle, sync, samples, written) = (
        col("cycle")?,
        col("sync_sent_us")?,
        col("samples_in_us")?,
        col("drive_written_us")?,
    );
    let nodes = [col("encoder_status")?, col("force_status")?];
    let mut t = TraceTiming::default();
    let mut runs = [0u64; 2];
    for row in reader.records() {
        let row = row.map_err(|e| e.to_string())?;
        let num = |c: usize| row.get(c).and_then(|v| v.parse::<u64>().ok());
        let (Some(k), Some(sync_us)) = (num(cycle), num(sync)) else {
            return Err(format!(
                "{}: a row without cycle or sync_sent_us",
                path.display()
            ));
        };
        let deadline_us = (k as f64 * period_us).round() as u64;
        t.sync_late_us.push(sync_us.saturating_sub(deadline_us));
        if let Some(w) = num(written) {
            t.latency_us.push(w.saturating_sub(sync_us));
        }
        if let Some(s) = num(samples) {
            t.samples_in_us.push(s.saturating_sub(sync_us));
            if let Some(w) = num(written) {
                t.bridge_added_us.push(w.saturating_sub(s));
            }
        }
        for (i, &c) in nodes.iter().enumerate() {
            let ok = row.get(c).and_then(SampleStatus::from_name) == Some(SampleStatus::Ok);
            runs[i] = if ok { 0 } else { runs[i] + 1 };
            t.longest_miss_run[i] = t.longest_miss_run[i].max(runs[i]);
        }
    }
    Ok(t)
}

fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.trim().to_owned())
        .unwrap_or_else(|e| format!("unreadable: {e}"))
}

fn unix_seconds() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// What one segment did.
#[derive(Debug)]
struct Segment {
    /// Its run folder.
    dir: PathBuf,
    /// Cycles run.
    cycles: u64,
    /// Seconds since the soak began when it started.
    started_s: f64,
    /// It ran its whole length.
    completed: bool,
    /// The stop's kind (`sample_lost`, ...) or the reason it could not start.
    stop_kind: Option<String>,
    /// The one line (why it stopped).
    stop_line: Option<String>,
    /// The runtime's timing figures (`RunTiming` as JSON; null if the run did not start).
    timing: Value,
    /// CAN and serial log entries the recorder dropped.
    log_entries_dropped: u64,
    /// What the realtime request got.
    realtime: Value,
}

fn sum(segments: &[Segment], field: &str) -> u64 {
    segments
        .iter()
        .filter_map(|s| s.timing[field].as_u64())
        .sum()
}

fn node_sum(segments: &[Segment], node: &str, field: &str) -> u64 {
    segments
        .iter()
        .filter_map(|s| s.timing[node][field].as_u64())
        .sum()
}

/// Segments that cannot even start in a row before the soak gives up (a mock that does not
/// start, a box that does not answer its setup: not a timing problem any more).
const MAX_FAILED_STARTS: usize = 3;

/// Runs the soak.
pub fn run(args: SoakArgs) -> CliResult {
    if !(args.duration.is_finite() && args.duration >= 1.0) {
        return Err(format!("--duration {}: expected at least 1 s", args.duration).into());
    }
    if !(args.rss_interval_s.is_finite() && (0.1..=600.0).contains(&args.rss_interval_s)) {
        return Err(format!(
            "--rss-interval-s {}: expected 0.1…600 s",
            args.rss_interval_s
        )
        .into());
    }
    if let Err(e) = interrupt::install_handler() {
        log::warn!("{e}");
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(format!("soak-{}", unix_seconds())));
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let rate_hz = 1000.0;
    let period_s = 1.0 / rate_hz;
    let load_before = loadavg();
    let title = format!(
        "soak: {} s sine {} Hz {} mm, {} at 1 kHz realtime",
        args.duration, args.freq, args.amp, args.controller
    );
    println!(
        "{title}; load before: {load_before}; folder {}",
        out.display()
    );

    let live = args.live.start()?;
    let soak_started = Instant::now();
    let sampler = MemorySampler::start(Duration::from_secs_f64(args.rss_interval_s))?;
    let mut segments: Vec<Segment> = Vec::new();
    let mut motion_s = 0.0;
    let mut failed_starts = 0;
    let mut mock_frames_lost = 0;
    let mut serial_max_backlog_s: f64 = 0.0;
    // Less than one cycle left is nothing to run.
    while args.duration - motion_s >= period_s && interrupt::interrupts() == 0 {
        let index = segments.len();
        let dir = out.join(format!("segment-{index:03}"));
        let started_s = soak_started.elapsed().as_secs_f64();
        sampler.watch(index, dir.join("trace.csv"));
        let mock = pum_device_mock::start(MockConfig {
            mode: Mode::Realtime,
            // One truth sample per SYNC would grow the process by 64 B per cycle (38 MB in ten
            // minutes): memory that is the test rig's, not the bridge's.
            truth_capacity: 0,
            rt_priority: (!args.realtime.no_rt).then_some(args.mock_rt_priority),
            ..MockConfig::default()
        })?;
        let can: CanSpec = mock.can_spec().parse()?;
        let spec = RunSpec {
            port: mock.serial_path().to_owned(),
            link: SerialLink::Usb,
            can,
            sensors: None,
            rate_hz,
            pace: PaceRequest::Realtime,
            compensate: Compensation::Auto,
            force_rate: false,
            realtime: args.realtime.request(),
            law: args.controller,
            gains: args.gains,
            plant: None,
            no_preflight: false,
            adaptation: args.adaptation,
            motion: MotionSpec::Track(TrackSpec {
                wave: Wave::Sine,
                amplitude_mm: args.amp,
                frequency_hz: args.freq,
                duration_s: args.duration - motion_s,
            }),
            safety: SafetyConfig {
                max_consecutive_misses: Some(args.max_consecutive_misses),
                ..SafetyConfig::default()
            },
            naive_baseline: Duration::from_secs(if index == 0 { 2 } else { 0 }),
            heartbeat_wait: Duration::from_secs(1),
            guard: Some(crate::runtime::output_guard::this_binary()?),
            record_best_effort: false,
        };
        let segment_title = format!("{title}, segment {index}");
        let outcome = job::run_to_folder(
            &spec,
            job::Output::new(&dir).live(live.feed()),
            &segment_title,
            None,
            None,
        );
        let stats = mock.shutdown();
        mock_frames_lost += stats.can_frames_lost;
        serial_max_backlog_s = serial_max_backlog_s.max(stats.serial_max_backlog_s);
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
                timing: serde_json::to_value(&r.timing)?,
                log_entries_dropped: outcome.entry["log_entries_dropped"].as_u64().unwrap_or(0),
                realtime: serde_json::to_value(&r.realtime)?,
            },
            Err(e) => Segment {
                dir,
                cycles: 0,
                started_s,
                completed: false,
                stop_kind: Some("did_not_start".into()),
                stop_line: Some(format!("the run could not start: {e}")),
                timing: Value::Null,
                log_entries_dropped: 0,
                realtime: Value::Null,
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
            args.duration
        );
        segments.push(segment);
        if failed_starts >= MAX_FAILED_STARTS {
            log::error!("{MAX_FAILED_STARTS} segments in a row could not start; the soak ends");
            break;
        }
    }
    let memory = sampler.finish();
    let load_after = loadavg();

    // The traces are read only now: their columns would be the soak's own memory growth.
    let mut trace = TraceTiming::default();
    let mut sync_late_over = [0usize; 3];
    for s in segments.iter().filter(|s| s.cycles > 0) {
        let t = trace_timing(&s.dir.join("trace.csv"), period_s * 1e6)?;
        for (n, us) in sync_late_over.iter_mut().zip([100, 500, 1000]) {
            *n += t.sync_late_us.iter().filter(|&&v| v > us).count();
        }
        trace.sync_late_us.extend(t.sync_late_us);
        trace.latency_us.extend(t.latency_us);
        trace.samples_in_us.extend(t.samples_in_us);
        trace.bridge_added_us.extend(t.bridge_added_us);
        for i in 0..2 {
            trace.longest_miss_run[i] = trace.longest_miss_run[i].max(t.longest_miss_run[i]);
        }
    }
    let cycles: u64 = segments.iter().map(|s| s.cycles).sum();
    let motion = motion_samples(&memory);
    let rss = |s: Option<&MemorySample>| s.map(|s| s.rss_kb);
    let slope = slope_kb_per_min(&motion);
    let settled: Vec<MemorySample> = motion
        .iter()
        .filter(|m| m.t_s >= WARM_UP_S)
        .copied()
        .collect();
    let slope_settled = slope_kb_per_min(&settled);
    let slope_within = slope_within_segments_kb_per_min(&motion);
    let recorder_dropped = sum(&segments, "recorder_dropped");
    let log_dropped: u64 = segments.iter().map(|s| s.log_entries_dropped).sum();
    let aborts: Vec<&Segment> = segments.iter().filter(|s| !s.completed).collect();
    let mut abort_kinds: std::collections::BTreeMap<&str, u64> = Default::default();
    for s in &aborts {
        *abort_kinds
            .entry(s.stop_kind.as_deref().unwrap_or("unknown"))
            .or_default() += 1;
    }
    let mut between: Vec<f64> = segments
        .iter()
        .filter(|s| !s.completed && s.cycles > 0)
        .map(|s| s.cycles as f64 * period_s)
        .collect();
    between.sort_by(f64::total_cmp);
    let median_between = between.get(between.len() / 2).copied();
    let completed = segments.len() == 1 && segments[0].completed;
    let (mut sync_late, mut latency, mut samples_in, mut bridge_added) = (
        trace.sync_late_us,
        trace.latency_us,
        trace.samples_in_us,
        trace.bridge_added_us,
    );
    let jitter_max = segments
        .iter()
        .filter_map(|s| s.timing["period_jitter_us_max"].as_u64())
        .max();
    let mut soak = json!({
        "duration_s": args.duration,
        "motion_s": motion_s,
        "wall_s": soak_started.elapsed().as_secs_f64(),
        "rate_hz": rate_hz,
        "wave": "sine",
        "frequency_hz": args.freq,
        "amplitude_mm": args.amp,
        "controller": args.controller.name(),
        "cycles": cycles,
        "completed_in_one_segment": completed,
        "interrupted": interrupt::interrupts() > 0,
        "max_consecutive_misses_held": args.max_consecutive_misses,
        "segments": segments.iter().map(|s| json!({
            "folder": s.dir.display().to_string(),
            "started_s": s.started_s,
            "cycles": s.cycles,
            "completed": s.completed,
            "stop": s.stop_kind,
            "stop_line": s.stop_line,
        })).collect::<Vec<_>>(),
        "aborts": {
            "count": aborts.len(),
            "by_kind": abort_kinds,
            "median_motion_s_before_an_abort": median_between,
        },
        "missed_cycles": {
            "overruns": sum(&segments, "overruns"),
            "overruns_note": "wake-ups more than one period after their deadline",
            "sync_late_over_100us": sync_late_over[0],
            "sync_late_over_500us": sync_late_over[1],
            "sync_late_over_1000us": sync_late_over[2],
            "period_jitter_us_max": jitter_max,
        },
        "sync_lateness_us": percentiles(&mut sync_late),
        "latency_sync_to_written_us": percentiles(&mut latency),
        "latency_sync_to_samples_us": percentiles(&mut samples_in),
        "samples": {
            "late": sum(&segments, "late_samples"),
            "missing": sum(&segments, "missing_samples"),
            "encoder_missing": node_sum(&segments, "encoder", "missing"),
            "force_missing": node_sum(&segments, "force", "missing"),
            "longest_miss_run_encoder": trace.longest_miss_run[0],
            "longest_miss_run_force": trace.longest_miss_run[1],
        },
        "recorder": {
            "cycle_records_dropped": recorder_dropped,
            "log_entries_dropped": log_dropped,
        },
        "drives_refused": sum(&segments, "drives_refused"),
        "output_queue_depth_max": segments.iter().filter_map(|s| s.timing["output_queue_depth_max"].as_u64()).max(),
        "naive_sleep_jitter_us_p99": segments.first().map(|s| s.timing["naive_sleep_jitter_us_p99"].clone()),
        "memory": {
            "note": "VmRSS of the whole process (bridge and in-process mock), sampled on its own \
                     thread; the figures cover the samples taken while a segment's trace.csv grew \
                     (the motion) after its first interval, across segments; the rise over that \
                     first interval (under --lock-memory every mapped page made resident at \
                     once) is step_at_motion_start_kb",
            "interval_s": args.rss_interval_s,
            "samples_in_motion": motion.len(),
            "start_kb": rss(motion.first()),
            "end_kb": rss(motion.last()),
            "max_kb": motion.iter().map(|s| s.rss_kb).max(),
            "hwm_kb_at_end": memory.last().map(|s| s.hwm_kb),
            "slope_kb_per_min": slope,
            "warm_up_s": WARM_UP_S,
            "slope_after_warm_up_kb_per_min": slope_settled,
            "slope_within_segments_kb_per_min": slope_within,
            "slope_within_segments_note": "the median of the segments' own slopes (segments \
                     with at least three samples in motion)",
            "start_after_warm_up_kb": rss(settled.first()),
            "samples": memory.iter().map(|s| json!([s.t_s, s.rss_kb, s.segment, s.trace_bytes])).collect::<Vec<_>>(),
        },
        "machine": {
            "loadavg_before": load_before,
            "loadavg_after": load_after,
            "cpus": std::thread::available_parallelism().map_or(0, |n| n.get()),
        },
        "realtime": segments.first().map(|s| s.realtime.clone()),
        "mock": {
            "frames_lost": mock_frames_lost,
            "serial_max_backlog_s": serial_max_backlog_s,
        },
    });
    // What the bridge adds between the last sample in and the SMO bytes out (issue: the
    // part of SYNC → written the bridge controls; the bus and the nodes set the rest).
    soak["bridge_added_us"] = percentiles(&mut bridge_added);
    soak["memory"]["step_at_motion_start_kb"] = json!(lock_step_kb(&memory));
    let path = out.join("soak.json");
    std::fs::write(&path, serde_json::to_string_pretty(&soak)? + "\n")?;

    let p = |v: &Value, k: &str| v[k].as_u64().map_or("-".to_owned(), |x| x.to_string());
    let l = &soak["latency_sync_to_written_us"];
    let s = &soak["latency_sync_to_samples_us"];
    let b = &soak["bridge_added_us"];
    let late = &soak["sync_lateness_us"];
    println!(
        "SYNC lateness p50/p99/p99.9/max {}/{}/{}/{} µs; bridge-added (last sample in → SMO \
         written) p50/p99/p99.9/max {}/{}/{}/{} µs",
        p(late, "p50_us"),
        p(late, "p99_us"),
        p(late, "p99_9_us"),
        p(late, "max_us"),
        p(b, "p50_us"),
        p(b, "p99_us"),
        p(b, "p99_9_us"),
        p(b, "max_us"),
    );
    let m = &soak["memory"];
    println!(
        "motion {motion_s:.1} s, {cycles} cycles in {} segment(s), {} abort(s) {} (median {} s \
         of motion before one); overruns {}; SYNC late > 500 µs: {}\n\
         SYNC→written p50/p99/p99.9/max {}/{}/{}/{} µs; SYNC→samples p50/p99/p99.9/max \
         {}/{}/{}/{} µs\n\
         samples late {} missing {} (longest run {} / {}); recorder dropped {recorder_dropped}, \
         log entries dropped {log_dropped}\n\
         RSS {} kB more at the start of motion, then start {} kB, end {} kB, max {} kB, slope {} kB/min over {} samples ({} kB/min after \
         the first {WARM_UP_S} s, {} kB/min within segments); load after: {load_after}",
        segments.len(),
        aborts.len(),
        soak["aborts"]["by_kind"],
        median_between.map_or("-".to_owned(), |v| format!("{v:.1}")),
        soak["missed_cycles"]["overruns"],
        sync_late_over[1],
        p(l, "p50_us"),
        p(l, "p99_us"),
        p(l, "p99_9_us"),
        p(l, "max_us"),
        p(s, "p50_us"),
        p(s, "p99_us"),
        p(s, "p99_9_us"),
        p(s, "max_us"),
        soak["samples"]["late"],
        soak["samples"]["missing"],
        trace.longest_miss_run[0],
        trace.longest_miss_run[1],
        m["step_at_motion_start_kb"],
        m["start_kb"],
        m["end_kb"],
        m["max_kb"],
        slope.map_or("-".to_owned(), |v| format!("{v:.1}")),
        motion.len(),
        slope_settled.map_or("-".to_owned(), |v| format!("{v:.1}")),
        slope_within.map_or("-".to_owned(), |v| format!("{v:.1}")),
    );
    println!("soak.json: {}", path.display());
    if let Some(s) = aborts.first() {
        eprintln!(
            "pum-bridge: the 1 kHz loop did not hold for the whole soak: {} abort(s); the first: \
             {}",
            aborts.len(),
            s.stop_line.as_deref().unwrap_or("?")
        );
    }
    let ok = completed && recorder_dropped == 0 && log_dropped == 0;
    Ok(ExitCode::from(if ok { 0 } else { 1 }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t_s: f64, rss_kb: u64, trace_bytes: u64) -> MemorySample {
        MemorySample {
            t_s,
            rss_kb,
            hwm_kb: rss_kb,
            segment: Some(0),
            trace_bytes,
        }
    }

    #[test]
    fn the_slope_of_a_linear_growth_and_of_a_flat_line() {
        let growing: Vec<_> = (0..10)
            .map(|i| sample(i as f64 * 6.0, 1000 + 10 * i, 0))
            .collect();
        // 10 kB per 6 s = 100 kB/min.
        assert!((slope_kb_per_min(&growing).unwrap() - 100.0).abs() < 1e-9);
        let flat: Vec<_> = (0..10).map(|i| sample(i as f64, 5000, 0)).collect();
        assert_eq!(slope_kb_per_min(&flat), Some(0.0));
        assert_eq!(slope_kb_per_min(&flat[..1]), None);
    }

    #[test]
    fn only_samples_taken_while_the_trace_grew_are_the_motions() {
        // The header at 1 s, the motion from 1.5 s on: the sample at 2 s covers the start (the
        // memory lock: 200 → 800 kB) and is the step, not growth; 3 s and 4 s are the motion;
        // 4.5 s covers its end, 5 s is the trace read back.
        let s = [
            sample(0.0, 100, 0),
            sample(1.0, 200, 120),
            sample(2.0, 800, 5000),
            sample(3.0, 810, 9000),
            sample(4.0, 815, 13000),
            sample(4.5, 817, 15000),
            sample(5.0, 990, 13000),
        ];
        let m = motion_samples(&s);
        assert_eq!(m.iter().map(|s| s.rss_kb).collect::<Vec<_>>(), [810, 815]);
        assert_eq!(lock_step_kb(&s), Some(600));
        // A new segment's trace starts small again: its first samples compare with nothing of
        // its own, and samples between segments belong to none.
        let seg1 = |t_s, rss_kb, trace_bytes| MemorySample {
            segment: Some(1),
            ..sample(t_s, rss_kb, trace_bytes)
        };
        let idle = MemorySample {
            segment: None,
            ..sample(8.0, 990, 0)
        };
        let s = [
            s[3],
            s[4],
            seg1(6.0, 950, 100),
            seg1(6.5, 1300, 900),
            seg1(7.0, 1310, 1900),
            seg1(7.5, 1315, 2900),
            idle,
        ];
        let m = motion_samples(&s);
        assert_eq!(m.iter().map(|s| s.rss_kb).collect::<Vec<_>>(), [1310]);
        assert_eq!(lock_step_kb(&s), Some(350));
        // No motion started between two samples: no step to tell.
        assert_eq!(lock_step_kb(&s[..2]), None);
    }

    #[test]
    fn the_slope_within_segments_ignores_the_steps_between_them() {
        let at = |seg, t_s, rss_kb| MemorySample {
            segment: Some(seg),
            ..sample(t_s, rss_kb, 0)
        };
        // Flat within each segment, 500 kB more from one to the next, and one segment where
        // the allocator gave memory back: no growth while running.
        let steps = [
            at(0, 0.0, 1000),
            at(0, 5.0, 1000),
            at(0, 9.0, 1000),
            at(1, 10.0, 1500),
            at(1, 15.0, 1500),
            at(1, 19.0, 1500),
            at(2, 20.0, 1500),
            at(2, 25.0, 1500),
            at(2, 29.0, 1500),
            at(3, 30.0, 1500),
            at(3, 35.0, 900),
            at(3, 39.0, 900),
        ];
        assert_eq!(slope_within_segments_kb_per_min(&steps), Some(0.0));
        assert!(slope_kb_per_min(&steps[..9]).unwrap() > 0.0);
        // 10 kB per 6 s in every segment: 100 kB/min.
        let growing: Vec<_> = (0..3)
            .flat_map(|seg| {
                (0..3).map(move |i| at(seg, 20.0 * seg as f64 + 6.0 * i as f64, 1000 + 10 * i))
            })
            .collect();
        assert!((slope_within_segments_kb_per_min(&growing).unwrap() - 100.0).abs() < 1e-9);
        // Segments of fewer than three samples say nothing.
        assert_eq!(slope_within_segments_kb_per_min(&steps[..2]), None);
    }

    #[test]
    fn percentiles_are_exact_ranks() {
        let mut v: Vec<u64> = (1..=10_000).rev().collect();
        let p = percentiles(&mut v);
        assert_eq!(p["p50_us"], 5000);
        assert_eq!(p["p99_us"], 9900);
        assert_eq!(p["p99_9_us"], 9990);
        assert_eq!(p["p99_99_us"], 9999);
        assert_eq!(p["max_us"], 10_000);
    }

    #[test]
    fn rss_is_read_from_proc() {
        let (rss, hwm) = read_rss_kb().expect("/proc/self/status");
        assert!(rss > 0 && hwm >= rss, "{rss} {hwm}");
    }
}
