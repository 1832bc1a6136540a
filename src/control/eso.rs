//! The linear third-order extended state observer the three benchmark laws share (paper §4.2:
//! "an ESO … with the observer bandwidth at 150 Hz").
//!
//! Built on the nominal model with the extended state d = input-equivalent total disturbance
//! (volts): x1' = x2, x2' = (−k_n x1 − b_n x2 + T(u + d))/m_n, d' = 0. All three observer poles at
//! −ω, ω = 2π·bandwidth. Forward Euler; u_k uses the estimate from step k−1, and the observer is then
//! advanced with y_k and the saturated u_k.
//!
//! Delay-aware mode: with a known delay between sampling and actuation, the observer is fed the
//! input the motor actually sees over [t_k, t_k + Ts) — u_{k−1} for one sample of delay, and the
//! time-weighted mean f·u_{k−n−1} + (1 − f)·u_{k−n} for a delay n + f. This is how the ESO laws
//! compensate delay (golden `pid_eso_delay_aware_d1`); their reference stays at t_k.

use std::f64::consts::PI;

use super::{CommittedInputs, DelaySamples, NominalPlant, SamplePeriod};

/// Observer bandwidth of the paper's benchmarks (Hz).
pub const PAPER_BANDWIDTH_HZ: f64 = 150.0;

/// A bandwidth the forward-Euler ESO loops stay stable with at a rate other than 1 kHz:
/// 150 Hz × (rate / 1 kHz)², capped at 150 Hz.
///
/// Why: with the paper's 150 Hz the three ESO laws are stable at 1 kHz but chatter at ±10 V from
/// ≈ 950 Hz down (the Euler observer's ω·Ts approaches 1). On the nominal plant with a 0.3 V
/// disturbance, this rule keeps all three stable at 900, 800 (96 Hz), 700, 600 and 500 Hz
/// (`tests/control_closed_loop.rs`); the limits found were ≈ 120 Hz at 800 Hz and ≈ 90 Hz at 700 Hz.
/// An empirical rule, not the paper's: a run that uses it must say so (see `ControllerConfig`).
pub fn bandwidth_for_rate_hz(sample_period: SamplePeriod) -> f64 {
    let ratio = sample_period.rate_hz() / 1000.0;
    (PAPER_BANDWIDTH_HZ * ratio * ratio).min(PAPER_BANDWIDTH_HZ)
}

/// Bandwidth and delay awareness of the observer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EsoOptions {
    /// All three poles at −2π·bandwidth (Hz). Default 150 Hz.
    pub bandwidth_hz: f64,
    /// Delay between sampling and actuation the observer accounts for (default 0).
    pub input_delay: DelaySamples,
}

impl Default for EsoOptions {
    fn default() -> Self {
        Self {
            bandwidth_hz: PAPER_BANDWIDTH_HZ,
            input_delay: DelaySamples::ZERO,
        }
    }
}

/// The observer's estimates after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EsoState {
    /// ẑ1, position estimate (mm); golden column `eso_z1`.
    pub z1: f64,
    /// ẑ2, velocity estimate (mm/s); golden column `eso_z2`.
    pub z2: f64,
    /// ẑ3 = d̂, input-equivalent total disturbance (V); golden column `eso_z3`.
    pub z3: f64,
}

/// Linear ESO on the nominal model, forward Euler.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eso {
    plant: NominalPlant,
    ts_s: f64,
    l1: f64,
    l2: f64,
    l3: f64,
    input_delay: DelaySamples,
    inputs: CommittedInputs,
    state: EsoState,
}

impl Eso {
    /// An observer at rest (all estimates zero).
    pub fn new(plant: NominalPlant, sample_period: SamplePeriod, options: EsoOptions) -> Self {
        let NominalPlant {
            mass: mn,
            damping: bn,
            stiffness: kn,
            force_constant: t,
        } = plant;
        let w = 2.0 * PI * options.bandwidth_hz;
        // Characteristic polynomial of the error dynamics: s³ + (l1 + b_n/m_n) s²
        // + (l1 b_n/m_n + k_n/m_n + l2) s + l3 T/m_n = (s + ω)³.
        let l1 = 3.0 * w - bn / mn;
        let l2 = 3.0 * w * w - l1 * bn / mn - kn / mn;
        let l3 = w.powf(3.0) * mn / t;
        Self {
            plant,
            ts_s: sample_period.seconds(),
            l1,
            l2,
            l3,
            input_delay: options.input_delay,
            inputs: CommittedInputs::new(),
            state: EsoState::default(),
        }
    }

    /// d̂ for the current step (volts), to be subtracted from the law.
    #[inline]
    pub fn disturbance_v(&self) -> f64 {
        self.state.z3
    }

    /// Advances the observer with y_k and the saturated input just committed, u_k.
    #[inline]
    pub fn update(&mut self, position_mm: f64, u_committed_v: f64) {
        self.inputs.push(u_committed_v);
        let u = self.inputs.applied_over_current_period(self.input_delay);
        let NominalPlant {
            mass: mn,
            damping: bn,
            stiffness: kn,
            force_constant: t,
        } = self.plant;
        let EsoState { z1, z2, z3 } = self.state;
        let e = position_mm - z1;
        let dz1 = z2 + self.l1 * e;
        let dz2 = (-kn * z1 - bn * z2 + t * (u + z3)) / mn + self.l2 * e;
        let dz3 = self.l3 * e;
        self.state = EsoState {
            z1: z1 + self.ts_s * dz1,
            z2: z2 + self.ts_s * dz2,
            z3: z3 + self.ts_s * dz3,
        };
    }

    /// The estimates (after the last update).
    pub fn state(&self) -> EsoState {
        self.state
    }

    /// Observer gains (l1, l2, l3).
    pub fn gains(&self) -> (f64, f64, f64) {
        (self.l1, self.l2, self.l3)
    }

    /// The delay the observer accounts for.
    pub fn input_delay(&self) -> DelaySamples {
        self.input_delay
    }

    /// Estimates and input history back to zero.
    pub fn reset(&mut self) {
        self.state = EsoState::default();
        self.inputs.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converges_on_the_nominal_plant_with_a_constant_disturbance() {
        let ts = SamplePeriod::DEFAULT;
        let zoh = crate::control::ZohModel::new(NominalPlant::PAPER, ts.seconds());
        let mut eso = Eso::new(NominalPlant::PAPER, ts, EsoOptions::default());
        let (mut x, mut v) = (0.0, 0.0);
        let (u, d) = (0.3, -0.5);
        for _ in 0..200 {
            eso.update(x, u);
            (x, v) = zoh.propagate(x, v, u + d);
        }
        let s = eso.state();
        assert!((s.z3 - d).abs() < 1e-3, "d̂ = {}", s.z3);
        assert!(
            (s.z2 - v).abs() < 1e-2 * v.abs().max(1.0),
            "v̂ = {} v = {v}",
            s.z2
        );
    }
}
