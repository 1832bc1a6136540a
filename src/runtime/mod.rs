//! The 1 kHz cycle over the real stack: SYNC, both samples, the law, the drive write, the record.
//!
//! - [`session::run`]: a whole run — [`setup::connect`] (link budget, box, sensors with both
//!   heartbeats, the first samples), [`setup::prepare_motion`] (travel limits, servo off,
//!   output 0, `ERR?` = 0, the law around the start position, the run link), the cycles
//!   ([`MotionRun`]), and [`shutdown::finish`] (`#24` after a fault, output 0, `ERR?`, NMT stop).
//! - [`MotionRun::run_cycle`] (in [`cycle`]): one cycle, top to bottom, allocation-free.
//! - [`Pace`]: `realtime` (absolute deadlines, [`deadline::DeadlineClock`]) or `free` (a
//!   lockstep mock: the next SYNC as soon as the drive is handed over).
//! - [`StopReason`] (`crate::stop_reason`): why a run stopped, and how many cycles each fault takes to
//!   stop the motor; [`sample_guard`]: the hold-once rule, fault flags, the position window;
//!   [`stuck_encoder`]: an encoder whose counts stand still under a drive that moves the slider;
//!   [`track_end`]: how a `track` run ends (at rest, back at its start, then 0 V).
//! - [`timing_figures`]: jitter, latency, samples, queue depth, bus load, the naive-sleep
//!   baseline; [`timing`]: the fixed-memory histograms; [`realtime`]: SCHED_FIFO / mlockall.
//! - [`interrupt`]: Ctrl-C as a counter the cycle reads.
//! - [`preflight`]: the run simulated offline before any motion, refused if the prediction
//!   diverges, saturates or chatters.

pub mod chatter_watch;
pub mod cycle;
pub mod deadline;
mod error;
pub mod interrupt;
pub mod output_guard;
mod pace;
pub mod panic_record;
pub mod preflight;
pub mod realtime;
pub mod run_result;
pub mod run_settings;
mod run_spec;
pub mod sample_guard;
pub mod session;
pub mod setup;
pub mod shutdown;
pub mod stuck_encoder;
pub mod timing;
pub mod timing_figures;
pub mod track_end;

pub use crate::stop_reason::StopReason;
pub use cycle::{Flow, MotionRun};
pub use error::{FirstSamplesError, ParameterError, RuntimeError};
pub use pace::{Pace, PaceMismatch, PaceRequest};
pub use run_result::{
    CompensationReport, EndPosition, OpenLoopRun, RunResult, ShutdownReport, StopRecord, SurgeryRun,
};
pub use run_spec::{
    FREE_PACE_MISSES_HELD, MotionKind, MotionSpec, OpenLoopSpec, REALTIME_MISSES_HELD, RunSpec,
    SafetyConfig, TrackSpec, Wave,
};
pub use session::run;
pub use timing_figures::RunTiming;
