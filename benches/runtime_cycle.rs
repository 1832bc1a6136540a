//! The runtime's hot paths.
//!
//! - `runtime/full_stack_cycle_lockstep`: one whole cycle over the real stack — SYNC over the
//!   slcan pty, both TPDOs from the in-process mock's nodes, the sample rules, ITSMAIBC, the
//!   `SMO` handed to the writer, the link events, the record to the recorder — in free pace
//!   against the lockstep mock (which waits for each drive value): the rate a lockstep run
//!   (the demo, CI) goes at.
//! - `runtime/full_stack_cycle_lockstep_live`: the same with `--live` on (the Foxglove server
//!   running, no client connected): the recorder publishes every message; the cycle must not
//!   notice.
//! - `runtime/sample_guard_and_law`: the cycle's own computation without I/O.
//! - `record/trace_row`: the recorder's cost per cycle record (one CSV row).
//! - `record/cycle_message_mcap`: the recorder's cost per cycle record for run.mcap (the
//!   `/cycle` JSON and its MCAP record, zstd chunks included).
//!
//! `cargo bench -p pum-bridge --bench runtime_cycle -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use pum_bridge::can::{CanSpec, CycleSamples, EncoderReading, ForceReading};
use pum_bridge::control::{ClosedLoop, ControllerConfig, GainSet, LawKind};
use pum_bridge::gcs::SerialLink;
use pum_bridge::record::messages::{CycleMessage, encode};
use pum_bridge::record::run_mcap::RunMcap;
use pum_bridge::record::{
    CycleRecord, LiveServer, Recorder, RecorderConfig, RunFolder, SampleStatus, Topic,
};
use pum_bridge::reference::Sine;
use pum_bridge::runtime::realtime::RealtimeRequest;
use pum_bridge::runtime::sample_guard::SampleGuard;
use pum_bridge::runtime::setup::{connect, prepare_motion};
use pum_bridge::runtime::shutdown::finish;
use pum_bridge::runtime::{Flow, MotionSpec, PaceRequest, RunSpec, SafetyConfig, TrackSpec, Wave};
use pum_bridge::sim::Compensation;
use pum_device_mock::MockConfig;
use pum_protocols::can::{EncoderStatus, ForceStatus, SyncCounter};

fn bench_full_stack(c: &mut Criterion) {
    full_stack(c, "full_stack_cycle_lockstep", false);
    full_stack(c, "full_stack_cycle_lockstep_live", true);
}

fn full_stack(c: &mut Criterion, name: &str, live: bool) {
    let server = live.then(|| LiveServer::start("127.0.0.1:0".parse().unwrap()).expect("live"));
    let mock = pum_device_mock::start(MockConfig::default()).expect("mock");
    let spec = RunSpec {
        port: mock.serial_path().to_owned(),
        link: SerialLink::Usb,
        can: mock.can_spec().parse::<CanSpec>().unwrap(),
        sensors: None,
        rate_hz: 1000.0,
        pace: PaceRequest::Free,
        compensate: Compensation::Auto,
        force_rate: false,
        realtime: Some(RealtimeRequest::NONE),
        law: LawKind::Itsmaibc,
        gains: GainSet::Stable,
        plant: None,
        no_preflight: false,
        adaptation: pum_bridge::control::Adaptation::DeadZone,
        motion: MotionSpec::Track(TrackSpec {
            wave: Wave::Sine,
            amplitude_mm: 2.0,
            frequency_hz: 5.0,
            duration_s: 3600.0,
        }),
        safety: SafetyConfig::default(),
        naive_baseline: Duration::ZERO,
        heartbeat_wait: Duration::from_secs(1),
        guard: None,
        record_best_effort: false,
    };
    let tmp = tempfile::tempdir().unwrap();
    let folder = RunFolder::create(tmp.path(), false).unwrap();
    let (recorder, links) = Recorder::start(
        &folder,
        RecorderConfig {
            live: server.as_ref().map(LiveServer::feed),
            ..RecorderConfig::new("slcan0", vec!["track".into(), "stopped".into()])
        },
    )
    .unwrap();
    let connected = connect(&spec, &links).expect("connect");
    let (mut motion, context) = prepare_motion(&spec, connected, &links).expect("prepare");
    motion.start();
    let mut group = c.benchmark_group("runtime");
    group.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let started = Instant::now();
            for _ in 0..iters {
                assert_eq!(motion.run_next_cycle(), Flow::Continue, "the run stopped");
            }
            started.elapsed()
        })
    });
    group.finish();
    let _ = finish(motion, context, &spec);
    drop(links);
    let _ = recorder.finish();
}

