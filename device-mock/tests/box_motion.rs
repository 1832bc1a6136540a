//! The box moves the stage like a real one: reference moves that take time (busy byte, `#4`
//! bit 14), then `POS?` in stage coordinates equal to the CAN encoder; `MOV`/`MVR` that really
//! travel and arrive (`ONT?`, `#5`, `#4` bits 13/15); `HLT` mid-move; open-loop `SMO` moving the
//! slider; the limit switch cutting the output.

mod common;

use std::time::{Duration, Instant};

use common::{Gcs, PATIENCE, Slcan, mock};
use pum_device_mock::MockConfig;
use pum_protocols::can::NmtCommand;
use pum_protocols::gcs::{Status, answer, error_code};

/// The settling window of `ONT?` (parameter 0x36, 10 counts of 0.1 µm), mm.
const WINDOW_MM: f64 = 1e-3 + 1e-12;

fn status(g: &mut Gcs) -> Status {
    g.write(&[0x04]);
    answer::status(&g.answer()[..]).expect("#4 answer")
}

#[test]
fn frf_is_busy_for_a_while_then_referenced_in_stage_coordinates() {
    let m = mock(MockConfig {
        start_position_mm: 6.0,
        ..MockConfig::default()
    });
    let mut g = Gcs::open(&m);
    let mut can = Slcan::open(&m);
    can.open_channel();
    can.nmt(NmtCommand::Start, 0);
    assert_eq!(g.position(), 0.0, "unreferenced: 0 at power-on");
    g.ok("SVO 1 1");
    g.ok("FRF 1");
    let t0 = Instant::now();
    let mut busy = 0;
    let mut referencing_bit = false;
    loop {
        // Referencing is one interval from FRF on: what FRF? and #4 said before a busy #7 was
        // said while referencing.
        let frf = g.query("FRF? 1");
        let s = status(&mut g);
        g.write(&[0x07]);
        match g.answer().as_slice() {
            b"\xb0\n" => busy += 1,
            b"\xb1\n" => break,
            other => panic!("#7 answered {other:?}"),
        }
        assert_eq!(frf, b"1=0\n", "not referenced while referencing");
        referencing_bit |= s.contains(Status::REFERENCING | Status::MOVING);
        assert!(t0.elapsed() < PATIENCE * 2, "FRF did not finish");
        std::thread::sleep(Duration::from_millis(20));
    }
    // 3 mm to the switch at 5 mm/s (parameter 0x50) take at least 0.6 s of stage time, and
    // stage time follows the wall clock while the servo is on.
    assert!(
        t0.elapsed() >= Duration::from_millis(550),
        "{:?}",
        t0.elapsed()
    );
    assert!(busy > 5 && referencing_bit);
    assert_eq!(g.query("FRF? 1"), b"1=1\n");
    assert_eq!(g.err(), 0);
    // Referenced at the switch edge, 9.0 mm, and the box now counts in stage coordinates:
    // POS? is the CAN encoder's reading, count for count.
    g.wait_on_target(PATIENCE);
    let pos = g.position();
    assert!((pos - 9.0).abs() < 0.01, "{pos}");
    let (enc, _) = can.cycle(1);
    assert_eq!((pos * 1e4).round() as i32, enc.counts);
    assert_eq!(g.query("MOV? 1"), g.query("POS? 1"));
}

#[test]
fn fnl_references_at_the_negative_limit_switch() {
    let m = mock(MockConfig {
        start_position_mm: 0.3,
        ..MockConfig::default()
    });
    let mut g = Gcs::open(&m);
    g.ok("SVO 1 1");
    g.ok("FNL 1");
    let t0 = Instant::now();
    loop {
        g.write(&[0x07]);
        if g.answer() == b"\xb1\n" {
            break;
        }
        assert!(t0.elapsed() < PATIENCE * 2, "FNL did not finish");
        std::thread::sleep(Duration::from_millis(10));
    }
    assert_eq!(g.query("FRF? 1"), b"1=1\n");
    let pos = g.position();
    // Backed off the switch edge at -0.5 mm: just above it, switch released.
    assert!((-0.5..-0.49).contains(&pos), "{pos}");
    assert!(!status(&mut g).contains(Status::NEGATIVE_LIMIT));
    g.ok("MOV 1 0.5");
    g.wait_on_target(PATIENCE);
    assert!((g.position() - 0.5).abs() <= WINDOW_MM);
}

