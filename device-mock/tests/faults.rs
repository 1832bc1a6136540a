//! Every fault kind does what `--fault` says (pum_device_mock::fault), seen from the host over
//! the real ptys. `at=` faults in lockstep hit an exact cycle; `after=` faults a wall time.

mod common;

use std::io::Read;
use std::time::{Duration, Instant};

use common::{Gcs, PATIENCE, Slcan, mock, next_counter};
use pum_device_mock::{Fault, MockConfig, MockError, Scenario};
use pum_protocols::can::catalogue::{self, Message};
use pum_protocols::can::{NmtCommand, Node};
use pum_protocols::gcs::error_code;

fn with_faults(faults: &[&str]) -> MockConfig {
    MockConfig {
        faults: faults.iter().map(|f| f.parse::<Fault>().unwrap()).collect(),
        ..MockConfig::default()
    }
}

/// Everything the nodes send for one SYNC, up to the force TPDO (sent last), or until `wait`.
fn sync_frames(host: &mut Slcan, counter: u8, wait: Duration) -> Vec<(Message, Instant)> {
    host.sync(counter);
    let deadline = Instant::now() + wait;
    let mut out = Vec::new();
    while let Some(f) = host.frame(deadline.saturating_duration_since(Instant::now())) {
        let msg = catalogue::from_frame(&f.frame).unwrap();
        let last = matches!(msg, Message::ForceSample(s) if s.sync_counter.map(|c| c.get()) == Some(counter));
        if !matches!(msg, Message::Heartbeat(_)) {
            out.push((msg, f.at));
        }
        if last {
            break;
        }
    }
    out
}

fn has_encoder(frames: &[(Message, Instant)]) -> bool {
    frames
        .iter()
        .any(|(m, _)| matches!(m, Message::EncoderSample(_)))
}

fn started(m: &pum_device_mock::MockHandle) -> Slcan {
    let mut host = Slcan::open(m);
    host.open_channel();
    host.nmt(NmtCommand::Start, 0);
    host
}

#[test]
fn drop_frames_with_a_count_hits_exact_cycles_in_lockstep() {
    for _run in 0..2 {
        let m = mock(with_faults(&["drop-frames:node=encoder,at=0.01,count=3"]));
        let mut host = started(&m);
        let mut c = 1;
        let mut missing = Vec::new();
        for n in 0..20 {
            if !has_encoder(&sync_frames(&mut host, c, PATIENCE)) {
                missing.push(n);
            }
            c = next_counter(c);
        }
        assert_eq!(
            missing,
            [10, 11, 12],
            "stage 0.010 s after the first SYNC = SYNC 10"
        );
        // The counters are final once the mock has stopped.
        let s = m.shutdown();
        assert_eq!(
            (s.encoder_tpdos, s.force_tpdos, s.frames_dropped_by_fault),
            (17, 20, 3)
        );
        assert_eq!(s.faults_fired.len(), 1);
    }
}

#[test]
fn drop_frames_for_a_while_silences_the_heartbeat_too() {
    let m = mock(with_faults(&["drop-frames:node=both,after=0.3,for=0.5"]));
    let mut host = Slcan::open(&m);
    host.open_channel();
    let beats: Vec<Instant> = host
        .frames_for(Duration::from_millis(1200))
        .into_iter()
        .filter(|f| f.frame.raw_id() == 0x701)
        .map(|f| f.at)
        .collect();
    let longest = beats
        .windows(2)
        .map(|w| w[1] - w[0])
        .max()
        .expect("heartbeats");
    // A 0.5 s hole in a 100 ms heartbeat: a host's 300 ms node-lost timer fires.
    assert!(longest >= Duration::from_millis(400), "{longest:?}");
    assert!(beats.len() >= 4, "heartbeats before and after the hole");
}

#[test]
fn delay_frames_hold_a_node_back() {
    let m = mock(with_faults(&[
        "delay-frames:node=force,by=40,at=0.005,for=0.003",
    ]));
    let mut host = started(&m);
    let mut c = 1;
    for n in 0..12 {
        let sent = Instant::now();
        let frames = sync_frames(&mut host, c, PATIENCE);
        let force_at = frames
            .iter()
            .find(|(m, _)| matches!(m, Message::ForceSample(_)))
            .map(|(_, at)| *at)
            .expect("the force TPDO comes, late or not");
        assert!(has_encoder(&frames));
        if (5..8).contains(&n) {
            assert!(
                force_at - sent >= Duration::from_millis(40),
                "SYNC {n}: {:?}",
                force_at - sent
            );
        }
        c = next_counter(c);
    }
    // The three TPDOs, and any heartbeat of the force node that fell into the window.
    assert!(m.stats().frames_delayed_by_fault >= 3);
}

