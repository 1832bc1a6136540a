//! What one control cycle computes from a position sample: sample → reference → law → drive value.
//!
//! The offline simulation (`crate::sim`) and the 1 kHz runtime both run their cycles through
//! [`ClosedLoop::step`], so the two cannot compute different things from the same samples. The
//! cycle holds:
//! - the law ([`Controller`]) and the velocity estimate ([`BackwardDifference`], v₀ = 0);
//! - the [`Reference`], in absolute stage coordinates, sampled at t_k = k·Ts for the error and at
//!   t_k + lead·Ts for the law (the [`ControlLaw::reference_lead_samples`] contract: the one-step
//!   predictor evaluates ITSMAIBC for the instant its output takes effect);
//! - the law's coordinate origin: the nominal model (47) has a spring term k_n x, i.e. it is
//!   linearised about a position. The law is given y − origin and x_d − origin, so that position
//!   is where the run starts, not wherever the stage's zero happens to be;
//! - the drive bound: the largest |SMO| the box accepts (its parameter 0x9 clamps, it does not
//!   scale, `pum_protocols::gcs::drive`).
//!
//! The drive value is quantised to one SMO count (10 V / 32766 ≈ 0.31 mV). The paper's rig drove
//! the C-867 from a 16-bit DAC (≈ 0.31 mV per LSB over ±10 V), so one count is the resolution the
//! paper's laws actually had; the simulation applies the quantised value by default.
//!
//! No allocation, no I/O, no clocks: the caller owns time (k) and the transport.

use pum_protocols::gcs::drive::{SMO_FULL_SCALE, smo_from_volts, volts_from_smo};

use super::{BackwardDifference, ControlLaw, Controller, ControllerConfig, Measurement};
use crate::reference::{Reference, ReferenceError, ReferenceSample};

/// Why a [`ClosedLoop`] could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ClosedLoopError {
    /// The reference has a NaN, infinite or negative parameter.
    #[error("reference: {0}")]
    Reference(#[from] ReferenceError),
    /// The coordinate origin is NaN or infinite.
    #[error("law origin {origin_mm} mm is not a finite position")]
    OriginNotFinite {
        /// The origin given (mm).
        origin_mm: f64,
    },
    /// The drive bound is not in 1..=32766 SMO counts.
    #[error("drive bound {smo} SMO counts is outside 1..={SMO_FULL_SCALE}")]
    DriveBound {
        /// The bound given (SMO counts).
        smo: i32,
    },
}

/// Everything one cycle computed, in absolute stage coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CycleOutput {
    /// t_k = k·Ts (s).
    pub t_s: f64,
    /// y_k, the position sample given (mm).
    pub position_mm: f64,
    /// e_k = y_k − x_d(t_k), the measured tracking error (mm).
    pub error_mm: f64,
    /// The reference at t_k (for the error and the records).
    pub reference: ReferenceSample,
    /// The reference the law was given, at t_k + lead·Ts (absolute; the law saw it minus the origin).
    pub law_reference: ReferenceSample,
    /// v_k, backward difference of y (mm/s).
    pub velocity_mm_s: f64,
    /// u_k as the law computed it, saturated to ±10 V (V).
    pub u_volts: f64,
    /// The `SMO` value for u_k: one count per 10/32766 V, clamped to the drive bound.
    pub smo: i32,
    /// The volts `smo` stands for: what the box applies (V).
    pub u_applied_volts: f64,
}

/// The control cycle: law, velocity estimate, reference, origin, lead and drive bound.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    controller: Controller,
    velocity: BackwardDifference,
    reference: Reference,
    ts_s: f64,
    origin_mm: f64,
    lead_samples: f64,
    drive_bound_smo: i32,
}

impl ClosedLoop {
    /// The law `config` names, tracking `reference` (absolute stage coordinates), with the law's
    /// model linearised about `origin_mm` (where the run starts). Drive bound: full scale.
    pub fn new(
        config: &ControllerConfig,
        reference: Reference,
        origin_mm: f64,
    ) -> Result<Self, ClosedLoopError> {
        reference.validate()?;
        if !origin_mm.is_finite() {
            return Err(ClosedLoopError::OriginNotFinite { origin_mm });
        }
        let controller = Controller::new(config);
        let lead_samples = controller.reference_lead_samples();
        Ok(Self {
            velocity: BackwardDifference::new(config.sample_period),
            ts_s: config.sample_period.seconds(),
            controller,
            reference,
            origin_mm,
            lead_samples,
            drive_bound_smo: SMO_FULL_SCALE,
        })
    }

