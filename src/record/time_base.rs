//! One instant of the monotonic clock and the wall-clock time it was: the run's `Instant`s as
//! nanoseconds since the Unix epoch — the log times of run.mcap and of the live view (Foxglove's
//! time axis is absolute) — and as candump's timestamps, from the same pair, so that run.mcap
//! and can.log give a frame the same time (to the µs candump prints).

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::can::CandumpClock;

/// The mapping of a run's instants to wall-clock time, fixed when the recorder starts (a wall
/// clock stepped during the run does not bend the run's times).
#[derive(Debug, Clone, Copy)]
pub struct TimeBase {
    instant: Instant,
    system: SystemTime,
}

impl TimeBase {
    /// The mapping as of now.
    pub fn now() -> TimeBase {
        TimeBase {
            instant: Instant::now(),
            system: SystemTime::now(),
        }
    }

    /// A fixed mapping: `instant` is `system` (for reproducible files and tests).
    pub fn at(instant: Instant, system: SystemTime) -> TimeBase {
        TimeBase { instant, system }
    }

    /// Nanoseconds since the Unix epoch at `at` (0 before the epoch, `u64::MAX` after 2554).
    pub fn unix_ns(&self, at: Instant) -> u64 {
        let wall = if at >= self.instant {
            self.system.checked_add(at - self.instant)
        } else {
            self.system.checked_sub(self.instant - at)
        };
        wall.and_then(|w| w.duration_since(UNIX_EPOCH).ok())
            .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
    }

    /// `at` plus `micros` µs, in nanoseconds since the Unix epoch: a cycle's stamps count µs
    /// from the motion's start.
    pub fn unix_ns_after(&self, at: Instant, micros: u64) -> u64 {
        self.unix_ns(at + Duration::from_micros(micros))
    }

    /// The candump clock of the same mapping.
    pub fn candump_clock(&self) -> CandumpClock {
        CandumpClock::at(self.instant, self.system)
    }

    /// The origins of a run folder's files on this mapping: serial.log counts from
    /// `serial_origin`, the trace's `*_us` columns from `cycle0` (deadline 0 of the cycles).
    pub fn origins(&self, serial_origin: Instant, cycle0: Option<Instant>) -> RecordOrigins {
        RecordOrigins {
            serial_log_origin: UnixTime::from_ns(self.unix_ns(serial_origin)),
            cycle0: cycle0.map(|at| UnixTime::from_ns(self.unix_ns(at))),
        }
    }
}

/// One instant as Unix time: nanoseconds since the epoch and the same in RFC 3339 UTC.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct UnixTime {
    /// Nanoseconds since 1970-01-01T00:00:00Z.
    pub unix_ns: u64,
    /// The same instant, RFC 3339 in UTC to the µs (`2026-12-16T23:55:01.123456Z`).
    pub utc: String,
}

impl UnixTime {
    /// Now, on the wall clock.
    pub fn now() -> UnixTime {
        let base = TimeBase::now();
        UnixTime::from_ns(base.unix_ns(base.instant))
    }

    /// The instant `unix_ns` ns after the epoch.
    pub fn from_ns(unix_ns: u64) -> UnixTime {
        let utc = jiff::Timestamp::from_nanosecond(i128::from(unix_ns))
            .map_or_else(|_| "out of range".to_owned(), |t| format!("{t:.6}"));
        UnixTime { unix_ns, utc }
    }
}

/// How a run folder's files line up (report.json's `time_base`): each file keeps its native
/// time format, and these are their origins on one clock.
///
/// - `can.log`: candump's `(seconds.micros)` since the Unix epoch — already absolute;
/// - `serial.log`: seconds since [`serial_log_origin`](Self::serial_log_origin) (the recorder's
///   start, before the line was opened);
/// - `trace.csv`: the `*_us` columns count µs from [`cycle0`](Self::cycle0) (deadline 0 of
///   the cycles); its `sync_unix_us` column is the cycle's SYNC in µs since the epoch, the time
///   can.log gives that SYNC frame;
/// - `run.mcap`: log times in ns since the epoch.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct RecordOrigins {
    /// serial.log's 0 s.
    pub serial_log_origin: UnixTime,
    /// Deadline 0 of the cycles (None: the motion never started).
    pub cycle0: Option<UnixTime>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::{CanDirection, CanLogEntry, format_candump};
    use pum_protocols::can::CanFrame;

    #[test]
    fn mcap_and_candump_times_agree() {
        let t0 = Instant::now();
        let base = TimeBase::at(
            t0,
            UNIX_EPOCH + Duration::from_nanos(1_700_000_000_123_456_789),
        );
        let at = t0 + Duration::from_micros(2_500);
        assert_eq!(base.unix_ns(at), 1_700_000_000_125_956_789);
        assert_eq!(base.unix_ns_after(t0, 2_500), base.unix_ns(at));
        assert_eq!(
            base.unix_ns(t0 - Duration::from_millis(1)),
            1_700_000_000_122_456_789
        );
        let entry = CanLogEntry {
            at,
            frame: CanFrame::standard(0x080, &[]).unwrap(),
            direction: CanDirection::Tx,
        };
        let line = format_candump(&entry, "slcan0", &base.candump_clock()).unwrap();
        // candump prints µs: the same instant, truncated.
        assert!(line.starts_with("(1700000000.125956) "), "{line}");
    }

    #[test]
    fn origins_are_unix_time_and_utc() {
        let t0 = Instant::now();
        let base = TimeBase::at(
            t0,
            UNIX_EPOCH + Duration::from_nanos(1_797_465_301_123_456_789),
        );
        let o = base.origins(t0 - Duration::from_millis(2250), Some(t0));
        assert_eq!(
            o.cycle0.as_ref().unwrap().unix_ns,
            1_797_465_301_123_456_789
        );
        assert_eq!(o.cycle0.unwrap().utc, "2026-12-16T23:55:01.123456Z");
        assert_eq!(o.serial_log_origin.unix_ns, 1_797_465_298_873_456_789);
        assert_eq!(base.origins(t0, None).cycle0, None);
    }
}
