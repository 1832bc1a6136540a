//! The fault matrix on the surgical procedure: `pum-bridge surgery` live (the real binary, the
//! ventilation-tube procedure of scripts/vta-surgery.toml) against the lockstep mock's membrane
//! in this process, free pace (tests/fault_support). Every fault starts 0.5 s of stage time after
//! the first SYNC: mid-approach, 0.45 mm before the membrane.
//!
//! After a stop the cycle goes on for the procedure's on_abort sequence (output 0, `#24`, hold
//! 0.2 s, retract to the start if the sensors are healthy), so the truth shows the drive the
//! plant got on every cycle after the stop. A fault the procedure can recover from (healthy
//! sensors) retracts; a sensor fault holds and never retracts blind; a fault that makes the
//! encoder untrustworthy ends the run on the zero drive.
//!
//! (tests/surgery_live_mock.rs covers the nominal run, a tear from the membrane's own
//! parameters, no contact, over-force from a stiff membrane, and frames lost in the incision.)

mod fault_support;

use fault_support::{
    Motion, Run, Stopped, Timing, assert_stopped, counts, fired, run, stuck_rule_cycle,
};

const AT_S: f64 = 0.5;

fn surgery(fault: &str) -> Run {
    run(Motion::Surgery, Timing::Lockstep, &[fault], &[])
}

fn phases(run: &Run) -> Vec<String> {
    run.folder.report["surgery"]["phases"]
        .as_array()
        .expect("surgery.phases")
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_owned())
        .collect()
}

/// The plant got 0 V on every cycle from `from` to `to` (exclusive) — truth sample k carries the
/// drive of cycle k − 1.
fn plant_at_zero(run: &Run, from: usize, to: usize) {
    for k in from..to {
        assert_eq!(
            run.truth_at(k).applied_volts,
            0.0,
            "cycle {k}: the plant is driven"
        );
    }
}

/// The trace ends back at the start (9 mm): the on_abort retract ran.
fn retracted(run: &Run) -> bool {
    (*run.folder.trace.position_mm.last().unwrap() - 9.0).abs() < 0.02
}

#[test]
fn a_force_spike_over_the_limit_aborts_on_its_cycle_holds_at_zero_and_retracts() {
    let run = surgery("force-spike:newtons=0.5,at=0.5");
    let k = run.onset_cycle(AT_S);
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "procedure_aborted",
            words: &["force 0.500000 N above the limit 0.3 N"],
            confirmed: true,
            line_alive: true,
        },
    );
    println!(
        "spike at cycle {k}; stop {stop:?}; phases {:?}",
        phases(&run)
    );
    assert_eq!(
        (stop.detected, stop.zero),
        (k, k),
        "on the spike's own cycle"
    );
    assert_eq!(
        phases(&run),
        ["approach", "on_abort.hold", "on_abort.retract"]
    );
    let trace = &run.folder.trace;
    let retract = trace
        .phase
        .iter()
        .position(|p| p == "on_abort.retract")
        .expect("the retract");
    // Hold: 0.2 s at 0 V, on the plant too (truth k carries the drive of k − 1).
    assert!(trace.smo[stop.zero..retract].iter().all(|&v| v == 0));
    assert!(retract - stop.zero >= 200, "the 0.2 s hold");
    plant_at_zero(&run, stop.zero + 1, retract + 1);
    assert!(
        retracted(&run),
        "the force sensor is healthy: the tool is back at the start"
    );
    // Up to the hold the plant got every drive on its cycle. (The retract's first value may
    // land a cycle late: after `#24` the lockstep mock stops waiting for drive values until
    // the next `SMO`, so the SYNC after it can overtake it.)
    run.assert_plant_followed_the_drive(0..retract + 1);
    assert_eq!(run.drive_after_run_volts(), 0.0);
}

#[test]
fn a_force_sensor_fault_aborts_on_its_cycle_and_holds_without_a_blind_retract() {
    let run = surgery("sensor-fault:node=force,at=0.5");
    let k = run.onset_cycle(AT_S);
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
    assert_eq!(phases(&run), ["approach", "on_abort.hold"]);
    let trace = &run.folder.trace;
    assert!(
        trace.smo[stop.zero..].iter().all(|&v| v == 0),
        "0 V to the end"
    );
    plant_at_zero(&run, stop.zero + 1, trace.len());
    assert!(!retracted(&run));
    assert_eq!(run.drive_after_run_volts(), 0.0);
}

