//! Replays a candump log of the sensor nodes: boot-up heartbeats, NMT start, six control cycles
//! across the SYNC counter's wrap (238 … 240, 1 … 3) with both TPDOs per cycle, a force-sensor
//! EMCY and faulted sample, heartbeats, NMT stop. The log is parsed line by line, decoded by the
//! catalogue, checked for the cycle pairing the bridge relies on, re-formatted byte for byte,
//! and carried over slcan as an adapter would deliver it.

use pum_protocols::can::{
    CanFrame, EncoderStatus, ForceStatus, Message, NmtCommand, NmtState, Node, SyncCounter,
    from_frame,
};
use pum_protocols::candump;
use pum_protocols::slcan;

const LOG: &str = include_str!("data/sensor_nodes_start_sync_wrap_stop.log");

fn records() -> Vec<(candump::Timestamp, CanFrame, Message)> {
    LOG.lines()
        .map(|line| {
            let rec = candump::parse(line.as_bytes()).unwrap_or_else(|e| panic!("{line}: {e}"));
            assert_eq!(rec.iface, "can0");
            let m = from_frame(&rec.frame).unwrap_or_else(|e| panic!("{line}: {e}"));
            (rec.timestamp, rec.frame, m)
        })
        .collect()
}

#[test]
fn log_decodes_into_paired_cycles() {
    let recs = records();
    assert_eq!(recs.len(), 27);
    let mut started = false;
    let mut sync: Option<SyncCounter> = None;
    let mut cycles = Vec::new();
    let mut last_ts = candump::Timestamp::default();
    for (ts, _, m) in &recs {
        assert!(*ts >= last_ts, "timestamps run forward");
        last_ts = *ts;
        match m {
            Message::Nmt(nmt) => {
                assert_eq!(nmt.node, 0, "NMT addresses all nodes");
                started = nmt.command == NmtCommand::Start;
            }
            Message::Sync(s) => {
                let counter = s.counter.expect("the bridge always sends a counter");
                if let Some(previous) = sync {
                    assert_eq!(
                        previous.next(),
                        counter,
                        "SYNC counter steps and wraps 240 → 1"
                    );
                }
                sync = Some(counter);
                cycles.push((counter.get(), None, None));
            }
            Message::EncoderSample(s) => {
                assert!(started, "no PDO before NMT start");
                assert_eq!(s.sync_counter, sync, "encoder sample answers the last SYNC");
                cycles.last_mut().unwrap().1 = Some((s.position_mm(), s.status));
            }
            Message::ForceSample(s) => {
                assert!(started, "no PDO before NMT start");
                assert_eq!(s.sync_counter, sync, "force sample answers the last SYNC");
                cycles.last_mut().unwrap().2 = Some((s.force_n(), s.status));
            }
            Message::Emcy(e) => {
                assert_eq!(e.node, Node::ForceSensor);
                assert_eq!(e.error_code, 0x5000);
            }
            Message::Heartbeat(h) => {
                let expected = if started {
                    NmtState::Operational
                } else {
                    NmtState::BootUp
                };
                assert_eq!(h.state, expected, "{h:?}");
            }
        }
    }
    assert!(!started, "the log ends with NMT stop");
    let counters: Vec<u8> = cycles.iter().map(|c| c.0).collect();
    assert_eq!(counters, [238, 239, 240, 1, 2, 3]);
    let (pos0, enc0) = cycles[0].1.unwrap();
    assert_eq!(pos0, 0.02);
    assert_eq!(enc0, EncoderStatus::NOT_REFERENCED);
    let (force0, _) = cycles[0].2.unwrap();
    assert_eq!(force0, 0.05);
    let (_, faulted) = cycles[4].2.unwrap();
    assert_eq!(faulted, ForceStatus::SENSOR_FAULT);
    assert!(
        cycles.iter().all(|c| c.1.is_some() && c.2.is_some()),
        "no sample lost"
    );
}

#[test]
fn log_reformats_byte_for_byte() {
    for (line, (ts, frame, _)) in LOG.lines().zip(records()) {
        let mut buf = [0; candump::MAX_LINE];
        assert_eq!(candump::format(ts, "can0", &frame, &mut buf).unwrap(), line);
    }
}

#[test]
fn log_carried_over_slcan_decodes_the_same() {
    // The adapter's side: every frame as a timestamped slcan line, all in one stream.
    let mut stream = Vec::new();
    for (ts, frame, _) in records() {
        let ms = (ts.as_micros() / 1000 % 60_000) as u16;
        let mut buf = [0; slcan::MAX_FRAME_LINE];
        stream.extend_from_slice(slcan::encode_frame(&frame, Some(ms), &mut buf).unwrap());
    }
    // The host's side, in awkward chunks.
    let mut splitter = slcan::LineSplitter::new();
    let mut got = Vec::new();
    for chunk in stream.chunks(5) {
        let mut input = chunk;
        while let Some(line) = splitter.feed(&mut input) {
            let line = line.unwrap();
            let slcan::Reply::Frame { frame, timestamp } =
                slcan::Reply::parse(line.text, line.terminator).unwrap()
            else {
                panic!("not a frame")
            };
            assert!(timestamp.is_some());
            got.push(from_frame(&frame).unwrap());
        }
    }
    let want: Vec<Message> = records().into_iter().map(|r| r.2).collect();
    assert_eq!(got, want);
}
