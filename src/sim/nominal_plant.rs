//! The nominal linear plant (47), x'' + 248.4 x' + 202 x = 4940 u, simulated exactly: the input is
//! held between drive changes (ZOH) and every interval is propagated with its exact discretisation
//! ([`ZohModel`]), so the simulation has no integration error at all. No friction, hysteresis,
//! heat or encoder: the position is read unquantised. This is the plant of the paper's Sec. 4.3
//! convergence simulation and of the causal bound on triangle errors.
//!
//! [`NominalStage`] drives it the way `pum_device_mock::stage::DrivenStage` drives the m663 plant:
//! each drive value takes effect at its own instant, so the delay between sampling and actuation is
//! simulated the same way on both plants.

use crate::control::{NominalPlant, U_MAX_V, ZohModel};

/// Drive values that may wait for their instant: a delay of d samples needs ⌈d⌉ + 1, and the
/// laws compensate at most `MAX_DELAY_SAMPLES` = 8.
pub const NOMINAL_MAX_PENDING: usize = 16;

/// Why a drive value could not be scheduled on the nominal stage.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum NominalStageError {
    /// More than [`NOMINAL_MAX_PENDING`] values are waiting.
    #[error("{NOMINAL_MAX_PENDING} drive values are already waiting for their instant")]
    QueueFull,
    /// A NaN or infinite instant.
    #[error("drive value scheduled for a non-finite instant {at_s}")]
    NotFinite {
        /// The instant asked for.
        at_s: f64,
    },
    /// Drive values must be scheduled in time order.
    #[error("drive value scheduled for t = {at_s} s, after one for {last_s} s")]
    OutOfOrder {
        /// The instant asked for (s).
        at_s: f64,
        /// The last instant scheduled (s).
        last_s: f64,
    },
}

/// Plant (47) with a drive timeline; position in mm, velocity in mm/s, drive clamped to ±10 V.
#[derive(Debug, Clone)]
pub struct NominalStage {
    plant: NominalPlant,
    t_s: f64,
    x_mm: f64,
    v_mm_s: f64,
    applied_v: f64,
    pending: [(f64, f64); NOMINAL_MAX_PENDING],
    head: usize,
    len: usize,
}

impl NominalStage {
    /// The plant at rest at `x_mm`, t = 0, driven with 0 V.
    pub fn new(plant: NominalPlant, x_mm: f64) -> Self {
        Self {
            plant,
            t_s: 0.0,
            x_mm,
            v_mm_s: 0.0,
            applied_v: 0.0,
            pending: [(0.0, 0.0); NOMINAL_MAX_PENDING],
            head: 0,
            len: 0,
        }
    }

    /// Position (mm), exact.
    pub fn position_mm(&self) -> f64 {
        self.x_mm
    }

    /// Velocity (mm/s), exact.
    pub fn velocity_mm_s(&self) -> f64 {
        self.v_mm_s
    }

    /// Stage time (s).
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// The drive being applied (V).
    pub fn applied_volts(&self) -> f64 {
        self.applied_v
    }

    /// Lets `volts` take effect at `at_s` (at once if `at_s` is not in the future).
    pub fn schedule(&mut self, at_s: f64, volts: f64) -> Result<(), NominalStageError> {
        if !at_s.is_finite() {
            return Err(NominalStageError::NotFinite { at_s });
        }
        if self.len > 0 {
            let last_s = self.pending[(self.head + self.len - 1) % NOMINAL_MAX_PENDING].0;
            if at_s < last_s {
                return Err(NominalStageError::OutOfOrder { at_s, last_s });
            }
        }
        if at_s <= self.t_s && self.len == 0 {
            self.applied_v = clamp_drive(volts);
            return Ok(());
        }
        if self.len == NOMINAL_MAX_PENDING {
            return Err(NominalStageError::QueueFull);
        }
        self.pending[(self.head + self.len) % NOMINAL_MAX_PENDING] =
            (at_s.max(self.t_s), clamp_drive(volts));
        self.len += 1;
        Ok(())
    }

    /// Propagates exactly to `t_s`, switching the drive at each scheduled instant on the way.
    pub fn advance_to(&mut self, t_s: f64) {
        while self.len > 0 {
            let (at_s, volts) = self.pending[self.head];
            if at_s > t_s {
                break;
            }
            self.hold_until(at_s);
            self.applied_v = volts;
            self.head = (self.head + 1) % NOMINAL_MAX_PENDING;
            self.len -= 1;
        }
        self.hold_until(t_s);
    }

    /// Propagates by `duration_s` with `u_volts` held (no timeline; for studies of one interval).
    pub fn hold(&mut self, u_volts: f64, duration_s: f64) {
        if duration_s > 0.0 {
            let zoh = ZohModel::new(self.plant, duration_s);
            (self.x_mm, self.v_mm_s) = zoh.propagate(self.x_mm, self.v_mm_s, clamp_drive(u_volts));
            self.t_s += duration_s;
        }
    }

    fn hold_until(&mut self, t_s: f64) {
        if t_s > self.t_s {
            // Exact for any interval: Φ and Γ of (47) over exactly this duration.
            let zoh = ZohModel::new(self.plant, t_s - self.t_s);
            (self.x_mm, self.v_mm_s) = zoh.propagate(self.x_mm, self.v_mm_s, self.applied_v);
            self.t_s = t_s;
        }
    }
}

/// The C-867's output stage saturates at ±10 V; NaN is no drive.
fn clamp_drive(u_volts: f64) -> f64 {
    if u_volts.is_nan() {
        0.0
    } else {
        u_volts.clamp(-U_MAX_V, U_MAX_V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settles_at_the_static_gain() {
        // x_∞ = T u / k = 4940 / 202 mm per volt.
        let mut stage = NominalStage::new(NominalPlant::PAPER, 0.0);
        stage.schedule(0.0, 0.01).unwrap();
        stage.advance_to(20.0);
        let expected = 4940.0 * 0.01 / 202.0;
        assert!(
            (stage.position_mm() - expected).abs() < 1e-6 * expected,
            "{}",
            stage.position_mm()
        );
        assert!(stage.velocity_mm_s().abs() < 1e-6);
    }

    #[test]
    fn a_delayed_drive_splits_the_interval_exactly() {
        let plant = NominalPlant::PAPER;
        let mut stage = NominalStage::new(plant, 0.1);
        stage.schedule(0.0, 1.0).unwrap();
        stage.schedule(0.25e-3, -2.0).unwrap();
        stage.advance_to(1e-3);
        let (x, v) = ZohModel::new(plant, 0.25e-3).propagate(0.1, 0.0, 1.0);
        let (x, v) = ZohModel::new(plant, 0.75e-3).propagate(x, v, -2.0);
        assert_eq!((stage.position_mm(), stage.velocity_mm_s()), (x, v));
        assert_eq!(stage.applied_volts(), -2.0);
    }

    #[test]
    fn drive_is_clamped_and_order_is_enforced() {
        let mut stage = NominalStage::new(NominalPlant::PAPER, 0.0);
        stage.schedule(0.0, 25.0).unwrap();
        assert_eq!(stage.applied_volts(), 10.0);
        stage.schedule(0.002, f64::NAN).unwrap();
        assert_eq!(
            stage.schedule(0.001, 1.0),
            Err(NominalStageError::OutOfOrder {
                at_s: 0.001,
                last_s: 0.002
            })
        );
        assert!(matches!(
            stage.schedule(f64::NAN, 1.0),
            Err(NominalStageError::NotFinite { .. })
        ));
        stage.advance_to(0.003);
        assert_eq!(stage.applied_volts(), 0.0);
    }
}