#[test]
fn a_stuck_encoder_in_the_approach_stops_by_the_stuck_rule_and_never_retracts() {
    let run = surgery("stuck-sensor:node=encoder,at=0.5");
    let k = run.onset_cycle(AT_S);
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "encoder_stuck",
            words: &["encoder node (id 1)", "stuck"],
            confirmed: true,
            line_alive: true,
        },
    );
    let trace = &run.folder.trace;
    let x = |j: usize| run.truth_at(j).x_mm;
    let travel_mm = (x(stop.zero) - x(k)).abs();
    println!(
        "stuck at cycle {k}; drive {:?} V; stop at {}; the tool moved {travel_mm:.4} mm \
         unseen; phases {:?}",
        &trace.u_volts[k..=stop.zero],
        stop.zero,
        phases(&run)
    );
    assert!((k..trace.len()).all(|j| counts(&run, j) == counts(&run, k)));
    assert_eq!(
        stop.zero,
        stuck_rule_cycle(&run, k),
        "the stated rule, exactly"
    );
    // No on_abort motion with a stuck encoder: the run ends on its zero drive.
    assert_eq!(stop.zero + 1, trace.len());
    assert!(!phases(&run).iter().any(|p| p == "on_abort.retract"));
    assert!(travel_mm < 0.2, "{travel_mm} mm moved before the stop");
    run.assert_plant_followed_the_drive(0..trace.len());
    assert_eq!(run.drive_after_run_volts(), 0.0);
}

/// A constant force reading is what a free approach looks like: the runtime cannot tell a stuck
/// force sensor from no contact. The procedure's own limit is the backstop — the approach's
/// travel limit — and the truth shows what the tool did meanwhile.
#[test]
fn a_stuck_force_sensor_is_caught_by_the_approachs_travel_limit() {
    let run = surgery("stuck-sensor:node=force,at=0.5");
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "procedure_aborted",
            words: &["no contact within the approach's travel"],
            confirmed: true,
            line_alive: true,
        },
    );
    let trace = &run.folder.trace;
    let truth_peak_n = (0..=stop.detected)
        .map(|k| run.truth_at(k).force_n)
        .fold(0.0, f64::max);
    let torn = (0..=stop.detected).any(|k| run.truth_at(k).membrane_torn);
    let read_peak_n = trace.force_n[..=stop.detected]
        .iter()
        .cloned()
        .fold(0.0, f64::max);
    println!(
        "stuck force: abort at cycle {}; true force peaked at {truth_peak_n:.4} N (membrane \
         torn: {torn}), the reading at {read_peak_n:.4} N; {}",
        stop.detected,
        fired(&run.stats)
    );
    assert!(truth_peak_n >= 0.03, "the tool did touch the membrane");
    assert!(read_peak_n < 0.03, "the reading never showed it");
    assert_eq!(stop.zero, stop.detected);
    assert!(
        retracted(&run),
        "the encoder is fine: the retract brings the tool back"
    );
}

#[test]
fn a_membrane_that_tears_early_aborts_within_the_tear_triggers_window_and_retracts() {
    let run = surgery("membrane-tear:force=0.02");
    let stop = assert_stopped(
        &run,
        Stopped {
            kind: "procedure_aborted",
            words: &["early tear"],
            confirmed: true,
            line_alive: true,
        },
    );
    let tear = (0..run.folder.trace.len())
        .find(|&k| run.truth_at(k).membrane_torn)
        .expect("the membrane tore");
    println!(
        "tore at cycle {tear} (truth); abort at cycle {}",
        stop.detected
    );
    // The procedure's trigger: a 50 % drop within 20 ms (20 cycles at 1 kHz).
    assert!(stop.detected > tear && stop.detected - tear <= 20);
    assert_eq!(stop.zero, stop.detected);
    assert_eq!(
        phases(&run),
        ["approach", "on_abort.hold", "on_abort.retract"]
    );
    assert!(retracted(&run));
}
