//! The two named gain sets. A report or a log line always says which one ran.
//!
//! - **paper**: Table 1 exactly as printed. At 1 kHz without delay PID + ESO and ITSMAIBC are
//!   stable with it, AIBC + ESO is not (a 288 Hz mode whose ±10 V chatter hides behind a small
//!   error) and PIDSMC + ESO is violently unstable (T·D_c = 49).
//! - **stable**: the minimal fixes found in an independent simulation (control.md): AIBC + ESO
//!   k1 = 700 (limit ≈ 760 with the 150 Hz ESO); PIDSMC + ESO D_c = 0 and I_c = 40; the other two
//!   laws as printed.

use std::fmt;
use std::str::FromStr;

use super::{AibcEsoGains, ControlError, ItsmaibcGains, LawKind, PidEsoGains, PidsmcEsoGains};

/// Which gains a law runs with.
/// Deliberately no `Default`: every caller names the set it runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GainSet {
    /// Table 1 as printed.
    Paper,
    /// Table 1 with the minimal stabilising fixes.
    Stable,
}

impl GainSet {
    /// Both sets.
    pub const ALL: [GainSet; 2] = [GainSet::Paper, GainSet::Stable];

    /// `paper` or `stable`.
    pub fn name(self) -> &'static str {
        match self {
            GainSet::Paper => "paper",
            GainSet::Stable => "stable",
        }
    }

    /// What this set changes from Table 1 for `law`, if anything (for reports).
    pub fn deviation(self, law: LawKind) -> Option<&'static str> {
        match (self, law) {
            (GainSet::Stable, LawKind::AibcEso) => Some("k1 = 700 instead of Table 1's 1000"),
            (GainSet::Stable, LawKind::PidsmcEso) => {
                Some("D_c = 0 and I_c = 40 instead of Table 1's 0.01 and 120")
            }
            _ => None,
        }
    }

    /// ITSMAIBC gains (Table 1 in both sets).
    pub fn itsmaibc(self) -> ItsmaibcGains {
        ItsmaibcGains::TABLE1
    }

    /// PID + ESO gains (Table 1 in both sets).
    pub fn pid_eso(self) -> PidEsoGains {
        PidEsoGains::TABLE1
    }

    /// AIBC + ESO gains.
    pub fn aibc_eso(self) -> AibcEsoGains {
        match self {
            GainSet::Paper => AibcEsoGains::TABLE1,
            GainSet::Stable => AibcEsoGains::STABLE,
        }
    }

    /// PIDSMC + ESO gains.
    pub fn pidsmc_eso(self) -> PidsmcEsoGains {
        match self {
            GainSet::Paper => PidsmcEsoGains::TABLE1,
            GainSet::Stable => PidsmcEsoGains::STABLE,
        }
    }
}

impl fmt::Display for GainSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for GainSet {
    type Err = ControlError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "paper" => Ok(GainSet::Paper),
            "stable" => Ok(GainSet::Stable),
            _ => Err(ControlError::UnknownGainSet { name: s.to_owned() }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_differ_exactly_where_documented() {
        assert_eq!(GainSet::Stable.aibc_eso().k1, 700.0);
        assert_eq!(GainSet::Paper.aibc_eso().k1, 1000.0);
        let (paper, stable) = (GainSet::Paper.pidsmc_eso(), GainSet::Stable.pidsmc_eso());
        assert_eq!((paper.dc, paper.ic), (0.01, 120.0));
        assert_eq!(
            (stable.dc, stable.ic, stable.mc, stable.pc),
            (0.0, 40.0, 80.0, 0.15)
        );
        assert_eq!(GainSet::Paper.itsmaibc(), GainSet::Stable.itsmaibc());
        assert_eq!(GainSet::Paper.pid_eso(), GainSet::Stable.pid_eso());
        for set in GainSet::ALL {
            assert_eq!(set.name().parse::<GainSet>().unwrap(), set);
            for law in LawKind::ALL {
                let differs = match law {
                    LawKind::AibcEso => set.aibc_eso() != AibcEsoGains::TABLE1,
                    LawKind::PidsmcEso => set.pidsmc_eso() != PidsmcEsoGains::TABLE1,
                    _ => false,
                };
                assert_eq!(differs, set.deviation(law).is_some(), "{set} {law}");
            }
        }
        assert!("tuned".parse::<GainSet>().is_err());
    }
}
