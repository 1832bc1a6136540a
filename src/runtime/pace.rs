//! How the cycle is paced: by the wall clock, or by the plant of a lockstep mock.

use std::fmt;
use std::str::FromStr;

/// The pace of the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Pace {
    /// Absolute deadlines at the rate ([`super::deadline::DeadlineClock`]): what a real box needs.
    Realtime,
    /// The next SYNC as soon as the cycle's drive value is handed over. Only meaningful against
    /// a lockstep mock, whose plant advances one period per SYNC and waits for the drive value:
    /// the run is then deterministic and faster than real time, and its timing figures say
    /// nothing about real time.
    Free,
}

impl Pace {
    /// `realtime` or `free`.
    pub fn name(self) -> &'static str {
        match self {
            Pace::Realtime => "realtime",
            Pace::Free => "free",
        }
    }
}

impl fmt::Display for Pace {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Pace {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "realtime" => Ok(Pace::Realtime),
            "free" => Ok(Pace::Free),
            _ => Err(format!(
                "unknown pace `{s}`: expected realtime (wall clock, for a real box) or free \
                 (lockstep mock only)"
            )),
        }
    }
}
