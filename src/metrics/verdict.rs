//! The verdict on a run's control: did the law behave, beyond the error figures?
//!
//! e_rms and e_max alone can deceive (control.md): a law that chatters between the rails at
//! ±10 V may keep a small error, and a loop that ran on held samples tracked something it did not
//! see. Every run — `paper`'s simulated cells, `track`, `surgery`, each cell of `demo` — carries
//! the same flags with the same limits:
//!
//! - **saturated**: the drive sat at its limit for more than [`SATURATED_FLAG_FRACTION`] of the
//!   metrics window;
//! - **chatter**: the mean |u_k − u_{k−1}| exceeds [`CHATTER_FLAG_V_PER_SAMPLE`];
//! - **diverged**: the position left the run's window (live: the window stop; offline: the
//!   simulation's divergence limit);
//! - **samples_held**: more than [`HELD_FLAG_FRACTION`] of the cycles ran on a held sample
//!   (a sample that did not arrive in time is held once).
//!
//! A run that completed with any flag set is "completed, but the control was not well behaved":
//! exit status [`EXIT_NOT_WELL_BEHAVED`], so that CI scripts notice.

use serde::Serialize;

use super::RunMetrics;

/// Mean |u_k − u_{k−1}| above this is flagged (V per sample). A smooth 10 Hz, 2 mm sine needs
/// ≈ 0.35 V per sample; the ±10 V chatter of AIBC + ESO with the paper's gains is 2–10 V.
pub const CHATTER_FLAG_V_PER_SAMPLE: f64 = 1.0;

/// A drive at its limit for more than this fraction of the window is flagged.
pub const SATURATED_FLAG_FRACTION: f64 = 0.05;

/// More than this fraction of the cycles on a held sample is flagged: one in a hundred. The
/// development VM's realtime runs hold 0.1–1.5 % (its stalls), a lockstep run none.
pub const HELD_FLAG_FRACTION: f64 = 0.01;

/// The exit status of a run that completed with a verdict flag set (0 done, 1 aborted or
/// failed, 2 bad input).
pub const EXIT_NOT_WELL_BEHAVED: u8 = 3;

/// The flags of one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, schemars::JsonSchema)]
pub struct Verdict {
    /// The drive sat at its limit too long.
    pub saturated: bool,
    /// The drive jumped too much from sample to sample.
    pub chatter: bool,
    /// The position left the run's window.
    pub diverged: bool,
    /// Too many cycles ran on a held sample.
    pub samples_held: bool,
}

impl Verdict {
    /// The flags of a run with these figures; `held_fraction` is the share of cycles that ran
    /// on a held sample (0 offline).
    pub fn assess(metrics: Option<RunMetrics>, diverged: bool, held_fraction: f64) -> Verdict {
        Verdict {
            saturated: metrics.is_some_and(|m| m.saturated_fraction > SATURATED_FLAG_FRACTION),
            chatter: metrics.is_some_and(|m| m.chatter_v_per_sample > CHATTER_FLAG_V_PER_SAMPLE),
            diverged,
            samples_held: held_fraction > HELD_FLAG_FRACTION,
        }
    }

    /// True when nothing is flagged.
    pub fn well_behaved(self) -> bool {
        self.names().is_empty()
    }

    /// `["saturated", "chatter", "diverged", "samples_held"]`, the ones that apply.
    pub fn names(self) -> Vec<&'static str> {
        [
            (self.saturated, "saturated"),
            (self.chatter, "chatter"),
            (self.diverged, "diverged"),
            (self.samples_held, "samples_held"),
        ]
        .into_iter()
        .filter_map(|(on, name)| on.then_some(name))
        .collect()
    }

    /// One line for a summary: `well behaved`, or the flags with their figures.
    pub fn describe(self, metrics: Option<RunMetrics>, held_fraction: f64) -> String {
        if self.well_behaved() {
            return "well behaved".to_owned();
        }
        let mut parts = Vec::new();
        if let Some(m) = metrics {
            if self.saturated {
                parts.push(format!(
                    "saturated {:.1} % of the time (limit {:.0} %)",
                    m.saturated_fraction * 100.0,
                    SATURATED_FLAG_FRACTION * 100.0
                ));
            }
            if self.chatter {
                parts.push(format!(
                    "chatter: mean |Δu| {:.2} V per sample (limit {CHATTER_FLAG_V_PER_SAMPLE} V)",
                    m.chatter_v_per_sample
                ));
            }
        }
        if self.diverged {
            parts.push("diverged: the position left the run's window".to_owned());
        }
        if self.samples_held {
            parts.push(format!(
                "{:.1} % of the cycles ran on a held sample (limit {:.0} %)",
                held_fraction * 100.0,
                HELD_FLAG_FRACTION * 100.0
            ));
        }
        format!("NOT WELL BEHAVED: {}", parts.join("; "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics(saturated_fraction: f64, chatter_v_per_sample: f64) -> Option<RunMetrics> {
        Some(RunMetrics {
            e_rms_mm: 0.001,
            e_max_mm: 0.01,
            saturated_fraction,
            chatter_v_per_sample,
            samples: 1000,
            window_start_s: 0.2,
        })
    }

    #[test]
    fn each_limit_flags_just_beyond_it() {
        assert!(Verdict::assess(metrics(0.05, 1.0), false, 0.01).well_behaved());
        let v = Verdict::assess(metrics(0.051, 1.01), true, 0.011);
        assert_eq!(
            v.names(),
            ["saturated", "chatter", "diverged", "samples_held"]
        );
        let line = v.describe(metrics(0.302, 11.3), 0.011);
        assert!(line.contains("saturated 30.2 %"), "{line}");
        assert!(line.contains("mean |Δu| 11.30 V"), "{line}");
        assert_eq!(Verdict::default().describe(None, 0.0), "well behaved");
    }
}
