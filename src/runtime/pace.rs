//! How the cycle is paced: by the wall clock, or by the plant of a lockstep mock.

use std::fmt;
use std::str::FromStr;

use pum_protocols::gcs::MockClock;

/// The pace of the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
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

/// What `--pace` asks for: a pace, or the one that matches the box (`auto`, the default).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PaceRequest {
    /// Free pace against a lockstep mock, realtime against anything else (a real box, a
    /// realtime mock): the box's `*IDN?` says which it is.
    #[default]
    Auto,
    /// Realtime, and refuse a lockstep mock (it would stand still between SYNCs).
    Realtime,
    /// Free, and refuse anything but a lockstep mock (against a box on the wall clock a free
    /// loop runs at whatever rate the machine allows).
    Free,
}

impl PaceRequest {
    /// `auto`, `realtime` or `free`.
    pub fn name(self) -> &'static str {
        match self {
            PaceRequest::Auto => "auto",
            PaceRequest::Realtime => "realtime",
            PaceRequest::Free => "free",
        }
    }

    /// The pace for a box whose `*IDN?` firmware field says `mock` (`None`: not the mock, i.e. a
    /// real C-867), or why the request does not fit the box.
    pub fn resolve(self, mock: Option<MockClock>) -> Result<Pace, PaceMismatch> {
        let lockstep = matches!(mock, Some(MockClock::Lockstep { .. }));
        match (self, lockstep) {
            (PaceRequest::Auto, true) | (PaceRequest::Free, true) => Ok(Pace::Free),
            (PaceRequest::Auto, false) | (PaceRequest::Realtime, false) => Ok(Pace::Realtime),
            (PaceRequest::Realtime, true) => Err(PaceMismatch::RealtimeAgainstLockstep),
            (PaceRequest::Free, false) => Err(PaceMismatch::FreeAgainstWallClock {
                mock: mock.is_some(),
            }),
        }
    }
}

/// A `--pace` that does not fit the box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PaceMismatch {
    /// `--pace realtime` against a lockstep mock.
    #[error(
        "this mock runs lockstep (its plant advances one period per SYNC and waits for each \
         drive): add --pace free, or leave --pace out to match the box"
    )]
    RealtimeAgainstLockstep,
    /// `--pace free` against a box on the wall clock.
    #[error(
        "--pace free runs only against a lockstep mock; this {} runs on the wall clock, and a \
         free-paced loop would drive it at whatever rate the machine allows: use --pace \
         realtime, or leave --pace out to match the box",
        if *mock { "mock (pum-mock --mode realtime)" } else { "box (a C-867, not pum-mock)" }
    )]
    FreeAgainstWallClock {
        /// The box is the mock in realtime mode (else a real box).
        mock: bool,
    },
}

impl From<Pace> for PaceRequest {
    /// Exactly this pace (refused if the box does not fit it).
    fn from(pace: Pace) -> Self {
        match pace {
            Pace::Realtime => PaceRequest::Realtime,
            Pace::Free => PaceRequest::Free,
        }
    }
}

impl fmt::Display for PaceRequest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PaceRequest {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => Ok(PaceRequest::Auto),
            "realtime" => Ok(PaceRequest::Realtime),
            "free" => Ok(PaceRequest::Free),
            _ => Err(format!(
                "unknown pace `{s}`: expected auto (match the box), realtime (wall clock, for a \
                 real box) or free (lockstep mock only)"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pace_follows_the_box_and_a_mismatch_is_refused() {
        let lockstep = Some(MockClock::Lockstep {
            apply_delay_samples: 0.0,
        });
        let realtime_mock = Some(MockClock::Realtime);
        assert_eq!(PaceRequest::Auto.resolve(lockstep), Ok(Pace::Free));
        assert_eq!(PaceRequest::Auto.resolve(realtime_mock), Ok(Pace::Realtime));
        assert_eq!(PaceRequest::Auto.resolve(None), Ok(Pace::Realtime));
        assert_eq!(PaceRequest::Free.resolve(lockstep), Ok(Pace::Free));
        assert_eq!(PaceRequest::Realtime.resolve(None), Ok(Pace::Realtime));
        assert_eq!(
            PaceRequest::Realtime.resolve(lockstep),
            Err(PaceMismatch::RealtimeAgainstLockstep)
        );
        let real_box = PaceRequest::Free.resolve(None).unwrap_err();
        assert!(
            real_box.to_string().contains("a C-867, not pum-mock"),
            "{real_box}"
        );
        assert_eq!(
            PaceRequest::Free.resolve(realtime_mock),
            Err(PaceMismatch::FreeAgainstWallClock { mock: true })
        );
    }
}
