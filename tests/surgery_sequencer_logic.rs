//! The sequencer's logic on scripted sensor readings (no plant): the paths the closed-loop runs
//! do not reach — a stuck slider (approach timeout), a runaway (travel and velocity limits),
//! samples out of order, aborts from the runtime, the on_abort retract and its refusals,
//! `complete`, `record`.

use pum_bridge::control::SamplePeriod;
use pum_bridge::surgery::{
    AbortReason, AbortStage, Procedure, ReportError, RuntimeAbort, SensorView, Sequencer,
    SequencerError, SequencerEvent, Status, Then,
};

const DEFAULT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/vta-surgery.toml");
const TS: f64 = 1e-3;

fn sequencer(procedure: Procedure) -> Sequencer {
    Sequencer::new(procedure, 9.0, SamplePeriod::DEFAULT).unwrap()
}

fn default() -> Sequencer {
    sequencer(Procedure::from_path(DEFAULT).unwrap())
}

fn view(position_mm: f64, force_n: f64) -> SensorView {
    SensorView {
        position_mm,
        force_n,
        encoder_ok: true,
        force_ok: true,
    }
}

/// Feeds samples k = from.. with the measured position following the reference exactly and the
/// force from `force(position)`, until `stop` says so or `max` samples; returns every event.
fn track(
    s: &mut Sequencer,
    from: u64,
    max: u64,
    force: impl Fn(f64) -> f64,
    mut stop: impl FnMut(&SequencerEvent) -> bool,
) -> (u64, Vec<SequencerEvent>) {
    let mut all = Vec::new();
    for k in from..from + max {
        let x = s.reference_at(k as f64 * TS).position_mm;
        let events = s.observe(k, view(x, force(x)));
        let done = events.iter().any(|e| stop(&e));
        all.extend(events);
        if done {
            return (k, all);
        }
    }
    (from + max, all)
}

const PROCEDURE_HEAD: &str = r#"
[procedure]
name = "logic"
start_mm = 9.0
[limits]
travel_min_mm = 8.5
travel_max_mm = 11.5
force_max_n = 0.3
velocity_max_mm_s = 10.0
acceleration_max_mm_s2 = 500.0
total_time_s = 8.0
sensor_loss_samples = 1
"#;

#[test]
fn the_first_sample_starts_the_first_step() {
    let mut s = default();
    assert_eq!(s.status(), Status::NotStarted);
    let events: Vec<_> = s.observe(0, view(9.0, 0.0)).into_iter().collect();
    assert_eq!(events, [SequencerEvent::PhaseStarted { step: 0, t_s: 0.0 }]);
    assert_eq!(s.current_step(), Some(0));
    assert_eq!(s.reference_at(0.0).position_mm, 9.0);
    // The approach ramps up: moving forward, slower than 1 mm/s, within the first 0.1 s.
    let r = s.reference_at(0.05);
    assert!(r.velocity_mm_s > 0.0 && r.velocity_mm_s < 1.0, "{r:?}");
    assert!(matches!(
        s.report(&[], &[]),
        Err(ReportError::NotFinished { .. })
    ));
}

#[test]
fn a_stuck_slider_times_the_approach_out() {
    // The encoder never moves: no travel, no contact; the 2.5 s timeout aborts.
    let mut s = default();
    let mut aborted = None;
    for k in 0..4000u64 {
        if let Some(e) = s.observe(k, view(9.0, 0.0)).iter().next()
            && let SequencerEvent::Aborted { reason, t_s, .. } = e
        {
            aborted = Some((k, t_s, reason));
            break;
        }
    }
    let (k, t_s, reason) = aborted.expect("no abort");
    assert_eq!(k, 2500);
    assert_eq!(t_s, 2.5);
    let AbortReason::ApproachTimeout {
        step: 0,
        elapsed_s,
        timeout_s,
    } = reason
    else {
        panic!("{reason:?}");
    };
    assert_eq!((elapsed_s, timeout_s), (2.5, 2.5));
    assert_eq!(
        s.status(),
        Status::Aborted {
            stage: AbortStage::Holding
        }
    );
    // The reference holds where the slider is.
    assert_eq!(s.reference_at(3.0).position_mm, 9.0);
    assert!(s.describe(&reason).contains("approach"));
}