#[test]
fn a_stuck_sensor_repeats_its_value_while_the_stage_moves() {
    let m = mock(with_faults(&["stuck-sensor:node=encoder,at=0.03"]));
    let mut gcs = Gcs::open(&m);
    let mut host = started(&m);
    let mut c = 1;
    let mut counts = Vec::new();
    for _ in 0..80 {
        let (enc, _) = host.cycle(c);
        counts.push(enc.counts);
        // 3 V open loop, answered every cycle like the bridge does.
        gcs.write(b"SMO 1 9830\n");
        c = next_counter(c);
    }
    let truth = m.truth();
    assert!(
        truth[79].encoder_mm - truth[30].encoder_mm > 0.01,
        "the stage moved"
    );
    assert!(
        counts[29] != counts[30] || counts[28] != counts[29],
        "moving before"
    );
    assert!(
        counts[30..].iter().all(|&x| x == counts[30]),
        "frozen from SYNC 30 on"
    );
    assert_eq!(counts[30], (truth[30].encoder_mm * 1e4).round() as i32);
}

#[test]
fn a_sensor_fault_without_syncs_is_announced_by_emcy() {
    let m = mock(with_faults(&[
        "sensor-fault:node=encoder,after=0.2,for=0.3",
    ]));
    let mut host = Slcan::open(&m);
    host.open_channel();
    let t0 = Instant::now();
    let emcys: Vec<(u16, Duration)> = host
        .frames_for(Duration::from_millis(900))
        .into_iter()
        .filter_map(|f| match catalogue::from_frame(&f.frame) {
            Ok(Message::Emcy(e)) => {
                assert_eq!(e.node, Node::Encoder);
                Some((e.error_code, f.at - t0))
            }
            _ => None,
        })
        .collect();
    assert_eq!(
        emcys.iter().map(|e| e.0).collect::<Vec<_>>(),
        [0x7300, 0x0000]
    );
    assert!(
        emcys[1].1 - emcys[0].1 >= Duration::from_millis(200),
        "{emcys:?}"
    );
}

#[test]
fn a_force_spike_adds_to_the_reading_for_one_sync_or_a_duration() {
    let m = mock(with_faults(&[
        "force-spike:newtons=0.5,at=0.01",
        "force-spike:newtons=-0.25,at=0.02,for=0.003",
    ]));
    let mut host = started(&m);
    let mut c = 1;
    let mut force = Vec::new();
    for _ in 0..30 {
        force.push(host.cycle(c).1.micronewtons);
        c = next_counter(c);
    }
    let mut want = vec![0; 30];
    want[10] = 500_000;
    want[20..23].copy_from_slice(&[-250_000; 3]);
    assert_eq!(force, want);
    assert!(
        m.truth().iter().all(|t| t.force_n == 0.0),
        "the truth has no spike"
    );
}

#[test]
fn serial_garbage_goes_out_in_front_of_the_next_answer_and_is_seeded() {
    let mut seen = Vec::new();
    for _ in 0..2 {
        let m = mock(with_faults(&["serial-garbage:after=0.1,bytes=7"]));
        let mut g = Gcs::open(&m);
        assert_eq!(g.query("POS? 1"), b"1=0.0000000\n", "clean before");
        std::thread::sleep(Duration::from_millis(200));
        g.write(b"POS? 1\n");
        let got = g.read_for(Duration::from_millis(300));
        assert_eq!(got.len(), 7 + 12, "{got:?}");
        assert!(got.ends_with(b"1=0.0000000\n"));
        seen.push(got);
        assert_eq!(g.query("POS? 1"), b"1=0.0000000\n", "only once");
    }
    assert_eq!(seen[0], seen[1], "same seed, same garbage");
}

#[test]
fn serial_cut_stops_the_next_answer_halfway() {
    let m = mock(with_faults(&["serial-cut:after=0.1"]));
    let mut g = Gcs::open(&m);
    std::thread::sleep(Duration::from_millis(200));
    g.write(b"POS? 1\n");
    assert_eq!(
        g.read_for(Duration::from_millis(300)),
        b"1=0.00",
        "6 of 12 bytes, no LF"
    );
    assert_eq!(g.query("ERR?"), b"0\n");
}

#[test]
fn a_silent_box_neither_executes_nor_answers() {
    let m = mock(with_faults(&["box-silent:after=0.3,for=0.4"]));
    let mut g = Gcs::open(&m);
    assert_eq!(g.query("SVO? 1"), b"1=0\n");
    std::thread::sleep(Duration::from_millis(400));
    g.write(b"*IDN?\nSVO 1 1\nFOO\n");
    assert_eq!(g.read_for(Duration::from_millis(150)), b"", "silent");
    std::thread::sleep(Duration::from_millis(400));
    assert_eq!(g.query("SVO? 1"), b"1=0\n", "SVO 1 1 was ignored");
    assert_eq!(g.err(), 0, "and so was FOO");
    assert_eq!(m.stats().commands_ignored, 3);
}

