//! How a `track` run ends: at rest, back at its start, with the loop still closed; then 0 V.
//!
//! A wave cut off after whole periods leaves the reference at the start at full speed (a ±2 mm
//! 5 Hz sine: 62.8 mm/s). Writing 0 V there let the slider coast: against the lockstep mock
//! three 1 s runs of that sine in a row started at 9.0000, 9.0870 and 9.1733 mm — 87 µm of
//! uncontrolled travel per run, in one direction, so repeated runs walk the stage towards a
//! limit. The end instead, under the same law and every safety rule of the run:
//!
//! 1. the wave goes on to its next rest — a peak or trough of a sine or triangle (a quarter
//!    period at most; a step is at rest already);
//! 2. a minimum-jerk move back to the start in half a period (0.1 … 5 s): its peak velocity
//!    1.875·A/d = 3.75·A·f and acceleration 5.77·A/d² = 23·A·f² stay below the sine's 2π·A·f
//!    and 39.5·A·f², so the end asks no more of the stage than the experiment did;
//! 3. a hold at the start for [`END_HOLD_S`], for the law to settle, after which the run's
//!    shutdown writes 0 V and static friction (0.75–1.0 V of breakaway) keeps the slider where
//!    it is. Against the mock's stick-slip ITSMAIBC hunts around the start in the hold
//!    (±2.5 µm, drive under 1 V: a friction limit cycle), so that is where the slider stays:
//!    three runs in a row started at 9.0000, 9.0023 and 9.0005 mm.
//!
//! Every position of the end lies within the wave's own extent (a peak, then monotonically to
//! the start), so the run's position window still holds. The tracking metrics and the
//! comparison with the offline simulation cover the experiment only (the cycles of
//! `--duration`); the trace marks the end's cycles with the phase `end`.

use super::Wave;
use crate::reference::{PointToPoint, Reference, ReferenceError, ReferenceSample};

/// The hold at the start after the move back, s: ITSMAIBC's error settles within 0.02 s
/// (the paper's convergence bound is 0.014–0.018 s; measured 0.013–0.020 s), ten times that.
pub const END_HOLD_S: f64 = 0.2;

/// The move back lasts half a period, but not less than this (s)…
pub const BACK_MIN_S: f64 = 0.1;
/// … nor more than this (s): a 0.01 Hz wave's return need not take 50 s.
pub const BACK_MAX_S: f64 = 5.0;

/// The reference of a `track` run from its experiment's end on.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackEnd {
    wave: Reference,
    experiment_end_s: f64,
    rest_s: f64,
    back: PointToPoint,
    end_s: f64,
}

/// The first instant at or after `t_s` at which `wave` of `frequency_hz` is at rest.
pub fn next_rest_s(wave: Wave, frequency_hz: f64, t_s: f64) -> f64 {
    match wave {
        // Peaks and troughs of the paper's phase (rising from the offset at t = 0): t = (1/4 +
        // n/2)/f. The 1e-9 keeps a rest that t_s equals up to rounding.
        Wave::Sine | Wave::Triangle if frequency_hz > 0.0 => {
            let n = (2.0 * (frequency_hz * t_s - 0.25) - 1e-9).ceil().max(0.0);
            (0.25 + 0.5 * n) / frequency_hz
        }
        Wave::Sine | Wave::Triangle | Wave::Step => t_s,
    }
}

impl TrackEnd {
    /// The end of a run of `wave_kind` (`wave`, of `frequency_hz`) whose experiment ends at
    /// `experiment_end_s`, back to `start_mm`.
    pub fn new(
        wave_kind: Wave,
        wave: Reference,
        frequency_hz: f64,
        start_mm: f64,
        experiment_end_s: f64,
    ) -> Result<Self, ReferenceError> {
        let rest_s = next_rest_s(wave_kind, frequency_hz, experiment_end_s);
        let back_s = if frequency_hz > 0.0 {
            (0.5 / frequency_hz).clamp(BACK_MIN_S, BACK_MAX_S)
        } else {
            BACK_MIN_S
        };
        let rest_mm = wave.sample(rest_s).position_mm;
        let back = PointToPoint::new(rest_mm, start_mm, back_s)?;
        Ok(TrackEnd {
            wave,
            experiment_end_s,
            rest_s,
            back,
            end_s: rest_s + back_s + END_HOLD_S,
        })
    }