#[test]
fn a_runaway_trips_the_velocity_limit_before_the_travel_limit() {
    // 20 mm/s forward from k = 100: over 5 samples that reads 20 mm/s > 10 mm/s.
    let mut s = default();
    let position = |k: u64| 9.0 + 0.02 * k.saturating_sub(100) as f64;
    let mut found = None;
    for k in 0..300u64 {
        for e in s.observe(k, view(position(k), 0.0)) {
            if let SequencerEvent::Aborted { reason, .. } = e {
                found = Some((k, reason));
            }
        }
        if found.is_some() {
            break;
        }
    }
    let (k, reason) = found.expect("no abort");
    // The window spans k−5..k: at k = 102 it holds 0.04 mm in 5 ms (8 mm/s, under the limit),
    // at k = 103 0.06 mm (12 mm/s): the abort, 3 samples = 60 µm into the runaway.
    assert_eq!(k, 103, "{reason:?}");
    let AbortReason::VelocityLimit {
        velocity_mm_s,
        limit_mm_s,
    } = reason
    else {
        panic!("{reason:?}");
    };
    assert!(
        (velocity_mm_s - 0.06 / 0.005).abs() < 1e-9,
        "{velocity_mm_s}"
    );
    assert_eq!(limit_mm_s, 10.0);
}

#[test]
fn a_position_outside_the_window_aborts() {
    let mut s = default();
    s.observe(0, view(9.0, 0.0));
    let events: Vec<_> = s.observe(1, view(8.4, 0.0)).into_iter().collect();
    assert_eq!(
        events,
        [SequencerEvent::Aborted {
            step: Some(0),
            t_s: TS,
            reason: AbortReason::TravelLimit {
                position_mm: 8.4,
                min_mm: 8.5,
                max_mm: 11.5
            }
        }]
    );
}

#[test]
fn samples_out_of_order_abort() {
    let mut s = default();
    s.observe(0, view(9.0, 0.0));
    s.observe(5, view(9.0, 0.0));
    let events: Vec<_> = s.observe(5, view(9.0, 0.0)).into_iter().collect();
    assert!(
        matches!(
            events[..],
            [SequencerEvent::Aborted {
                reason: AbortReason::SampleOutOfOrder { k: 5, last_k: 5 },
                ..
            }]
        ),
        "{events:?}"
    );
}

#[test]
fn runtime_aborts_hold_then_retract_then_stop_the_retract() {
    let mut s = default();
    let contact_at = |x: f64| if x > 10.0 { 0.3 * (x - 10.0) } else { 0.0 };
    // Run into the incision, then Ctrl-C.
    let (k, _) = track(&mut s, 0, 3000, contact_at, |e| {
        matches!(e, SequencerEvent::PhaseStarted { step: 1, .. })
    });
    let (k, _) = track(&mut s, k + 1, 100, contact_at, |_| false);
    assert_eq!(s.current_step(), Some(1));
    assert!(matches!(
        s.begin_retract(k as f64 * TS),
        Err(SequencerError::NotHolding { .. })
    ));
    let last_x = s.reference_at((k - 1) as f64 * TS).position_mm;
    let event = s.abort(RuntimeAbort::Interrupted).unwrap();
    assert!(matches!(
        event,
        SequencerEvent::Aborted {
            step: Some(1),
            reason: AbortReason::Runtime {
                cause: RuntimeAbort::Interrupted
            },
            ..
        }
    ));
    assert_eq!(s.abort(RuntimeAbort::SerialError), None, "already holding");
    // The retract runs from the last measured position to the start at 0.5 mm/s peak.
    let measured = s.reference_at(k as f64 * TS + 1.0).position_mm;
    assert!((measured - last_x).abs() < 0.01);
    let t0 = (k + 200) as f64 * TS;
    let SequencerEvent::RetractStarted {
        from_mm,
        to_mm,
        duration_s,
        ..
    } = s.begin_retract(t0).unwrap()
    else {
        panic!()
    };
    assert_eq!(to_mm, 9.0);
    assert!(
        (duration_s - 1.875 * (from_mm - 9.0) / 0.5).abs() < 1e-9,
        "{duration_s}"
    );
    assert_eq!(s.reference_at(t0).position_mm, from_mm);
    assert!((s.reference_at(t0 + duration_s).position_mm - 9.0).abs() < 1e-12);
    let peak = (0..=1000)
        .map(|i| {
            s.reference_at(t0 + duration_s * i as f64 / 1000.0)
                .velocity_mm_s
                .abs()
        })
        .fold(0.0, f64::max);
    assert!((peak - 0.5).abs() < 1e-3, "{peak}");
    // A serial error during the retract stops it where it is.
    track(&mut s, k + 201, 100, contact_at, |_| false);
    let stop = s.abort(RuntimeAbort::SerialError).unwrap();
    assert!(matches!(stop, SequencerEvent::Aborted { step: None, .. }));
    assert_eq!(
        s.status(),
        Status::Aborted {
            stage: AbortStage::RetractStopped
        }
    );
    assert!(s.is_finished());
    let names: Vec<&str> = s.timeline().iter().map(|p| s.phase_name(p.phase)).collect();
    assert_eq!(
        names,
        [
            "approach",
            "myringotomy",
            "on_abort.hold",
            "on_abort.retract"
        ]
    );
    assert!(s.timeline().iter().all(|p| p.end_s.is_some()));
    let report = s.report(&[0.0], &[0.0]).unwrap();
    let reason = report.abort_reason.unwrap();
    assert!(
        reason.contains("Ctrl-C") && reason.contains("retract was stopped"),
        "{reason}"
    );
}

