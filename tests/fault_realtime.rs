//! The fault matrix in real time: `pum-bridge track --pace realtime` (the real binary, 1 kHz on
//! the wall clock) against the mock in its realtime mode in this process (tests/fault_support).
//!
//! Here the cycle a fault hits, and how long a frame takes, depend on the machine, so the cases
//! check the causal chain — the stop comes after the fault's onset, from that fault, and the
//! detecting cycle drives 0 — and print the cycles it took as figures, without asserting them.
//! The runs hold up to N missing samples in a row (`--max-consecutive-misses`): a shared 2-core
//! machine misses the 0.8 ms sample deadline now and then in bursts, which the default rule
//! (hold once) would turn into a stop before the fault.

mod fault_support;

use fault_support::{Motion, Run, Stopped, Timing, assert_stopped, fired, run};
use pum_bridge::record::SampleStatus;

const TRACK: Motion = Motion::Track { duration_s: 3.0 };
const AT_S: f64 = 1.0;

fn realtime(fault: &str, misses: u32) -> Run {
    run(
        TRACK,
        Timing::Realtime,
        &[fault],
        &["--max-consecutive-misses", &misses.to_string()],
    )
}

fn figures(run: &Run, onset: usize, what: &str) {
    let t = &run.report()["timing"];
    println!(
        "{what}: onset cycle {onset}, stop {}; SYNC→written p50/p99 {}/{} µs, samples late {} \
         missing {}; {}",
        run.report()["stop"],
        t["latency_us_p50"],
        t["latency_us_p99"],
        t["late_samples"],
        t["missing_samples"],
        fired(&run.stats)
    );
    assert_eq!(t["real_time"], true);
}

#[test]
fn late_frames_in_real_time_are_held_then_stop_the_motor_after_the_tolerated_misses() {
    // 5 ms late: far past the 0.8 ms sample deadline, on every frame from the onset on.
    let misses = 20;
    let run = realtime("delay-frames:node=encoder,by=5,at=1", misses);
    let onset = run.onset_cycle(AT_S);
    figures(&run, onset, "late encoder frames");
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "sample_lost",
            words: &["encoder node (id 1)", "21 consecutive cycles"],
            confirmed: true,
            line_alive: true,
        },
    );
    let trace = &run.folder.trace;
    // Stated: the (N + 1)-th missing sample in a row stops, on its own cycle.
    let first_miss = stop.detected - misses as usize;
    assert!(
        trace.encoder_status[first_miss..stop.detected]
            .iter()
            .all(|&s| s == SampleStatus::Held)
    );
    assert_eq!(trace.encoder_status[stop.detected], SampleStatus::Lost);
    assert_eq!(stop.zero, stop.detected);
    assert!(
        first_miss <= onset && onset <= stop.detected,
        "the misses that stopped the run are the fault's (first {first_miss}, onset {onset})"
    );
    assert!(run.report()["timing"]["encoder"]["late"].as_u64().unwrap() >= 1);
    assert_eq!(run.drive_after_run_volts(), 0.0);
}

#[test]
fn a_sensor_fault_in_real_time_stops_the_motor_on_the_cycle_that_drains_its_emcy() {
    let run = realtime("sensor-fault:node=force,at=1", 50);
    let onset = run.onset_cycle(AT_S);
    figures(&run, onset, "force sensor fault");
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "emcy",
            words: &["force node (id 2)", "EMCY 0x7300"],
            confirmed: true,
            line_alive: true,
        },
    );
    assert!(stop.detected >= onset);
    assert_eq!(stop.zero, stop.detected, "the detecting cycle drives 0");
    println!(
        "EMCY: {} cycle(s) from the onset to the zero drive (stated: ≤ 1 after it arrives)",
        stop.zero - onset
    );
    assert_eq!(run.drive_after_run_volts(), 0.0);
}

#[test]
fn a_closed_serial_line_in_real_time_stops_the_cycle_at_once() {
    let run = realtime("pty-close:at=1", 50);
    let onset = run.onset_cycle(AT_S);
    figures(&run, onset, "pty closed");
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "serial_closed",
            words: &["the serial line to the box closed"],
            confirmed: false,
            line_alive: false,
        },
    );
    assert!(stop.detected >= onset);
    assert!(stop.zero - stop.detected <= 1);
    println!(
        "pty close: {} cycle(s) from the onset to the zero drive",
        stop.zero - onset
    );
}

#[test]
fn a_stuck_encoder_in_real_time_is_stopped_by_the_stuck_rule_on_wall_clock_time() {
    // The rule counts stage time, which on the wall clock is the time between SYNCs: a real
    // freeze must still be caught (and catch-up cycles after a stall must not be: unit test in
    // src/runtime/stuck_encoder.rs).
    let run = realtime("stuck-sensor:node=encoder,at=1", 50);
    let onset = run.onset_cycle(AT_S);
    figures(&run, onset, "stuck encoder");
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "encoder_stuck",
            words: &["encoder node (id 1)", "stuck", "did not change", " ms)"],
            confirmed: true,
            line_alive: true,
        },
    );
    assert!(stop.detected >= onset);
    assert_eq!(stop.zero, stop.detected, "the detecting cycle drives 0");
    // Every reading that came after the onset is the frozen one. A cycle whose reading did not
    // come (a loaded host) is held, extrapolated from the readings before it, and is no reading.
    let trace = &run.folder.trace;
    let read: Vec<f64> = (onset..=stop.zero)
        .filter(|&k| trace.encoder_status[k] == SampleStatus::Ok)
        .map(|k| trace.position_mm[k])
        .collect();
    assert!(
        read.len() >= 3,
        "three still readings before the stop, got {read:?}"
    );
    assert!(
        read.iter().all(|&y| y == read[0]),
        "the reading stood still from the onset: {read:?}"
    );
    let x = |j: usize| run.truth_at(j).x_mm;
    println!(
        "stuck encoder in real time: {} cycle(s) from the onset to the zero drive; the slider \
         moved {:.4} mm meanwhile",
        stop.zero - onset,
        (x(stop.zero) - x(onset)).abs()
    );
    assert_eq!(run.drive_after_run_volts(), 0.0);
}