    /// The reference at `t_s` (s from the run's start; from the experiment's end on).
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        if t_s < self.rest_s {
            self.wave.sample(t_s)
        } else {
            // After its duration the move rests at the start: the hold.
            self.back.sample(t_s - self.rest_s)
        }
    }

    /// When the experiment ends (s).
    pub fn experiment_end_s(&self) -> f64 {
        self.experiment_end_s
    }

    /// When the end is over: the hold's last instant (s).
    pub fn end_s(&self) -> f64 {
        self.end_s
    }

    /// The cycles of period `ts_s` the end adds after the experiment's.
    pub fn cycles(&self, ts_s: f64) -> u64 {
        ((self.end_s - self.experiment_end_s) / ts_s - 1e-9)
            .ceil()
            .max(1.0) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const START: f64 = 9.0;

    fn end(wave: Wave, f: f64, duration_s: f64) -> TrackEnd {
        TrackEnd::new(wave, wave.reference(2.0, f, START), f, START, duration_s).unwrap()
    }

    #[test]
    fn the_next_rest_is_the_next_peak_or_trough() {
        // 5 Hz: peaks and troughs every 0.1 s from 0.05 s.
        assert!((next_rest_s(Wave::Sine, 5.0, 1.0) - 1.05).abs() < 1e-12);
        assert!((next_rest_s(Wave::Triangle, 5.0, 1.02) - 1.05).abs() < 1e-12);
        assert!((next_rest_s(Wave::Sine, 5.0, 1.06) - 1.15).abs() < 1e-12);
        // On a rest already (up to rounding): that one.
        assert!((next_rest_s(Wave::Sine, 5.0, 0.05 + 1e-13) - 0.05).abs() < 1e-12);
        assert_eq!(next_rest_s(Wave::Step, 5.0, 1.0), 1.0);
        assert_eq!(next_rest_s(Wave::Sine, 5.0, 0.0), 0.05);
    }

    #[test]
    fn the_end_goes_to_a_peak_then_back_to_the_start_and_holds_there() {
        let e = end(Wave::Sine, 5.0, 1.0);
        assert!((e.sample(1.05).position_mm - 11.0).abs() < 1e-9, "the peak");
        assert!(e.sample(1.05).velocity_mm_s.abs() < 1e-9);
        // Half a period back: 0.1 s; then the hold.
        assert!((e.sample(1.15).position_mm - START).abs() < 1e-12);
        assert_eq!(e.sample(1.2).position_mm, START);
        assert_eq!(e.sample(1.2).velocity_mm_s, 0.0);
        assert!((e.end_s() - 1.35).abs() < 1e-12);
        assert_eq!(e.cycles(0.001), 350);
        // Before the rest the end is the wave itself, sample for sample.
        let wave = Wave::Sine.reference(2.0, 5.0, START);
        for k in 1000..1050 {
            let t = k as f64 * 1e-3;
            assert_eq!(e.sample(t), wave.sample(t));
        }
    }

    #[test]
    fn the_end_stays_within_the_waves_extent_and_asks_no_more_than_the_wave() {
        for wave in [Wave::Sine, Wave::Triangle, Wave::Step] {
            for f in [0.5, 1.0, 5.0, 10.0] {
                for duration_s in [1.0, 1.013, 2.37] {
                    let e = end(wave, f, duration_s);
                    let (lo, hi) = wave.extent_mm(2.0);
                    let peak_wave_v = match wave {
                        Wave::Sine => 2.0 * std::f64::consts::PI * f * 2.0,
                        Wave::Triangle => 4.0 * f * 2.0,
                        Wave::Step => f64::INFINITY,
                    };
                    let n = e.cycles(1e-3);
                    for k in 0..=n {
                        let t = duration_s + k as f64 * 1e-3;
                        let s = e.sample(t);
                        assert!(
                            s.position_mm >= START + lo - 1e-9
                                && s.position_mm <= START + hi + 1e-9,
                            "{wave} {f} Hz, {duration_s} s: {} mm at {t}",
                            s.position_mm
                        );
                        assert!(s.velocity_mm_s.abs() <= peak_wave_v + 1e-9);
                    }
                    let last = e.sample(duration_s + n as f64 * 1e-3);
                    assert_eq!(last.position_mm, START, "{wave} {f} Hz: back at the start");
                    assert_eq!(last.velocity_mm_s, 0.0);
                }
            }
        }
    }

    #[test]
    fn slow_and_fast_waves_clamp_the_move_back() {
        let slow = end(Wave::Sine, 0.01, 100.0);
        // The rest of 0.01 Hz after 100 s (a whole period) is a quarter period on: 125 s.
        assert!((slow.end_s() - (125.0 + BACK_MAX_S + END_HOLD_S)).abs() < 1e-9);
        let fast = end(Wave::Sine, 50.0, 1.0);
        assert!((fast.end_s() - (1.005 + BACK_MIN_S + END_HOLD_S)).abs() < 1e-9);
    }
}
