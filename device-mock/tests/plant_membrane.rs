//! The membrane of the surgery scenario: no force before contact, a linear spring after, a tear
//! at the set force followed by a fast fall, and the force acting back on the slider.

use pum_device_mock::plant::{MembraneParams, Plant, PlantProfile};

const CONTACT_MM: f64 = 0.5;
const K_N_PER_MM: f64 = 0.3;

fn plant(m: MembraneParams) -> Plant {
    Plant::new(PlantProfile::m663()).with_membrane(m)
}

#[test]
fn force_is_zero_before_contact_and_a_spring_after() {
    let mut p = plant(MembraneParams::pe_film(CONTACT_MM));
    let (mut before, mut after) = (0, 0);
    for _ in 0..1000 {
        p.step(1.5);
        let s = p.state();
        assert_eq!(s.contact_force_n, p.force_n());
        if s.x_mm <= CONTACT_MM {
            assert_eq!(p.force_n(), 0.0, "{s:?}");
            before += 1;
        } else {
            let spring = K_N_PER_MM * (s.x_mm - CONTACT_MM);
            assert!((p.force_n() - spring).abs() <= 1e-15, "{s:?}");
            after += 1;
        }
        assert!(!s.torn);
    }
    assert!(
        before > 10 && after > 10,
        "{before} samples before contact, {after} after"
    );
    // The force acts on the slider: it comes to rest in the membrane, where a free slider runs on.
    let s = p.state();
    assert!(s.stuck && s.contact_force_n > 0.0, "{s:?}");
    // Held by static friction with the membrane pushing back: the net force (volts) lies in the
    // stick band [−0.75, +1.00] V with the membrane's F / 0.2 N/V, and outside it without.
    let t = 4940.0;
    let without = 1.5 * (1.0 - 0.05 * s.theta)
        - 0.85 * 202.0 * s.x_mm / t
        - 0.2 * s.w_mm / 0.05
        - 0.2 * s.theta;
    let with = without - s.contact_force_n / 0.2;
    assert!((-0.75..=1.0).contains(&with), "net {with} V: {s:?}");
    assert!(without > 1.0, "net without membrane {without} V");
    let mut free = Plant::new(PlantProfile::m663());
    for _ in 0..1000 {
        free.step(1.5);
    }
    assert!(free.state().x_mm > s.x_mm + 1.0, "{:?}", free.state());
}

#[test]
fn membrane_tears_at_the_tear_force_and_the_force_falls() {
    let tear_n = 0.05;
    let mut p = plant(MembraneParams::pe_film(CONTACT_MM).tearing_at(tear_n));
    // Substep by substep (50 µs) to see the exact moment.
    let h = 50e-6;
    let mut last_intact_force = 0.0;
    let mut torn = None;
    for _ in 0..40_000 {
        p.advance(2.0, h);
        let s = p.state();
        if s.torn {
            torn = Some(s);
            break;
        }
        assert!(s.contact_force_n < tear_n, "{s:?}");
        last_intact_force = s.contact_force_n;
    }
    let at = torn.expect("the membrane tears");
    let t_tear = at.torn_at_s.unwrap();
    assert_eq!(
        t_tear, at.t_s,
        "tears at the end of the substep where the force reaches it"
    );
    assert!(last_intact_force > 0.9 * tear_n);
    // The force at the tear is the intact spring force and has just reached the tear force.
    let spring = K_N_PER_MM * (at.x_mm - CONTACT_MM);
    assert!((at.contact_force_n - spring).abs() < 1e-15);
    assert!(
        at.contact_force_n >= tear_n && at.contact_force_n < tear_n * 1.01,
        "{at:?}"
    );

    // Within 10 ms (5 decay constants) the load falls to the flaps' residual drag (0.005 N).
    for _ in 0..10 {
        p.step(2.0);
    }
    let later = p.state();
    assert!(later.torn && later.torn_at_s == Some(t_tear));
    assert!(later.x_mm > at.x_mm, "the slider lurches on: {later:?}");
    let spring = K_N_PER_MM * (later.x_mm - CONTACT_MM);
    let decay = (-(later.t_s - t_tear) / 2e-3).exp();
    let expected = spring * decay + 0.005 * (1.0 - decay);
    assert!(
        (later.contact_force_n - expected).abs() < 1e-15,
        "{later:?}"
    );
    assert!(later.contact_force_n < 0.3 * tear_n, "{later:?}");
    // Pushing on through the hole, the force settles at the drag and does not build up again.
    for _ in 0..300 {
        p.step(2.0);
        if p.state().t_s > t_tear + 0.05 {
            assert!((p.force_n() - 0.005).abs() < 1e-10, "{:?}", p.state());
        }
    }
    assert!(p.state().x_mm > CONTACT_MM + 2.0, "{:?}", p.state());

    // Pulled back out of the hole: no force, still torn.
    for _ in 0..2000 {
        p.step(-3.0);
    }
    assert!(p.state().x_mm < CONTACT_MM && p.force_n() == 0.0 && p.state().torn);
    // Reset heals it.
    p.reset();
    assert!(!p.state().torn && p.state().torn_at_s.is_none());
}

#[test]
fn without_a_tear_force_it_never_tears() {
    let mut p = plant(MembraneParams::pe_film(CONTACT_MM));
    let mut max_force: f64 = 0.0;
    for _ in 0..1000 {
        p.step(4.0);
        max_force = max_force.max(p.force_n());
    }
    assert!(max_force > 0.2, "{max_force}");
    assert!(!p.state().torn);
}

#[test]
fn membrane_can_be_removed() {
    let mut p = plant(MembraneParams::pe_film(0.0));
    p.set_position_mm(0.5);
    assert!((p.force_n() - 0.15).abs() < 1e-15);
    assert_eq!(p.membrane().map(|m| m.contact_mm), Some(0.0));
    p.set_membrane(None);
    assert_eq!(p.force_n(), 0.0);
    assert!(p.membrane().is_none());
}
