//! The fault matrix, CAN side: each sensor fault the mock can inject, on a `pum-bridge track`
//! run (the real binary; ±2 mm 5 Hz sine, ITSMAIBC) against the lockstep mock in this process,
//! free pace, so the fault hits the same cycle every run. Each case states its expected
//! reaction and the cycles it may take (src/runtime/stop_reason.rs), and checks them against the
//! mock's ground truth and the run folder (tests/fault_support).
//!
//! Where a fault must not stop the run — one missing or late sample is held once (DESIGN.md
//! "A sample that does not arrive holds the last value once; repeated loss stops the motor"),
//! and a force below the sensor's range, which `track` does not limit — the run completes and
//! the report counts the event.

mod fault_support;

use fault_support::{
    Motion, Run, Stopped, Timing, assert_completed, assert_stopped, counts, fired, run,
    stuck_rule_cycle,
};
use pum_bridge::record::SampleStatus;
use pum_protocols::gcs::drive::volts_from_smo;

const TRACK: Motion = Motion::Track { duration_s: 3.0 };
/// Every fault starts 1 s of stage time after the first SYNC: mid-run, the sine at full speed.
const AT_S: f64 = 1.0;

/// A fault starting at [`AT_S`], in the `--fault` syntax.
fn at(fault: &str) -> String {
    let sep = if fault.contains(':') { ',' } else { ':' };
    format!("{fault}{sep}at={AT_S}")
}

fn track(faults: &[String], extra: &[&str]) -> Run {
    let faults: Vec<&str> = faults.iter().map(String::as_str).collect();
    run(TRACK, Timing::Lockstep, &faults, extra)
}

/// The run's stderr line, cycles and figures, for the test log.
fn report_line(run: &Run, onset: usize) {
    let stop = &run.report()["stop"];
    println!(
        "fault onset at cycle {onset}; stop {}; faults fired: {}",
        stop,
        fired(&run.stats)
    );
}

#[test]
fn one_lost_encoder_frame_is_held_once_and_the_run_completes() {
    // Half a period of stage time: exactly the TPDO answering the SYNC at 1 s is dropped.
    let run = track(&[at("drop-frames:node=encoder") + ",for=0.0005"], &[]);
    assert_completed(&run);
    let k = run.onset_cycle(AT_S);
    let trace = &run.folder.trace;
    assert_eq!(trace.encoder_status[k], SampleStatus::Held, "cycle {k}");
    // Held: the last position moved on by the last slope (sample_guard.rs), not the stale one
    // (the trace rounds to 0.1 µm: three rounded values).
    let p = &trace.position_mm;
    let extrapolated = 2.0 * p[k - 1] - p[k - 2];
    assert!(
        (p[k] - extrapolated).abs() < 1.6e-4,
        "held {} mm, extrapolated {extrapolated} mm",
        p[k]
    );
    assert_ne!(p[k], p[k - 1], "the stage was moving");
    assert!(
        trace
            .encoder_status
            .iter()
            .filter(|&&s| s != SampleStatus::Ok)
            .count()
            == 1,
        "only cycle {k} misses its encoder sample"
    );
    let timing = &run.report()["timing"];
    assert_eq!(timing["missing_samples"], 1, "the report counts it");
    assert_eq!(timing["encoder"]["missing"], 1);
    assert_eq!(timing["late_samples"], 0);
    assert_eq!(
        run.stats.encoder_tpdos + 1,
        run.stats.syncs,
        "one TPDO dropped"
    );
    run.assert_plant_followed_the_drive(0..trace.len());
}

#[test]
fn one_late_encoder_frame_is_held_once_counted_late_and_the_run_completes() {
    // 50 ms (wall) is past the 20 ms a free-pace cycle waits for the second sample.
    let run = track(
        &[at("delay-frames:node=encoder,by=50") + ",for=0.0005"],
        &[],
    );
    assert_completed(&run);
    let k = run.onset_cycle(AT_S);
    let trace = &run.folder.trace;
    assert_eq!(trace.encoder_status[k], SampleStatus::Held, "cycle {k}");
    assert_eq!(
        trace.encoder_status[k + 1],
        SampleStatus::Ok,
        "the next sample is on time"
    );
    let timing = &run.report()["timing"];
    assert_eq!(timing["encoder"]["late"], 1, "the late frame is counted");
    assert_eq!(
        timing["encoder"]["missing"], 1,
        "its cycle closed without it"
    );
    assert_eq!(timing["late_samples"], 1);
    // The stage stands at the fault's instant while the cycle waits 20 ms for the late frame:
    // a heartbeat sent then is delayed too (harmless: 300 ms without one loses a node).
    assert!((1..=2).contains(&run.stats.frames_delayed_by_fault));
    run.assert_plant_followed_the_drive(0..trace.len());
}

