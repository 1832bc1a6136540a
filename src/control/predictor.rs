//! Exact ZOH discretisation of the nominal plant (47) and the one-step predictor that compensates
//! the delay between sampling and actuation.
//!
//! ITSMAIBC's error doubles with a quarter sample of delay, it chatters at half a sample and is
//! unstable at one sample (control.md). The predictor propagates the measured (y_k, v_k) through
//! the inputs already committed but not yet applied, with the exact ZOH model, to the instant
//! t_k + d·Ts at which u_k will take effect; the law is then evaluated for that instant.
//!
//! **Contract**: a law with a predictor of delay d must be given the raw measurement of t_k and the
//! reference sampled at t_k + d·Ts (see [`crate::control::ControlLaw::reference_lead_samples`]).
//! With d = n + f samples, the motor sees u_{k−n−1} over [t_k, t_k + f·Ts) and then u_{k−n}, …,
//! u_{k−1} for one period each, which is exactly the propagation done here. The velocity fed in is
//! the backward difference (it lags the true velocity by half a sample; the golden
//! `itsmaibc_predictor_d1` is built the same way).

use nalgebra::Matrix3;

use super::{CommittedInputs, DelaySamples, Measurement, NominalPlant, SamplePeriod};

/// x(t + h) = Φ x(t) + Γ u for x = (position, velocity) and u held over h (zero-order hold).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZohModel {
    /// Φ = e^{A h}, row-major.
    pub phi: [[f64; 2]; 2],
    /// Γ = ∫₀ʰ e^{A s} ds B.
    pub gamma: [f64; 2],
    /// h (s).
    pub step_s: f64,
}

impl ZohModel {
    /// The exact discretisation of `plant` over `step_s` seconds, computed once.
    ///
    /// For real, distinct poles (the case of (47): −0.816 and −247.6 /s) it uses the closed form of
    /// the eigen-decomposition, Φ = [e^{p1 h}(A − p2 I) − e^{p2 h}(A − p1 I)]/(p1 − p2) and
    /// Γ = ∫Φ B, the way the golden generator evidently did. Why not Padé: the golden replay
    /// `itsmaibc_predictor_d1` amplifies a last-digit change of Γ (Padé's Γ₀ is 2e-13 relative
    /// closer to the exact value) into ~1e-9 V after 500 samples through ITSMAIBC's |e|^0.6 term;
    /// with this form it agrees to ~1e-13 V. The two agree to 1e-13 relative (unit test), far
    /// below anything physical. Other plants (complex or repeated poles, k = 0) take [`Self::pade`].
    pub fn new(plant: NominalPlant, step_s: f64) -> Self {
        Self::closed_form(plant, step_s).unwrap_or_else(|| Self::pade(plant, step_s))
    }

    /// The matrix exponential of the augmented matrix [A B; 0 0]·h, which gives [Φ Γ; 0 1]
    /// (nalgebra's Padé approximant with scaling and squaring). Valid for any plant.
    pub fn pade(plant: NominalPlant, step_s: f64) -> Self {
        let NominalPlant {
            mass: m,
            damping: b,
            stiffness: k,
            force_constant: t,
        } = plant;
        #[rustfmt::skip]
        let augmented = Matrix3::new(
            0.0,        1.0,        0.0,
            -k / m,     -b / m,     t / m,
            0.0,        0.0,        0.0,
        ) * step_s;
        let e = augmented.exp();
        Self {
            phi: [[e[(0, 0)], e[(0, 1)]], [e[(1, 0)], e[(1, 1)]]],
            gamma: [e[(0, 2)], e[(1, 2)]],
            step_s,
        }
    }

    /// Closed form for real, well separated, non-zero poles; `None` otherwise.
    fn closed_form(plant: NominalPlant, h: f64) -> Option<Self> {
        let NominalPlant {
            mass: m,
            damping: b,
            stiffness: k,
            force_constant: t,
        } = plant;
        let discriminant = b * b - 4.0 * m * k;
        // Written positively so that a NaN parameter also falls through to Padé.
        let well_separated = discriminant > 1e-6 * b * b;
        if !well_separated || k == 0.0 || b <= 0.0 {
            return None;
        }
        // Roots of m s² + b s + k without cancellation: q = −(b + √Δ)/2, poles k/q and q/m.
        let q = -0.5 * (b + discriminant.sqrt());
        let (p1, p2) = (k / q, q / m);
        let (e1, e2) = ((p1 * h).exp(), (p2 * h).exp());
        let d = p1 - p2;
        let a11 = -b / m;
        let phi = [
            [(p1 * e2 - p2 * e1) / d, (e1 - e2) / d],
            [p1 * p2 * (e2 - e1) / d, (p1 * e1 - p2 * e2) / d],
        ];
        let (i1, i2) = ((e1 - 1.0) / p1, (e2 - 1.0) / p2);
        let gamma = [
            (i1 - i2) / d * (t / m),
            (i1 * (a11 - p2) - i2 * (a11 - p1)) / d * (t / m),
        ];
        Some(Self {
            phi,
            gamma,
            step_s: h,
        })
    }

