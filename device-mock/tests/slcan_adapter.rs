//! The emulated slcan USB-CAN adapter over its pty, as real hosts drive one: python-can's
//! opening sequence written blind, the bridge's sequence, commands refused while open,
//! listen-only, `V`/`N`/`F`, timestamps with `Z1`, a wrong bit rate, transmit acks.

mod common;

use std::time::Duration;

use common::{PATIENCE, Slcan, mock};
use pum_device_mock::MockConfig;
use pum_protocols::can::catalogue::{self, Message};
use pum_protocols::can::{NmtCommand, NmtState};
use pum_protocols::slcan::{Reply, StatusFlags, Terminator};

#[test]
fn python_can_opening_sequence_then_syncs_get_tpdos() {
    let m = mock(MockConfig::default());
    let mut host = Slcan::open(&m);
    // Exactly what python-can 4.6 writes, without reading a single reply in between.
    host.write(b"C\rS8\r\rO\rO\r");
    host.nmt(NmtCommand::Start, 0);
    for c in 1..=5u8 {
        host.sync(c);
    }
    // The replies, in order (frames may already be interleaved after the first O).
    let mut replies = Vec::new();
    let mut tpdo_counters = Vec::new();
    while tpdo_counters.len() < 10 {
        let (text, term) = host.line(PATIENCE).expect("more from the adapter");
        match Reply::parse(&text, term).unwrap() {
            Reply::Frame { frame, timestamp } => {
                assert_eq!(timestamp, None);
                match catalogue::from_frame(&frame).unwrap() {
                    Message::EncoderSample(s) => {
                        tpdo_counters.push((1, s.sync_counter.unwrap().get()))
                    }
                    Message::ForceSample(s) => {
                        tpdo_counters.push((2, s.sync_counter.unwrap().get()))
                    }
                    _ => {}
                }
            }
            other => replies.push(other),
        }
    }
    // C, S8, bare CR, O: OK; the second O: refused (already open), channel stays open.
    assert_eq!(
        replies,
        [Reply::Ok, Reply::Ok, Reply::Ok, Reply::Ok, Reply::Error]
    );
    let want: Vec<(u8, u8)> = (1..=5).flat_map(|c| [(1, c), (2, c)]).collect();
    assert_eq!(tpdo_counters, want);
}

#[test]
fn configuration_only_while_closed_and_queries_any_time() {
    let m = mock(MockConfig::default());
    let mut host = Slcan::open(&m);
    host.write(b"V\r");
    assert_eq!(
        host.line(PATIENCE).unwrap(),
        (b"V1013".to_vec(), Terminator::Cr)
    );
    host.write(b"N\r");
    assert_eq!(
        host.line(PATIENCE).unwrap(),
        (b"NA123".to_vec(), Terminator::Cr)
    );
    host.write(b"F\r");
    assert_eq!(
        host.line(PATIENCE).unwrap(),
        (b"F00".to_vec(), Terminator::Cr)
    );
    // Closed: a frame is refused, configuration is accepted.
    host.write(b"t08010A\r");
    assert_eq!(host.reply(PATIENCE), Some(Reply::Error));
    for cmd in [
        &b"S8\r"[..],
        b"s031C\r",
        b"Z0\r",
        b"M00000000\r",
        b"mFFFFFFFF\r",
        b"S8\r",
    ] {
        host.write(cmd);
        assert_eq!(host.reply(PATIENCE), Some(Reply::Ok), "{cmd:?}");
    }
    host.write(b"O\r");
    assert_eq!(host.reply(PATIENCE), Some(Reply::Ok));
    // Open: configuration is refused, and so are a second open and listen-only.
    for cmd in [
        &b"S6\r"[..],
        b"s031C\r",
        b"Z1\r",
        b"M00000000\r",
        b"m00000000\r",
        b"O\r",
        b"L\r",
        b"X\r",
        b"t12\r",
    ] {
        host.write(cmd);
        let mut got = host.reply(PATIENCE);
        while matches!(got, Some(Reply::Frame { .. })) {
            got = host.reply(PATIENCE);
        }
        assert_eq!(got, Some(Reply::Error), "{cmd:?} while open");
    }
    host.write(b"V\r");
    let mut got = host.reply(PATIENCE);
    while matches!(got, Some(Reply::Frame { .. })) {
        got = host.reply(PATIENCE);
    }
    assert_eq!(
        got,
        Some(Reply::Version {
            hardware: 0x10,
            software: 0x13
        })
    );
    assert!(m.stats().slcan_refused >= 10);
}

#[test]
fn frames_reach_the_host_only_while_open() {
    let m = mock(MockConfig::default());
    let mut host = Slcan::open(&m);
    // Closed: the nodes' heartbeats (every 100 ms) do not come through.
    assert!(host.frames_for(Duration::from_millis(350)).is_empty());
    host.open_channel();
    let frames = host.frames_for(Duration::from_millis(350));
    assert!(frames.len() >= 4, "heartbeats of both nodes: {frames:?}");
    host.write(b"C\r");
    // Drain what was on its way before the close.
    let _ = host.frames_for(Duration::from_millis(50));
    assert!(host.frames_for(Duration::from_millis(350)).is_empty());
}

