//! Properties of the references: analytic derivatives agree with finite differences of the
//! position, sequences are continuous at their joints, point-to-point moves start and end at rest.

use proptest::prelude::*;
use pum_bridge::reference::{
    ConstantVelocity, PointToPoint, Reference, Sequence, Sine, Step, Triangle,
};

/// Central differences of position and velocity at `t` with step `h`.
fn differences(r: &Reference, t: f64, h: f64) -> (f64, f64) {
    let (before, after) = (r.sample(t - h), r.sample(t + h));
    (
        (after.position_mm - before.position_mm) / (2.0 * h),
        (after.velocity_mm_s - before.velocity_mm_s) / (2.0 * h),
    )
}

/// |analytic − finite difference| within a relative tolerance of the signal's scale.
fn assert_derivatives(
    r: &Reference,
    t: f64,
    h: f64,
    velocity_scale: f64,
    acceleration_scale: f64,
    tolerance: f64,
) {
    let s = r.sample(t);
    let (dx, dv) = differences(r, t, h);
    prop_assert_close(
        s.velocity_mm_s,
        dx,
        tolerance * velocity_scale.max(1e-9),
        "x'",
        t,
    );
    prop_assert_close(
        s.acceleration_mm_s2,
        dv,
        tolerance * acceleration_scale.max(1e-9),
        "x''",
        t,
    );
}

fn prop_assert_close(a: f64, b: f64, tolerance: f64, what: &str, t: f64) {
    assert!(
        (a - b).abs() <= tolerance,
        "{what} at t = {t}: analytic {a}, finite difference {b}"
    );
}

