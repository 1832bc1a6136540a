//! Errors of the CAN catalogue and its unit conversions.

/// A frame is not a message of the catalogue, or a message or value cannot be encoded.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CatalogueError {
    /// The frame has a 29-bit id; the catalogue uses 11-bit ids only.
    #[error("extended id 0x{id:08X}: the catalogue uses 11-bit ids")]
    ExtendedId { id: u32 },
    /// The frame is a remote frame; the catalogue has none.
    #[error("remote frame with id 0x{id:03X}")]
    RemoteFrame { id: u16 },
    /// No catalogue message has this id.
    #[error("id 0x{id:03X} is not in the catalogue")]
    UnknownId { id: u16 },
    /// The frame's data length does not match the message.
    #[error("id 0x{id:03X}: {got} data bytes, expected {expected}")]
    WrongDlc { id: u16, expected: u8, got: usize },
    /// Bits that the catalogue reserves (must be zero) are set.
    #[error("id 0x{id:03X}: reserved bits set: 0x{bits:016X} (little-endian payload)")]
    ReservedNotZero { id: u16, bits: u64 },
    /// The NMT command byte is not one CANopen defines.
    #[error("unknown NMT command 0x{value:02X}")]
    UnknownNmtCommand { value: u8 },
    /// The heartbeat state byte is not one CANopen defines.
    #[error("unknown NMT state 0x{value:02X} in heartbeat")]
    UnknownNmtState { value: u8 },
    /// A SYNC counter (or its echo in a sample) is outside 1..=240.
    #[error("id 0x{id:03X}: SYNC counter {value} outside 1..=240")]
    SyncCounterOutOfRange { id: u16, value: u8 },
    /// An NMT node id is outside 0..=127.
    #[error("node id {node} outside 0..=127")]
    InvalidNode { node: u8 },
    /// The target frame type refused the id or data (`Frame::new` returned `None`).
    #[error("the frame type refused id 0x{id:03X} with {len} data bytes")]
    FrameRejected { id: u16, len: usize },
    /// A value to convert to counts is NaN or infinite.
    #[error("{value} is not a finite number")]
    NotFinite { value: f64 },
    /// A value to convert to counts does not fit in the 32-bit signal.
    #[error("{value} {unit} does not fit in a 32-bit signal")]
    OutOfRange { value: f64, unit: &'static str },
}