    /// A cycle whose reference the caller supplies every cycle through
    /// [`step_with`](Self::step_with) (the surgery sequencer); the held reference is a hold at
    /// the origin and is never sampled.
    pub fn with_external_reference(
        config: &ControllerConfig,
        origin_mm: f64,
    ) -> Result<Self, ClosedLoopError> {
        Self::new(
            config,
            crate::reference::ConstantVelocity::hold(origin_mm).into(),
            origin_mm,
        )
    }

    /// The same cycle with |SMO| limited to `smo` counts (the box's parameter 0x9).
    pub fn with_drive_bound_smo(mut self, smo: i32) -> Result<Self, ClosedLoopError> {
        if !(1..=SMO_FULL_SCALE).contains(&smo) {
            return Err(ClosedLoopError::DriveBound { smo });
        }
        self.drive_bound_smo = smo;
        Ok(self)
    }

    /// Cycle k with the position sample `y_mm` taken at t_k = k·Ts.
    ///
    /// Call it once per sample with consecutive k (the velocity is the difference to the previous
    /// call). A NaN sample gives 0 V (the law's NaN rule); the caller decides whether to go on.
    #[inline]
    pub fn step(&mut self, k: u64, y_mm: f64) -> CycleOutput {
        let (t_s, t_law_s) = self.reference_instants(k);
        let reference = self.reference.sample(t_s);
        let law_reference = if t_law_s == t_s {
            reference
        } else {
            self.reference.sample(t_law_s)
        };
        self.step_with(k, y_mm, reference, law_reference)
    }

    /// The instants cycle k samples its reference at: t_k = k·Ts (for the error) and
    /// t_k + lead·Ts (for the law), computed as the control module's contract writes them.
    #[inline]
    pub fn reference_instants(&self, k: u64) -> (f64, f64) {
        let t_s = k as f64 * self.ts_s;
        if self.lead_samples == 0.0 {
            (t_s, t_s)
        } else {
            (t_s, t_s + self.lead_samples * self.ts_s)
        }
    }

    /// [`step`](Self::step) with the reference supplied by the caller (sampled at the two
    /// [`reference_instants`](Self::reference_instants)), for references that change while
    /// the run goes on: the surgery sequencer switches phases on force triggers. The fixed
    /// [`Reference`] held by the cycle is not used.
    #[inline]
    pub fn step_with(
        &mut self,
        k: u64,
        y_mm: f64,
        reference: ReferenceSample,
        law_reference: ReferenceSample,
    ) -> CycleOutput {
        let t_s = k as f64 * self.ts_s;
        let velocity_mm_s = self.velocity.update(y_mm);
        let measured = Measurement {
            position_mm: y_mm - self.origin_mm,
            velocity_mm_s,
        };
        let relative = ReferenceSample {
            position_mm: law_reference.position_mm - self.origin_mm,
            ..law_reference
        };
        let u_volts = self.controller.step(measured, relative);
        let smo = smo_from_volts(u_volts, self.drive_bound_smo);
        CycleOutput {
            t_s,
            position_mm: y_mm,
            error_mm: y_mm - reference.position_mm,
            reference,
            law_reference,
            velocity_mm_s,
            u_volts,
            smo,
            u_applied_volts: volts_from_smo(smo),
        }
    }

    pub fn reset(&mut self) {
        self.controller.reset();
        self.velocity.reset();
    }

    /// The law (to read its states and signals).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The reference, absolute.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Ts (s).
    pub fn sample_period_s(&self) -> f64 {
        self.ts_s
    }

    /// The position the law's model is linearised about (mm).
    pub fn origin_mm(&self) -> f64 {
        self.origin_mm
    }

    /// How many samples after t_k the law's reference is taken.
    pub fn lead_samples(&self) -> f64 {
        self.lead_samples
    }

