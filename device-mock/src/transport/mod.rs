//! How the host reaches the mock: pseudo terminals (the GCS line and the slcan adapter) and a
//! kernel CAN interface.

pub(crate) mod pty;
pub(crate) mod slcan_adapter;
pub(crate) mod socketcan;
