//! The default ventilation-tube procedure (`scripts/vta-surgery.toml`) loads, and its plan's
//! numbers are the ones computed here independently: from the file's values, the minimum-jerk
//! formulas, and a quintic solved here from its six boundary conditions (not the library's closed
//! form).

use pum_bridge::control::SamplePeriod;
use pum_bridge::surgery::{
    AbortAction, Condition, MoveTarget, Problem, Procedure, RetractPace, RetractTarget, Scope,
    Sequencer, SequencerError, StepKind, Then,
};

const DEFAULT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/vta-surgery.toml");

fn close(a: f64, b: f64, tolerance: f64, what: &str) {
    assert!((a - b).abs() <= tolerance, "{what}: {a} vs {b}");
}

/// x(t) = Σ c_i t^i on [0, T] with x(0) = x0, x'(0) = v0, x''(0) = 0, x(T) = x1, x'(T) = x''(T) = 0:
/// c0..c2 from the start, c3..c5 by Gaussian elimination of the three end conditions.
fn quintic(x0: f64, v0: f64, x1: f64, t_end: f64) -> [f64; 6] {
    let t = t_end;
    let mut m = [
        [t.powi(3), t.powi(4), t.powi(5), x1 - x0 - v0 * t],
        [3.0 * t * t, 4.0 * t.powi(3), 5.0 * t.powi(4), -v0],
        [6.0 * t, 12.0 * t * t, 20.0 * t.powi(3), 0.0],
    ];
    for col in 0..3 {
        let pivot = (col..3)
            .max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))
            .unwrap();
        m.swap(col, pivot);
        for row in 0..3 {
            if row != col {
                let pivot_row = m[col];
                let f = m[row][col] / pivot_row[col];
                for (x, p) in m[row].iter_mut().zip(pivot_row) {
                    *x -= f * p;
                }
            }
        }
    }
    [
        x0,
        v0,
        0.0,
        m[0][3] / m[0][0],
        m[1][3] / m[1][1],
        m[2][3] / m[2][2],
    ]
}

/// Peak |x'| and |x''| of the quintic by dense sampling.
fn sampled_peaks(c: [f64; 6], t_end: f64) -> (f64, f64) {
    let (mut v, mut a) = (0.0f64, 0.0f64);
    let n = 200_000;
    for i in 0..=n {
        let t = t_end * i as f64 / n as f64;
        let vel = c[1]
            + 2.0 * c[2] * t
            + 3.0 * c[3] * t * t
            + 4.0 * c[4] * t.powi(3)
            + 5.0 * c[5] * t.powi(4);
        let acc = 2.0 * c[2] + 6.0 * c[3] * t + 12.0 * c[4] * t * t + 20.0 * c[5] * t.powi(3);
        v = v.max(vel.abs());
        a = a.max(acc.abs());
    }
    (v, a)
}

