//! PIDSMC + ESO, paper eq. (51): PID on the sliding variable q = m_c e + ė.
//!
//! u = (x_d'' + b_n x_d' + k_n x_d − m_c ė + b_n ė + k_n e)/T − (P_c q + I_c ∫q + D_c q') − d̂,
//! q' the backward difference of q, with q'_0 = 0 (the same convention as v_0 = 0; the goldens
//! cannot tell, u_0 saturates either way).
//!
//! With Table 1's D_c = 0.01 the loop is violently unstable: T·D_c = 49 turns the D term into
//! delayed acceleration feedback. D_c = 0 and I_c = 40 restore it, see
//! [`crate::control::GainSet::Stable`].

use super::{
    ControlLaw, DelaySamples, Eso, EsoOptions, EsoState, Measurement, NominalPlant,
    ReferenceSample, SamplePeriod, saturate,
};

/// Name on the command line and in reports.
pub const NAME: &str = "pidsmc_eso";

/// Gains of (51).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct PidsmcEsoGains {
    /// m_c, slope of the sliding variable (1/s).
    pub mc: f64,
    /// P_c (V·s/mm).
    pub pc: f64,
    /// I_c (V/mm).
    pub ic: f64,
    /// D_c (V·s²/mm).
    pub dc: f64,
}

impl PidsmcEsoGains {
    /// Table 1 as printed: 80, 0.15, 120, 0.01 (violently unstable at 1 kHz).
    pub const TABLE1: PidsmcEsoGains = PidsmcEsoGains {
        mc: 80.0,
        pc: 0.15,
        ic: 120.0,
        dc: 0.01,
    };
    /// Table 1 with D_c = 0 and I_c = 40, the minimal fix (control.md).
    pub const STABLE: PidsmcEsoGains = PidsmcEsoGains {
        ic: 40.0,
        dc: 0.0,
        ..Self::TABLE1
    };
}

/// Internal states after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PidsmcEsoState {
    /// ∫q (mm), including q_k; golden column `Iq`.
    pub integral_q: f64,
    /// q_k, kept for the next backward difference (0 before the first step); golden column `q_prev`.
    pub q_prev: f64,
    /// The observer.
    pub eso: EsoState,
}

/// PIDSMC + ESO.
#[derive(Debug, Clone)]
pub struct PidsmcEso {
    gains: PidsmcEsoGains,
    plant: NominalPlant,
    ts: SamplePeriod,
    eso: Eso,
    integral_q: f64,
    q_prev: Option<f64>,
}

impl PidsmcEso {
    /// The law with `gains` on `plant` at `sample_period`.
    pub fn new(
        gains: PidsmcEsoGains,
        plant: NominalPlant,
        sample_period: SamplePeriod,
        eso: EsoOptions,
    ) -> Self {
        Self {
            gains,
            plant,
            ts: sample_period,
            eso: Eso::new(plant, sample_period, eso),
            integral_q: 0.0,
            q_prev: None,
        }
    }

    /// Table 1 gains as printed, plant (47), 1 ms, 150 Hz ESO, no delay.
    pub fn paper() -> Self {
        Self::new(
            PidsmcEsoGains::TABLE1,
            NominalPlant::PAPER,
            SamplePeriod::DEFAULT,
            EsoOptions::default(),
        )
    }

    /// The gains in use.
    pub fn gains(&self) -> PidsmcEsoGains {
        self.gains
    }

    /// The delay the observer accounts for.
    pub fn delay_compensation(&self) -> DelaySamples {
        self.eso.input_delay()
    }

    /// States after the last step.
    pub fn state(&self) -> PidsmcEsoState {
        PidsmcEsoState {
            integral_q: self.integral_q,
            q_prev: self.q_prev.unwrap_or(0.0),
            eso: self.eso.state(),
        }
    }
}

impl ControlLaw for PidsmcEso {
    #[inline]
    fn step(&mut self, measured: Measurement, reference: ReferenceSample) -> f64 {
        let PidsmcEsoGains { mc, pc, ic, dc } = self.gains;
        let NominalPlant {
            damping: bn,
            stiffness: kn,
            force_constant: t,
            ..
        } = self.plant;
        let ReferenceSample {
            position_mm: xd,
            velocity_mm_s: xd1,
            acceleration_mm_s2: xd2,
        } = reference;
        let ts = self.ts.seconds();
        let e = measured.position_mm - xd;
        let e_dot = measured.velocity_mm_s - xd1;
        let q = mc * e + e_dot;
        let q_dot = (q - self.q_prev.unwrap_or(q)) / ts;
        let u = saturate(
            (xd2 + bn * xd1 + kn * xd - mc * e_dot + bn * e_dot + kn * e) / t
                - (pc * q + ic * self.integral_q + dc * q_dot)
                - self.eso.disturbance_v(),
        );
        self.integral_q += ts * q;
        self.q_prev = Some(q);
        self.eso.update(measured.position_mm, u);
        u
    }

    fn reset(&mut self) {
        self.integral_q = 0.0;
        self.q_prev = None;
        self.eso.reset();
    }

    fn name(&self) -> &'static str {
        NAME
    }

    fn sample_period(&self) -> SamplePeriod {
        self.ts
    }
}
