//! Free-plant physics of the m663 profile: stiction thresholds, sticking, hysteresis, heat,
//! encoder, drive clamp. Numbers are control.md's.

use proptest::prelude::*;
use pum_device_mock::plant::{Plant, PlantProfile};

const L_MM: f64 = 0.05;

fn m663() -> Plant {
    Plant::new(PlantProfile::m663())
}

/// Drives a fresh m663 plant with a constant voltage; returns it after `ms` samples and whether
/// it ever left the stick state.
fn constant(u: f64, ms: usize) -> (Plant, bool) {
    let mut p = m663();
    let mut moved = false;
    for _ in 0..ms {
        p.step(u);
        moved |= !p.state().stuck;
    }
    (p, moved)
}

#[test]
fn without_drive_the_slider_stays_stuck_forever() {
    let mut p = m663();
    for _ in 0..10_000 {
        p.step(0.0);
        let s = p.state();
        assert!(s.stuck);
        assert_eq!((s.x_mm, s.v_mm_s, s.w_mm, s.theta), (0.0, 0.0, 0.0, 0.0));
        assert_eq!(p.encoder_counts(), 0);
        assert_eq!(p.force_n(), 0.0);
    }
    assert!((p.state().t_s - 10.0).abs() < 1e-9);
}

#[test]
fn breakaway_thresholds_are_asymmetric() {
    // +x breaks away above +1.00 V, −x below −0.75 V. Just above breakaway it moves only a few
    // counts: the Bouc-Wen force (0.2 V over 0.05 mm) builds up and holds it again.
    for (u, breaks, min_travel_mm) in [
        (0.9, false, 0.0),
        (0.999, false, 0.0),
        (1.001, true, 1e-4),
        (1.1, true, 1e-2),
        (-0.7, false, 0.0),
        (-0.749, false, 0.0),
        (-0.751, true, 1e-4),
        (-0.8, true, 1e-2),
    ] {
        let (p, moved) = constant(u, 2000);
        let s = p.state();
        assert_eq!(moved, breaks, "u = {u} V");
        if breaks {
            assert!(s.x_mm * u > 0.0, "u = {u} V moves the way it pushes: {s:?}");
            assert!(s.x_mm.abs() > min_travel_mm, "u = {u} V: {s:?}");
        } else {
            assert_eq!((s.x_mm, s.v_mm_s), (0.0, 0.0), "u = {u} V");
        }
    }
    // Well above breakaway it runs: at 1.1 V it has covered more than 0.1 mm in 0.2 s.
    let (p, _) = constant(1.1, 200);
    assert!(p.state().x_mm > 0.1, "{:?}", p.state());
}

#[test]
fn released_slider_sticks_and_holds_inside_the_stick_band() {
    let mut p = m663();
    for _ in 0..150 {
        p.step(3.0);
    }
    let s = p.state();
    assert!(!s.stuck && s.v_mm_s > 20.0, "{s:?}");
    // Sliding one way for 5 mm saturates the Bouc-Wen state at +L from below.
    assert!(s.w_mm > 0.999 * L_MM && s.w_mm <= L_MM, "{s:?}");
    let mut stuck_at = None;
    for k in 0..200 {
        p.step(0.0);
        if p.state().stuck && stuck_at.is_none() {
            stuck_at = Some((k, p.state()));
        }
    }
    let (k, at) = stuck_at.expect("a released slider stops");
    assert!(k < 100, "took {k} ms to stop");
    let end = p.state();
    assert!(end.stuck && end.v_mm_s == 0.0);
    assert_eq!(
        (end.x_mm, end.w_mm),
        (at.x_mm, at.w_mm),
        "a stuck slider does not creep"
    );
    // Held by static friction against spring and hysteresis: net force within [−F_s−, F_s+].
    let (t, k_spring, k_h) = (4940.0, 0.85 * 202.0, 0.2 * 4940.0 / L_MM);
    let net_v = (-k_spring * end.x_mm - k_h * end.w_mm - 0.2 * t * end.theta) / t;
    assert!((-0.75..=1.0).contains(&net_v), "net {net_v} V");
}

