//! The per-cycle sample rules of DESIGN.md "Safety": a missing sample is held (up to the run's
//! tolerance), another consecutive miss stops; a fault flag stops at once; the position must stay
//! inside the run's window. No allocation.
//!
//! A held position is not the stale one: the law gets the last reading moved on by the measured
//! velocity (the slope of the last two readings over the instants they were latched, the SYNC's
//! lateness included) to the instant this cycle's SYNC went out. On a 2 mm 10 Hz sine the stage
//! moves 126 µm per millisecond: the stale value read as 125 µm of error, which ITSMAIBC answered
//! at the rails for ten cycles (heavy-tool, realtime: e_rms 42–90 µm, 7–24 % saturated); the
//! extrapolation is off by a·Ts²/2 ≈ 4 µm.
//!
//! A reading that came is given as it is, at the instant it was latched, even when its SYNC went
//! out late: moved back to the cycle's nominal instant it would add the lateness to the loop's
//! delay (the drive it yields still takes effect after the real instant), and a cycle that runs
//! late for a while (an RS-232 run at 800 Hz) then drives on a position milliseconds old — tried,
//! it made that run diverge.
//!
//! A held position is kept inside the window; the window rule checks readings only. The force
//! is held as it was (it changes slowly, and the procedure's triggers count real samples only).
//! The extrapolation reaches [`MAX_LATE_CYCLES`] at most (a longer gap is past any slope: the
//! position reached is held).

use pum_protocols::can::{EncoderStatus, ForceStatus, Node};

use super::StopReason;
use crate::can::CycleSamples;
use crate::record::SampleStatus;

/// The farthest a held position is extrapolated from the last reading (cycles).
pub const MAX_LATE_CYCLES: f64 = 5.0;

/// The shortest span between two samples a slope is taken over (cycles).
const MIN_SLOPE_SPAN_CYCLES: f64 = 0.5;

/// What the cycle takes from its samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleView {
    /// The position the law gets, at t_k: this cycle's (moved back by its lateness), or, held,
    /// the last one moved on by the slope (mm).
    pub position_mm: f64,
    /// The force: this cycle's, or the last one held (N).
    pub force_n: f64,
    /// The encoder sample.
    pub encoder: SampleStatus,
    /// The force sample.
    pub force: SampleStatus,
    /// This cycle's encoder sample came and is valid (no fault flag).
    pub encoder_valid: bool,
    /// This cycle's force sample came and is valid.
    pub force_valid: bool,
}

/// Holds the last values and counts consecutive misses per node.
#[derive(Debug, Clone, Copy)]
pub struct SampleGuard {
    max_consecutive_misses: u32,
    encoder_misses: u32,
    force_misses: u32,
    /// The position the law got last (mm).
    last_position_mm: f64,
    /// Cycles taken so far.
    cycle: u64,
    /// The last sample of the run as measured: position (mm) and the instant it was latched
    /// (cycles since the first `take`, its lateness included). `None` before the first (the
    /// first position is the setup's, cycles before the run).
    last_measured: Option<(f64, f64)>,
    /// The velocity between the last two measured samples, mm per cycle, over their real
    /// instants (never from the moved positions: a slope that fed on its own correction would
    /// grow through a catch-up of several late cycles).
    slope_mm_per_cycle: Option<f64>,
    last_force_n: f64,
    min_mm: f64,
    max_mm: f64,
}

impl SampleGuard {
    /// A guard that holds up to `max_consecutive_misses` missing samples in a row per node
    /// (DESIGN.md: 1), starting from the first samples read before the motion, with the
    /// position window `min_mm..=max_mm`.
    pub fn new(
        max_consecutive_misses: u32,
        first_position_mm: f64,
        first_force_n: f64,
        min_mm: f64,
        max_mm: f64,
    ) -> Self {
        SampleGuard {
            max_consecutive_misses,
            encoder_misses: 0,
            force_misses: 0,
            last_position_mm: first_position_mm,
            cycle: 0,
            last_measured: None,
            slope_mm_per_cycle: None,
            last_force_n: first_force_n,
            min_mm,
            max_mm,
        }
    }

    /// The window the position must stay in (mm).
    pub fn window_mm(&self) -> (f64, f64) {
        (self.min_mm, self.max_mm)
    }

