//! The stage clock: how stage time (the plant's t) relates to wall time.
//!
//! # Realtime
//! Stage time is the wall clock since the mock started. The plant is integrated up to "now"
//! whenever anything looks at it (a command, a SYNC) and by a 1 ms background tick. A drive
//! value takes effect when the last byte of its `SMO` command has crossed the emulated link.
//!
//! # Lockstep
//! Stage time advances exactly one period per SYNC while the bridge drives the stage open loop,
//! and follows the wall clock otherwise:
//! - **A stream** of SYNCs starts with the first SYNC (n = 0) after start, after an NMT start,
//!   after a pause, or after the box's servo was on. SYNC 0 is answered at the present stage
//!   time t_0; for n ≥ 1 the stage advances to t_n = t_0 + n·period, is sampled, and the nodes
//!   answer. Between SYNCs stage time stands still.
//! - **The wait**: while the box is in open-loop drive mode (servo off and at least one `SMO`
//!   accepted since the servo went off — the bridge writes `SMO 1 0` right after `SVO 1 0`),
//!   SYNC n ≥ 1 first waits until a drive value has arrived since SYNC n−1 was sampled: the
//!   value answering SYNC n−1. This is causally safe — the bridge writes it only after it has
//!   received the TPDOs of SYNC n−1 — and makes the run independent of thread timing. A wait
//!   gives up after 250 ms (wall), proceeds with the last value and counts
//!   `lockstep_wait_timeouts` (nonzero: the run was not deterministic).
//! - **The drive instant**: a drive value that arrives while the stream stands at cycle n is
//!   scheduled at t_n + apply_delay·period (0: the sample instant, so the plant over
//!   [t_n, t_n+1] is driven by u_n — what the offline simulation does by default).
//! - **Wall following**: while no stream runs — before the first SYNC, after a pause (no SYNC
//!   for 200 ms once the last SYNC was answered by a drive value, or for 250 ms while it was
//!   not), or while the box's own servo is on (`SVO 1 1`, reference moves) — stage time
//!   follows the wall clock from where it stood, so setup motions (`FRF`, `MOV`, `SMO` without
//!   SYNCs) take their real time. SYNCs in that state just sample the present.
//!
//! Two lockstep runs that see the same commands and SYNCs in the same order therefore produce
//! identical traces, whatever the machine's load, and equal a [`DrivenStage`] simulation fed
//! the same drive values (tests/lockstep_determinism.rs).
//!
//! [`DrivenStage`]: crate::stage::DrivenStage

use std::time::{Duration, Instant};

use crate::config::Mode;

/// No SYNC for this long after the last one was answered by a drive value ends a stream.
/// 200 ms, not less: with 50 ms a host on a loaded 2-core machine (the whole test suite in
/// parallel) was descheduled that long between two SYNCs of one run, the stream broke in two
/// and the run was no longer deterministic (tests/lockstep_determinism.rs failed with 3
/// streams). A host that really stops (a run's end) only sees its stage stand still that much
/// longer before wall following resumes.
pub const LOCKSTEP_PAUSE: Duration = Duration::from_millis(200);
/// The longest a SYNC waits for the drive value of the cycle before; also the pause after a
/// SYNC that was never answered.
pub const LOCKSTEP_WAIT_TIMEOUT: Duration = Duration::from_millis(250);

/// A run of SYNCs in lockstep.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stream {
    /// Stage time of SYNC 0, s.
    pub t0_s: f64,
    /// Index of the last SYNC sampled.
    pub n: u64,
    /// When the last SYNC was answered.
    pub last_sync_done: Instant,
    /// A drive value has arrived since the last SYNC was sampled.
    pub answered: bool,
}

/// Stage time bookkeeping.
#[derive(Clone, Debug)]
pub(crate) struct StageClock {
    mode: Mode,
    period_s: f64,
    start: Instant,
    /// Lockstep wall following: stage time = wall − offset.
    follow_offset_s: f64,
    stream: Option<Stream>,
}

impl StageClock {
    pub(crate) fn new(mode: Mode, period_s: f64, start: Instant) -> Self {
        StageClock {
            mode,
            period_s,
            start,
            follow_offset_s: 0.0,
            stream: None,
        }
    }

