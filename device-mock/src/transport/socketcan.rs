//! The nodes on a kernel CAN interface (`vcan0`, or a real bus through an adapter with a
//! kernel driver), through the `socketcan` crate.
//!
//! One raw socket carries both directions: the kernel delivers every frame sent on the
//! interface by *other* sockets (the bridge's SYNC and NMT) and none of our own, so the nodes
//! never hear themselves.
//!
//! Where the kernel has no CAN at all (the build machines of this project), opening fails
//! with errno 97 (EAFNOSUPPORT from socket(AF_CAN)); a missing interface with errno 19
//! (ENODEV). Both become errors that say what to do: use slcan, or run inside
//! `scripts/vcan-vm.sh`.

use std::sync::atomic::{AtomicBool, Ordering};

use pum_protocols::can::CanFrame;
use pum_protocols::embedded_can::Frame as _;
use socketcan::{CanSocket, Socket};

use super::pty::POLL_INTERVAL;
use crate::error::MockError;
use crate::nodes::bus::{Bus, CanSink};
use crate::rig::Shared;

/// errno of socket(AF_CAN) on a kernel without CAN.
const EAFNOSUPPORT: i32 = 97;
/// errno of opening an interface that does not exist.
const ENODEV: i32 = 19;

/// The nodes' socket on an interface.
pub(crate) struct SocketCanPort {
    socket: CanSocket,
    iface: String,
    closed: AtomicBool,
}

impl SocketCanPort {
    /// Opens a raw CAN socket on `iface`.
    pub(crate) fn open(iface: &str) -> Result<SocketCanPort, MockError> {
        let socket = CanSocket::open(iface).map_err(|e| match e.raw_os_error() {
            Some(EAFNOSUPPORT) => MockError::NoKernelCan {
                iface: iface.to_owned(),
            },
            Some(ENODEV) => MockError::NoCanInterface {
                iface: iface.to_owned(),
            },
            _ => MockError::SocketCan {
                iface: iface.to_owned(),
                source: e,
            },
        })?;
        socket
            .set_read_timeout(POLL_INTERVAL)
            .map_err(|source| MockError::SocketCan {
                iface: iface.to_owned(),
                source,
            })?;
        Ok(SocketCanPort {
            socket,
            iface: iface.to_owned(),
            closed: AtomicBool::new(false),
        })
    }

    /// The nodes vanish from the bus (`can-close`): nothing is sent or received any more.
    pub(crate) fn close(&self) {
        self.closed.store(true, Ordering::Release);
    }

    /// Receives frames for the nodes until the mock stops or the port closes.
    pub(crate) fn run(&self, shared: &Shared, bus: &Bus) {
        while !shared.shutdown.load(Ordering::Relaxed) && !self.closed.load(Ordering::Acquire) {
            match self.socket.read_frame() {
                Ok(frame) => {
                    if let Some(f) =
                        CanFrame::new(frame.id(), frame.data()).filter(|_| !frame.is_remote_frame())
                    {
                        bus.on_host_frame(&f);
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::Interrupted
                    ) => {}
                Err(e) => {
                    log::warn!("pum-mock: socketcan:{}: {e}", self.iface);
                    std::thread::sleep(POLL_INTERVAL);
                }
            }
        }
    }
}

impl CanSink for SocketCanPort {
    fn send(&self, frames: &[CanFrame]) -> bool {
        if self.closed.load(Ordering::Acquire) {
            return false;
        }
        frames.iter().all(|f| {
            socketcan::CanFrame::new(f.id(), f.data()).is_some_and(|frame| {
                self.socket
                    .write_frame(&frame)
                    .inspect_err(|e| log::debug!("pum-mock: socketcan:{}: {e}", self.iface))
                    .is_ok()
            })
        })
    }
}