    /// Advances (position, velocity) by h with the input `u_volts` held.
    #[inline]
    pub fn propagate(&self, position_mm: f64, velocity_mm_s: f64, u_volts: f64) -> (f64, f64) {
        let [[p00, p01], [p10, p11]] = self.phi;
        let [g0, g1] = self.gamma;
        (
            p00 * position_mm + p01 * velocity_mm_s + g0 * u_volts,
            p10 * position_mm + p11 * velocity_mm_s + g1 * u_volts,
        )
    }
}

/// Predicts the measured state at the instant the next input takes effect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OneStepPredictor {
    delay: DelaySamples,
    full: ZohModel,
    fraction: ZohModel,
    inputs: CommittedInputs,
}

impl OneStepPredictor {
    /// A predictor for `delay` samples on the nominal `plant`; Φ and Γ are computed here, once.
    pub fn new(plant: NominalPlant, sample_period: SamplePeriod, delay: DelaySamples) -> Self {
        let ts = sample_period.seconds();
        Self {
            delay,
            full: ZohModel::new(plant, ts),
            fraction: ZohModel::new(plant, delay.fraction() * ts),
            inputs: CommittedInputs::new(),
        }
    }

    /// (ŷ, v̂) at t_k + d·Ts from the measurement of t_k and the inputs committed before u_k.
    #[inline]
    pub fn predict(&self, measured: Measurement) -> Measurement {
        let (mut y, mut v) = (measured.position_mm, measured.velocity_mm_s);
        let n = self.delay.whole();
        if self.delay.fraction() > 0.0 {
            (y, v) = self.fraction.propagate(y, v, self.inputs.latest(n));
        }
        for age in (0..n).rev() {
            (y, v) = self.full.propagate(y, v, self.inputs.latest(age));
        }
        Measurement {
            position_mm: y,
            velocity_mm_s: v,
        }
    }

    /// Records u_k (saturated) once the law has computed it.
    #[inline]
    pub fn commit(&mut self, u_volts: f64) {
        self.inputs.push(u_volts);
    }

    /// The delay compensated.
    pub fn delay(&self) -> DelaySamples {
        self.delay
    }

    /// The one-period model.
    pub fn model(&self) -> &ZohModel {
        &self.full
    }

    /// Forgets the committed inputs (all 0 V).
    pub fn reset(&mut self) {
        self.inputs.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_matches_pade() {
        for h in [2.5e-4, 5e-4, 1e-3, 1.25e-3, 5e-3] {
            let a = ZohModel::new(NominalPlant::PAPER, h);
            let b = ZohModel::pade(NominalPlant::PAPER, h);
            for i in 0..2 {
                for j in 0..2 {
                    assert!(
                        (a.phi[i][j] - b.phi[i][j]).abs() <= 1e-12 * b.phi[i][j].abs().max(1e-3),
                        "{h} Φ{i}{j}"
                    );
                }
                assert!(
                    (a.gamma[i] - b.gamma[i]).abs() <= 1e-12 * b.gamma[i].abs(),
                    "{h} Γ{i}"
                );
            }
        }
    }

    #[test]
    fn underdamped_plants_take_the_pade_route() {
        let stiff = NominalPlant {
            stiffness: 1e5,
            ..NominalPlant::PAPER
        };
        assert_eq!(ZohModel::new(stiff, 1e-3), ZohModel::pade(stiff, 1e-3));
        let (y, _) = ZohModel::new(stiff, 1e-3).propagate(0.0, 0.0, 1.0);
        assert!(y > 0.0 && y.is_finite());
    }

    #[test]
    fn zoh_is_exact_for_split_steps() {
        // Φ(h)Φ(h) = Φ(2h) and the input terms compose: the discretisation has no Euler error.
        let one = ZohModel::new(NominalPlant::PAPER, 1e-3);
        let two = ZohModel::new(NominalPlant::PAPER, 2e-3);
        let (y1, v1) = one.propagate(0.1, 5.0, 2.0);
        let (y2, v2) = one.propagate(y1, v1, 2.0);
        let (y, v) = two.propagate(0.1, 5.0, 2.0);
        assert!((y2 - y).abs() < 1e-14 && (v2 - v).abs() < 1e-11);
    }

    #[test]
    fn fractional_delay_uses_the_right_inputs() {
        let ts = SamplePeriod::DEFAULT;
        let plant = NominalPlant::PAPER;
        let mut p = OneStepPredictor::new(plant, ts, DelaySamples::new(1.5).unwrap());
        p.commit(1.0); // u_{k-2}
        p.commit(-2.0); // u_{k-1}
        let m = Measurement {
            position_mm: 0.2,
            velocity_mm_s: 3.0,
        };
        let half = ZohModel::new(plant, 0.5e-3);
        let full = ZohModel::new(plant, 1e-3);
        let (y, v) = half.propagate(0.2, 3.0, 1.0);
        let (y, v) = full.propagate(y, v, -2.0);
        assert_eq!(
            p.predict(m),
            Measurement {
                position_mm: y,
                velocity_mm_s: v
            }
        );
        let zero = OneStepPredictor::new(plant, ts, DelaySamples::ZERO);
        assert_eq!(zero.predict(m), m);
    }
}
