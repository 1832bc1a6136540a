//! Replays what python-can 4.6 writes when it opens `interface='slcan', bitrate=1000000` —
//! `C\r S8\r \r O\r O\r` — then the bridge's traffic through an emulated adapter: NMT start,
//! SYNC, a `V` query, and the adapter's answers (OK CR, BEL on a refused command, `V1013`,
//! transmit acks of both kinds, received frames with and without timestamps).

use pum_protocols::can::{self, CanFrame, Message, Nmt, NmtCommand, Sync, SyncCounter};
use pum_protocols::slcan::{Bitrate, Command, LineSplitter, Reply, Terminator};

fn split_all(stream: &[u8], chunk: usize) -> Vec<(Vec<u8>, Terminator)> {
    let mut splitter = LineSplitter::new();
    let mut out = Vec::new();
    for piece in stream.chunks(chunk.max(1)) {
        let mut input = piece;
        while let Some(line) = splitter.feed(&mut input) {
            let line = line.unwrap();
            out.push((line.text.to_vec(), line.terminator));
        }
    }
    assert!(splitter.pending().is_empty());
    out
}

#[test]
fn python_can_open_sequence_splits_and_parses() {
    const OPEN: &[u8] = b"C\rS8\r\rO\rO\r";
    let want = [
        Command::Close,
        Command::Bitrate(Bitrate::M1),
        Command::Empty,
        Command::Open,
        Command::Open,
    ];
    for chunk in 1..=OPEN.len() {
        let lines = split_all(OPEN, chunk);
        let got: Vec<Command> = lines
            .iter()
            .map(|(text, term)| {
                assert_eq!(*term, Terminator::Cr);
                Command::parse(text).unwrap()
            })
            .collect();
        assert_eq!(got, want, "chunk {chunk}");
    }
    // And the host encodes the same bytes.
    let mut bytes = Vec::new();
    for c in &want {
        let mut buf = [0; pum_protocols::slcan::MAX_FRAME_LINE];
        bytes.extend_from_slice(c.encode(&mut buf).unwrap());
    }
    assert_eq!(bytes, OPEN);
}

#[test]
fn bridge_traffic_through_an_adapter() {
    // Host → adapter: start the nodes, one SYNC, ask the version, try a bit rate while open.
    let host: &[u8] = b"t00020100\rt080101\rV\rS8\r";
    let commands: Vec<Command> = split_all(host, 4)
        .iter()
        .map(|(t, _)| Command::parse(t).unwrap())
        .collect();
    let Command::Transmit(nmt) = commands[0] else {
        panic!()
    };
    assert_eq!(
        can::from_frame(&nmt),
        Ok(Message::Nmt(Nmt {
            command: NmtCommand::Start,
            node: 0
        }))
    );
    let Command::Transmit(sync) = commands[1] else {
        panic!()
    };
    assert_eq!(
        can::from_frame(&sync),
        Ok(Message::Sync(Sync {
            counter: SyncCounter::new(1)
        }))
    );
    assert_eq!(
        &commands[2..],
        [Command::Version, Command::Bitrate(Bitrate::M1)]
    );

    // Adapter → host: acks (firmwares differ), the version, a BEL for S8 while open, then the
    // two samples of cycle 1 — one line with a timestamp, one in lower case without.
    let adapter: &[u8] = b"z\r\rV1013\r\x07t1818C800000000010000EA5F\rt18285";
    let mut adapter = adapter.to_vec();
    adapter.extend_from_slice(b"0c3000000010000\r");
    for chunk in [1, 2, 7, adapter.len()] {
        let replies: Vec<Reply> = split_all(&adapter, chunk)
            .iter()
            .map(|(t, term)| Reply::parse(t, *term).unwrap())
            .collect();
        assert_eq!(replies.len(), 6, "chunk {chunk}");
        assert_eq!(replies[0], Reply::TransmitAck { extended: false });
        assert_eq!(replies[1], Reply::Ok);
        assert_eq!(
            replies[2],
            Reply::Version {
                hardware: 0x10,
                software: 0x13
            }
        );
        assert_eq!(replies[3], Reply::Error);
        let Reply::Frame {
            frame: enc,
            timestamp: Some(0xea5f),
        } = replies[4]
        else {
            panic!("{:?}", replies[4])
        };
        let Reply::Frame {
            frame: force,
            timestamp: None,
        } = replies[5]
        else {
            panic!("{:?}", replies[5])
        };
        let Ok(Message::EncoderSample(e)) = can::from_frame(&enc) else {
            panic!()
        };
        assert_eq!(
            (e.position_mm(), e.sync_counter),
            (0.02, SyncCounter::new(1))
        );
        let Ok(Message::ForceSample(f)) = can::from_frame::<CanFrame>(&force) else {
            panic!()
        };
        assert_eq!((f.force_n(), f.sync_counter), (0.05, SyncCounter::new(1)));
    }
}