#[test]
fn the_default_file_holds_the_procedure_it_documents() {
    let p = Procedure::from_path(DEFAULT).unwrap();
    assert_eq!(p.name, "vta-ventilation-tube");
    assert_eq!(p.start_mm, 9.0);
    let l = p.limits;
    assert_eq!(
        (
            l.travel_min_mm,
            l.travel_max_mm,
            l.force_max_n,
            l.velocity_max_mm_s
        ),
        (8.5, 11.5, 0.3, 10.0)
    );
    assert_eq!(
        (
            l.acceleration_max_mm_s2,
            l.total_time_s,
            l.sensor_loss_samples
        ),
        (500.0, 8.0, 1)
    );
    let names: Vec<&str> = p.steps.iter().map(|s| s.name.as_str()).collect();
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
    let StepKind::Approach(a) = &p.steps[0].kind else {
        panic!("step 1 is not an approach");
    };
    assert_eq!(
        (a.velocity_mm_s, a.ramp_s, a.max_distance_mm, a.timeout_s),
        (1.0, 0.1, 1.8, 2.5)
    );
    assert_eq!(
        a.until.condition,
        Condition::ForceAbove {
            force_above_n: 0.03,
            debounce_samples: 3
        }
    );
    assert_eq!(a.until.then, Then::Next);
    // A tear during the approach aborts; during the incision it is recorded only.
    assert_eq!(p.steps[0].triggers[0].then, Then::Abort);
    assert!(matches!(
        p.steps[0].triggers[0].condition,
        Condition::ForceDrop { .. }
    ));
    assert_eq!(p.steps[1].triggers[0].then, Then::Record);
    assert!(matches!(
        p.steps[1].triggers[0].condition,
        Condition::ForceDrop { .. }
    ));
    assert_eq!(
        p.steps[1].triggers[1].condition,
        Condition::SensorLoss {
            tolerance_samples: 0
        }
    );
    let StepKind::Move(m) = &p.steps[1].kind else {
        panic!("step 2 is not a move");
    };
    assert_eq!(m.target, MoveTarget::By { distance_mm: 0.35 });
    assert_eq!(m.duration_s, 0.35);
    let StepKind::Move(m) = &p.steps[2].kind else {
        panic!("step 3 is not a move");
    };
    assert_eq!(m.duration_s, 0.138);
    let StepKind::Retract(r) = &p.steps[4].kind else {
        panic!("step 5 is not a retract");
    };
    assert_eq!(r.target, RetractTarget::Start);
    assert_eq!(r.pace, RetractPace::Velocity { velocity_mm_s: 2.0 });
    assert_eq!(
        p.on_abort.actions,
        [
            AbortAction::OutputZero,
            AbortAction::StopAll,
            AbortAction::Hold { duration_s: 0.2 },
            AbortAction::Retract {
                velocity_mm_s: 0.5,
                if_sensors_healthy: true
            }
        ]
    );
}

