//! The C-867 driver: GCS 2.0 over the box's serial line (RS-232 or USB), with `serialport`.
//!
//! - The line is opened exclusively by [`crate::serial_port`] (`flock`, because `TIOCEXCL` does
//!   not stop root), 8N1, no flow control, explicit timeouts on every read.
//! - [`C867`]: connect (drain, `*IDN?`, `CSV?`, `SAI?`, `ERR?`), [`BoxInfo`], and typed calls for
//!   setup and shutdown. Every setup command is followed by `ERR?`; a query that times out is
//!   followed by `ERR?` to learn why (a box answers nothing to a failed query); timeouts and
//!   garbage resynchronise the line and come back as typed [`DriverError`]s.
//! - [`RunLink`]: the serial side of the run phase: a writer thread that writes each `SMO` at
//!   once from a bounded queue the cycle thread only `try_send`s into, and a reader thread that
//!   parses the low-rate `ERR?` polls and reports [`LinkEvent`]s.
//! - [`LinkBudget`]: what the line can carry at a cycle rate, and the delay it adds.
//! - [`transcript`]: the serial transcript entries both sides can send to a recorder.
//!
//! Every byte is produced and parsed by `pum_protocols::gcs`; nothing here formats GCS itself.

mod box_info;
mod c867;
mod error;
pub mod link_budget;
pub mod link_detect;
mod run_link;
mod serial_link;
pub mod transcript;

pub use crate::serial_port::PortError;
pub use box_info::{BoxInfo, ErrorState, TravelLimits};
pub use c867::{C867, DriverConfig, DriverStats, ReferenceKind};
pub use error::{DriverError, RunLinkError};
pub use link_budget::{LinkBudget, Verdict};
pub use run_link::{
    DriveCommand, DriveHandle, DriveRefused, LinkEvent, LinkSide, RunLink, RunLinkConfig,
    RunLinkStats,
};
pub use serial_link::{SerialLink, SerialLinkError};
pub use transcript::{
    Direction, SerialLogEntry, TranscriptLines, format_serial_line, format_serial_log_line,
    write_escaped, write_serial_line,
};
