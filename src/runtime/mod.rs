//! The 1 kHz cycle over the real stack: SYNC, both samples, the law, the drive write, the record.

pub mod deadline;
pub mod realtime;
pub mod timing;
