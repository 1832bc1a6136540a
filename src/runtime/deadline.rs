//! Absolute cycle deadlines: sleep to just before the deadline, spin the last stretch.
//!
//! Deadlines are t_k = start + slip + k·period on `CLOCK_MONOTONIC` (the clock `Instant` uses
//! on Linux), so a cycle late by less than a period never shifts the ones after it (no drift),
//! and the sleep is `clock_nanosleep(TIMER_ABSTIME)`: a preemption between reading the clock and
//! going to sleep cannot make the thread oversleep by that much. The kernel wakes a sleeper late
//! by its timer slack (50 µs by default, set to 1 ns by [`super::realtime`]) plus scheduling
//! latency, so the last `spin` of each period is busy-waited.
//!
//! **A stall of more than a period slips the grid.** A cycle that wakes more than one period
//! after its deadline (the host stalled the thread, or the cycle before it waited that long)
//! has missed the deadlines after it too. Running those at once, to catch up, hands the law
//! samples microseconds apart as if they were a period apart and races the reference ahead of
//! the stage: measured on a noisy host, a loop 24 ms behind ran 27 cycles 0.12 ms apart while
//! its reference swept 24 ms of a sine (PID + ESO, 1 Hz: 4 V per sample, stopped for chatter).
//! Instead the grid moves to that wake-up (`slip` grows by its lateness) and the cycles after it
//! come a period apart again: the run's time is the control's time, k·period, and falls behind
//! the wall clock by the slips, which the report counts (`overruns`, `slipped_ms`).

use std::time::{Duration, Instant};

/// Cycle deadlines on the monotonic clock.
#[derive(Debug, Clone)]
pub struct DeadlineClock {
    start: Instant,
    start_ts: libc::timespec,
    period: Duration,
    spin: Duration,
    /// How far the grid has slipped behind start + k·period.
    slip: Duration,
}

/// What a wait for a deadline found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// When the wait ended.
    pub woke: Instant,
    /// The deadline waited for (on the grid before this wake-up).
    pub due: Instant,
    /// The lateness the grid slipped by, if the wake-up came more than a period after `due`.
    pub slipped: Option<Duration>,
}

impl Wake {
    /// A cycle that waits for no deadline (free pace): due when it woke.
    pub fn unpaced(now: Instant) -> Self {
        Wake {
            woke: now,
            due: now,
            slipped: None,
        }
    }
}

impl DeadlineClock {
    /// Deadlines every `period` from now; the last `spin` before each is busy-waited.
    pub fn start_now(period: Duration, spin: Duration) -> Self {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: clock_gettime writes one timespec into the valid pointer given.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        DeadlineClock {
            start: Instant::now(),
            start_ts: ts,
            period,
            spin: spin.min(period),
            slip: Duration::ZERO,
        }
    }

    /// The instant the clock started (deadline 0).
    pub fn start(&self) -> Instant {
        self.start
    }

    /// The period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// Deadline k as an `Instant`, on the grid as it has slipped so far.
    pub fn deadline(&self, k: u64) -> Instant {
        self.start + self.offset(k)
    }

    /// How far the grid has slipped behind start + k·period in all.
    pub fn slipped(&self) -> Duration {
        self.slip
    }

    fn offset(&self, k: u64) -> Duration {
        let nanos = self.period.as_nanos().saturating_mul(u128::from(k));
        self.slip + Duration::from_nanos(u64::try_from(nanos).unwrap_or(u64::MAX))
    }

    /// Waits for deadline k: sleeps until `spin` before it, then spins; the wait ends at or
    /// after the deadline, or now if it has passed. A wake-up more than a period late slips the
    /// grid to it (the module's doc).
    pub fn wait_for(&mut self, k: u64) -> Wake {
        let due = self.deadline(k);
        let wake = self.offset(k).saturating_sub(self.spin);
        if Instant::now() + self.spin < due {
            self.sleep_until_offset(wake);
        }
        let woke = loop {
            let now = Instant::now();
            if now >= due {
                break now;
            }
            std::hint::spin_loop();
        };
        let late = woke - due;
        let slipped = (late > self.period).then(|| {
            self.slip += late;
            late
        });
        Wake { woke, due, slipped }
    }

