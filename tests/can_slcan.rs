//! The slcan backend and the sensor rx thread against an slcan adapter with two nodes on a real
//! pty: the open sequence, NMT, SYNC counters across the wrap, every sample paired by counter
//! and decoded to mm and N, firmware ack variants, heartbeat loss and recovery, undecodable
//! lines counted, the adapter vanishing, and the candump hook.

mod can_support;

use std::time::{Duration, Instant};

use can_support::{Acks, SlcanPeer, encoder_counts, force_micronewtons};
use pum_bridge::can::{
    CanBus, CanDirection, CanError, CanSpec, CandumpClock, SamplePairing, SensorEvent, SensorInput,
    SensorRxConfig, format_candump,
};
use pum_protocols::can::{NmtState, Node, SyncCounter};
use std::sync::atomic::Ordering;

fn spec(peer: &SlcanPeer) -> CanSpec {
    peer.spec().parse().unwrap()
}

fn wait_for(
    input: &SensorInput,
    timeout: Duration,
    mut pred: impl FnMut(&SensorEvent) -> bool,
) -> Option<SensorEvent> {
    let deadline = Instant::now() + timeout;
    while let Ok(e) = input.rx.events().recv_deadline(deadline) {
        if pred(&e) {
            return Some(e);
        }
    }
    None
}

#[test]
fn open_sequence_nmt_and_close_are_exactly_the_catalogue() {
    let peer = SlcanPeer::start(Acks::Cr);
    let input = SensorInput::connect(&spec(&peer), SensorRxConfig::default()).unwrap();
    assert_eq!(input.info.backend, "slcan");
    let replies: Vec<(&str, &str)> = input
        .info
        .adapter_replies
        .iter()
        .map(|(c, r)| (c.as_str(), r.as_str()))
        .collect();
    assert_eq!(replies, [("C", "CR"), ("S8", "CR"), ("O", "CR")]);
    let hb = wait_for(&input, Duration::from_secs(2), |e| {
        matches!(
            e,
            SensorEvent::Heartbeat {
                state: NmtState::Operational,
                ..
            }
        )
    });
    assert!(hb.is_some(), "an operational heartbeat after NMT start");
    input.shutdown().unwrap();
    std::thread::sleep(Duration::from_millis(50));
    // C, S8, O; NMT start all (000#0100); NMT stop all (000#0200); C.
    assert_eq!(
        peer.lines(),
        ["C", "S8", "O", "t00020100", "t00020200", "C"]
    );
    peer.stop();
}

#[test]
fn a_thousand_syncs_every_sample_paired_by_counter_across_the_wrap() {
    let peer = SlcanPeer::start(Acks::Cr);
    let mut input = SensorInput::connect(&spec(&peer), SensorRxConfig::default()).unwrap();
    // Let the nodes become operational (the NMT start went first).
    wait_for(&input, Duration::from_secs(2), |e| {
        matches!(
            e,
            SensorEvent::Heartbeat {
                state: NmtState::Operational,
                ..
            }
        )
    })
    .expect("heartbeat");
    let mut pairing = SamplePairing::new();
    let mut counters = Vec::new();
    for k in 0..1000u64 {
        // The write is stamped when it returns, which may be after the answer came: the
        // causal bound is the instant before the send.
        let before = Instant::now();
        let sent = input.master.send_sync().unwrap();
        counters.push(sent.counter);
        pairing.begin(sent.counter);
        let deadline = Instant::now() + Duration::from_millis(500);
        while !pairing.is_complete() {
            let Ok(e) = input.rx.events().recv_deadline(deadline) else {
                break;
            };
            pairing.offer(&e);
        }
        let cycle = pairing.close().unwrap();
        let enc = cycle
            .encoder
            .unwrap_or_else(|| panic!("cycle {k}: no encoder sample"));
        let force = cycle
            .force
            .unwrap_or_else(|| panic!("cycle {k}: no force sample"));
        assert_eq!(enc.sync_counter, Some(sent.counter));
        assert_eq!(enc.counts, encoder_counts(k));
        assert!((enc.position_mm - f64::from(encoder_counts(k)) * 1e-4).abs() < 1e-12);
        assert_eq!(force.micronewtons, force_micronewtons(k));
        assert!((force.force_n - f64::from(force_micronewtons(k)) * 1e-6).abs() < 1e-12);
        assert!(enc.received_at >= before && force.received_at >= before);
    }
    // 1, 2, …, 240, 1, 2, …: the counter wraps to 1, never 0.
    for (k, c) in counters.iter().enumerate() {
        assert_eq!(c.get() as usize, k % 240 + 1);
    }
    assert_eq!(counters[240], SyncCounter::FIRST);
    let counts = pairing.counts(Node::Encoder);
    assert_eq!((counts.on_time, counts.missing, counts.late), (1000, 0, 0));
    assert_eq!(pairing.counts(Node::ForceSensor).on_time, 1000);
    let (rx, bus) = input.shutdown().unwrap();
    assert_eq!(rx.encoder_samples, 1000);
    assert_eq!(rx.force_samples, 1000);
    assert_eq!(
        (rx.decode_failures, rx.unknown_ids, rx.events_dropped),
        (0, 0, 0)
    );
    assert_eq!(bus.lines_undecodable, 0);
    // 1000 SYNC lines of 8 bytes, NMT start/stop, the open sequence and the close.
    assert!(bus.serial_bytes_sent >= 8000, "{bus:?}");
    peer.stop();
}