    /// Applies the rules to a closed cycle whose SYNC went out `late_cycles` after its deadline
    /// (0 in free pace); the second value is the first rule that stops.
    #[inline]
    pub fn take(
        &mut self,
        samples: &CycleSamples,
        late_cycles: f64,
    ) -> (SampleView, Option<StopReason>) {
        let late = if late_cycles.is_finite() {
            late_cycles.clamp(0.0, MAX_LATE_CYCLES)
        } else {
            0.0
        };
        let now = self.cycle as f64;
        self.cycle += 1;
        let mut measured_mm = self.last_position_mm;
        let mut stop = None;
        let mut encoder_valid = false;
        match samples.encoder {
            Some(r) if r.status.contains(EncoderStatus::SENSOR_FAULT) => {
                stop = Some(StopReason::SensorFaultFlag {
                    node: Node::Encoder,
                });
            }
            Some(r) if r.position_mm.is_finite() => {
                encoder_valid = true;
                measured_mm = r.position_mm;
                let latched = now + late;
                if let Some((y, at)) = self.last_measured {
                    // Catch-up cycles come fractions of a period apart: too close for a slope
                    // (the encoder's step over 0.1 cycle is a velocity ten times its own).
                    if latched - at >= MIN_SLOPE_SPAN_CYCLES {
                        self.slope_mm_per_cycle = Some((r.position_mm - y) / (latched - at));
                    }
                }
                self.last_measured = Some((r.position_mm, latched));
                self.last_position_mm = r.position_mm;
            }
            _ => {}
        }
        let mut force_valid = false;
        match samples.force {
            Some(r) if r.status.contains(ForceStatus::SENSOR_FAULT) => {
                stop = stop.or(Some(StopReason::SensorFaultFlag {
                    node: Node::ForceSensor,
                }));
            }
            Some(r) if r.status.contains(ForceStatus::OVERLOAD) => {
                stop = stop.or(Some(StopReason::ForceOverload));
            }
            Some(r) if r.force_n.is_finite() => {
                force_valid = true;
                self.last_force_n = r.force_n;
            }
            _ => {}
        }
        let tolerance = self.max_consecutive_misses;
        let mut status = |valid: bool, misses: &mut u32, node: Node| {
            if valid {
                *misses = 0;
                SampleStatus::Ok
            } else {
                *misses = misses.saturating_add(1);
                if *misses > tolerance {
                    stop = stop.or(Some(StopReason::SampleLost {
                        node,
                        consecutive: *misses,
                    }));
                    SampleStatus::Lost
                } else {
                    SampleStatus::Held
                }
            }
        };
        let encoder = status(encoder_valid, &mut self.encoder_misses, Node::Encoder);
        let force = status(force_valid, &mut self.force_misses, Node::ForceSensor);
        if encoder_valid && !(self.min_mm..=self.max_mm).contains(&measured_mm) {
            stop = stop.or(Some(StopReason::PositionOutsideLimits {
                position_mm: measured_mm,
                min_mm: self.min_mm,
                max_mm: self.max_mm,
            }));
        }
        if !encoder_valid
            && let (Some(slope), Some((y, at))) = (self.slope_mm_per_cycle, self.last_measured)
        {
            // Not further than MAX_LATE_CYCLES on: a longer gap (a run that tolerates many
            // misses) holds the position reached, as a stale slope is no better than none.
            let ahead = (now + late - at).min(MAX_LATE_CYCLES);
            self.last_position_mm = (y + slope * ahead).clamp(self.min_mm, self.max_mm);
        }
        let position_mm = self.last_position_mm;
        (
            SampleView {
                position_mm,
                force_n: self.last_force_n,
                encoder,
                force,
                encoder_valid,
                force_valid,
            },
            stop,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::{EncoderReading, ForceReading};
    use pum_protocols::can::SyncCounter;
    use std::time::Instant;

    fn cycle(position_mm: Option<f64>, force_n: Option<f64>) -> CycleSamples {
        let counter = SyncCounter::new(1).unwrap();
        CycleSamples {
            counter,
            encoder: position_mm.map(|p| EncoderReading {
                sync_counter: Some(counter),
                position_mm: p,
                counts: (p * 1e4) as i32,
                status: EncoderStatus::empty(),
                received_at: Instant::now(),
            }),
            force: force_n.map(|f| ForceReading {
                sync_counter: Some(counter),
                force_n: f,
                micronewtons: (f * 1e6) as i32,
                status: ForceStatus::empty(),
                received_at: Instant::now(),
            }),
        }
    }

    impl SampleGuard {
        fn take0(&mut self, samples: &CycleSamples) -> (SampleView, Option<StopReason>) {
            self.take(samples, 0.0)
        }
    }

    /// The stage at 0.1 mm per cycle from 8.5 mm: where it is at instant `t` (cycles).
    fn ramp(t: f64) -> f64 {
        8.5 + 0.1 * t
    }

    #[test]
    fn a_late_reading_is_given_as_read_and_a_held_one_at_the_real_instant() {
        let mut g = SampleGuard::new(1, 9.0, 0.0, 8.0, 10.0);
        g.take0(&cycle(Some(ramp(0.0)), Some(0.0)));
        g.take0(&cycle(Some(ramp(1.0)), Some(0.0)));
        // 1.5 cycles late: latched at 3.5, given as read (moved back to 2 it would add the
        // lateness to the loop's delay).
        let (v, stop) = g.take(&cycle(Some(ramp(3.5)), Some(0.0)), 1.5);
        assert_eq!((v.encoder, stop), (SampleStatus::Ok, None));
        assert_eq!(v.position_mm, ramp(3.5));
        // Held next, its SYNC 1.5 late too: where the stage is at 4.5.
        let (v, _) = g.take(&cycle(None, Some(0.0)), 1.5);
        assert!(
            (v.position_mm - ramp(4.5)).abs() < 1e-12,
            "{}",
            v.position_mm
        );
    }

    #[test]
    fn the_slope_of_a_catch_up_is_the_stages_and_a_held_sample_follows_it() {
        // A 3.4-cycle stall, then the cycles catch up a fraction of a period apart, every one
        // latched late, then a miss: the slope over the real instants is the stage's.
        let mut g = SampleGuard::new(1, 8.5, 0.0, 0.0, 20.0);
        for k in 0..5 {
            g.take0(&cycle(Some(ramp(k as f64)), Some(0.0)));
        }
        for (k, late) in [(5, 3.4), (6, 2.55), (7, 1.7), (8, 0.85)] {
            let at = k as f64 + late;
            let (v, stop) = g.take(&cycle(Some(ramp(at)), Some(0.0)), late);
            assert_eq!((v.position_mm, stop), (ramp(at), None), "cycle {k}");
        }
        let (v, _) = g.take(&cycle(None, Some(0.0)), 0.1);
        assert!(
            (v.position_mm - ramp(9.1)).abs() < 1e-9,
            "{}",
            v.position_mm
        );
    }

    #[test]
    fn the_window_rule_checks_readings_and_lateness_is_bounded() {
        let mut g = SampleGuard::new(1, 9.0, 0.0, 8.0, 10.0);
        g.take0(&cycle(Some(9.8), Some(0.0)));
        let (_, stop) = g.take(&cycle(Some(10.05), Some(0.0)), 2.0);
        assert!(matches!(
            stop,
            Some(StopReason::PositionOutsideLimits { position_mm, .. }) if position_mm == 10.05
        ));
        // A held position ahead by more than MAX_LATE_CYCLES counts as MAX_LATE_CYCLES ahead; a
        // NaN lateness as none.
        let mut g = SampleGuard::new(1, 8.5, 0.0, 0.0, 20.0);
        g.take0(&cycle(Some(ramp(0.0)), Some(0.0)));
        g.take0(&cycle(Some(ramp(1.0)), Some(0.0)));
        let (v, _) = g.take(&cycle(None, Some(0.0)), 50.0);
        assert!((v.position_mm - ramp(1.0 + MAX_LATE_CYCLES)).abs() < 1e-12);
        let mut g = SampleGuard::new(1, 8.5, 0.0, 0.0, 20.0);
        g.take0(&cycle(Some(ramp(0.0)), Some(0.0)));
        g.take0(&cycle(Some(ramp(1.0)), Some(0.0)));
        let (v, _) = g.take(&cycle(None, Some(0.0)), f64::NAN);
        assert!(
            (v.position_mm - ramp(2.0)).abs() < 1e-12,
            "{}",
            v.position_mm
        );
    }

    #[test]
    fn one_miss_is_held_the_second_stops() {
        let mut g = SampleGuard::new(1, 9.0, 0.0, 8.0, 10.0);
        let (v, stop) = g.take0(&cycle(Some(9.1), Some(0.01)));
        assert_eq!(
            (v.position_mm, v.encoder, stop),
            (9.1, SampleStatus::Ok, None)
        );
        let (v, stop) = g.take0(&cycle(None, Some(0.02)));
        assert_eq!(
            (v.position_mm, v.encoder, stop),
            (9.1, SampleStatus::Held, None)
        );
        assert!(!v.encoder_valid && v.force_valid);
        let (v, stop) = g.take0(&cycle(None, Some(0.02)));
        assert_eq!(v.encoder, SampleStatus::Lost);
        assert_eq!(
            stop,
            Some(StopReason::SampleLost {
                node: Node::Encoder,
                consecutive: 2
            })
        );
        // A sample resets the count.
        let mut g = SampleGuard::new(1, 9.0, 0.0, 8.0, 10.0);
        for _ in 0..5 {
            assert_eq!(g.take0(&cycle(None, Some(0.0))).1, None);
            assert_eq!(g.take0(&cycle(Some(9.0), Some(0.0))).1, None);
        }
    }

    #[test]
    fn a_held_position_is_extrapolated_from_the_last_two_samples_inside_the_window() {
        let mut g = SampleGuard::new(4, 9.0, 0.0, 8.0, 10.0);
        // The first sample of the run: no slope yet (the setup's position is cycles older), held
        // as it was.
        g.take0(&cycle(Some(9.5), Some(0.0)));
        assert_eq!(g.take0(&cycle(None, Some(0.0))).0.position_mm, 9.5);
        // 9.5, (missed), 9.7: 0.1 mm per cycle over the gap.
        g.take0(&cycle(Some(9.7), Some(0.0)));
        let (v, stop) = g.take0(&cycle(None, Some(0.0)));
        assert_eq!((v.encoder, stop), (SampleStatus::Held, None));
        assert!((v.position_mm - 9.8).abs() < 1e-12, "{}", v.position_mm);
        let (v, _) = g.take0(&cycle(None, Some(0.0)));
        assert!((v.position_mm - 9.9).abs() < 1e-12, "{}", v.position_mm);
        // Never beyond the window, however far the slope would carry it.
        g.take0(&cycle(None, Some(0.0)));
        let (v, stop) = g.take0(&cycle(None, Some(0.0)));
        assert_eq!((v.position_mm, stop), (10.0, None));
        // A sample: the measured position, the slope from the last one over five cycles.
        let (v, _) = g.take0(&cycle(Some(9.3), Some(0.0)));
        assert_eq!(v.position_mm, 9.3);
        let (v, _) = g.take0(&cycle(None, Some(0.0)));
        assert!((v.position_mm - 9.22).abs() < 1e-12, "{}", v.position_mm);
    }

    #[test]
    fn a_long_gap_is_extrapolated_no_further_than_the_bound() {
        let mut g = SampleGuard::new(100, 8.5, 0.0, 0.0, 20.0);
        g.take0(&cycle(Some(ramp(0.0)), Some(0.0)));
        g.take0(&cycle(Some(ramp(1.0)), Some(0.0)));
        let held: Vec<f64> = (0..20)
            .map(|_| g.take0(&cycle(None, Some(0.0))).0.position_mm)
            .collect();
        let bound = ramp(1.0 + MAX_LATE_CYCLES);
        assert!((held[3] - ramp(5.0)).abs() < 1e-12, "{held:?}");
        assert!(
            held[5..].iter().all(|&p| (p - bound).abs() < 1e-12),
            "{held:?}"
        );
    }

    #[test]
    fn fault_flags_and_the_window_stop_at_once() {
        let mut g = SampleGuard::new(1, 9.0, 0.0, 8.0, 10.0);
        let mut c = cycle(Some(9.0), Some(0.0));
        c.force.as_mut().unwrap().status = ForceStatus::SENSOR_FAULT;
        let (v, stop) = g.take0(&c);
        assert_eq!(
            stop,
            Some(StopReason::SensorFaultFlag {
                node: Node::ForceSensor
            })
        );
        assert!(!v.force_valid);
        let (_, stop) = g.take0(&cycle(Some(10.2), Some(0.0)));
        assert!(matches!(
            stop,
            Some(StopReason::PositionOutsideLimits { position_mm, .. }) if position_mm == 10.2
        ));
    }
}
