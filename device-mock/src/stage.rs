//! The stage as the C-867's output stage drives it: the [`Plant`] and the drive value as a
//! function of time.
//!
//! Every new drive value takes effect at its own instant: in lockstep at the sample instant plus
//! the configured sub-period delay, in real time when the last byte of its `SMO` command has
//! crossed the (emulated) UART. The mock's box and the bridge's offline simulation both drive the
//! plant through this one type, so "the transport adds nothing" can be checked number for number:
//! the same drive values at the same instants give bit-identical traces.
//!
//! ```
//! use pum_device_mock::plant::{Plant, PlantProfile};
//! use pum_device_mock::stage::DrivenStage;
//!
//! let mut stage = DrivenStage::new(Plant::new(PlantProfile::m663()));
//! let ts = 1e-3;
//! for k in 0..100 {
//!     stage.advance_to(k as f64 * ts);
//!     // sample here, compute u_k, and let it act a quarter sample later:
//!     stage.schedule(k as f64 * ts + 0.25 * ts, 2.0).unwrap();
//! }
//! stage.advance_to(100.0 * ts);
//! assert!(stage.plant().encoder_counts() > 0);
//! ```

use crate::plant::Plant;

/// How many drive changes may wait for their instant. A delay of d samples needs ⌈d⌉ + 1.
pub const MAX_PENDING: usize = 64;

/// Why a drive value could not be scheduled.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StageError {
    /// More than [`MAX_PENDING`] drive values are waiting for their instant.
    #[error("{MAX_PENDING} drive values are already waiting; a delay that long is not emulated")]
    QueueFull,
    /// Drive values must be scheduled in time order.
    #[error("drive value scheduled for t = {at_s} s, before the last one at {last_s} s")]
    OutOfOrder {
        /// The instant asked for, s.
        at_s: f64,
        /// The instant of the last scheduled value, s.
        last_s: f64,
    },
    /// A NaN or infinite instant.
    #[error("drive value scheduled for a non-finite instant {at_s}")]
    NotFinite {
        /// The instant asked for.
        at_s: f64,
    },
}

/// The plant, the drive value currently applied, and the drive values waiting for their instant.
#[derive(Clone, Debug)]
pub struct DrivenStage {
    plant: Plant,
    t_s: f64,
    applied_v: f64,
    /// Ring buffer of (instant, volts), in time order.
    pending: [(f64, f64); MAX_PENDING],
    head: usize,
    len: usize,
}

impl DrivenStage {
    /// The plant at its current state, driven with 0 V, at t = 0.
    pub fn new(plant: Plant) -> Self {
        DrivenStage {
            plant,
            t_s: 0.0,
            applied_v: 0.0,
            pending: [(0.0, 0.0); MAX_PENDING],
            head: 0,
            len: 0,
        }
    }

    /// The plant (to sample the encoder and the force sensor).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The plant, mutable (to place the slider, change the membrane).
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// The stage's time, s.
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// The drive being applied now, V.
    pub fn applied_volts(&self) -> f64 {
        self.applied_v
    }

    /// The most recent drive value scheduled (applied or not), V.
    pub fn last_scheduled_volts(&self) -> f64 {
        if self.len == 0 {
            self.applied_v
        } else {
            self.pending[(self.head + self.len - 1) % MAX_PENDING].1
        }
    }

    /// Drive values scheduled but not applied yet.
    pub fn pending(&self) -> usize {
        self.len
    }

    /// Lets `volts` take effect at `at_s`. An instant at or before the stage's time applies it
    /// at once. Instants must not decrease from one call to the next.
    pub fn schedule(&mut self, at_s: f64, volts: f64) -> Result<(), StageError> {
        if !at_s.is_finite() {
            return Err(StageError::NotFinite { at_s });
        }
        if self.len > 0 {
            let last_s = self.pending[(self.head + self.len - 1) % MAX_PENDING].0;
            if at_s < last_s {
                return Err(StageError::OutOfOrder { at_s, last_s });
            }
        }
        if at_s <= self.t_s && self.len == 0 {
            self.applied_v = volts;
            return Ok(());
        }
        if self.len == MAX_PENDING {
            return Err(StageError::QueueFull);
        }
        self.pending[(self.head + self.len) % MAX_PENDING] = (at_s.max(self.t_s), volts);
        self.len += 1;
        Ok(())
    }

