//! The sequencer in closed loop, offline, on the mock's m663 plant with the membrane: `Plant` +
//! `DrivenStage` + ITSMAIBC (stable gains) + backward difference at 1 kHz, the force read from the
//! plant (quantised to 1 µN as the force node sends it), positions relative to the start for the
//! law (`pum_bridge::surgery::offline`). What is checked comes from the plant (its force, its tear
//! instant, its position), not from the sequencer's own account.

use pum_bridge::control::{ControllerConfig, DelaySamples, GainSet, LawKind};
use pum_bridge::surgery::offline::{OfflineRig, OfflineRun, run_offline};
use pum_bridge::surgery::{
    AbortAction, AbortReason, AbortStage, Outcome, Procedure, Sensor, SequencerError,
    SequencerEvent, Status, Then, TriggerKind,
};
use pum_device_mock::plant::MembraneParams;

const DEFAULT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/vta-surgery.toml");
const TS: f64 = 1e-3;
const START_MM: f64 = 9.0;

fn procedure() -> Procedure {
    Procedure::from_path(DEFAULT).unwrap()
}

fn run_with(membrane: MembraneParams) -> OfflineRun {
    let rig = OfflineRig::vta().with_membrane(Some(membrane));
    run_offline(&procedure(), &rig, |_, _, _| {}).unwrap()
}

fn phase<'a>(run: &'a OfflineRun, name: &str) -> &'a pum_bridge::surgery::PhaseReport {
    run.report
        .phases
        .iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no phase {name}: {:?}", run.report.phases))
}

fn k_of(t_s: f64) -> u64 {
    (t_s / TS).round() as u64
}

/// The run ended back at the start: the on_abort retract (or the last step) finished there.
fn assert_back_at_start(run: &OfflineRun) {
    let last = run.samples.last().unwrap();
    assert!(
        (last.position_mm - START_MM).abs() < 0.005,
        "ended at {} mm",
        last.position_mm
    );
    assert!(
        (run.sequencer.reference_at(last.t_s).position_mm - START_MM).abs() < 1e-9,
        "the reference did not end at the start"
    );
}

/// Once aborted, the drive is 0 V until the retract starts.
fn assert_drive_cut_until_retract(run: &OfflineRun) {
    let aborted_at = run
        .events
        .iter()
        .find_map(|e| match e {
            SequencerEvent::Aborted { t_s, .. } => Some(*t_s),
            _ => None,
        })
        .expect("no abort");
    let retract_at = run
        .events
        .iter()
        .find_map(|e| match e {
            SequencerEvent::RetractStarted { t_s, .. } => Some(*t_s),
            _ => None,
        })
        .unwrap_or(f64::INFINITY);
    let held: Vec<_> = run
        .samples
        .iter()
        .filter(|s| s.t_s >= aborted_at && s.t_s < retract_at)
        .collect();
    assert!(!held.is_empty());
    assert!(
        held.iter().all(|s| s.volts == 0.0),
        "drive not cut while holding"
    );
    let actions: Vec<&str> = run.actions.iter().map(|(_, a)| a.name()).collect();
    assert_eq!(actions, ["output_zero", "stop_all", "hold", "retract"]);
    let hold_s = match run.actions[2].1 {
        AbortAction::Hold { duration_s } => duration_s,
        other => panic!("{other:?}"),
    };
    assert!(
        (retract_at - aborted_at - hold_s).abs() < TS + 1e-9,
        "hold {}",
        retract_at - aborted_at
    );
}

