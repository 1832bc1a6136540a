//! Lockstep is deterministic, and the transport adds nothing.
//!
//! A harness plays the bridge: SYNC over the slcan pty, both TPDOs back, `SMO 1 n` over the GCS
//! pty from a fixed law of the received position (a P controller following a sine, through
//! stick–slip, so any difference would grow). Two fresh mocks must give the identical position
//! trace, and that trace must equal an in-process [`DrivenStage`] simulation of the same law:
//! the ptys, threads and waits of the mock change nothing, bit for bit.
//!
//! It also prints the lockstep rate of the harness (cycles per wall second).

mod common;

use std::io::Write;
use std::time::Instant;

use common::{Gcs, Slcan, mock, next_counter};
use pum_device_mock::plant::{Plant, PlantProfile};
use pum_device_mock::stage::DrivenStage;
use pum_device_mock::{MockConfig, MockStats, Mode, TruthSample};
use pum_protocols::can::NmtCommand;
use pum_protocols::gcs::drive::{smo_from_volts, volts_from_smo};
use pum_protocols::gcs::{Axis, SMO_LINE_CAPACITY, encode_smo};

const CYCLES: usize = 2500;
const PERIOD_S: f64 = 1e-3;
/// Counts of the 9.0 mm start position (0.1 µm each).
const START_COUNTS: i32 = 90_000;

/// The fixed law: P control of the encoder position to a 1 mm, 2 Hz sine around the start.
fn law(k: usize, counts: i32) -> i32 {
    let t = k as f64 * PERIOD_S;
    let reference_mm = 9.0 + 1.0 * (2.0 * std::f64::consts::PI * 2.0 * t).sin();
    let y_mm = f64::from(counts) * 1e-4;
    smo_from_volts(200.0 * (reference_mm - y_mm), 32767)
}

struct Run {
    counts: Vec<i32>,
    stats: MockStats,
    truth: Vec<TruthSample>,
    cycles_per_s: f64,
}

fn run_mock(apply_delay_samples: f64) -> Run {
    let m = mock(MockConfig {
        mode: Mode::Lockstep {
            apply_delay_samples,
        },
        ..MockConfig::default()
    });
    let mut gcs = Gcs::open(&m);
    let mut can = Slcan::open(&m);
    // The bridge's setup: servo off, output 0, then the nodes.
    gcs.ok("SVO 1 0");
    gcs.ok("SMO 1 0");
    can.open_channel();
    can.nmt(NmtCommand::Start, 0);
    let mut counts = Vec::with_capacity(CYCLES);
    let mut buf = [0u8; SMO_LINE_CAPACITY];
    let mut c = 1u8;
    let t0 = Instant::now();
    for k in 0..CYCLES {
        let (enc, _force) = can.cycle(c);
        counts.push(enc.counts);
        let line = encode_smo(Axis::ONE, law(k, enc.counts), &mut buf);
        gcs.port.write_all(line).expect("SMO write");
        c = next_counter(c);
    }
    let cycles_per_s = CYCLES as f64 / t0.elapsed().as_secs_f64();
    // ERR? after the last SMO: every drive value was executed, and none failed.
    assert_eq!(gcs.err(), 0);
    let truth = m.truth();
    Run {
        counts,
        stats: m.shutdown(),
        truth,
        cycles_per_s,
    }
}

/// The same law in-process on a DrivenStage, as the offline simulation runs it.
fn simulate(apply_delay_samples: f64) -> (Vec<i32>, Vec<f64>) {
    let mut stage = DrivenStage::new(Plant::new(PlantProfile::m663()));
    let mut counts = Vec::with_capacity(CYCLES);
    let mut volts = Vec::with_capacity(CYCLES);
    for k in 0..CYCLES {
        let t = k as f64 * PERIOD_S;
        stage.advance_to(t);
        let y = stage.plant().encoder_counts() + START_COUNTS;
        counts.push(y);
        volts.push(stage.applied_volts());
        let u = volts_from_smo(law(k, y));
        stage
            .schedule(t + apply_delay_samples * PERIOD_S, u)
            .expect("in order");
    }
    (counts, volts)
}

fn first_difference(a: &[i32], b: &[i32]) -> Option<(usize, i32, i32)> {
    a.iter()
        .zip(b)
        .enumerate()
        .find(|(_, (x, y))| x != y)
        .map(|(i, (x, y))| (i, *x, *y))
}

fn check_clean(run: &Run) {
    let s = &run.stats;
    assert_eq!(
        s.lockstep_wait_timeouts, 0,
        "a wait timed out: not deterministic"
    );
    assert_eq!(s.lockstep_streams, 1, "one stream from NMT start on");
    assert_eq!(s.syncs, CYCLES as u64);
    assert_eq!(s.command_count("SMO"), CYCLES as u64 + 1);
    assert_eq!(run.truth.len(), CYCLES);
    // Within the stream stage time is t_0 + n·period exactly.
    let t0 = run.truth[0].t_s;
    for (n, t) in run.truth.iter().enumerate() {
        assert_eq!(t.t_s, t0 + n as f64 * PERIOD_S, "n = {n}");
    }
}

#[test]
fn two_lockstep_runs_are_identical_and_equal_the_offline_simulation() {
    let (sim, sim_volts) = simulate(0.0);
    let span = sim.iter().max().unwrap() - sim.iter().min().unwrap();
    assert!(
        span > 15_000,
        "the law must move the stage (span {span} counts)"
    );
    let a = run_mock(0.0);
    let b = run_mock(0.0);
    check_clean(&a);
    check_clean(&b);
    assert_eq!(
        first_difference(&a.counts, &b.counts),
        None,
        "run a vs run b"
    );
    assert_eq!(
        first_difference(&a.counts, &sim),
        None,
        "mock vs DrivenStage"
    );
    let truth_volts: Vec<f64> = a.truth.iter().map(|t| t.applied_volts).collect();
    assert_eq!(truth_volts, sim_volts, "the drive applied at each sample");
    println!(
        "lockstep harness: {:.0} and {:.0} cycles per wall second (SYNC + 2 TPDOs + SMO over ptys)",
        a.cycles_per_s, b.cycles_per_s
    );
}

#[test]
fn a_sub_period_apply_delay_matches_the_simulation_too() {
    let (sim, _) = simulate(0.5);
    let run = run_mock(0.5);
    check_clean(&run);
    assert_eq!(
        first_difference(&run.counts, &sim),
        None,
        "mock vs DrivenStage, delay 0.5"
    );
    // And the delay matters: the trace differs from the zero-delay one.
    let (sim0, _) = simulate(0.0);
    assert!(first_difference(&run.counts, &sim0).is_some());
}
