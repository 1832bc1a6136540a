//! A whole run in one call: connect and check, prepare the motion, run the cycles on this
//! thread (with the real-time settings asked for), stop everything the safe way.

use super::realtime::{self, RealtimeRequest};
use super::run_result::RunResult;
use super::setup::{connect, prepare_motion};
use super::shutdown::finish;
use super::{RunSpec, RuntimeError};
use crate::record::RecorderLinks;

/// Runs `spec`, recording through `links`. `Err` only when the run could not start (nothing
/// moved); a run stopped by a fault is an `Ok` whose [`RunResult::stop`] says why.
pub fn run(spec: &RunSpec, links: &RecorderLinks) -> Result<RunResult, RuntimeError> {
    let connected = connect(spec, links)?;
    let (mut motion, mut context) = prepare_motion(spec, connected, links)?;
    context.realtime = realtime::apply(spec.realtime);
    motion.run_to_end();
    if spec.realtime != RealtimeRequest::NONE {
        realtime::restore_normal_priority();
    }
    Ok(finish(motion, context, spec))
}