#[test]
fn mov_and_mvr_travel_at_vel_and_arrive_on_target() {
    let m = mock(MockConfig {
        start_referenced: true,
        ..MockConfig::default()
    });
    let mut g = Gcs::open(&m);
    g.ok("SVO 1 1");
    g.ok("MOV 1 12.5");
    let t0 = Instant::now();
    // While moving: #5 bit 0, #4 bit 13, not on target.
    g.write(&[0x05]);
    assert_eq!(g.answer(), b"1\n");
    let s = status(&mut g);
    assert!(s.contains(Status::MOVING | Status::SERVO_ON) && !s.contains(Status::ON_TARGET));
    assert_eq!(g.query("ONT? 1"), b"1=0\n");
    let mid = g.position();
    assert!(mid < 12.5);
    let took = g.wait_on_target(PATIENCE * 2);
    // 3.5 mm at 10 mm/s and 200 mm/s²: 0.4 s at the least (stage time = wall time here).
    assert!(t0.elapsed() >= Duration::from_millis(390), "{took:?}");
    let pos = g.position();
    assert!(
        (pos - 12.5).abs() <= WINDOW_MM,
        "within the settling window: {pos}"
    );
    assert_eq!(g.query("MOV? 1"), b"1=12.5000000\n");
    // The integrator keeps working against stick–slip: a little later the error is 0 counts.
    common::wait_until("zero position error", PATIENCE, || {
        g.query("POS? 1") == b"1=12.5000000\n"
    });
    g.write(&[0x05]);
    assert_eq!(g.answer(), b"0\n");
    assert!(status(&mut g).contains(Status::ON_TARGET | Status::SERVO_ON));

    g.ok("VEL 1 50");
    g.ok("MVR 1 -4.5");
    assert_eq!(g.query("MOV? 1"), b"1=8.0000000\n");
    let t1 = Instant::now();
    g.wait_on_target(PATIENCE * 2);
    assert!(
        t1.elapsed() >= Duration::from_millis(90),
        "4.5 mm at 50 mm/s"
    );
    assert!((g.position() - 8.0).abs() <= WINDOW_MM);
}

#[test]
fn hlt_brakes_a_move_short_of_its_target() {
    let m = mock(MockConfig {
        start_referenced: true,
        ..MockConfig::default()
    });
    let mut g = Gcs::open(&m);
    g.ok("SVO 1 1");
    g.ok("MOV 1 17");
    std::thread::sleep(Duration::from_millis(200));
    g.fails(b"HLT 1\n", error_code::STOP);
    g.wait_on_target(PATIENCE);
    let pos = g.position();
    assert!(pos > 9.5 && pos < 16.0, "stopped on the way: {pos}");
    let target =
        answer::axis_value::<f64>(&g.query("MOV? 1"), pum_protocols::gcs::Axis::ONE).unwrap();
    assert!(
        (target - pos).abs() <= WINDOW_MM,
        "MOV? is where it stopped"
    );
}

#[test]
fn smo_with_the_servo_off_drives_the_slider_open_loop() {
    let m = mock(MockConfig {
        start_referenced: true,
        ..MockConfig::default()
    });
    let mut g = Gcs::open(&m);
    g.ok("SVO 1 0");
    // 1 V: below the 1.0 V breakaway in +x, the slider stays stuck.
    g.ok("SMO 1 3277");
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(g.position(), 9.0);
    // 3 V: it slides.
    g.ok("SMO 1 9830");
    std::thread::sleep(Duration::from_millis(100));
    g.ok("SMO 1 0");
    let after = g.position();
    assert!(after > 9.5, "{after}");
    std::thread::sleep(Duration::from_millis(100));
    let rest = g.position();
    assert!(
        (rest - after).abs() < 0.3,
        "coasts a little, then sticks: {after} → {rest}"
    );
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(g.position(), rest, "stuck");
    // #5 does not report SMO-driven motion.
    g.ok("SMO 1 -9830");
    g.write(&[0x05]);
    assert_eq!(g.answer(), b"0\n");
    g.ok("SMO 1 0");
}

#[test]
fn a_limit_switch_cuts_the_output_and_refuses_more_into_it() {
    let m = mock(MockConfig {
        start_referenced: true,
        start_position_mm: 18.0,
        ..MockConfig::default()
    });
    let mut g = Gcs::open(&m);
    g.ok("SMO 1 8000");
    common::wait_until("the positive limit switch", PATIENCE, || {
        status(&mut g).contains(Status::POSITIVE_LIMIT)
    });
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(g.query("SMO? 1"), b"1=0\n", "the box cut its output");
    let pos = g.position();
    assert!(
        (18.5..19.0).contains(&pos),
        "on the switch, short of the hard stop: {pos}"
    );
    g.fails(b"SMO 1 5000\n", error_code::ON_LIMIT_SWITCH);
    g.ok("SVO 1 1");
    g.fails(b"MOV 1 18.4\n", error_code::POS_OUT_OF_LIMITS);
    // With the soft limit opened past the switch, a move further into it is refused too.
    g.ok("SPA 1 0x15 18.9");
    g.fails(b"MOV 1 18.9\n", error_code::ON_LIMIT_SWITCH);
    g.ok("SVO 1 0");
    // Driving back out is allowed.
    g.ok("SMO 1 -8000");
    common::wait_until("off the switch", PATIENCE, || {
        !status(&mut g).contains(Status::POSITIVE_LIMIT)
    });
    g.ok("SMO 1 0");
    assert!(m.stats().limit_switch_cuts >= 1);
}

#[test]
fn the_servo_trips_on_a_position_error_beyond_parameter_0x8() {
    let m = mock(MockConfig {
        start_referenced: true,
        ..MockConfig::default()
    });
    let mut g = Gcs::open(&m);
    // A servo that cannot push (0x9 = 100: 0.03 V, far below the breakaway) cannot follow.
    g.ok("SPA 1 0x9 100");
    g.ok("SVO 1 1");
    g.ok("MOV 1 12");
    common::wait_until("the servo to trip", PATIENCE, || g.ask("SVO? 1") == "1=0");
    assert_eq!(g.err(), error_code::MOTION_ERROR);
}
