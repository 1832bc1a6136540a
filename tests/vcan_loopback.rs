//! Frames of the bridge's CAN catalogue survive a round trip through a real kernel CAN interface.
//!
//! This is the first test of the vcan group: it proves that the SocketCAN path (kernel, `vcan0`,
//! `socketcan::CanSocket`, embedded-can's `Frame`) works before the mock's nodes and the bridge
//! are put on it. It needs `vcan0` up, so it only builds with `--features vcan_tests`:
//!
//! ```sh
//! scripts/vcan-tests.sh     # the whole group: here if the kernel has vcan, else in a qemu VM
//! ```
//!
//! Two sockets on one interface see each other's frames (the kernel loops every sent frame back
//! to the other sockets on the interface), just as the bridge and a sensor node would on a bus.
#![cfg(feature = "vcan_tests")]

use std::time::Duration;

use embedded_can::{Frame as _, Id};
use pum_protocols::can::{EncoderSample, EncoderStatus, Message, Sync, SyncCounter, catalogue};
use socketcan::id::{CAN_EFF_FLAG, CAN_RTR_FLAG, CAN_SFF_MASK};
use socketcan::{CanFilter, CanFrame, CanSocket, ShouldRetry, Socket, SocketOptions};

const VCAN: &str = "vcan0";
/// Long enough for a TCG VM on a busy machine, short enough that a lost frame fails at once.
const READ_TIMEOUT: Duration = Duration::from_secs(2);

const SYNC: u16 = 0x080;
const TPDO1_ENCODER: u16 = 0x181;

/// A socket on `vcan0` that receives only standard data frames with exactly these ids (none for
/// an empty list): the tests of this binary run in parallel on one interface and must not see
/// each other's traffic.
fn open(ids: &[u16]) -> CanSocket {
    let socket = CanSocket::open(VCAN).unwrap_or_else(|e| {
        panic!(
            "cannot open {VCAN}: {e} (os error {:?}); set it up with scripts/vcan.sh, \
             or run the test in the VM: scripts/vcan-tests.sh",
            e.raw_os_error()
        )
    });
    let mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
    let filters: Vec<CanFilter> = ids
        .iter()
        .map(|&id| CanFilter::new(u32::from(id), mask))
        .collect();
    if filters.is_empty() {
        socket.set_filter_drop_all().expect("set_filter_drop_all");
    } else {
        socket.set_filters(&filters).expect("set_filters");
    }
    // The socket receives from the moment it is bound, before the filter is set: drop what
    // slipped in meanwhile (seen: another test's SYNC in the queue of a "quiet" socket).
    socket.set_nonblocking(true).expect("set_nonblocking");
    while socket.read_frame().is_ok() {}
    socket.set_nonblocking(false).expect("set_nonblocking");
    socket
        .set_read_timeout(READ_TIMEOUT)
        .expect("set_read_timeout");
    socket
}

/// A frame of the catalogue, encoded by `pum_protocols` (every CAN byte comes from there).
fn frame(message: Message) -> CanFrame {
    catalogue::to_frame(&message).expect("a catalogue message encodes")
}

fn sync(counter: Option<u8>) -> CanFrame {
    frame(Message::Sync(Sync {
        counter: counter.map(|c| SyncCounter::new(c).expect("counter 1..=240")),
    }))
}

/// TPDO1 of encoder node 1: position (0.1 µm counts), status, the SYNC counter it answers.
fn encoder_tpdo(position_counts: i32, status: EncoderStatus, sync_counter: u8) -> CanFrame {
    frame(Message::EncoderSample(EncoderSample {
        counts: position_counts,
        status,
        sync_counter: SyncCounter::new(sync_counter),
    }))
}

fn assert_same(received: &CanFrame, sent: &CanFrame, what: &str) {
    assert!(
        matches!(received, CanFrame::Data(_)),
        "{what}: not a data frame: {received:?}"
    );
    assert_eq!(received.id(), sent.id(), "{what}: id");
    assert!(
        matches!(received.id(), Id::Standard(_)),
        "{what}: not an 11-bit id"
    );
    assert_eq!(received.dlc(), sent.dlc(), "{what}: DLC");
    assert_eq!(received.data(), sent.data(), "{what}: data");
}

#[test]
fn sync_and_encoder_tpdo_arrive_intact_and_in_order() {
    let node = open(&[SYNC, TPDO1_ENCODER]);
    let bridge = open(&[SYNC, TPDO1_ENCODER]);

    // Counter 240 wraps to 1; a SYNC with the counter disabled has DLC 0.
    let sent = [
        sync(Some(239)),
        encoder_tpdo(123_456, EncoderStatus::empty(), 239),
        sync(Some(240)),
        encoder_tpdo(-7, EncoderStatus::NOT_REFERENCED, 240),
        sync(Some(1)),
        encoder_tpdo(i32::MIN, EncoderStatus::SENSOR_FAULT, 1),
        sync(None),
    ];
    for f in &sent {
        bridge.write_frame(f).expect("write_frame");
    }
    for (i, f) in sent.iter().enumerate() {
        let got = node.read_frame().unwrap_or_else(|e| {
            panic!("frame {i} ({f:?}) did not arrive within {READ_TIMEOUT:?}: {e}")
        });
        assert_same(&got, f, &format!("frame {i}"));
    }

    // A socket does not read back what it sent itself (CAN_RAW_RECV_OWN_MSGS is off by
    // default), so the bridge never mistakes its own SYNC for traffic from a node.
    bridge
        .set_read_timeout(Duration::from_millis(200))
        .expect("set_read_timeout");
    let own = bridge.read_frame();
    assert!(
        own.should_retry(),
        "the sender read its own frame back: {own:?}"
    );
}

#[test]
fn a_read_times_out_on_a_quiet_bus() {
    let socket = open(&[]);
    socket
        .set_read_timeout(Duration::from_millis(100))
        .expect("set_read_timeout");
    let result = socket.read_frame();
    assert!(
        result.should_retry(),
        "expected a timeout (EAGAIN), got {result:?}"
    );
}