#[test]
fn force_frames_lost_from_then_on_stop_the_motor_one_cycle_after_the_first_miss() {
    let run = track(&[at("drop-frames:node=force")], &[]);
    let k = run.onset_cycle(AT_S);
    report_line(&run, k);
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "sample_lost",
            words: &["force node (id 2)", "no sample", "2 consecutive cycles"],
            confirmed: true,
            line_alive: true,
        },
    );
    let trace = &run.folder.trace;
    assert_eq!(trace.force_status[k], SampleStatus::Held);
    assert_eq!(trace.force_status[k + 1], SampleStatus::Lost);
    // Stated: the second miss in a row stops, on its own cycle.
    assert_eq!((stop.detected, stop.zero), (k + 1, k + 1));
    // The held cycle still drove (the law ran on the held value), the lost one drove 0.
    assert_ne!(trace.smo[k], 0);
    run.assert_plant_followed_the_drive(0..trace.len());
    assert_eq!(
        run.drive_after_run_volts(),
        0.0,
        "the plant is at 0 V after the run"
    );
}

#[test]
fn encoder_frames_late_from_then_on_stop_the_motor_one_cycle_after_the_first_miss() {
    let run = track(&[at("delay-frames:node=encoder,by=50")], &[]);
    let k = run.onset_cycle(AT_S);
    report_line(&run, k);
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "sample_lost",
            words: &["encoder node (id 1)", "no sample", "2 consecutive cycles"],
            confirmed: true,
            line_alive: true,
        },
    );
    assert_eq!((stop.detected, stop.zero), (k + 1, k + 1));
    run.assert_plant_followed_the_drive(0..run.folder.trace.len());
    assert_eq!(run.drive_after_run_volts(), 0.0);
}

#[test]
fn with_three_misses_tolerated_lost_frames_stop_the_motor_on_the_fourth() {
    let run = track(
        &[at("drop-frames:node=encoder")],
        &["--max-consecutive-misses", "3"],
    );
    let k = run.onset_cycle(AT_S);
    report_line(&run, k);
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "sample_lost",
            words: &["encoder node (id 1)", "4 consecutive cycles"],
            confirmed: true,
            line_alive: true,
        },
    );
    let trace = &run.folder.trace;
    assert_eq!(trace.encoder_status[k..k + 3], [SampleStatus::Held; 3]);
    assert_eq!((stop.detected, stop.zero), (k + 3, k + 3));
    run.assert_plant_followed_the_drive(0..trace.len());
}

#[test]
fn a_stuck_encoder_stops_the_motor_on_the_third_still_cycle_under_a_hard_drive() {
    let run = track(&[at("stuck-sensor:node=encoder")], &[]);
    let k = run.onset_cycle(AT_S);
    report_line(&run, k);
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "encoder_stuck",
            words: &["encoder node (id 1)", "stuck", "did not change"],
            confirmed: true,
            line_alive: true,
        },
    );
    let trace = &run.folder.trace;
    // The reading froze at cycle k; the truth moved on.
    assert!((k..trace.len()).all(|j| counts(&run, j) == counts(&run, k)));
    let x = |j: usize| run.truth_at(j).x_mm;
    let travel_mm = (x(stop.zero) - x(k)).abs();
    println!(
        "stuck at cycle {k}; drive from cycle {k}: {:?} V; stop at {}; the slider moved \
         {travel_mm:.4} mm meanwhile (without the rule it ran 9 mm into the limit switch)",
        &trace.u_volts[k..=stop.zero],
        stop.zero
    );
    assert!(
        travel_mm > 1e-4,
        "the slider really moved while the reading stood still"
    );
    assert_eq!(
        stop.zero,
        stuck_rule_cycle(&run, k),
        "the stated rule, exactly"
    );
    assert_eq!(stop.detected, stop.zero);
    assert_eq!(
        run.stats.limit_switch_cuts, 0,
        "stopped long before the limit switch"
    );
    assert!(travel_mm < 0.3, "{travel_mm} mm before the stop");
    run.assert_plant_followed_the_drive(0..trace.len());
    assert_eq!(run.drive_after_run_volts(), 0.0);
}

#[test]
fn a_sensor_fault_with_its_emcy_stops_the_motor_on_the_same_cycle() {
    let run = track(&[at("sensor-fault:node=force")], &[]);
    let k = run.onset_cycle(AT_S);
    report_line(&run, k);
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "emcy",
            words: &["force node (id 2)", "EMCY 0x7300", "sensor error"],
            confirmed: true,
            line_alive: true,
        },
    );
    assert_eq!((stop.detected, stop.zero), (k, k));
    assert!(run.stats.emcys >= 1);
    assert!(
        run.folder
            .serial_log
            .lines()
            .rev()
            .any(|l| l.contains("SMO 1 0")),
        "the shutdown's output reset"
    );
    let can = std::fs::read_to_string(run.folder.dir.join("can.log")).unwrap();
    assert!(
        can.lines().any(|l| l.contains(" 082#0073")),
        "the EMCY (0x7300, little-endian) in can.log"
    );
    run.assert_plant_followed_the_drive(0..run.folder.trace.len());
    assert_eq!(run.drive_after_run_volts(), 0.0);
}