#[test]
fn pty_close_hangs_up_the_host_and_removes_the_symlink() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("ttyC867");
    let m = mock(MockConfig {
        serial_link: Some(link.clone()),
        ..with_faults(&["pty-close:after=0.3"])
    });
    assert_eq!(m.serial_path(), link);
    let mut g = Gcs::open(&m);
    assert_eq!(g.query("CSV?"), b"2.0\n");
    let t0 = Instant::now();
    let mut buf = [0u8; 64];
    let err = loop {
        match g.port.read(&mut buf) {
            Ok(0) => break std::io::Error::other("end of file"),
            Ok(_) => panic!("unexpected bytes"),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {
                assert!(t0.elapsed() < PATIENCE, "the pty did not close");
            }
            Err(e) => break e,
        }
    };
    assert!(
        t0.elapsed() >= Duration::from_millis(250),
        "closed too early: {err}"
    );
    assert!(
        !link.exists(),
        "the symlink is gone, like an unplugged /dev/ttyUSB0"
    );
    assert!(m.stats().faults_fired[0].starts_with("pty-close:after=0.3"));
}

#[test]
fn can_close_makes_the_adapter_vanish() {
    let dir = tempfile::tempdir().unwrap();
    let link = dir.path().join("ttyCAN");
    let m = mock(MockConfig {
        can: pum_device_mock::CanTransport::Slcan {
            link: Some(link.clone()),
        },
        ..with_faults(&["can-close:after=0.3"])
    });
    assert_eq!(m.can_spec(), format!("slcan:{}", link.display()));
    let mut host = Slcan::open(&m);
    host.open_channel();
    let t0 = Instant::now();
    let mut buf = [0u8; 256];
    loop {
        match host.port.read(&mut buf) {
            Ok(0) => break,
            Ok(_) => {} // heartbeats until the adapter goes
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {
                assert!(t0.elapsed() < PATIENCE, "the adapter did not vanish");
            }
            Err(_) => break,
        }
    }
    assert!(t0.elapsed() >= Duration::from_millis(250));
    assert!(!link.exists());
}

#[test]
fn membrane_tear_overrides_the_scenarios_tear_force() {
    let peak = |faults: &[&str]| {
        let m = mock(MockConfig {
            scenario: Scenario::default_membrane(),
            start_position_mm: 9.8,
            ..with_faults(faults)
        });
        let mut gcs = Gcs::open(&m);
        let mut host = started(&m);
        let mut c = 1;
        let mut force = Vec::new();
        for _ in 0..300 {
            force.push(host.cycle(c).1.force_n());
            // 1.6 V: the slider slides into the membrane (sliding friction 0.7 V; the film
            // would hold it at about 0.17 N, beyond the default 0.12 N tear).
            gcs.write(b"SMO 1 5243\n");
            c = next_counter(c);
        }
        let torn = m.truth().iter().position(|t| t.membrane_torn);
        let max = force.iter().copied().fold(0.0, f64::max);
        (max, torn, *force.last().unwrap())
    };
    let (max, torn, last) = peak(&["membrane-tear:force=0.05"]);
    assert!(torn.is_some(), "torn");
    // Sampled every 1 ms: the last sample before the tear is within a millisecond's rise
    // (a few mN here) below the 0.05 N it tore at.
    assert!(
        (0.04..=0.05).contains(&max),
        "peak {max} N at a 0.05 N tear"
    );
    assert!(last < 0.01, "after the tear only the flaps' drag: {last} N");
    // The scenario's own tear force (0.12 N) is higher: the same push gets further.
    let (max_default, _, _) = peak(&[]);
    assert!((0.1..=0.12).contains(&max_default), "{max_default}");

    let err = pum_device_mock::start(with_faults(&["membrane-tear:force=0.05"])).unwrap_err();
    assert!(matches!(err, MockError::TearWithoutMembrane), "{err}");
    assert!(err.to_string().contains("--scenario membrane"));
}

#[test]
fn faults_are_refused_with_the_bad_key_named() {
    let err = "drop-frames:node=left,at=1".parse::<Fault>().unwrap_err();
    assert_eq!(
        err.to_string(),
        "fault drop-frames: node=left must be encoder, force or both"
    );
    // A failing GCS command is unaffected by faults on other parts.
    let m = mock(with_faults(&["drop-frames:node=both,after=0"]));
    let mut g = Gcs::open(&m);
    g.fails(b"FOO\n", error_code::UNKNOWN_COMMAND);
}