    pub(crate) fn mode(&self) -> Mode {
        self.mode
    }

    /// Wall seconds since the mock started.
    pub(crate) fn wall_s(&self, at: Instant) -> f64 {
        at.saturating_duration_since(self.start).as_secs_f64()
    }

    /// The stage time the plant should stand at `now` if it follows the wall clock; None while
    /// a lockstep stream holds it.
    pub(crate) fn follow_target(&self, now: Instant) -> Option<f64> {
        match self.mode {
            Mode::Realtime => Some(self.wall_s(now)),
            Mode::Lockstep { .. } if self.stream.is_none() => {
                Some(self.wall_s(now) - self.follow_offset_s)
            }
            Mode::Lockstep { .. } => None,
        }
    }

    pub(crate) fn stream(&self) -> Option<&Stream> {
        self.stream.as_ref()
    }

    pub(crate) fn stream_mut(&mut self) -> Option<&mut Stream> {
        self.stream.as_mut()
    }

    /// Starts a stream at stage time `t0_s` (SYNC 0).
    pub(crate) fn begin_stream(&mut self, t0_s: f64, now: Instant) {
        self.stream = Some(Stream {
            t0_s,
            n: 0,
            last_sync_done: now,
            answered: false,
        });
    }

    /// Ends a stream with the stage at `stage_s`: wall following resumes from there.
    pub(crate) fn end_stream(&mut self, stage_s: f64, now: Instant) {
        if self.stream.take().is_some() {
            self.follow_offset_s = self.wall_s(now) - stage_s;
        }
    }

    /// True if the running stream has paused (see the module doc).
    pub(crate) fn paused(&self, now: Instant, open_loop_drive: bool) -> bool {
        self.stream.is_some_and(|s| {
            let idle = now.saturating_duration_since(s.last_sync_done);
            if s.answered || !open_loop_drive {
                idle > LOCKSTEP_PAUSE
            } else {
                idle > LOCKSTEP_WAIT_TIMEOUT
            }
        })
    }

    /// Stage time of cycle `n` of the stream.
    pub(crate) fn cycle_time_s(&self, n: u64) -> Option<f64> {
        self.stream.map(|s| s.t0_s + n as f64 * self.period_s)
    }

    /// When a drive value that arrives now takes effect: t_n + delay·period in a stream,
    /// otherwise `arrival_s` (the stage time its last byte arrived).
    pub(crate) fn drive_instant_s(&self, arrival_s: f64) -> f64 {
        match (self.mode, self.stream) {
            (
                Mode::Lockstep {
                    apply_delay_samples,
                },
                Some(s),
            ) => s.t0_s + s.n as f64 * self.period_s + apply_delay_samples * self.period_s,
            _ => arrival_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lockstep_streams_hold_time_and_resume_following_from_where_they_stood() {
        let start = Instant::now();
        let mut c = StageClock::new(
            Mode::Lockstep {
                apply_delay_samples: 0.5,
            },
            1e-3,
            start,
        );
        let now = start + Duration::from_secs(2);
        assert_eq!(c.follow_target(now), Some(2.0));
        c.begin_stream(2.0, now);
        assert_eq!(c.follow_target(now + Duration::from_secs(1)), None);
        c.stream_mut().unwrap().n = 10;
        assert!((c.cycle_time_s(10).unwrap() - 2.010).abs() < 1e-12);
        assert!((c.drive_instant_s(99.0) - 2.0105).abs() < 1e-12);
        assert!(!c.paused(now + Duration::from_millis(10), true));
        assert!(c.paused(now + Duration::from_millis(300), true));
        let later = now + Duration::from_secs(5);
        c.end_stream(2.010, later);
        let t = c.follow_target(later + Duration::from_millis(1)).unwrap();
        assert!((t - 2.011).abs() < 1e-9, "{t}");
        assert_eq!(c.drive_instant_s(3.5), 3.5);
    }

    #[test]
    fn realtime_is_the_wall_clock() {
        let start = Instant::now();
        let c = StageClock::new(Mode::Realtime, 1e-3, start);
        assert_eq!(
            c.follow_target(start + Duration::from_millis(1500)),
            Some(1.5)
        );
    }
}
