//! slcan (Lawicel ASCII over a serial line), both directions: the host side (python-can, the
//! bridge) and the adapter side (the emulated USB-CAN adapter).
//!
//! | direction | encode | decode |
//! |---|---|---|
//! | host → adapter | [`Command::encode`] | [`LineSplitter`] → [`Command::parse`] |
//! | adapter → host | [`Reply::encode`] | [`LineSplitter`] → [`Reply::parse`] |
//!
//! Frames alone: [`encode_frame`] / [`decode_frame`], over any `embedded_can::Frame`.

mod command;
mod error;
mod frame_line;
mod line_splitter;
mod reply;

pub use command::{Bitrate, Command};
pub use error::SlcanError;
pub use frame_line::{MAX_FRAME_LINE, MAX_TIMESTAMP, decode_frame, encode_frame};
pub use line_splitter::{LINE_CAPACITY, Line, LineSplitter, Terminator};
pub use reply::{Reply, StatusFlags};
