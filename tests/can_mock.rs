//! The slcan backend and the sensor rx thread against the mock's emulated slcan adapter and
//! sensor nodes (`pum_device_mock::start`, in process) over a real pty: NMT start, 1000 SYNCs
//! with every sample paired by counter, dropped frames counted as missing, heartbeat loss as a
//! lost node, a sensor fault as EMCY plus status bit, and the adapter vanishing.

use std::time::{Duration, Instant};

use pum_bridge::can::{CanSpec, SamplePairing, SensorEvent, SensorInput, SensorRxConfig};
use pum_device_mock::{Fault, MockConfig, MockHandle};
use pum_protocols::can::{EncoderStatus, NmtState, Node};

fn mock(faults: &[&str]) -> MockHandle {
    pum_device_mock::start(MockConfig {
        faults: faults
            .iter()
            .map(|f| f.parse::<Fault>().unwrap_or_else(|e| panic!("{f}: {e}")))
            .collect(),
        ..MockConfig::default()
    })
    .expect("mock starts")
}

fn connect(handle: &MockHandle) -> SensorInput {
    let spec: CanSpec = handle.can_spec().parse().unwrap();
    SensorInput::connect(&spec, SensorRxConfig::default()).unwrap()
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

/// Runs `n` cycles: SYNC, then wait up to `sample_wait` for both samples.
fn cycles(input: &mut SensorInput, pairing: &mut SamplePairing, n: usize, sample_wait: Duration) {
    for _ in 0..n {
        let sent = input.master.send_sync().unwrap();
        pairing.begin(sent.counter);
        let deadline = Instant::now() + sample_wait;
        while !pairing.is_complete() {
            let Ok(e) = input.rx.events().recv_deadline(deadline) else {
                break;
            };
            pairing.offer(&e);
        }
        pairing.close();
    }
}

#[test]
fn nmt_start_then_1000_syncs_every_sample_paired_by_counter() {
    let handle = mock(&[]);
    let mut input = connect(&handle);
    assert_eq!(input.info.backend, "slcan");
    wait_for(&input, Duration::from_secs(2), |e| {
        matches!(
            e,
            SensorEvent::Heartbeat {
                state: NmtState::Operational,
                ..
            }
        )
    })
    .expect("an operational heartbeat after NMT start");
    let mut pairing = SamplePairing::new();
    let mut positions = Vec::new();
    for k in 0..1000 {
        let sent = input.master.send_sync().unwrap();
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
        assert_eq!(force.sync_counter, Some(sent.counter));
        positions.push(enc.position_mm);
        assert_eq!(force.force_n, 0.0, "free travel: no contact force");
    }
    // Nothing drives the stage: it stands at its start position, 9.0 mm.
    assert!(
        positions.iter().all(|p| (p - 9.0).abs() < 1e-3),
        "{:?}",
        &positions[..3]
    );
    assert_eq!(pairing.counts(Node::Encoder).on_time, 1000);
    assert_eq!(pairing.counts(Node::ForceSensor).on_time, 1000);
    let (rx, bus) = input.shutdown().unwrap();
    assert_eq!((rx.encoder_samples, rx.force_samples), (1000, 1000));
    assert_eq!((rx.decode_failures, rx.unknown_ids), (0, 0), "{rx:?}");
    assert_eq!(bus.lines_undecodable, 0, "{bus:?}");
    let stats = handle.shutdown();
    assert_eq!(stats.syncs, 1000);
    assert_eq!((stats.encoder_tpdos, stats.force_tpdos), (1000, 1000));
}

#[test]
fn dropped_frames_are_counted_missing_and_a_silent_node_is_lost() {
    // The encoder's next 30 frames after 0.3 s are dropped; the force node goes silent
    // (heartbeats too) from 1.0 s for 0.6 s.
    let handle = mock(&[
        "drop-frames:node=encoder,after=0.3,count=30",
        "drop-frames:node=force,after=1.0,for=0.6",
    ]);
    let mut input = connect(&handle);
    std::thread::sleep(Duration::from_millis(350));
    let mut pairing = SamplePairing::new();
    cycles(&mut input, &mut pairing, 200, Duration::from_millis(20));
    let encoder = pairing.counts(Node::Encoder);
    assert!(
        (1..=30).contains(&encoder.missing),
        "the dropped TPDOs are missing: {encoder:?}"
    );
    assert_eq!(encoder.on_time + encoder.missing, 200);
    assert_eq!(pairing.counts(Node::ForceSensor).missing, 0);
    // (The encoder may be lost too: whatever of its 30 dropped frames the SYNCs above did not
    // use up are heartbeats.)
    let lost = wait_for(&input, Duration::from_secs(3), |e| {
        matches!(
            e,
            SensorEvent::NodeLost {
                node: Node::ForceSensor,
                ..
            }
        )
    });
    assert!(
        matches!(lost, Some(SensorEvent::NodeLost { node: Node::ForceSensor, silent_ms, .. }) if silent_ms >= 300),
        "{lost:?}"
    );
    let back = wait_for(&input, Duration::from_secs(3), |e| {
        matches!(
            e,
            SensorEvent::NodeRecovered {
                node: Node::ForceSensor,
                ..
            }
        )
    });
    assert!(
        matches!(
            back,
            Some(SensorEvent::NodeRecovered {
                node: Node::ForceSensor,
                ..
            })
        ),
        "{back:?}"
    );
    let (rx, _) = input.shutdown().unwrap();
    assert!((1..=2).contains(&rx.nodes_lost), "{rx:?}");
    let stats = handle.shutdown();
    assert!(stats.frames_dropped_by_fault >= 30, "{stats:?}");
}

#[test]
fn a_sensor_fault_is_an_emcy_and_a_status_bit() {
    let handle = mock(&["sensor-fault:node=encoder,after=0.3"]);
    let mut input = connect(&handle);
    std::thread::sleep(Duration::from_millis(450));
    let emcy = wait_for(&input, Duration::from_secs(2), |e| {
        matches!(e, SensorEvent::Emcy { .. })
    });
    assert!(
        matches!(emcy, Some(SensorEvent::Emcy { node: Node::Encoder, code, .. }) if code != 0),
        "{emcy:?}"
    );
    input.master.send_sync().unwrap();
    let sample = wait_for(&input, Duration::from_secs(1), |e| {
        matches!(e, SensorEvent::Encoder(_))
    });
    match sample {
        Some(SensorEvent::Encoder(r)) => {
            assert!(r.status.contains(EncoderStatus::SENSOR_FAULT), "{r:?}")
        }
        other => panic!("{other:?}"),
    }
    input.shutdown().unwrap();
    handle.shutdown();
}

#[test]
fn the_adapter_vanishing_is_a_bus_error() {
    let handle = mock(&["can-close:after=0.4"]);
    let input = connect(&handle);
    let err = wait_for(&input, Duration::from_secs(3), |e| {
        matches!(e, SensorEvent::BusError { .. })
    });
    assert!(
        matches!(&err, Some(SensorEvent::BusError { detail, .. }) if detail.contains("the CAN transport closed")),
        "{err:?}"
    );
    assert!(input.shutdown().is_err());
    handle.shutdown();
}
