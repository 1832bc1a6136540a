//! CAN input: the encoder and force sensor nodes over SocketCAN or slcan.
//!
//! - [`CanSpec`]: `socketcan:IFACE` or `slcan:PATH[@BAUD]`, the one syntax of every `--can`.
//! - [`bus`]: one bus over `embedded_can::Frame` frames (this crate uses
//!   `pum_protocols::can::CanFrame`) with two backends, each split into a receive half for the rx
//!   thread and a transmit half for the cycle thread: [`socketcan_bus`] and [`slcan_bus`].
//! - [`CanMaster`]: the transmit side's CANopen roles: NMT master (`01 00` start all, `02 00`
//!   stop all) and SYNC producer (counter 1…240).
//! - [`SensorRx`]: the rx thread: decodes encoder and force samples into timestamped values in
//!   mm and N with their SYNC counter and status, monitors heartbeats (a node silent for 300 ms
//!   is lost), reports EMCYs, counts what does not decode, and sends [`SensorEvent`]s over a
//!   bounded channel to the cycle thread.
//! - [`SamplePairing`]: pairs the samples of a cycle with its SYNC — by the counter they echo,
//!   or by time for nodes that echo none — and counts late and missing ones per node.
//! - [`SensorProfile`] (`--sensors FILE`): what the nodes are and how to read them; the
//!   [`ProfileDecoder`](profile_decoder::ProfileDecoder) the rx thread uses for it; the
//!   [`SdoClient`](sdo_client::SdoClient); the start-up over SDO before any motion
//!   ([`sensor_startup`]); the SDO reads and the diagnosis of `probe` ([`sensor_probe`]).
//! - [`bus_load`]: bits on the wire (with worst-case stuffing) and the load they make.
//! - [`can_log`]: the raw-frame hook for the recorder's candump log.
//! - [`SensorInput`]: all of it connected in one call.
//!
//! Every byte is produced and parsed by `pum_protocols` (catalogue, slcan, candump).

pub mod bus;
pub mod bus_load;
pub mod can_log;
mod error;
pub mod heartbeat;
mod master;
pub mod profile_decoder;
pub mod sample_pairing;
pub mod sdo_client;
mod sensor_event;
mod sensor_input;
pub mod sensor_probe;
mod sensor_profile;
pub mod sensor_profile_file;
mod sensor_rx;
pub mod sensor_startup;
pub mod slcan_bus;
pub mod socketcan_bus;
mod spec;

pub use bus::{BusInfo, BusStats, CanBus, FrameReceiver, FrameSender, ReceivedFrame};
pub use can_log::{CanDirection, CanLogEntry, CandumpClock, format_candump, write_candump};
pub use error::CanError;
pub use master::{CanMaster, SyncSent};
pub use sample_pairing::{CycleSamples, NodeSampleCounts, SamplePairing};
pub use sensor_event::{EncoderReading, ForceReading, SdoAnswer, SensorEvent};
pub use sensor_input::{Gathered, SampleWait, SensorInput};
pub use sensor_profile::{
    NodeIds, PairingMode, SdoEntry, SdoValue, SensorNode, SensorProfile, StatusBits, role_name,
};
pub use sensor_profile_file::{ProfileProblem, SensorProfileError};
pub use sensor_rx::{SensorRx, SensorRxConfig, SensorRxStats};
pub use sensor_startup::SensorSetup;
pub use spec::CanSpec;
