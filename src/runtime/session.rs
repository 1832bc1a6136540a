//! A whole run in one call: connect and check, prepare the motion, run the cycles on this
//! thread (with the real-time settings asked for), stop everything the safe way.

use super::realtime::{self, RealtimeRequest};
use super::run_result::RunResult;
use super::run_settings::RunSettings;
use super::setup::{SetupStage, connect, prepare_motion, stage_passed};
use super::shutdown::finish;
use super::{RunSpec, RuntimeError};
use crate::record::{RecorderLinks, RunEvent};

/// Runs `spec`, recording through `links`. `Err` only when the run could not start (nothing
/// moved); a run stopped by a fault is an `Ok` whose [`RunResult::stop`] says why.
///
/// A Ctrl-C (or SIGTERM) at any point before the first SYNC is
/// [`RuntimeError::InterruptedBeforeMotion`]: nothing but a zero drive was ever written, and the
/// box and the bus are shut down the usual way.
pub fn run(spec: &RunSpec, links: &RecorderLinks) -> Result<RunResult, RuntimeError> {
    let connected = connect(spec, links)?;
    let (mut motion, mut context) = prepare_motion(spec, connected, links)?;
    let request = spec.realtime.unwrap_or(match context.pace {
        super::Pace::Realtime => RealtimeRequest::LIVE_DEFAULT,
        super::Pace::Free => RealtimeRequest::NONE,
    });
    context.realtime = realtime::apply(request, &motion.chain_threads());
    if stage_passed(SetupStage::Realtime).is_ok() {
        // `/run`: what runs, on what, how — once, before the first SYNC.
        let _ = links.events.try_send(RunEvent::Settings {
            at: std::time::Instant::now(),
            settings: Box::new(
                serde_json::to_value(RunSettings::new(spec, &context)).unwrap_or_default(),
            ),
        });
        log::info!("motion begins");
        // A panic out of a cycle must not skip the stop: the motor goes to 0 the normal way
        // (and if the process cannot go on at all, the output guard does it).
        let ran = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| motion.run_to_end()));
        if ran.is_err() {
            motion.stop_after_panic();
        }
    }
    if request != RealtimeRequest::NONE {
        realtime::restore_normal_priority();
    }
    let before_motion = motion.cycles() == 0 || motion.interrupted_before_motion;
    let mut result = finish(motion, context, spec);
    result.panic = super::panic_record::take();
    result.record_error = links.health.first_error();
    if before_motion {
        log::info!(
            "shut down before the motion: {}",
            result.shutdown.steps.join("; ")
        );
        return Err(RuntimeError::InterruptedBeforeMotion);
    }
    Ok(result)
}