#[test]
fn adapters_that_ack_with_z_or_not_at_all_work_alike() {
    for acks in [Acks::Z, Acks::Silent] {
        let peer = SlcanPeer::start(acks);
        let mut input = SensorInput::connect(&spec(&peer), SensorRxConfig::default()).unwrap();
        if acks == Acks::Silent {
            assert!(input.info.adapter_replies.iter().all(|(_, r)| r == "none"));
        }
        std::thread::sleep(Duration::from_millis(150));
        for _ in 0..10 {
            input.master.send_sync().unwrap();
            std::thread::sleep(Duration::from_millis(1));
        }
        let mut samples = 0;
        while wait_for(&input, Duration::from_millis(300), |e| {
            matches!(e, SensorEvent::Encoder(_))
        })
        .is_some()
        {
            samples += 1;
            if samples == 10 {
                break;
            }
        }
        assert_eq!(samples, 10, "{acks:?}");
        let (_, bus) = input.shutdown().unwrap();
        match acks {
            Acks::Z => assert!(bus.transmit_acks >= 11, "{bus:?}"),
            _ => assert_eq!(bus.transmit_acks, 0, "{bus:?}"),
        }
        peer.stop();
    }
}

#[test]
fn an_adapter_that_refuses_open_is_named() {
    let peer = SlcanPeer::start(Acks::RefuseOpen);
    let err = CanBus::open(&spec(&peer)).unwrap_err();
    assert!(
        matches!(err, CanError::AdapterRefused { command: "O", .. }),
        "{err:?}"
    );
    assert!(
        err.to_string().contains("the adapter refused O (BEL)"),
        "{err}"
    );
    peer.stop();
}

#[test]
fn a_second_open_of_the_adapter_is_refused() {
    let peer = SlcanPeer::start(Acks::Cr);
    let first = CanBus::open(&spec(&peer)).unwrap();
    let err = CanBus::open(&spec(&peer)).unwrap_err();
    assert!(
        err.to_string()
            .ends_with("is in use by another process (flock)"),
        "{err}"
    );
    drop(first);
    peer.stop();
}

#[test]
fn lost_samples_are_missing_and_a_silent_heartbeat_is_a_lost_node() {
    let peer = SlcanPeer::start(Acks::Cr);
    let mut input = SensorInput::connect(&spec(&peer), SensorRxConfig::default()).unwrap();
    std::thread::sleep(Duration::from_millis(150));
    peer.switches
        .drop_encoder_every
        .store(10, Ordering::Relaxed);
    let mut pairing = SamplePairing::new();
    for _ in 0..240 {
        let sent = input.master.send_sync().unwrap();
        pairing.begin(sent.counter);
        let deadline = Instant::now() + Duration::from_millis(20);
        while !pairing.is_complete() {
            let Ok(e) = input.rx.events().recv_deadline(deadline) else {
                break;
            };
            pairing.offer(&e);
        }
        pairing.close();
    }
    // Counters 10, 20, …, 240: 24 encoder samples dropped.
    assert_eq!(pairing.counts(Node::Encoder).missing, 24);
    assert_eq!(pairing.counts(Node::Encoder).on_time, 216);
    assert_eq!(pairing.counts(Node::ForceSensor).missing, 0);

    peer.switches
        .mute_force_heartbeat
        .store(true, Ordering::Relaxed);
    let lost = wait_for(&input, Duration::from_secs(2), |e| {
        matches!(e, SensorEvent::NodeLost { .. })
    });
    match lost {
        Some(SensorEvent::NodeLost {
            node, silent_ms, ..
        }) => {
            assert_eq!(node, Node::ForceSensor);
            assert!(silent_ms >= 300, "{silent_ms}");
        }
        other => panic!("expected NodeLost, got {other:?}"),
    }
    peer.switches
        .mute_force_heartbeat
        .store(false, Ordering::Relaxed);
    let back = wait_for(&input, Duration::from_secs(2), |e| {
        matches!(e, SensorEvent::NodeRecovered { .. })
    });
    assert!(
        matches!(
            back,
            Some(SensorEvent::NodeRecovered {
                node: Node::ForceSensor,
                state: NmtState::Operational,
                ..
            })
        ),
        "{back:?}"
    );
    let (rx, _) = input.shutdown().unwrap();
    assert_eq!(rx.nodes_lost, 1);
    peer.stop();
}