fn bench_compute(c: &mut Criterion) {
    let config = ControllerConfig::new(LawKind::Itsmaibc, GainSet::Stable);
    let mut cycle = ClosedLoop::new(&config, Sine::new(2.0, 5.0).into(), 9.0).unwrap();
    let mut guard = SampleGuard::new(1, 9.0, 0.0, 6.0, 12.0);
    let counter = SyncCounter::new(7).unwrap();
    let now = Instant::now();
    let mut k = 0u64;
    c.bench_function("runtime/sample_guard_and_law", |b| {
        b.iter(|| {
            let y = 9.0 + 2.0 * (k as f64 * 0.0314).sin();
            let samples = CycleSamples {
                counter,
                encoder: Some(EncoderReading {
                    sync_counter: Some(counter),
                    position_mm: y,
                    counts: (y * 1e4) as i32,
                    status: EncoderStatus::empty(),
                    received_at: now,
                }),
                force: Some(ForceReading {
                    sync_counter: Some(counter),
                    force_n: 0.0,
                    micronewtons: 0,
                    status: ForceStatus::empty(),
                    received_at: now,
                }),
            };
            let (view, stop) = guard.take(black_box(&samples), black_box(0.02));
            let out = cycle.step(k, view.position_mm);
            k += 1;
            black_box((out.smo, stop))
        })
    });
    let record = CycleRecord {
        cycle: 12_345,
        t_s: 12.345,
        sync_counter: 106,
        reference_mm: 9.123_456_789,
        position_mm: 9.1235,
        force_n: 0.031_2,
        error_mm: 4.321e-5,
        u_volts: 1.234_567_8,
        smo: 4045,
        phase: 0,
        encoder: SampleStatus::Ok,
        force: SampleStatus::Ok,
        sync_sent_us: 12_345_010,
        samples_in_us: Some(12_345_230),
        drive_queued_us: Some(12_345_250),
        drive_written_us: Some(12_345_300),
    };
    let mut out = Vec::with_capacity(1 << 20);
    let precision = pum_bridge::record::trace_csv::TracePrecision::default();
    c.bench_function("record/trace_row", |b| {
        b.iter(|| {
            if out.len() > (1 << 19) {
                out.clear();
            }
            // As the recorder writes a row: rounded to the columns' precision, then formatted.
            let r = precision.apply(black_box(&record));
            pum_bridge::record::trace_csv::write_row(
                &mut out,
                &r,
                "track",
                Some(1_797_465_301_007_010),
                &precision,
            )
            .unwrap();
        })
    });
    let tmp = tempfile::tempdir().unwrap();
    let mut mcap = RunMcap::create(&tmp.path().join("run.mcap")).unwrap();
    let mut buf = Vec::with_capacity(1024);
    let mut k = 0u64;
    c.bench_function("record/cycle_message_mcap", |b| {
        b.iter(|| {
            let r = CycleRecord { cycle: k, ..record };
            encode(
                &mut buf,
                &CycleMessage::new(black_box(&r), "track", Some(1_797_465_301_007_010)),
            )
            .unwrap();
            mcap.write(
                Topic::Cycle,
                1_700_000_000_000_000_000 + k * 1_000_000,
                &buf,
            )
            .unwrap();
            k += 1;
            if k.is_multiple_of(200) {
                // The recorder's flush, every 200 ms at 1 kHz: ends a zstd chunk.
                mcap.flush().unwrap();
            }
        })
    });
    let _ = mcap.finish();
}

criterion_group!(benches, bench_full_stack, bench_compute);
criterion_main!(benches);
