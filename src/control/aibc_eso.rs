//! AIBC + ESO, paper eqs. (49)–(50): adaptive integral backstepping on the position error.
//!
//! χ1 = ∫e, φ = −k1 e + x_d' − λ1 χ1, z = v − φ, χ2 = ∫z, φ' = −k1 ė + x_d'' − λ1 e,
//! F̂ = γ z/m_n (static, as printed: nothing adapts despite the name),
//! u = [b_n v + k_n y + m_n(φ' − k2 z − λ2 χ2 − e) + F̂]/T − d̂.
//!
//! With Table 1's k1 = 1000 the loop is unstable at 1 kHz with the 150 Hz ESO (a 288 Hz mode:
//! ±10 V chatter while the error still looks small); k1 = 700 restores it (limit ≈ 760), see
//! [`crate::control::GainSet::Stable`].

use super::{
    ControlLaw, DelaySamples, Eso, EsoOptions, EsoState, Measurement, NominalPlant,
    ReferenceSample, SamplePeriod, saturate,
};

/// Name on the command line and in reports.
pub const NAME: &str = "aibc_eso";

/// Gains of (49)–(50).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct AibcEsoGains {
    /// k1 (1/s).
    pub k1: f64,
    /// k2 (1/s).
    pub k2: f64,
    /// λ1 (1/s²).
    pub lambda1: f64,
    /// λ2 (1/s²).
    pub lambda2: f64,
    /// γ (1/s, with m_n = 1).
    pub gamma: f64,
}

impl AibcEsoGains {
    /// Table 1 as printed: 1000, 300, 1000, 1000, 0.1 (unstable at 1 kHz).
    pub const TABLE1: AibcEsoGains = AibcEsoGains {
        k1: 1000.0,
        k2: 300.0,
        lambda1: 1000.0,
        lambda2: 1000.0,
        gamma: 0.1,
    };
    /// Table 1 with k1 = 700, the minimal fix (control.md).
    pub const STABLE: AibcEsoGains = AibcEsoGains {
        k1: 700.0,
        ..Self::TABLE1
    };
}

/// Internal states after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AibcEsoState {
    /// χ1 = ∫e (mm·s), including e_k; golden column `chi1`.
    pub chi1: f64,
    /// χ2 = ∫z (mm), z = v − φ the velocity error to the virtual control, including z_k; golden
    /// column `chi2`.
    pub chi2: f64,
    /// The observer.
    pub eso: EsoState,
}

/// AIBC + ESO.
#[derive(Debug, Clone)]
pub struct AibcEso {
    gains: AibcEsoGains,
    plant: NominalPlant,
    ts: SamplePeriod,
    eso: Eso,
    chi1: f64,
    chi2: f64,
}

impl AibcEso {
    /// The law with `gains` on `plant` at `sample_period`.
    pub fn new(
        gains: AibcEsoGains,
        plant: NominalPlant,
        sample_period: SamplePeriod,
        eso: EsoOptions,
    ) -> Self {
        Self {
            gains,
            plant,
            ts: sample_period,
            eso: Eso::new(plant, sample_period, eso),
            chi1: 0.0,
            chi2: 0.0,
        }
    }

    /// Table 1 gains as printed, plant (47), 1 ms, 150 Hz ESO, no delay.
    pub fn paper() -> Self {
        Self::new(
            AibcEsoGains::TABLE1,
            NominalPlant::PAPER,
            SamplePeriod::DEFAULT,
            EsoOptions::default(),
        )
    }

    /// The gains in use.
    pub fn gains(&self) -> AibcEsoGains {
        self.gains
    }

    /// The delay the observer accounts for.
    pub fn delay_compensation(&self) -> DelaySamples {
        self.eso.input_delay()
    }

    /// States after the last step.
    pub fn state(&self) -> AibcEsoState {
        AibcEsoState {
            chi1: self.chi1,
            chi2: self.chi2,
            eso: self.eso.state(),
        }
    }
}

impl ControlLaw for AibcEso {
    #[inline]
    fn step(&mut self, measured: Measurement, reference: ReferenceSample) -> f64 {
        let AibcEsoGains {
            k1,
            k2,
            lambda1,
            lambda2,
            gamma,
        } = self.gains;
        let NominalPlant {
            mass: mn,
            damping: bn,
            stiffness: kn,
            force_constant: t,
        } = self.plant;
        let (y, v) = (measured.position_mm, measured.velocity_mm_s);
        let e = y - reference.position_mm;
        let e_dot = v - reference.velocity_mm_s;
        let phi = -k1 * e + reference.velocity_mm_s - lambda1 * self.chi1;
        let z = v - phi;
        let phi_dot = -k1 * e_dot + reference.acceleration_mm_s2 - lambda1 * e;
        let f_hat = gamma * z / mn;
        let u = saturate(
            (bn * v + kn * y + mn * (phi_dot - k2 * z - lambda2 * self.chi2 - e) + f_hat) / t
                - self.eso.disturbance_v(),
        );
        let ts = self.ts.seconds();
        self.chi1 += ts * e;
        self.chi2 += ts * z;
        self.eso.update(y, u);
        u
    }

    fn reset(&mut self) {
        self.chi1 = 0.0;
        self.chi2 = 0.0;
        self.eso.reset();
    }

    fn name(&self) -> &'static str {
        NAME
    }

    fn sample_period(&self) -> SamplePeriod {
        self.ts
    }
}