    /// The largest |SMO| sent.
    pub fn drive_bound_smo(&self) -> i32 {
        self.drive_bound_smo
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{DelaySamples, GainSet, LawKind};
    use crate::reference::Sine;

    fn config(law: LawKind, delay: f64) -> ControllerConfig {
        ControllerConfig {
            delay_compensation: DelaySamples::new(delay).unwrap(),
            ..ControllerConfig::new(law, GainSet::Stable)
        }
    }

    /// Positions the law sees only relative to the origin: moving the run by 3 mm changes nothing.
    #[test]
    fn the_origin_shifts_the_law_not_the_physics() {
        for law in LawKind::ALL {
            let base = Sine::new(0.5, 5.0);
            let shifted = Sine {
                offset_mm: 3.0,
                ..base
            };
            let mut at_zero = ClosedLoop::new(&config(law, 0.0), base.into(), 0.0).unwrap();
            let mut at_three = ClosedLoop::new(&config(law, 0.0), shifted.into(), 3.0).unwrap();
            let mut plain = Controller::new(&config(law, 0.0));
            let mut velocity = BackwardDifference::new(config(law, 0.0).sample_period);
            for k in 0..200u64 {
                let y = 0.4 * (k as f64 * 0.03).sin();
                let a = at_zero.step(k, y);
                let b = at_three.step(k, y + 3.0);
                let u = plain.step(velocity.measure(y), base.sample(k as f64 * 1e-3));
                assert_eq!(a.u_volts, u, "{law} k = {k}");
                assert!((a.u_volts - b.u_volts).abs() < 1e-6, "{law} k = {k}");
                assert!((a.error_mm - b.error_mm).abs() < 1e-12);
                assert!((b.reference.position_mm - a.reference.position_mm - 3.0).abs() < 1e-12);
            }
            // Without the origin the spring term k_n·y sees 3 mm more: a different drive.
            let mut wrong = ClosedLoop::new(&config(law, 0.0), shifted.into(), 0.0).unwrap();
            let mut right = ClosedLoop::new(&config(law, 0.0), shifted.into(), 3.0).unwrap();
            let differs =
                (0..50u64).any(|k| wrong.step(k, 3.0).u_volts != right.step(k, 3.0).u_volts);
            assert!(differs, "{law}");
        }
    }

    #[test]
    fn the_law_reference_leads_by_the_predictor_delay() {
        let reference = Reference::from(Sine::new(2.0, 5.0));
        let mut cycle =
            ClosedLoop::new(&config(LawKind::Itsmaibc, 1.5), reference.clone(), 0.0).unwrap();
        assert_eq!(cycle.lead_samples(), 1.5);
        let out = cycle.step(10, 0.1);
        let t_s = 10.0 * 1e-3;
        assert_eq!(out.t_s, t_s);
        assert_eq!(out.reference, reference.sample(t_s));
        assert_eq!(out.law_reference, reference.sample(t_s + 1.5 * 1e-3));
        assert_eq!(out.error_mm, 0.1 - reference.sample(t_s).position_mm);
        // The ESO laws compensate in their observer: reference at t_k.
        let mut eso = ClosedLoop::new(&config(LawKind::PidEso, 1.0), reference, 0.0).unwrap();
        assert_eq!(eso.lead_samples(), 0.0);
        let out = eso.step(10, 0.1);
        assert_eq!(out.law_reference, out.reference);
    }

    #[test]
    fn drive_is_quantised_to_one_smo_count_and_bounded() {
        let reference = Reference::from(Sine::new(2.0, 5.0));
        let mut cycle = ClosedLoop::new(&config(LawKind::PidEso, 0.0), reference.clone(), 0.0)
            .unwrap()
            .with_drive_bound_smo(16383)
            .unwrap();
        let count_v = 10.0 / f64::from(SMO_FULL_SCALE);
        let mut bounded = false;
        for k in 0..300u64 {
            let out = cycle.step(k, 0.0);
            assert!(out.u_volts.abs() <= 10.0);
            assert!(out.smo.abs() <= 16383);
            if out.u_volts.abs() < 5.0 {
                assert!((out.u_applied_volts - out.u_volts).abs() <= 0.5 * count_v + 1e-15);
            } else {
                bounded = true;
                assert_eq!(out.u_applied_volts.abs(), volts_from_smo(16383));
            }
        }
        assert!(bounded, "the test must reach the bound");
        assert_eq!(
            cycle.clone().with_drive_bound_smo(0).unwrap_err(),
            ClosedLoopError::DriveBound { smo: 0 }
        );
        assert!(
            ClosedLoop::new(&config(LawKind::PidEso, 0.0), reference.clone(), f64::NAN).is_err()
        );
        let bad = Reference::from(Sine::new(f64::NAN, 5.0));
        assert!(matches!(
            ClosedLoop::new(&config(LawKind::PidEso, 0.0), bad, 0.0),
            Err(ClosedLoopError::Reference(_))
        ));
    }

    #[test]
    fn reset_restarts_the_cycle() {
        let reference = Reference::from(Sine::new(2.0, 5.0));
        let mut cycle = ClosedLoop::new(&config(LawKind::Itsmaibc, 1.0), reference, 0.0).unwrap();
        let first: Vec<f64> = (0..50u64)
            .map(|k| cycle.step(k, 0.001 * k as f64).u_volts)
            .collect();
        cycle.reset();
        let again: Vec<f64> = (0..50u64)
            .map(|k| cycle.step(k, 0.001 * k as f64).u_volts)
            .collect();
        assert_eq!(first, again);
        assert_eq!(
            cycle.step(50, 0.05).velocity_mm_s,
            (0.05 - 0.001 * 49.0) / 1e-3
        );
    }
}
