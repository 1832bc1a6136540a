//! `advance` (sub-period delays in lockstep, wall-clock in real time) against `step`, and
//! determinism.

use pum_device_mock::plant::{MembraneParams, Plant, PlantProfile, PlantState};

/// A plant sliding at about +30 mm/s.
fn sliding() -> Plant {
    let mut p = Plant::new(PlantProfile::m663());
    for _ in 0..100 {
        p.step(3.0);
    }
    assert!(!p.state().stuck && p.state().v_mm_s > 20.0);
    p
}

fn bits(s: &PlantState) -> [u64; 7] {
    [
        s.t_s.to_bits(),
        s.x_mm.to_bits(),
        s.v_mm_s.to_bits(),
        s.w_mm.to_bits(),
        s.theta.to_bits(),
        u64::from(s.stuck),
        s.contact_force_n.to_bits(),
    ]
}

#[test]
fn splitting_a_sample_at_substep_boundaries_equals_step() {
    let mut reference = sliding();
    reference.step(-2.0);
    for split in [
        [0.0005, 0.0005],
        [0.00025, 0.00075],
        [0.001, 0.0],
        [0.00005, 0.00095],
    ] {
        let mut p = sliding();
        for d in split {
            p.advance(-2.0, d);
        }
        assert_eq!(bits(&p.state()), bits(&reference.state()), "{split:?}");
    }
}

#[test]
fn splitting_a_sample_anywhere_is_close_to_step() {
    let mut reference = sliding();
    reference.step(-2.0);
    let r = reference.state();
    for split in [
        [0.00033, 0.00067],
        [0.000123, 0.000877],
        [0.0007777, 0.0002223],
    ] {
        let mut p = sliding();
        for d in split {
            p.advance(-2.0, d);
        }
        let s = p.state();
        assert!((s.t_s - r.t_s).abs() < 1e-15, "{split:?}");
        // RK4 on a shifted 50 µs grid: the difference is truncation error only (6e-13 mm,
        // 1.5e-10 mm/s).
        assert!(
            (s.x_mm - r.x_mm).abs() < 2e-12,
            "{split:?}: {:e}",
            s.x_mm - r.x_mm
        );
        assert!(
            (s.v_mm_s - r.v_mm_s).abs() < 1e-9,
            "{split:?}: {:e}",
            s.v_mm_s - r.v_mm_s
        );
        assert!((s.w_mm - r.w_mm).abs() < 1e-12, "{split:?}");
        assert!((s.theta - r.theta).abs() < 1e-12, "{split:?}");
    }
}

#[test]
fn lockstep_delay_applies_the_new_drive_late() {
    // 0.25 ms of the old drive, then the new one: between a whole period of either.
    let (mut old, mut new, mut delayed) = (sliding(), sliding(), sliding());
    old.step(3.0);
    new.step(-3.0);
    delayed.advance(3.0, 0.00025);
    delayed.advance(-3.0, 0.00075);
    let (o, n, d) = (
        old.state().v_mm_s,
        new.state().v_mm_s,
        delayed.state().v_mm_s,
    );
    assert!(n < d && d < o, "{n} < {d} < {o}");
}

#[test]
fn advance_of_nothing_does_nothing_and_long_advance_equals_steps() {
    let mut p = sliding();
    let before = p.state();
    for d in [0.0, -0.001, f64::NAN] {
        p.advance(1.0, d);
        assert_eq!(bits(&p.state()), bits(&before));
    }
    let (mut a, mut b) = (sliding(), sliding());
    for _ in 0..250 {
        a.step(-1.0);
    }
    b.advance(-1.0, 0.25);
    assert_eq!(bits(&a.state()), bits(&b.state()));
}

/// Stick–slip sine with a tearing membrane: every event path of the plant.
fn scripted_run(p: &mut Plant) -> Vec<[u64; 7]> {
    (0..3000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            p.step(1.6 * (2.0 * std::f64::consts::PI * 2.0 * t).sin() + 0.4);
            bits(&p.state())
        })
        .collect()
}

#[test]
fn runs_are_deterministic_bit_for_bit() {
    let membrane = MembraneParams::pe_film(0.1).tearing_at(0.04);
    let mut a = Plant::new(PlantProfile::m663()).with_membrane(membrane);
    let mut b = Plant::new(PlantProfile::m663()).with_membrane(membrane);
    let run_a = scripted_run(&mut a);
    assert!(a.state().torn, "the script exercises the tear");
    let sticks = run_a
        .windows(2)
        .filter(|w| w[0][5] == 0 && w[1][5] == 1)
        .count();
    assert!(
        sticks >= 3,
        "the script exercises stick-slip ({sticks} sticks)"
    );
    assert_eq!(run_a, scripted_run(&mut b));
    // Reset really resets everything (hysteresis, heat, membrane, time, friction direction).
    a.reset();
    assert_eq!(run_a, scripted_run(&mut a));
}