#[test]
fn the_nominal_procedure_completes_with_the_tear_in_the_incision() {
    let run = run_with(MembraneParams::pe_film(1.0).tearing_at(0.12));
    assert_eq!(run.report.outcome, Outcome::Completed, "{:?}", run.report);
    assert!(run.report.abort_reason.is_none());
    assert_eq!(run.sequencer.status(), Status::Completed);

    // Phases in order, back to back, with the paper's durations.
    let names: Vec<&str> = run.report.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "approach",
            "myringotomy",
            "tube-insertion",
            "dwell",
            "retract"
        ]
    );
    for pair in run.report.phases.windows(2) {
        assert_eq!(pair[0].end_s, Some(pair[1].start_s), "{pair:?}");
    }
    let duration = |name: &str| {
        let p = phase(&run, name);
        p.end_s.unwrap() - p.start_s
    };
    assert!((duration("myringotomy") - 0.35).abs() < 1e-9);
    assert!((duration("tube-insertion") - 0.138).abs() < 1e-9);
    assert!((duration("dwell") - 0.2).abs() < 1e-9);
    // Contact 1 mm ahead + 0.1 mm into the film (0.03 N at 0.3 N/mm) at 1 mm/s, after a 0.1 s
    // ramp that costs 0.05 s: about 1.15 s.
    assert!(
        (duration("approach") - 1.15).abs() < 0.02,
        "{}",
        duration("approach")
    );

    // The trigger fires within one sample of the first sample where the plant's force reaches
    // 0.03 N plus the debounce (3 samples: the third consecutive one).
    let first_k = run
        .samples
        .iter()
        .find(|s| s.true_force_n >= 0.03)
        .expect("the force never reached 0.03 N")
        .k;
    let (trigger_t, trigger_force, trigger_position) = run
        .events
        .iter()
        .find_map(|e| match *e {
            SequencerEvent::Triggered {
                step: 0,
                trigger: 0,
                then: Then::Next,
                t_s,
                force_n,
                position_mm,
                ..
            } => Some((t_s, force_n, position_mm)),
            _ => None,
        })
        .expect("no contact trigger");
    let expected_k = first_k + 2;
    let trigger_k = k_of(trigger_t);
    assert!(
        trigger_k.abs_diff(expected_k) <= 1,
        "trigger at k = {trigger_k}, first ≥ 0.03 N at {first_k}"
    );
    // The contact record is that sample's reading.
    let contact = run.sequencer.contact().unwrap();
    let sample = &run.samples[trigger_k as usize];
    assert_eq!(
        (contact.t_s, contact.position_mm, contact.force_n),
        (trigger_t, sample.position_mm, sample.force_n)
    );
    assert_eq!(
        (trigger_force, trigger_position),
        (sample.force_n, sample.position_mm)
    );
    assert!(sample.force_n >= 0.03);
    assert_eq!(run.report.contact_time_s, Some(trigger_t));
    assert_eq!(run.report.force_at_trigger_n, Some(sample.force_n));
    assert_eq!(run.report.contact_position_mm, Some(sample.position_mm));
    // 0.03 N at 0.3 N/mm is 0.1 mm into the film at 10.0 mm.
    assert!(
        (sample.position_mm - 10.1).abs() < 0.01,
        "{}",
        sample.position_mm
    );

    // The membrane tears during the incision, and the incision's record trigger sees it.
    let incision = phase(&run, "myringotomy");
    let torn = run.torn_at_s.expect("the membrane never tore");
    assert!(
        torn > incision.start_s && torn < incision.end_s.unwrap(),
        "tore at {torn} s, incision {incision:?}"
    );
    let recorded = run
        .events
        .iter()
        .find_map(|e| match *e {
            SequencerEvent::Triggered {
                step: 1,
                trigger_kind: TriggerKind::ForceDrop,
                then: Then::Record,
                t_s,
                ..
            } => Some(t_s),
            _ => None,
        })
        .expect("the tear was not recorded");
    assert!(
        recorded >= torn && recorded < torn + 0.005,
        "{recorded} vs {torn}"
    );
    // The peak force is the tear force, just before the film gave way.
    let peak = run.samples.iter().map(|s| s.force_n).fold(0.0, f64::max);
    assert_eq!(run.report.peak_force_n, peak);
    assert!((peak - 0.12).abs() < 0.002, "{peak}");

    // The reference is continuous in position and velocity at every sample, contact included:
    // the incision starts at the approach velocity (a 1 mm/s jump would show here).
    let (mut max_dx, mut max_dv) = (0.0f64, 0.0f64);
    for pair in run.samples.windows(2) {
        max_dx = max_dx.max((pair[1].reference.position_mm - pair[0].reference.position_mm).abs());
        max_dv =
            max_dv.max((pair[1].reference.velocity_mm_s - pair[0].reference.velocity_mm_s).abs());
    }
    let plan = run.sequencer.plan();
    assert!(max_dx <= plan.peak_velocity_mm_s * TS * 1.001, "{max_dx}");
    assert!(
        max_dv <= plan.peak_acceleration_mm_s2 * TS * 1.001,
        "{max_dv}"
    );
    let before = run.samples[trigger_k as usize - 1].reference.velocity_mm_s;
    let after = run.samples[trigger_k as usize + 1].reference.velocity_mm_s;
    assert!(
        (before - 1.0).abs() < 1e-9 && (after - 1.0).abs() < 0.05,
        "{before} → {after}"
    );

    // Tracking stays fine, no runaway, the drive within ±10 V, and it ends back at the start.
    for p in &run.report.phases {
        assert!(p.e_max_mm.unwrap() < 0.02, "{p:?}");
    }
    let fastest = run
        .samples
        .windows(6)
        .map(|w| ((w[5].position_mm - w[0].position_mm) / (5.0 * TS)).abs())
        .fold(0.0, f64::max);
    assert!(fastest < plan.peak_velocity_mm_s * 1.5, "{fastest} mm/s");
    assert!(run.samples.iter().all(|s| s.volts.abs() <= 10.0));
    assert_back_at_start(&run);
}