#[test]
fn the_plan_numbers_are_right() {
    let p = Procedure::from_path(DEFAULT).unwrap();
    let plan = p.plan(9.0).unwrap();
    let s = &plan.steps;
    assert_eq!(s.len(), 5);

    // Approach: ends anywhere up to 9.0 + 1.8; the ramp loses half its length (0.05 s) of time.
    let approach = &s[0];
    assert_eq!(approach.kind, "approach");
    close(approach.start_mm.min, 9.0, 0.0, "approach start");
    close(approach.end_mm.min, 9.0, 1e-12, "approach end min");
    close(approach.end_mm.max, 10.8, 1e-12, "approach end max");
    close(
        approach.travel_limit_mm.unwrap(),
        10.8,
        1e-12,
        "travel limit",
    );
    close(
        approach.reference_at_travel_limit_s.unwrap(),
        0.1 / 2.0 + 1.8 / 1.0,
        1e-9,
        "time to the travel limit",
    );
    close(
        approach.worst_case_duration_s,
        2.5,
        0.0,
        "approach worst case",
    );
    close(approach.peak_velocity_mm_s, 1.0, 1e-12, "approach peak v");
    // Smoothstep velocity ramp: peak acceleration 1.875·Δv/T_r.
    close(
        approach.peak_acceleration_mm_s2,
        1.875 * 1.0 / 0.1,
        1e-9,
        "ramp peak a",
    );

    // Myringotomy: from the contact, anywhere in [9.0, 10.8], entered at rest or at 1 mm/s.
    let incision = &s[1];
    close(incision.start_mm.max, 10.8, 1e-12, "incision start max");
    close(incision.end_mm.min, 9.35, 1e-12, "incision end min");
    close(incision.end_mm.max, 11.15, 1e-12, "incision end max");
    close(
        incision.entry_velocity_mm_s.max,
        1.0,
        0.0,
        "incision entry velocity",
    );
    let (v_rest, a_rest) = sampled_peaks(quintic(0.0, 0.0, 0.35, 0.35), 0.35);
    let (v_moving, a_moving) = sampled_peaks(quintic(0.0, 1.0, 0.35, 0.35), 0.35);
    close(
        v_rest,
        1.875 * 0.35 / 0.35,
        1e-6,
        "min-jerk formula vs solved quintic",
    );
    close(
        incision.peak_velocity_mm_s,
        v_rest.max(v_moving),
        1e-6,
        "incision peak v",
    );
    close(
        incision.peak_acceleration_mm_s2,
        a_rest.max(a_moving),
        1e-4,
        "incision peak a",
    );
    close(
        incision.worst_case_duration_s,
        0.35,
        0.0,
        "incision duration",
    );

    // Tube insertion: rest to rest, 0.25 mm in 0.138 s.
    let insertion = &s[2];
    close(
        insertion.entry_velocity_mm_s.max,
        0.0,
        0.0,
        "insertion entry",
    );
    close(
        insertion.peak_velocity_mm_s,
        1.875 * 0.25 / 0.138,
        1e-9,
        "insertion peak v",
    );
    close(
        insertion.peak_acceleration_mm_s2,
        10.0 / 3f64.sqrt() * 0.25 / (0.138 * 0.138),
        1e-6,
        "insertion peak a",
    );
    close(insertion.end_mm.max, 11.4, 1e-12, "insertion end max");

    // Dwell: still.
    assert_eq!(s[3].peak_velocity_mm_s, 0.0);
    close(s[3].worst_case_duration_s, 0.2, 0.0, "dwell");

    // Retract to 9.0 from [9.6, 11.4] at a 2 mm/s peak: T = 1.875·d/v (the 500 mm/s²
    // acceleration limit would need T ≥ sqrt(5.77·d/500), far shorter).
    let retract = &s[4];
    close(retract.end_mm.min, 9.0, 0.0, "retract end");
    close(
        retract.duration_s.min,
        1.875 * 0.6 / 2.0,
        1e-9,
        "retract shortest",
    );
    close(
        retract.duration_s.max,
        1.875 * 2.4 / 2.0,
        1e-9,
        "retract longest",
    );
    close(retract.peak_velocity_mm_s, 2.0, 1e-9, "retract peak v");
    close(
        retract.peak_acceleration_mm_s2,
        10.0 / 3f64.sqrt() * 0.6 / (1.875f64 * 0.6 / 2.0).powi(2),
        1e-6,
        "retract peak a (shortest retract)",
    );

    close(
        plan.worst_case_duration_s,
        2.5 + 0.35 + 0.138 + 0.2 + 1.875 * 2.4 / 2.0,
        1e-9,
        "worst case total",
    );
    close(plan.reachable_mm.min, 9.0, 1e-12, "reachable min");
    close(plan.reachable_mm.max, 11.4, 1e-9, "reachable max");
    close(
        plan.peak_velocity_mm_s,
        1.875 * 0.25 / 0.138,
        1e-9,
        "procedure peak v",
    );
}

#[test]
fn the_sequencer_plans_again_from_the_actual_start() {
    let p = Procedure::from_path(DEFAULT).unwrap();
    let ts = SamplePeriod::DEFAULT;
    assert!(Sequencer::new(p.clone(), 9.0, ts).is_ok());
    // From 9.5 mm the approach could end at 11.3 mm and the incision then reach 11.65 mm, beyond
    // the 11.5 mm travel limit: refused before any motion, naming the incision's distance.
    let Err(SequencerError::Plan { start_mm, source }) = Sequencer::new(p.clone(), 9.5, ts) else {
        panic!("a start at 9.5 mm must be refused");
    };
    assert_eq!(start_mm, 9.5);
    assert_eq!(source.scope, Scope::Step(1));
    assert_eq!(source.key, "distance_mm");
    let Problem::OutsideWindow { hi_mm, max_mm, .. } = *source.problem else {
        panic!("{source}");
    };
    close(hi_mm, 9.5 + 1.8 + 0.35, 1e-9, "reachable");
    assert_eq!(max_mm, 11.5);
    // A start outside the window itself.
    let Err(SequencerError::Plan { source, .. }) = Sequencer::new(p, 8.0, ts) else {
        panic!("a start at 8.0 mm must be refused");
    };
    assert_eq!((source.scope, source.key), (Scope::Procedure, "start_mm"));
}

