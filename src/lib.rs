//! pum-bridge: the host side of a hardware-in-the-loop motion bridge for a PI M-663 piezoelectric
//! ultrasonic motor stage on a PI C-867 controller box.

pub mod can;
pub mod cli;
pub mod control;
pub mod demo;
pub mod gcs;
pub mod identify;
pub mod job;
pub mod metrics;
pub mod paper;
pub mod plant;
pub mod probe;
pub mod record;
pub mod reference;
pub mod report;
pub mod runtime;
pub mod serial_port;
pub mod sim;
pub mod soak;
pub mod stop_reason;
pub mod surgery;
