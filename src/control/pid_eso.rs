//! PID + ESO, paper eq. (48): u = −K_p e − K_i ∫e − K_d ė − d̂.
//!
//! The printed second "K_p" in (48) is K_d: Table 1 lists K_p, K_i, K_d = 40.5, 160, 0.1 (LQR-tuned
//! in the paper). Stable at 1 kHz with the printed gains.

use super::{
    ControlLaw, DelaySamples, Eso, EsoOptions, EsoState, Measurement, NominalPlant,
    ReferenceSample, SamplePeriod, saturate,
};

/// Name on the command line and in reports.
pub const NAME: &str = "pid_eso";

/// Gains of (48).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct PidEsoGains {
    /// K_p (V/mm).
    pub kp: f64,
    /// K_i (V/(mm·s)).
    pub ki: f64,
    /// K_d (V·s/mm).
    pub kd: f64,
}

impl PidEsoGains {
    /// Table 1: 40.5, 160, 0.1.
    pub const TABLE1: PidEsoGains = PidEsoGains {
        kp: 40.5,
        ki: 160.0,
        kd: 0.1,
    };
}

/// Internal states after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PidEsoState {
    /// ∫e (mm·s), including e_k; golden column `Ie`.
    pub integral_e: f64,
    /// The observer.
    pub eso: EsoState,
}

/// PID + ESO.
#[derive(Debug, Clone)]
pub struct PidEso {
    gains: PidEsoGains,
    ts: SamplePeriod,
    eso: Eso,
    integral_e: f64,
}

impl PidEso {
    /// The law with `gains` on `plant` at `sample_period`.
    pub fn new(
        gains: PidEsoGains,
        plant: NominalPlant,
        sample_period: SamplePeriod,
        eso: EsoOptions,
    ) -> Self {
        Self {
            gains,
            ts: sample_period,
            eso: Eso::new(plant, sample_period, eso),
            integral_e: 0.0,
        }
    }

    /// Table 1 gains, plant (47), 1 ms, 150 Hz ESO, no delay.
    pub fn paper() -> Self {
        Self::new(
            PidEsoGains::TABLE1,
            NominalPlant::PAPER,
            SamplePeriod::DEFAULT,
            EsoOptions::default(),
        )
    }

    /// The gains in use.
    pub fn gains(&self) -> PidEsoGains {
        self.gains
    }

    /// The delay the observer accounts for.
    pub fn delay_compensation(&self) -> DelaySamples {
        self.eso.input_delay()
    }

    /// States after the last step.
    pub fn state(&self) -> PidEsoState {
        PidEsoState {
            integral_e: self.integral_e,
            eso: self.eso.state(),
        }
    }
}

impl ControlLaw for PidEso {
    #[inline]
    fn step(&mut self, measured: Measurement, reference: ReferenceSample) -> f64 {
        let PidEsoGains { kp, ki, kd } = self.gains;
        let e = measured.position_mm - reference.position_mm;
        let e_dot = measured.velocity_mm_s - reference.velocity_mm_s;
        let u = saturate(-kp * e - ki * self.integral_e - kd * e_dot - self.eso.disturbance_v());
        self.integral_e += self.ts.seconds() * e;
        self.eso.update(measured.position_mm, u);
        u
    }

    fn reset(&mut self) {
        self.integral_e = 0.0;
        self.eso.reset();
    }

    fn name(&self) -> &'static str {
        NAME
    }

    fn sample_period(&self) -> SamplePeriod {
        self.ts
    }
}