    fn sleep_until_offset(&self, offset: Duration) {
        let total_nsec = i128::from(self.start_ts.tv_nsec) + offset.subsec_nanos() as i128;
        let secs =
            self.start_ts.tv_sec as i128 + offset.as_secs() as i128 + total_nsec / 1_000_000_000;
        let ts = libc::timespec {
            tv_sec: secs as libc::time_t,
            tv_nsec: (total_nsec % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: clock_nanosleep reads one valid timespec; the remainder pointer may be
            // null with TIMER_ABSTIME.
            let rc = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            // EINTR (a signal, e.g. Ctrl-C): sleep again to the same absolute time.
            if rc != libc::EINTR {
                return;
            }
        }
    }
}

/// The naive loop users write first: `thread::sleep(period)` after each cycle's work. Kept to
/// measure the runtime against it side by side in one run (report: "jitter vs naive sleep").
pub fn naive_sleep_periods(
    period: Duration,
    cycles: usize,
    mut record: impl FnMut(Duration) -> std::ops::ControlFlow<()>,
) {
    let mut last = Instant::now();
    for _ in 0..cycles {
        std::thread::sleep(period);
        let now = Instant::now();
        if record(now - last).is_break() {
            return;
        }
        last = now;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deadlines_are_absolute_and_never_early() {
        let mut clock =
            DeadlineClock::start_now(Duration::from_millis(2), Duration::from_micros(200));
        for k in 1..=20 {
            let wake = clock.wait_for(k);
            assert!(wake.woke >= wake.due, "cycle {k} woke before its deadline");
        }
        // No drift: deadline 20 is 40 ms after the start, whatever the wake-ups were, plus the
        // slips of wake-ups more than a period late (none on a calm machine).
        assert_eq!(
            clock.deadline(20) - clock.start(),
            Duration::from_millis(40) + clock.slipped()
        );
    }

    #[test]
    fn a_missed_deadline_returns_at_once_and_slips_the_grid_to_the_wake_up() {
        let period = Duration::from_millis(1);
        let mut clock = DeadlineClock::start_now(period, Duration::from_micros(100));
        std::thread::sleep(Duration::from_millis(5));
        let before = Instant::now();
        let wake = clock.wait_for(2);
        assert!(wake.woke >= before, "a late wait must not go back in time");
        assert!(wake.due < before, "the test must really miss deadline 2");
        assert_eq!(wake.due, clock.start() + 2 * period);
        // At least 3 ms late: the grid moved by exactly that, so cycle 2 is due when it woke
        // and cycle 3 a period later (not at once, to catch up).
        let late = wake.slipped.expect("more than a period late");
        assert_eq!(late, wake.woke - wake.due);
        assert!(late >= Duration::from_millis(3), "{late:?}");
        assert_eq!(clock.deadline(2), wake.woke);
        assert_eq!(clock.deadline(3), wake.woke + period);
        assert_eq!(clock.slipped(), late);
    }

    #[test]
    fn a_wake_up_late_by_less_than_a_period_keeps_the_grid() {
        let period = Duration::from_millis(20);
        let mut clock = DeadlineClock::start_now(period, Duration::ZERO);
        // 30 ms: deadline 1 (20 ms) missed by 10 ms, half a period.
        std::thread::sleep(Duration::from_millis(30));
        let wake = clock.wait_for(1);
        let late = wake.woke - wake.due;
        if late <= period {
            assert_eq!(wake.slipped, None);
            assert_eq!(clock.deadline(2), clock.start() + 2 * period);
        } else {
            // The sleep overslept by more than 10 ms (a loaded machine): then it slipped.
            assert_eq!(wake.slipped, Some(late));
        }
    }

    #[test]
    fn the_monotonic_timespec_and_instant_agree() {
        // The absolute sleep is computed from the timespec, the deadline from the Instant: if the
        // two clocks differed, the sleep would end far from the deadline. Sleep to 30 ms with no
        // spin and check the wake-up lands after the deadline and within a generous bound.
        let mut clock = DeadlineClock::start_now(Duration::from_millis(30), Duration::ZERO);
        let wake = clock.wait_for(1);
        let late = wake.woke - wake.due;
        assert!(
            late < Duration::from_millis(500),
            "woke {late:?} after the deadline"
        );
    }
}
