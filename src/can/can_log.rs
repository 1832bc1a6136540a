//! The raw-frame hook: every frame sent or received, for the recorder's candump log.

use std::time::{Instant, SystemTime, UNIX_EPOCH};

use pum_protocols::can::CanFrame;
use pum_protocols::candump::{self, Timestamp};

use super::CanError;

/// Which way a frame went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum CanDirection {
    /// Received from the bus.
    Rx,
    /// Sent by the bridge.
    Tx,
}

/// One frame and when it was sent or read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CanLogEntry {
    /// When it was handed to or read from the transport.
    pub at: Instant,
    pub frame: CanFrame,
    /// Sent or received.
    pub direction: CanDirection,
}

/// Maps the monotonic `Instant`s of the entries to wall-clock time, as candump writes it.
#[derive(Debug, Clone, Copy)]
pub struct CandumpClock {
    instant: Instant,
    system: SystemTime,
}

impl CandumpClock {
    /// The mapping as of now.
    pub fn now() -> CandumpClock {
        CandumpClock {
            instant: Instant::now(),
            system: SystemTime::now(),
        }
    }

    /// A fixed mapping: `instant` is `system` (for reproducible logs and tests).
    pub fn at(instant: Instant, system: SystemTime) -> CandumpClock {
        CandumpClock { instant, system }
    }

    /// The wall-clock timestamp of `at`.
    pub fn timestamp(&self, at: Instant) -> Timestamp {
        let wall = if at >= self.instant {
            self.system + (at - self.instant)
        } else {
            self.system - (self.instant - at)
        };
        let micros = wall
            .duration_since(UNIX_EPOCH)
            .map(|d| u64::try_from(d.as_micros()).unwrap_or(u64::MAX))
            .unwrap_or(0);
        Timestamp::from_micros(micros)
    }
}

/// One candump line (without LF), e.g. `(1700000000.000123) slcan0 181#C8000000000A0000`.
/// The direction is not part of the format (candump logs both alike).
pub fn format_candump(
    entry: &CanLogEntry,
    iface: &str,
    clock: &CandumpClock,
) -> Result<String, CanError> {
    let mut buf = [0u8; candump::MAX_LINE];
    Ok(write_candump(entry, iface, clock, &mut buf)?.to_owned())
}

/// [`format_candump`] into `buf`, without allocating: the recorder writes a line per frame,
/// three frames a cycle.
pub fn write_candump<'b>(
    entry: &CanLogEntry,
    iface: &str,
    clock: &CandumpClock,
    buf: &'b mut [u8; candump::MAX_LINE],
) -> Result<&'b str, CanError> {
    Ok(candump::format(
        clock.timestamp(entry.at),
        iface,
        &entry.frame,
        buf,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn lines_carry_wall_clock_time_and_the_frame() {
        let t0 = Instant::now();
        let clock = CandumpClock::at(
            t0,
            UNIX_EPOCH + Duration::from_micros(1_700_000_000_000_123),
        );
        let entry = CanLogEntry {
            at: t0 + Duration::from_micros(1_000),
            frame: CanFrame::standard(0x181, &[0xc8, 0, 0, 0, 0, 0x0a, 0, 0]).unwrap(),
            direction: CanDirection::Rx,
        };
        assert_eq!(
            format_candump(&entry, "slcan0", &clock).unwrap(),
            "(1700000000.001123) slcan0 181#C8000000000A0000"
        );
        let early = CanLogEntry { at: t0, ..entry };
        assert!(
            format_candump(&early, "can0", &clock)
                .unwrap()
                .starts_with("(1700000000.000123) can0")
        );
        assert!(format_candump(&entry, "", &clock).is_err());
    }
}