#[test]
fn without_a_retract_in_on_abort_none_is_made() {
    let text = format!(
        "{PROCEDURE_HEAD}{}",
        r#"
[[steps]]
name = "dwell"
kind = "dwell"
duration_s = 1.0
[[on_abort]]
action = "output_zero"
"#
    );
    let mut s = sequencer(Procedure::from_toml_str(&text, "inline.toml").unwrap());
    s.observe(0, view(9.0, 0.0));
    s.abort(RuntimeAbort::ControllerError { code: 7 }).unwrap();
    assert_eq!(s.begin_retract(0.1), Err(SequencerError::NoRetract));
}

#[test]
fn complete_brakes_the_reference_and_record_reports_once() {
    // Approach until 0.5 mm travelled, then complete; a record trigger on the way at 0.25 mm.
    let text = format!(
        "{PROCEDURE_HEAD}{}",
        r#"
[[steps]]
name = "approach"
kind = "approach"
velocity_mm_s = 2.0
max_distance_mm = 1.0
timeout_s = 2.0
until = { kind = "position_reached", distance_mm = 0.5, then = "complete" }
[[steps.triggers]]
kind = "position_reached"
position_mm = 9.25
then = "record"
"#
    );
    let mut s = sequencer(Procedure::from_toml_str(&text, "inline.toml").unwrap());
    let (k, events) = track(
        &mut s,
        0,
        2000,
        |_| 0.0,
        |e| matches!(e, SequencerEvent::Completed { .. }),
    );
    let triggered: Vec<(usize, Then)> = events
        .iter()
        .filter_map(|e| match *e {
            SequencerEvent::Triggered { trigger, then, .. } => Some((trigger, then)),
            _ => None,
        })
        .collect();
    assert_eq!(triggered, [(1, Then::Record), (0, Then::Complete)]);
    assert_eq!(s.status(), Status::Completed);
    // Reached at 0.05 s (ramp) + 0.5 mm / 2 mm/s.
    assert!((k as f64 * TS - 0.3).abs() < 1.5 * TS, "{k}");
    // Brake at the acceleration limit: from 2 mm/s over 1.5·2/500 = 6 ms, 2·0.006/2 mm further.
    let t = k as f64 * TS;
    let x = s.reference_at(t).position_mm;
    let rest = s.reference_at(t + 0.006);
    assert_eq!(rest.velocity_mm_s, 0.0);
    assert!((rest.position_mm - (x + 2.0 * 0.006 / 2.0)).abs() < 1e-9);
    let peak_deceleration = (0..=600)
        .map(|i| {
            s.reference_at(t + 0.006 * i as f64 / 600.0)
                .acceleration_mm_s2
                .abs()
        })
        .fold(0.0, f64::max);
    assert!(peak_deceleration <= 500.0 * 1.001, "{peak_deceleration}");
    assert!(
        s.observe(k + 1, view(x, 0.0)).is_empty(),
        "nothing after completion"
    );
    assert!(s.is_finished());
}