#[test]
fn listen_only_passes_bus_frames_and_refuses_host_frames() {
    let m = mock(MockConfig::default());
    let mut host = Slcan::open(&m);
    host.write(b"S8\rL\r");
    assert_eq!(host.reply(PATIENCE), Some(Reply::Ok));
    assert_eq!(host.reply(PATIENCE), Some(Reply::Ok));
    let f = host.frame(PATIENCE).expect("a heartbeat while listening");
    assert!(matches!(
        catalogue::from_frame(&f.frame),
        Ok(Message::Heartbeat(h)) if h.state == NmtState::PreOperational
    ));
    host.nmt(NmtCommand::Start, 0);
    host.sync(1);
    let mut bels = 0;
    let deadline = std::time::Instant::now() + Duration::from_millis(400);
    while let Some(r) = host.reply(deadline.saturating_duration_since(std::time::Instant::now())) {
        match r {
            Reply::Error => bels += 1,
            Reply::Frame { frame, .. } => assert!(
                !matches!(catalogue::from_frame(&frame), Ok(Message::EncoderSample(_))),
                "a SYNC went through in listen-only"
            ),
            other => panic!("{other:?}"),
        }
    }
    assert_eq!(bels, 2, "NMT and SYNC refused with BEL");
    assert_eq!(m.stats().syncs, 0);
}

#[test]
fn timestamps_with_z1_count_milliseconds() {
    let m = mock(MockConfig::default());
    let mut host = Slcan::open(&m);
    host.write(b"C\rS8\rZ1\rO\r");
    for _ in 0..4 {
        assert_eq!(host.reply(PATIENCE), Some(Reply::Ok));
    }
    let frames = host.frames_for(Duration::from_millis(450));
    let encoder_beats: Vec<u16> = frames
        .iter()
        .filter(|f| f.frame.raw_id() == 0x701)
        .map(|f| f.timestamp.expect("a timestamp with Z1"))
        .collect();
    assert!(encoder_beats.len() >= 3, "{frames:?}");
    for pair in encoder_beats.windows(2) {
        let dt = (i32::from(pair[1]) - i32::from(pair[0])).rem_euclid(60_000);
        // Heartbeats are 100 ms apart: generous bounds for a loaded machine.
        assert!((50..=300).contains(&dt), "{dt} ms between heartbeats");
    }
    assert!(encoder_beats.iter().all(|&t| t <= 0xEA5F));
}

#[test]
fn a_wrong_bit_rate_sees_only_bus_errors() {
    let m = mock(MockConfig::default());
    let mut host = Slcan::open(&m);
    host.write(b"C\rS6\rO\r");
    for _ in 0..3 {
        assert_eq!(host.reply(PATIENCE), Some(Reply::Ok));
    }
    host.nmt(NmtCommand::Start, 0);
    host.sync(1);
    assert!(host.frames_for(Duration::from_millis(300)).is_empty());
    host.write(b"F\r");
    let Some(Reply::Status(flags)) = host.reply(PATIENCE) else {
        panic!("no F answer");
    };
    assert!(flags.contains(StatusFlags::BUS_ERROR));
    assert_eq!(m.stats().syncs, 0);
    // At the right rate everything works.
    host.write(b"C\rS8\rO\r");
    for _ in 0..3 {
        assert_eq!(host.reply(PATIENCE), Some(Reply::Ok));
    }
    host.nmt(NmtCommand::Start, 0);
    let (enc, _) = host.cycle(7);
    assert_eq!(enc.counts, 90_000, "9.0 mm in 0.1 µm counts");
}

#[test]
fn transmit_acknowledgements_when_asked_for() {
    let m = mock(MockConfig {
        slcan_transmit_ack: true,
        ..MockConfig::default()
    });
    let mut host = Slcan::open(&m);
    host.open_channel();
    host.nmt(NmtCommand::Start, 0);
    let mut got = host.reply(PATIENCE);
    while matches!(got, Some(Reply::Frame { .. })) {
        got = host.reply(PATIENCE);
    }
    assert_eq!(got, Some(Reply::TransmitAck { extended: false }));

    // The default (stock CANable): no acknowledgement, just the TPDOs.
    let m = mock(MockConfig::default());
    let mut host = Slcan::open(&m);
    host.open_channel();
    host.nmt(NmtCommand::Start, 0);
    host.sync(1);
    let mut lines = Vec::new();
    let deadline = std::time::Instant::now() + Duration::from_millis(300);
    while let Some(r) = host.reply(deadline.saturating_duration_since(std::time::Instant::now())) {
        lines.push(r);
    }
    assert!(lines.len() >= 2, "the TPDOs: {lines:?}");
    assert!(
        lines.iter().all(|r| matches!(r, Reply::Frame { .. })),
        "{lines:?}"
    );
}