#[test]
fn a_sensor_fault_bit_without_its_emcy_stops_the_motor_on_the_same_cycle() {
    // The node's next frame after the fault starts is its EMCY: drop exactly that one, so only
    // the TPDO's status bit 0 tells.
    let run = track(
        &[
            at("sensor-fault:node=encoder"),
            at("drop-frames:node=encoder") + ",count=1",
        ],
        &[],
    );
    let k = run.onset_cycle(AT_S);
    report_line(&run, k);
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "sensor_fault_flag",
            words: &["encoder node (id 1)", "sensor fault (status bit 0)"],
            confirmed: true,
            line_alive: true,
        },
    );
    assert_eq!(run.stats.emcys, 0, "the EMCY was dropped");
    assert_eq!(run.stats.frames_dropped_by_fault, 1);
    assert_eq!((stop.detected, stop.zero), (k, k));
    run.assert_plant_followed_the_drive(0..run.folder.trace.len());
    assert_eq!(run.drive_after_run_volts(), 0.0);
}

#[test]
fn a_force_spike_beyond_the_sensor_range_stops_track_on_the_same_cycle() {
    // The sensor's range is ±5 N: 6 N is clamped and flagged overload (status bit 1).
    let run = track(&[at("force-spike:newtons=6")], &[]);
    let k = run.onset_cycle(AT_S);
    report_line(&run, k);
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "force_overload",
            words: &["force sensor", "overload"],
            confirmed: true,
            line_alive: true,
        },
    );
    assert_eq!((stop.detected, stop.zero), (k, k));
    run.assert_plant_followed_the_drive(0..run.folder.trace.len());
    assert_eq!(run.drive_after_run_volts(), 0.0);
}

#[test]
fn a_force_spike_within_the_range_does_not_stop_track_which_has_no_force_limit() {
    // `track` reads the force only for the overload bit: it has no force limit of its own.
    let run = track(&[at("force-spike:newtons=0.5")], &[]);
    assert_completed(&run);
    let k = run.onset_cycle(AT_S);
    let trace = &run.folder.trace;
    assert_eq!(
        trace.force_n[k], 0.5,
        "the spike is in the trace, at its cycle"
    );
    assert!(
        trace
            .force_n
            .iter()
            .enumerate()
            .all(|(j, &f)| j == k || f == 0.0),
        "one SYNC only"
    );
    assert_eq!(run.report()["timing"]["missing_samples"], 0);
    run.assert_plant_followed_the_drive(0..trace.len());
}

#[test]
fn the_can_adapter_vanishing_stops_the_motor_on_the_first_cycle_without_it() {
    let run = track(&[at("can-close")], &[]);
    let k = run.onset_cycle(AT_S);
    report_line(&run, k);
    // Whichever notices first: the rx thread reading the closed adapter, or the cycle writing
    // its next SYNC to it (both happen; stated: the same cycle either way). The line names the
    // adapter and says to check it in both.
    let kind = run.report()["stop"]["kind"]
        .as_str()
        .unwrap_or_default()
        .to_owned();
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: if kind == "sync_failed" {
                "sync_failed"
            } else {
                "can_bus_error"
            },
            words: &["CAN transport", "slcan:", "is the adapter still connected?"],
            confirmed: true,
            line_alive: true,
        },
    );
    assert!(run.probe.is_none(), "the adapter is gone for good");
    // The first cycle without samples is the stop: every cycle before it had both.
    let trace = &run.folder.trace;
    let ok = |s: &SampleStatus| *s == SampleStatus::Ok;
    assert!(
        trace.encoder_status[..stop.zero].iter().all(ok)
            && trace.force_status[..stop.zero].iter().all(ok)
    );
    assert!(!ok(&trace.encoder_status[stop.zero]) && !ok(&trace.force_status[stop.zero]));
    assert_eq!(stop.detected, stop.zero);
    // The last SYNC the mock handled: the zero cycle's, or the one before if the pty closed
    // before it reached the adapter.
    let last_sampled = run.truth.len() - 1 - run.offset;
    assert!(last_sampled >= k, "the adapter closed after the fault time");
    assert!(
        stop.zero - last_sampled <= 1,
        "{} vs {last_sampled}",
        stop.zero
    );
    run.assert_plant_followed_the_drive(0..last_sampled + 1);
    // The CAN side is gone, the box is not: the zero and `#24` reached it, then `SMO 1 0`.
    let steps = run.report()["shutdown"]["steps"].to_string();
    assert!(steps.contains("SMO 1 0: output 0"), "{steps}");
    assert_eq!(run.report()["shutdown"]["final_error_code"], 0);
    let last_drive = run.folder.trace.smo[last_sampled];
    println!(
        "last drive the plant is known to have got: {} V",
        volts_from_smo(last_drive)
    );
}
