//! The per-cycle sample rules of DESIGN.md "Safety": a missing sample holds the last value once,
//! another consecutive miss stops; a fault flag stops at once; the position must stay inside
//! the run's window. No allocation.

use pum_protocols::can::{EncoderStatus, ForceStatus, Node};

use super::StopReason;
use crate::can::CycleSamples;
use crate::record::SampleStatus;

/// What the cycle takes from its samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleView {
    /// The position the law gets: this cycle's, or the last one held (mm).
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
    last_position_mm: f64,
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
            last_force_n: first_force_n,
            min_mm,
            max_mm,
        }
    }

    /// The window the position must stay in (mm).
    pub fn window_mm(&self) -> (f64, f64) {
        (self.min_mm, self.max_mm)
    }

    /// Applies the rules to a closed cycle; the second value is the first rule that stops.
    #[inline]
    pub fn take(&mut self, samples: &CycleSamples) -> (SampleView, Option<StopReason>) {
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
        if encoder_valid && !(self.min_mm..=self.max_mm).contains(&self.last_position_mm) {
            stop = stop.or(Some(StopReason::PositionOutsideLimits {
                position_mm: self.last_position_mm,
                min_mm: self.min_mm,
                max_mm: self.max_mm,
            }));
        }
        (
            SampleView {
                position_mm: self.last_position_mm,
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

    #[test]
    fn one_miss_is_held_the_second_stops() {
        let mut g = SampleGuard::new(1, 9.0, 0.0, 8.0, 10.0);
        let (v, stop) = g.take(&cycle(Some(9.1), Some(0.01)));
        assert_eq!(
            (v.position_mm, v.encoder, stop),
            (9.1, SampleStatus::Ok, None)
        );
        let (v, stop) = g.take(&cycle(None, Some(0.02)));
        assert_eq!(
            (v.position_mm, v.encoder, stop),
            (9.1, SampleStatus::Held, None)
        );
        assert!(!v.encoder_valid && v.force_valid);
        let (v, stop) = g.take(&cycle(None, Some(0.02)));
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
            assert_eq!(g.take(&cycle(None, Some(0.0))).1, None);
            assert_eq!(g.take(&cycle(Some(9.0), Some(0.0))).1, None);
        }
    }

    #[test]
    fn fault_flags_and_the_window_stop_at_once() {
        let mut g = SampleGuard::new(1, 9.0, 0.0, 8.0, 10.0);
        let mut c = cycle(Some(9.0), Some(0.0));
        c.force.as_mut().unwrap().status = ForceStatus::SENSOR_FAULT;
        let (v, stop) = g.take(&c);
        assert_eq!(
            stop,
            Some(StopReason::SensorFaultFlag {
                node: Node::ForceSensor
            })
        );
        assert!(!v.force_valid);
        let (_, stop) = g.take(&cycle(Some(10.2), Some(0.0)));
        assert!(matches!(
            stop,
            Some(StopReason::PositionOutsideLimits { position_mm, .. }) if position_mm == 10.2
        ));
    }
}