#[test]
fn the_nominal_procedure_completes_with_a_quarter_sample_of_delay_compensated() {
    // RS-232 at 115200 puts ~0.25 ms between sampling and the drive taking effect; the one-step
    // predictor compensates it (control.md) and the procedure still runs the same way.
    let rig = OfflineRig {
        apply_delay_samples: 0.25,
        controller: ControllerConfig {
            delay_compensation: DelaySamples::new(0.25).unwrap(),
            ..ControllerConfig::new(LawKind::Itsmaibc, GainSet::Stable)
        },
        ..OfflineRig::vta()
    };
    let run = run_offline(&procedure(), &rig, |_, _, _| {}).unwrap();
    assert_eq!(run.report.outcome, Outcome::Completed, "{:?}", run.report);
    let incision = phase(&run, "myringotomy");
    let torn = run.torn_at_s.unwrap();
    assert!(torn > incision.start_s && torn < incision.end_s.unwrap());
    assert!(run.report.phases.iter().all(|p| p.e_max_mm.unwrap() < 0.02));
}

#[test]
fn an_early_tear_aborts_the_approach_and_retracts() {
    let run = run_with(MembraneParams::pe_film(1.0).tearing_at(0.02));
    assert_eq!(run.report.outcome, Outcome::Aborted);
    let (step, reason) = run.sequencer.abort_reason().unwrap();
    assert_eq!(step, Some(0));
    assert_eq!(
        reason,
        AbortReason::Trigger {
            step: 0,
            trigger: 1,
            trigger_kind: TriggerKind::ForceDrop
        }
    );
    let text = run.report.abort_reason.as_deref().unwrap();
    assert!(text.contains("early tear"), "{text}");
    // It tore before the 0.03 N contact threshold, and the abort follows the tear within the
    // 20 ms window.
    let torn = run.torn_at_s.unwrap();
    let aborted = phase(&run, "on_abort.hold").start_s;
    assert!(
        aborted > torn && aborted < torn + 0.02,
        "{aborted} vs {torn}"
    );
    assert!(run.sequencer.contact().is_none());
    assert!(run.report.peak_force_n < 0.03);
    let names: Vec<&str> = run.report.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["approach", "on_abort.hold", "on_abort.retract"]);
    assert_eq!(
        run.sequencer.status(),
        Status::Aborted {
            stage: AbortStage::Retracted
        }
    );
    assert_drive_cut_until_retract(&run);
    assert_back_at_start(&run);
}

#[test]
fn no_contact_within_travel_aborts_and_retracts_to_the_start() {
    let run = run_with(MembraneParams::pe_film(5.0).tearing_at(0.12));
    assert_eq!(run.report.outcome, Outcome::Aborted);
    let (step, reason) = run.sequencer.abort_reason().unwrap();
    assert_eq!(step, Some(0));
    let AbortReason::ApproachTravel {
        position_mm,
        limit_mm,
        ..
    } = reason
    else {
        panic!("{reason:?}");
    };
    assert!((limit_mm - (START_MM + 1.8)).abs() < 1e-12);
    assert!(
        position_mm >= limit_mm && position_mm < limit_mm + 0.005,
        "{position_mm}"
    );
    // The stage never went (much) past the travel limit, and never touched the membrane.
    let farthest = run
        .samples
        .iter()
        .map(|s| s.position_mm)
        .fold(0.0, f64::max);
    assert!(farthest < limit_mm + 0.01, "{farthest}");
    assert_eq!(run.report.peak_force_n, 0.0);
    assert!(
        run.events
            .iter()
            .any(|e| matches!(e, SequencerEvent::RetractFinished { .. }))
    );
    assert_drive_cut_until_retract(&run);
    assert_back_at_start(&run);
}

