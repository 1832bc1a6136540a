//! Why a mock could not be started.

use std::path::PathBuf;

use crate::plant::ProfileError;

/// A mock could not be started. Every variant says what to change.
#[derive(Debug, thiserror::Error)]
pub enum MockError {
    /// A configuration value is outside what the mock can do.
    #[error("mock config: {field} = {value} {requirement}")]
    InvalidConfig {
        /// The `MockConfig` field (or CLI flag).
        field: &'static str,
        /// The value given.
        value: String,
        /// What it must be.
        requirement: &'static str,
    },
    /// The plant profile does not validate.
    #[error("mock config: {0}")]
    Profile(#[from] ProfileError),
    /// The membrane of the scenario does not validate.
    #[error("mock config: scenario membrane: {0}")]
    Membrane(ProfileError),
    /// `membrane-tear` needs a membrane to tear.
    #[error("fault membrane-tear needs a membrane: use --scenario membrane (Scenario::Membrane)")]
    TearWithoutMembrane,
    /// A pseudo terminal could not be opened.
    #[error("cannot open a pty for the {what}: {source}")]
    Pty {
        /// Which one (`GCS serial line`, `slcan adapter`).
        what: &'static str,
        /// The OS error.
        source: serialport::Error,
    },
    /// The symlink to a pty could not be created.
    #[error("cannot create the symlink {} -> {}: {source}", path.display(), target.display())]
    Symlink {
        /// The symlink's path.
        path: PathBuf,
        /// The pty it should point to.
        target: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The symlink's path is taken by something that is not a symlink (never overwritten).
    #[error(
        "{} exists and is not a symlink; refusing to replace it (choose another --serial-link / --can path)",
        path.display()
    )]
    LinkPathTaken { path: PathBuf },
    /// The kernel has no CAN support (socket(AF_CAN) fails with EAFNOSUPPORT, errno 97).
    #[error(
        "socketcan:{iface}: this kernel has no CAN support (socket(AF_CAN) fails, errno 97); \
         use --can slcan:PATH (an emulated USB-CAN adapter on a pty), or run inside \
         scripts/vcan-vm.sh, whose kernel has vcan"
    )]
    NoKernelCan {
        /// The interface asked for.
        iface: String,
    },
    /// The CAN interface does not exist (ENODEV, errno 19).
    #[error(
        "socketcan:{iface}: no such interface (errno 19); create it with \
         `ip link add dev {iface} type vcan && ip link set up {iface}` (scripts/vcan.sh), \
         or use --can slcan:PATH"
    )]
    NoCanInterface {
        /// The interface asked for.
        iface: String,
    },
    /// Any other error opening the CAN socket.
    #[error("socketcan:{iface}: {source}")]
    SocketCan {
        /// The interface asked for.
        iface: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A thread could not be spawned.
    #[error("cannot start the {name} thread: {source}")]
    Thread {
        /// The thread's name.
        name: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
}