#[test]
fn heat_follows_sliding_speed_and_relaxes_with_1_5_s() {
    let mut p = m663();
    let mut v_max: f64 = 0.0;
    for _ in 0..1000 {
        p.step(2.5);
        v_max = v_max.max(p.state().v_mm_s.abs());
    }
    let hot = p.state().theta;
    assert!(hot > 0.05 && hot < v_max / 100.0, "θ {hot}, v_max {v_max}");
    // Stop, then let it cool while stuck: θ(t) = θ0 exp(−t/1.5 s).
    for _ in 0..300 {
        p.step(0.0);
    }
    assert!(p.state().stuck);
    let theta0 = p.state().theta;
    for _ in 0..1500 {
        p.step(0.0);
    }
    let ratio = p.state().theta / theta0;
    assert!((ratio - (-1.0f64).exp()).abs() < 1e-9, "{ratio}");
}

#[test]
fn encoder_quantises_to_a_tenth_of_a_micrometre() {
    let mut p = m663();
    for k in 0..400 {
        p.step(2.0 * (k as f64 * 0.02).sin() + 0.5);
        let x = p.state().x_mm;
        let counts = p.encoder_counts();
        assert_eq!(counts as f64, (x / 1e-4).round());
        assert_eq!(p.encoder_mm(), counts as f64 * 1e-4);
        assert!((p.encoder_mm() - x).abs() <= 0.5e-4 + 1e-15);
    }
    assert!(p.encoder_counts().abs() > 100, "the test moved the slider");
}

#[test]
fn drive_is_clamped_to_the_output_stage() {
    let (mut a, mut b, mut c) = (m663(), m663(), m663());
    for _ in 0..50 {
        a.step(10.0);
        b.step(50.0);
        c.step(f64::INFINITY);
    }
    assert_eq!(a.state(), b.state());
    assert_eq!(a.state(), c.state());
    let mut d = m663();
    for _ in 0..50 {
        d.step(9.0);
    }
    assert!(a.state().x_mm > d.state().x_mm, "10 V is more than 9 V");
    // A NaN drive is 0 V: the slider stays stuck.
    let mut n = m663();
    n.step(f64::NAN);
    assert!(n.state().stuck && n.state().x_mm == 0.0);
}

#[test]
fn set_position_places_the_slider_at_rest() {
    let mut p = m663();
    p.set_position_mm(1.25);
    let s = p.state();
    assert_eq!((s.x_mm, s.v_mm_s, s.stuck), (1.25, 0.0, true));
    assert_eq!(p.encoder_counts(), 12_500);
    // The spring pulls with k x = 0.054 V only, far below breakaway: it stays.
    for _ in 0..100 {
        p.step(0.0);
    }
    assert_eq!(p.state().x_mm, 1.25);
    p.reset();
    assert_eq!(p.state().x_mm, 0.0);
    assert_eq!(p.state().t_s, 0.0);
}

#[test]
fn profile_variants_change_the_breakaway() {
    let run = |profile: PlantProfile, u: f64| {
        let mut p = Plant::new(profile);
        for _ in 0..500 {
            p.step(u);
        }
        p.state().x_mm
    };
    assert!(run(PlantProfile::milder(), 0.6) > 0.0);
    assert_eq!(run(PlantProfile::m663(), 0.6), 0.0);
    assert_eq!(run(PlantProfile::stronger(), 1.1), 0.0);
    assert!(run(PlantProfile::m663(), 1.1) > 0.0);
    assert!(run(PlantProfile::stronger(), -1.2) < 0.0);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Whatever the drive: the state stays finite, |w| never exceeds L, θ ≥ 0, and a stuck
    /// slider is at rest.
    #[test]
    fn state_invariants_hold(drive in prop::collection::vec((-12.0f64..12.0, 1usize..80), 1..20)) {
        let mut p = m663();
        for (u, ms) in drive {
            for _ in 0..ms {
                p.step(u);
                let s = p.state();
                prop_assert!(s.x_mm.is_finite() && s.v_mm_s.is_finite());
                prop_assert!(s.w_mm.abs() <= L_MM * (1.0 + 1e-9), "{:?}", s);
                prop_assert!(s.theta >= 0.0, "{:?}", s);
                prop_assert!(!s.stuck || s.v_mm_s == 0.0, "{:?}", s);
            }
        }
    }
}
