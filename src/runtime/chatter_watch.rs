//! A law that chatters is stopped while it runs: the drive jumping between the rails from one
//! sample to the next shakes the slider (and, in surgery, the tool in the ear), and a run that
//! goes on chattering "completes" with a useless record.
//!
//! The pre-flight refuses what the simulation predicts to chatter (runtime/preflight.rs), but it
//! cannot know a stage that was not identified (heavy-tool with the laws on (47): 13.8 V per
//! sample, 24 % of the samples at the rails, where the pre-flight simulated m663), nor a host
//! that holds the cycle. This watch measures what the pre-flight predicts, mean |Δu| per sample,
//! live: an exponential average over [`WINDOW_S`] of |u_k − u_{k−1}| while the law drives; above
//! [`LIMIT_V`] the run stops (`StopReason::Chatter`).
//!
//! The numbers: a well-damped law moves its drive 0.02–0.8 V per sample (ITSMAIBC at 10 Hz
//! 2 mm: 0.34 V, the reference's own), chatter between the rails is 5–18 V per sample. The
//! limit is 4 V — four times the pre-flight's 1 V over a whole run — over 0.25 s: sustained
//! chatter at 13.8 V trips it in ≈ 90 ms, while a host stall's kick (≈ 10 samples between the
//! rails, 20 V each) lifts the average to 0.8 V and passes.

use super::StopReason;

/// The average's time constant (s).
pub const WINDOW_S: f64 = 0.25;
/// The mean |Δu| per sample above which the run stops (V).
pub const LIMIT_V: f64 = 4.0;

/// The running mean |Δu| per sample of the law's drive. No allocation.
#[derive(Debug, Clone, Copy)]
pub struct ChatterWatch {
    /// Samples in the window (the average's weight is 1/n).
    n: f64,
    mean_abs_du_v: f64,
    last_u_v: Option<f64>,
    window_ms: u32,
}

impl ChatterWatch {
    /// A watch for a loop at `rate_hz`.
    pub fn new(rate_hz: f64) -> Self {
        let n = (WINDOW_S * rate_hz).max(1.0);
        ChatterWatch {
            n,
            mean_abs_du_v: 0.0,
            last_u_v: None,
            window_ms: (WINDOW_S * 1e3).round() as u32,
        }
    }

    /// The law drove `u_volts` this cycle (`None`: it did not — a stop's zero, a hold).
    #[inline]
    pub fn drove(&mut self, u_volts: Option<f64>) {
        match (u_volts, self.last_u_v) {
            (Some(u), Some(last)) if u.is_finite() && last.is_finite() => {
                self.mean_abs_du_v += ((u - last).abs() - self.mean_abs_du_v) / self.n;
            }
            _ => {}
        }
        self.last_u_v = u_volts;
    }

    /// The stop, once the average is above the limit.
    #[inline]
    pub fn check(&self) -> Option<StopReason> {
        (self.mean_abs_du_v > LIMIT_V).then_some(StopReason::Chatter {
            mean_abs_du_v: self.mean_abs_du_v,
            window_ms: self.window_ms,
            limit_v: LIMIT_V,
        })
    }

    /// The average now (V per sample).
    #[cfg(test)]
    fn mean_abs_du_v(&self) -> f64 {
        self.mean_abs_du_v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rail_to_rail_chatter_stops_within_a_tenth_of_a_second_and_a_kick_passes() {
        // A 10 Hz 2 mm sine's drive at 1 kHz: ≈ 0.34 V per sample, for a minute.
        let mut w = ChatterWatch::new(1000.0);
        for k in 0..60_000 {
            w.drove(Some(
                3.0 * (k as f64 * 0.0628).sin() + 0.17 * (k % 2) as f64,
            ));
            assert_eq!(w.check(), None, "k = {k}");
        }
        // A host stall's kick: ten samples between the rails, then smooth again.
        for k in 0..10 {
            w.drove(Some(if k % 2 == 0 { 10.0 } else { -10.0 }));
        }
        assert_eq!(w.check(), None, "{} V", w.mean_abs_du_v());
        // Chatter at 13.8 V per sample (heavy-tool on (47)): stopped in < 100 samples.
        let mut w = ChatterWatch::new(1000.0);
        let first = (0..1000)
            .find(|k| {
                w.drove(Some(if k % 2 == 0 { 6.9 } else { -6.9 }));
                w.check().is_some()
            })
            .expect("stopped");
        assert!((60..100).contains(&first), "stopped after {first} samples");
        assert!(matches!(
            w.check(),
            Some(StopReason::Chatter { mean_abs_du_v, window_ms: 250, .. }) if mean_abs_du_v > LIMIT_V
        ));
    }

    #[test]
    fn only_consecutive_law_drives_count() {
        let mut w = ChatterWatch::new(1000.0);
        // The law's 10 V, a stop's zero, the law again at −10 V: no jump of the law's own.
        for _ in 0..1000 {
            w.drove(Some(10.0));
            w.drove(None);
            w.drove(Some(-10.0));
            w.drove(None);
        }
        assert_eq!(w.mean_abs_du_v(), 0.0);
        assert_eq!(w.check(), None);
    }
}