#[test]
fn emcy_unknown_ids_and_undecodable_lines_are_reported_and_counted() {
    let peer = SlcanPeer::start(Acks::Cr);
    let input = SensorInput::connect(&spec(&peer), SensorRxConfig::default()).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    peer.inject.lock().unwrap().extend_from_slice(
        // EMCY of the force node: code 0x5000, register 0x01, vendor 1 2 3 4 5.
        b"t08280050010102030405\r\
          t7FF0\r\
          xyz\r\
          t1817C8000000000A00\r\
          t1818C8000000040A0000\r",
    );
    let emcy = wait_for(&input, Duration::from_secs(2), |e| {
        matches!(e, SensorEvent::Emcy { .. })
    });
    assert!(
        matches!(
            emcy,
            Some(SensorEvent::Emcy {
                node: Node::ForceSensor,
                code: 0x5000,
                register: 1,
                vendor: [1, 2, 3, 4, 5],
                ..
            })
        ),
        "{emcy:?}"
    );
    std::thread::sleep(Duration::from_millis(50));
    let (rx, bus) = input.shutdown().unwrap();
    assert_eq!(rx.emcys, 1);
    assert_eq!(rx.unknown_ids, 1, "{rx:?}");
    // DLC 7 for 0x181, and reserved status bits set: both refused by the catalogue.
    assert_eq!(rx.decode_failures, 2, "{rx:?}");
    assert_eq!(bus.lines_undecodable, 1, "{bus:?}");
    peer.stop();
}

#[test]
fn the_adapter_vanishing_ends_the_rx_thread_with_a_bus_error() {
    let peer = SlcanPeer::start(Acks::Cr);
    let mut input = SensorInput::connect(&spec(&peer), SensorRxConfig::default()).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    peer.switches.vanish.store(true, Ordering::Relaxed);
    let err = wait_for(&input, Duration::from_secs(2), |e| {
        matches!(e, SensorEvent::BusError { .. })
    });
    match err {
        Some(SensorEvent::BusError { detail, .. }) => {
            assert!(detail.contains("the CAN transport closed"), "{detail}");
        }
        other => panic!("{other:?}"),
    }
    std::thread::sleep(Duration::from_millis(20));
    assert!(!input.rx.is_running());
    assert!(matches!(
        input.master.send_sync(),
        Err(CanError::Closed { .. })
    ));
    assert!(input.shutdown().is_err());
    peer.stop();
}

#[test]
fn the_candump_hook_logs_both_directions() {
    let peer = SlcanPeer::start(Acks::Cr);
    let (log_tx, log_rx) = crossbeam_channel::bounded(1024);
    let mut input = SensorInput::connect(
        &spec(&peer),
        SensorRxConfig {
            log: Some(log_tx),
            ..SensorRxConfig::default()
        },
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(150));
    input.master.send_sync().unwrap();
    wait_for(&input, Duration::from_secs(1), |e| {
        matches!(e, SensorEvent::Force(_))
    });
    input.shutdown().unwrap();
    let clock = CandumpClock::now();
    let entries: Vec<_> = log_rx.try_iter().collect();
    let lines: Vec<String> = entries
        .iter()
        .map(|e| format_candump(e, "slcan0", &clock).unwrap())
        .collect();
    assert!(
        lines.iter().any(|l| l.ends_with(" slcan0 000#0100")),
        "{lines:?}"
    );
    assert!(
        lines.iter().any(|l| l.ends_with(" slcan0 080#01")),
        "{lines:?}"
    );
    assert!(
        lines.iter().any(|l| l.contains(" slcan0 181#")),
        "{lines:?}"
    );
    assert!(
        lines.iter().any(|l| l.ends_with(" slcan0 000#0200")),
        "{lines:?}"
    );
    assert!(entries.iter().any(|e| e.direction == CanDirection::Rx));
    for line in &lines {
        let record = pum_protocols::candump::parse(line.as_bytes()).unwrap();
        assert_eq!(record.iface, "slcan0");
    }
    peer.stop();
}
