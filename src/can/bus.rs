//! One CAN bus, two backends, split in halves: the receive half for the rx thread, the
//! transmit half for the cycle thread's SYNC and NMT.
//!
//! Both backends deliver `pum_protocols::can::CanFrame`, a plain value implementing
//! `embedded_can::Frame` (SocketCAN frames are converted through that trait), so the same
//! catalogue decoder serves both.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use embedded_can::Frame;
use pum_protocols::can::CanFrame;

use super::{CanError, CanSpec, slcan_bus, socketcan_bus};

/// A frame and when the receive half got it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReceivedFrame {
    pub frame: CanFrame,
    /// When it was read (for slcan: when the read that completed its line returned).
    pub at: Instant,
}

/// The receive half of a bus.
pub trait FrameReceiver: Send {
    /// The next frame, waiting at most `timeout`; `Ok(None)` when none came. An error means
    /// the transport is gone or broken; the caller stops.
    fn receive(&mut self, timeout: Duration) -> Result<Option<ReceivedFrame>, CanError>;
}

/// The transmit half of a bus.
pub trait FrameSender: Send {
    /// Sends one frame; returns when it was handed to the transport. Never allocates.
    fn send(&mut self, frame: &CanFrame) -> Result<Instant, CanError>;

    /// Leaves the bus cleanly (slcan: `C`). Called once at shutdown.
    fn close(&mut self) -> Result<(), CanError> {
        Ok(())
    }
}

/// What the bus is and how it was opened.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct BusInfo {
    /// The spec it was opened from.
    pub spec: CanSpec,
    /// `socketcan` or `slcan`.
    pub backend: &'static str,
    /// The interface name for candump lines.
    pub candump_iface: String,
    /// slcan: how the adapter answered the open sequence (`C`, `S8`, `O`): `"CR"`, `"BEL"`
    /// or `"none"` each (stock CANable firmware answers nothing).
    pub adapter_replies: Vec<(String, String)>,
    /// slcan: the serial baud set.
    pub serial_baud: Option<u32>,
    /// How the sensors are read and what their start-up did (set once the nodes are started).
    pub sensors: Option<super::SensorSetup>,
}

/// Counters shared by both halves and the rx thread.
#[derive(Debug, Default)]
pub struct BusCounters {
    pub frames_received: AtomicU64,
    pub frames_sent: AtomicU64,
    /// slcan lines that are not a frame or a known reply (skipped).
    pub lines_undecodable: AtomicU64,
    /// slcan BEL replies (the adapter refused something, e.g. a transmit while bus-off).
    pub adapter_errors: AtomicU64,
    /// slcan transmit acknowledgements (`z`, `Z` or a bare CR).
    pub transmit_acks: AtomicU64,
    /// Bytes read from the slcan serial line.
    pub serial_bytes_received: AtomicU64,
    /// Bytes written to the slcan serial line.
    pub serial_bytes_sent: AtomicU64,
}

impl BusCounters {
    /// A snapshot.
    pub fn snapshot(&self) -> BusStats {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        BusStats {
            frames_received: g(&self.frames_received),
            frames_sent: g(&self.frames_sent),
            lines_undecodable: g(&self.lines_undecodable),
            adapter_errors: g(&self.adapter_errors),
            transmit_acks: g(&self.transmit_acks),
            serial_bytes_received: g(&self.serial_bytes_received),
            serial_bytes_sent: g(&self.serial_bytes_sent),
        }
    }

    pub(super) fn add(counter: &AtomicU64, n: u64) {
        counter.fetch_add(n, Ordering::Relaxed);
    }
}

/// A snapshot of [`BusCounters`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct BusStats {
    pub frames_received: u64,
    pub frames_sent: u64,
    /// slcan lines skipped as undecodable.
    pub lines_undecodable: u64,
    /// slcan BEL replies.
    pub adapter_errors: u64,
    /// slcan transmit acknowledgements.
    pub transmit_acks: u64,
    /// Bytes read from the slcan serial line.
    pub serial_bytes_received: u64,
    /// Bytes written to the slcan serial line.
    pub serial_bytes_sent: u64,
}

/// An open bus, in halves.
pub struct CanBus {
    /// For the rx thread.
    pub receiver: Box<dyn FrameReceiver>,
    /// For the cycle thread (SYNC, NMT).
    pub sender: Box<dyn FrameSender>,
    /// What it is.
    pub info: BusInfo,
    /// Counters of both halves.
    pub counters: Arc<BusCounters>,
}

impl std::fmt::Debug for CanBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CanBus").field("info", &self.info).finish()
    }
}

impl CanBus {
    /// Opens the bus `spec` names.
    pub fn open(spec: &CanSpec) -> Result<CanBus, CanError> {
        match spec {
            CanSpec::SocketCan { iface } => socketcan_bus::open(iface),
            CanSpec::Slcan { path, baud } => slcan_bus::open(path, *baud),
        }
    }
}

/// Any `embedded_can::Frame` as this crate's plain frame (every classic frame converts).
pub fn to_plain<F: Frame>(frame: &F) -> Option<CanFrame> {
    if frame.is_remote_frame() {
        CanFrame::new_remote(frame.id(), frame.dlc())
    } else {
        CanFrame::new(frame.id(), frame.data())
    }
}