    /// Integrates the plant up to `t_s`, switching the drive at each scheduled instant on the
    /// way. A `t_s` at or before the stage's time only applies values that are due.
    pub fn advance_to(&mut self, t_s: f64) {
        while self.len > 0 {
            let (at_s, volts) = self.pending[self.head];
            if at_s > t_s {
                break;
            }
            self.run_until(at_s);
            self.applied_v = volts;
            self.head = (self.head + 1) % MAX_PENDING;
            self.len -= 1;
        }
        self.run_until(t_s);
    }

    fn run_until(&mut self, t_s: f64) {
        if t_s > self.t_s {
            self.plant.advance(self.applied_v, t_s - self.t_s);
            self.t_s = t_s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::PlantProfile;

    fn fresh() -> DrivenStage {
        DrivenStage::new(Plant::new(PlantProfile::m663()))
    }

    #[test]
    fn zero_delay_is_the_plain_plant_bit_for_bit() {
        let ts = 1e-3;
        let mut stage = fresh();
        let mut plant = Plant::new(PlantProfile::m663());
        for k in 0..500 {
            let u = 3.0 * (k as f64 * 0.02).sin();
            stage.advance_to(k as f64 * ts);
            assert_eq!(stage.plant().state().x_mm, plant.state().x_mm, "k = {k}");
            stage.schedule(k as f64 * ts, u).unwrap();
            plant.step(u);
        }
        assert!(
            plant.encoder_counts() != 0,
            "the test input must move the slider"
        );
    }

    #[test]
    fn a_quarter_sample_delay_splits_each_sample() {
        let ts = 1e-3;
        let mut stage = fresh();
        let mut plant = Plant::new(PlantProfile::m663());
        let mut previous = 0.0;
        for k in 0..300 {
            let u = if k < 150 { 2.5 } else { -2.5 };
            stage.advance_to(k as f64 * ts);
            assert_eq!(stage.plant().state().x_mm, plant.state().x_mm, "k = {k}");
            stage.schedule(k as f64 * ts + 0.25 * ts, u).unwrap();
            plant.advance(previous, 0.25 * ts);
            plant.advance(u, 0.75 * ts);
            previous = u;
        }
    }

    #[test]
    fn a_delay_of_one_and_a_half_samples_keeps_two_values_waiting() {
        let ts = 1e-3;
        let mut stage = fresh();
        for k in 0..10 {
            stage.advance_to(k as f64 * ts);
            stage.schedule(k as f64 * ts + 1.5 * ts, k as f64).unwrap();
            assert!(stage.pending() <= 2, "k = {k}: {}", stage.pending());
        }
        stage.advance_to(10.0 * ts);
        // u_8 took effect at 9.5 ms; u_9 waits for 10.5 ms.
        assert_eq!(stage.applied_volts(), 8.0);
        assert_eq!(stage.pending(), 1);
        assert_eq!(stage.last_scheduled_volts(), 9.0);
    }

    #[test]
    fn out_of_order_and_non_finite_instants_are_refused() {
        let mut stage = fresh();
        stage.schedule(0.002, 1.0).unwrap();
        assert_eq!(
            stage.schedule(0.001, 1.0),
            Err(StageError::OutOfOrder {
                at_s: 0.001,
                last_s: 0.002
            })
        );
        assert!(matches!(
            stage.schedule(f64::NAN, 1.0),
            Err(StageError::NotFinite { .. })
        ));
    }

    #[test]
    fn the_queue_is_bounded() {
        let mut stage = fresh();
        for i in 0..MAX_PENDING {
            stage.schedule(1.0 + i as f64, 0.0).unwrap();
        }
        assert_eq!(stage.schedule(1e6, 0.0), Err(StageError::QueueFull));
        stage.advance_to(1.5);
        stage.schedule(1e6, 0.0).unwrap();
    }
}