proptest! {
    #[test]
    fn sine_derivatives(a in -3.0..3.0f64, f in 0.1..20.0f64, phase in -3.2..3.2f64, offset in -5.0..5.0f64, t in 0.0..2.0f64) {
        let sine = Sine { amplitude_mm: a, frequency_hz: f, phase_rad: phase, offset_mm: offset };
        let h = 1e-5 / f;
        let r = Reference::from(sine);
        assert_derivatives(&r, t, h, sine.peak_velocity_mm_s(), sine.peak_acceleration_mm_s2(), 1e-5);
        prop_assert!((r.sample(0.0).position_mm - (offset + a * phase.sin())).abs() < 1e-12);
    }

    #[test]
    fn triangle_derivatives_away_from_corners(a in 0.01..3.0f64, f in 0.1..20.0f64, phase in -3.2..3.2f64, t in 0.0..2.0f64) {
        let tri = Triangle { amplitude_mm: a, frequency_hz: f, phase_rad: phase, offset_mm: 0.0 };
        let h = 1e-6 / f;
        // Skip instants within 2h of a corner (phase fraction 0.25 or 0.75).
        let p = (f * t + phase / (2.0 * std::f64::consts::PI)).rem_euclid(1.0);
        prop_assume!((p - 0.25).abs() > 4e-6 && (p - 0.75).abs() > 4e-6);
        let r = Reference::from(tri);
        assert_derivatives(&r, t, h, tri.peak_velocity_mm_s(), 1.0, 1e-6);
        prop_assert!(r.sample(t).position_mm.abs() <= a * (1.0 + 1e-12));
    }

    #[test]
    fn constant_velocity_derivatives(x0 in -5.0..5.0f64, v in -50.0..50.0f64, t in 0.0..2.0f64) {
        let r = Reference::from(ConstantVelocity::new(x0, v));
        assert_derivatives(&r, t, 1e-5, v.abs(), 1.0, 1e-6);
    }

    #[test]
    fn point_to_point_derivatives_and_endpoints(a in -5.0..5.0f64, b in -5.0..5.0f64, d in 0.01..3.0f64, tau in 0.0..1.0f64) {
        let m = PointToPoint::new(a, b, d).unwrap();
        let r = Reference::from(m);
        let h = 1e-6 * d;
        let t = (tau * d).clamp(2.0 * h, d - 2.0 * h);
        assert_derivatives(&r, t, h, m.peak_velocity_mm_s(), m.peak_acceleration_mm_s2(), 1e-5);
        for (t_end, x_end) in [(0.0, a), (d, b)] {
            let s = r.sample(t_end);
            prop_assert!((s.position_mm - x_end).abs() <= 1e-12 * (1.0 + x_end.abs()));
            prop_assert!(s.velocity_mm_s.abs() <= 1e-12 && s.acceleration_mm_s2.abs() <= 1e-12);
        }
        // Approaching the ends, the interior formulas also tend to rest.
        for t_near in [1e-9 * d, d * (1.0 - 1e-9)] {
            let s = r.sample(t_near);
            prop_assert!(s.velocity_mm_s.abs() <= 1e-6 * m.peak_velocity_mm_s().max(1e-9));
            prop_assert!(s.acceleration_mm_s2.abs() <= 1e-6 * m.peak_acceleration_mm_s2().max(1e-9));
        }
        prop_assert!(r.sample(tau * d).velocity_mm_s.abs() <= m.peak_velocity_mm_s() * (1.0 + 1e-12));
        prop_assert!(r.sample(tau * d).acceleration_mm_s2.abs() <= m.peak_acceleration_mm_s2() * (1.0 + 1e-9));
    }

    #[test]
    fn sequence_is_continuous_at_joints(
        start in -2.0..2.0f64,
        kinds in prop::collection::vec((0u8..5, -2.0..2.0f64, 0.05..0.5f64), 1..8),
        probe in 0.0..1.0f64,
    ) {
        let mut s = Sequence::new(start).unwrap();
        for (kind, value, duration) in kinds {
            match kind {
                0 => { s.move_to(value, duration).unwrap(); }
                1 => { s.hold(duration).unwrap(); }
                2 => { s.ramp(value, duration).unwrap(); }
                3 => { s.push(Sine { phase_rad: value, ..Sine::new(0.5, 3.0) }, duration).unwrap(); }
                _ => { s.push(Triangle::new(value, 2.0), duration).unwrap(); }
            }
        }
        prop_assert_eq!(s.sample(0.0).position_mm, start);
        let eps = 1e-9;
        for joint in s.segments().iter().skip(1) {
            let t = joint.start_s();
            let (left, right) = (s.sample(t - eps), s.sample(t));
            let slope = left.velocity_mm_s.abs().max(right.velocity_mm_s.abs()) + 1.0;
            prop_assert!((left.position_mm - right.position_mm).abs() <= 10.0 * eps * slope,
                "jump at {}: {} → {}", t, left.position_mm, right.position_mm);
            prop_assert!((right.position_mm - joint.start_mm()).abs() <= 1e-12 * (1.0 + joint.start_mm().abs()));
        }
        let end = s.duration_s();
        prop_assert!((s.sample(end - eps).position_mm - s.end_position_mm()).abs() <= 1e-6);
        prop_assert_eq!(s.sample(end + 1.0).position_mm, s.end_position_mm());
        // Inside a segment the sequence's derivatives are its segment's.
        let t = probe * end;
        if let Some((i, tau)) = s.segment_at(t) {
            let seg = &s.segments()[i];
            let inner = seg.reference().sample(tau);
            let outer = s.sample(t);
            prop_assert_eq!(inner.velocity_mm_s, outer.velocity_mm_s);
            prop_assert_eq!(inner.acceleration_mm_s2, outer.acceleration_mm_s2);
        }
    }
}

#[test]
fn step_holds_then_jumps() {
    let r = Reference::from(Step::new(0.0, 0.5, 0.1));
    assert_eq!(r.sample(0.099).position_mm, 0.0);
    assert_eq!(r.sample(0.1).position_mm, 0.5);
    assert_eq!(r.sample(0.2).velocity_mm_s, 0.0);
    assert_eq!(r.peak_velocity_mm_s(), f64::INFINITY);
}

#[test]
fn waves_start_at_zero_going_up() {
    let sine = Reference::from(Sine::new(2.0, 5.0));
    let tri = Reference::from(Triangle::new(2.0, 5.0));
    for r in [&sine, &tri] {
        let s = r.sample(0.0);
        assert_eq!(s.position_mm, 0.0, "{}", r.name());
        assert!(s.velocity_mm_s > 0.0, "{}", r.name());
    }
    assert_eq!(tri.sample(0.0).velocity_mm_s, 4.0 * 2.0 * 5.0);
    assert!(
        (tri.sample(0.05).position_mm - 2.0).abs() < 1e-12,
        "peak at 1/(4f)"
    );
    assert!(
        (tri.sample(0.15).position_mm + 2.0).abs() < 1e-12,
        "trough at 3/(4f)"
    );
    assert!(Reference::from(Sine::new(1.0, -1.0)).validate().is_err());
}