#[test]
fn a_stiff_membrane_aborts_on_the_force_limit() {
    let run = run_with(MembraneParams {
        stiffness_n_per_mm: 3.0,
        ..MembraneParams::pe_film(1.0)
    });
    assert_eq!(run.report.outcome, Outcome::Aborted);
    let (step, reason) = run.sequencer.abort_reason().unwrap();
    assert_eq!(step, Some(1), "the force limit trips during the incision");
    let AbortReason::ForceLimit { force_n, limit_n } = reason else {
        panic!("{reason:?}");
    };
    assert_eq!(limit_n, 0.3);
    // At the first sample above the limit, with that sample's reading.
    let k = k_of(phase(&run, "on_abort.hold").start_s) as usize;
    assert_eq!(run.samples[k].force_n, force_n);
    assert!(force_n > 0.3);
    assert!(run.samples[k - 1].force_n <= 0.3);
    assert!(run.torn_at_s.is_none());
    assert!(run.sequencer.contact().is_some());
    assert_drive_cut_until_retract(&run);
    assert_back_at_start(&run);
}

#[test]
fn a_lost_force_reading_during_the_incision_aborts() {
    // Three force samples lost 100 ms into the incision.
    let mut incision_k = None;
    let run = run_offline(&procedure(), &OfflineRig::vta(), |k, sequencer, view| {
        if sequencer.current_step() == Some(1) {
            let k0 = *incision_k.get_or_insert(k);
            if (k0 + 100..k0 + 103).contains(&k) {
                view.force_ok = false;
            }
        }
    })
    .unwrap();
    let k0 = incision_k.expect("the incision never started");
    assert_eq!(run.report.outcome, Outcome::Aborted);
    let (step, reason) = run.sequencer.abort_reason().unwrap();
    assert_eq!(step, Some(1));
    assert!(reason.is_sensor_loss(), "{reason:?}");
    assert_eq!(
        reason,
        AbortReason::Trigger {
            step: 1,
            trigger: 1,
            trigger_kind: TriggerKind::SensorLoss
        }
    );
    // On the first lost sample (the step's tolerance is 0).
    let aborted_k = k_of(phase(&run, "on_abort.hold").start_s);
    assert_eq!(aborted_k, k0 + 100);
    assert!(!run.samples[aborted_k as usize].view.force_ok);
    assert!(
        run.report
            .abort_reason
            .as_deref()
            .unwrap()
            .contains("sensor reading lost during the incision")
    );
    // The readings came back before the hold ended, so the retract ran.
    assert_drive_cut_until_retract(&run);
    assert_back_at_start(&run);
}

#[test]
fn the_global_tolerance_bridges_one_lost_sample_and_a_lasting_loss_blocks_the_retract() {
    // During the approach: one lost force sample at k = 500 is bridged (sensor_loss_samples = 1);
    // from k = 600 on the force is gone: the second lost sample (k = 601) aborts, and the retract
    // is refused because the sensors are not healthy.
    let run = run_offline(&procedure(), &OfflineRig::vta(), |k, _, view| {
        if k == 500 || k >= 600 {
            view.force_ok = false;
        }
    })
    .unwrap();
    assert_eq!(run.report.outcome, Outcome::Aborted);
    let (step, reason) = run.sequencer.abort_reason().unwrap();
    assert_eq!(step, Some(0));
    assert_eq!(
        reason,
        AbortReason::SensorLoss {
            sensor: Sensor::Force,
            samples: 2,
            tolerance: 1
        }
    );
    assert_eq!(k_of(phase(&run, "on_abort.hold").start_s), 601);
    assert!(matches!(
        run.retract_refused,
        Some(SequencerError::SensorsUnhealthy { force_lost, .. }) if force_lost > 1
    ));
    assert_eq!(
        run.sequencer.status(),
        Status::Aborted {
            stage: AbortStage::Holding
        }
    );
    // The drive stayed cut from the abort on.
    assert!(run.samples[601..].iter().all(|s| s.volts == 0.0));
    let actions: Vec<&str> = run.actions.iter().map(|(_, a)| a.name()).collect();
    assert_eq!(actions, ["output_zero", "stop_all", "hold", "retract"]);
}