#[test]
fn a_procedure_built_in_code_is_checked_too() {
    let mut p = Procedure::from_path(DEFAULT).unwrap();
    if let StepKind::Move(m) = &mut p.steps[2].kind {
        m.duration_s = f64::NAN;
    }
    let Err(SequencerError::Plan { source, .. }) = Sequencer::new(p, 9.0, SamplePeriod::DEFAULT)
    else {
        panic!("a NaN duration must be refused");
    };
    assert_eq!((source.scope, source.key), (Scope::Step(2), "duration_s"));
    assert!(matches!(*source.problem, Problem::NotFinite { .. }));
}

#[test]
fn a_step_entered_moving_is_planned_with_its_entry_velocity() {
    // Approach at 5 mm/s, then a short slow move: entered at 5 mm/s the quintic starts at 5 mm/s
    // and overshoots its target, so both its peak velocity and its reach exceed the rest-to-rest
    // figures (1.875·0.1/0.2 = 0.94 mm/s, 0.1 mm).
    let mut p = Procedure::from_path(DEFAULT).unwrap();
    if let StepKind::Approach(a) = &mut p.steps[0].kind {
        a.velocity_mm_s = 5.0;
        a.ramp_s = 0.05;
    }
    if let StepKind::Move(m) = &mut p.steps[1].kind {
        m.target = MoveTarget::By { distance_mm: 0.1 };
        m.duration_s = 0.2;
    }
    let plan = p.plan(9.0).unwrap();
    let incision = &plan.steps[1];
    let (v_rest, _) = sampled_peaks(quintic(0.0, 0.0, 0.1, 0.2), 0.2);
    let (v_moving, a_moving) = sampled_peaks(quintic(0.0, 5.0, 0.1, 0.2), 0.2);
    assert!(v_moving > 2.0 * v_rest, "{v_moving} {v_rest}");
    close(
        incision.peak_velocity_mm_s,
        v_moving,
        1e-6,
        "peak v entered moving",
    );
    close(
        incision.peak_acceleration_mm_s2,
        a_moving,
        1e-4,
        "peak a entered moving",
    );
    // Overshoot: the highest position of the solved quintic, from the farthest contact (10.8).
    let c = quintic(0.0, 5.0, 0.1, 0.2);
    let overshoot = (0..=20_000)
        .map(|i| {
            let t = 0.2 * i as f64 / 20_000.0;
            c.iter()
                .enumerate()
                .map(|(k, ck)| ck * t.powi(k as i32))
                .sum::<f64>()
        })
        .fold(f64::MIN, f64::max);
    assert!(overshoot > 0.1 + 1e-3, "{overshoot}");
    close(
        incision.reachable_mm.max,
        10.8 + overshoot,
        1e-6,
        "reach entered moving",
    );
}

#[test]
fn the_window_must_lie_within_the_stage_travel() {
    let p = Procedure::from_path(DEFAULT).unwrap();
    // The M-663.465 travels 0…18 mm.
    p.check_stage_travel(0.0, 18.0).unwrap();
    let e = p.check_stage_travel(9.0, 18.0).unwrap_err();
    assert_eq!((e.scope, e.key), (Scope::Limits, "travel_min_mm"));
    assert_eq!(
        *e.problem,
        Problem::OutsideStageTravel {
            value_mm: 8.5,
            tmn_mm: 9.0,
            tmx_mm: 18.0
        }
    );
    let e = p.check_stage_travel(0.0, 11.0).unwrap_err();
    assert_eq!(e.key, "travel_max_mm");
    assert!(p.check_stage_travel(f64::NAN, 18.0).is_err());
}
