//! The paper's four control laws as plain structs with a `step` over plain numbers.
//!
//! No I/O, no clocks, no allocation, no logging: the same code runs in the 1 kHz cycle, in the
//! offline simulation of the paper's experiments and in the golden tests
//! (`tests/control_golden.rs` against `tests/data/golden/ctrl_*.csv`).
//!
//! Conventions shared by every law (`docs/reference/control.md`):
//! - units: position mm, velocity mm/s, acceleration mm/s², drive in volts, |u| ≤ 10 V;
//! - `Measurement::velocity_mm_s` is the backward difference of the encoder ([`BackwardDifference`],
//!   v₀ = 0), never a filtered velocity (a low-pass below 200 Hz hurts ITSMAIBC);
//! - every integral is forward Euler at the sample period, starts at zero and is updated *after*
//!   u_k is computed (u_k uses the sums over samples < k); sgn(0) = 0;
//! - u is saturated to ±10 V after the law, and the ESO (if any) is advanced with the saturated u.
//!
//! # Delay and the reference instant
//! A law whose [`ControlLaw::reference_lead_samples`] is `d > 0` (ITSMAIBC with the one-step
//! predictor) evaluates itself for the instant its output takes effect, t_k + d·Ts. The caller must
//! then pass the reference sampled at **t_k + d·Ts** together with the raw measurement of t_k.
//! Every other law wants the reference at t_k. The runtime and the simulation should always sample
//! the reference at `t_k + law.reference_lead_samples() * Ts` and never special-case a law.
//!
//! # Example
//! ```
//! use pum_bridge::control::{BackwardDifference, ControlLaw, Controller, ControllerConfig,
//!     GainSet, LawKind, ReferenceSample};
//!
//! let config = ControllerConfig::new(LawKind::Itsmaibc, GainSet::Paper);
//! let mut law = Controller::new(&config);
//! let mut velocity = BackwardDifference::new(config.sample_period);
//! let measured = velocity.measure(0.0);
//! let reference = ReferenceSample { position_mm: 0.0, velocity_mm_s: 1.0, acceleration_mm_s2: 0.0 };
//! let u_volts = law.step(measured, reference);
//! assert!(u_volts.abs() <= 10.0);
//! ```

pub mod aibc_eso;
pub mod auto_gains;
pub mod closed_loop;
pub mod delay;
pub mod eso;
pub mod gains;
pub mod itsmaibc;
pub mod open_loop;
pub mod pid_eso;
pub mod pidsmc_eso;
pub mod predictor;

use std::fmt;
use std::str::FromStr;

pub use aibc_eso::{AibcEso, AibcEsoGains, AibcEsoState};
pub use auto_gains::DesignPoint;
pub use closed_loop::{ClosedLoop, ClosedLoopError, CycleOutput};
pub use delay::{CommittedInputs, DelaySamples, MAX_DELAY_SAMPLES};
pub use eso::{Eso, EsoOptions, EsoState};
pub use gains::GainSet;
pub use itsmaibc::{
    Adaptation, Itsmaibc, ItsmaibcGains, ItsmaibcOptions, ItsmaibcSignals, ItsmaibcState,
};
pub use open_loop::SineDrive;
pub use pid_eso::{PidEso, PidEsoGains, PidEsoState};
pub use pidsmc_eso::{PidsmcEso, PidsmcEsoGains, PidsmcEsoState};
pub use predictor::{OneStepPredictor, ZohModel};

/// Drive limit of the C-867 analogue input (the paper's ±10 V DAC range).
pub const U_MAX_V: f64 = 10.0;

/// Errors of building a law or reading a law's name or gain set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// The sample period is not a positive finite number of seconds.
    #[error("sample period {ts_s} s is not a positive finite number")]
    InvalidSamplePeriod { ts_s: f64 },
    /// The delay is negative, not finite, or longer than the input history holds.
    #[error("delay of {samples} samples is outside 0..={max} samples")]
    InvalidDelay { samples: f64, max: f64 },
    /// No law of that name (`itsmaibc`, `pid_eso`, `aibc_eso`, `pidsmc_eso`).
    #[error("unknown control law `{name}` (expected itsmaibc, pid_eso, aibc_eso or pidsmc_eso)")]
    UnknownLaw { name: String },
    /// No gain set of that name (`paper`, `stable`, `auto`).
    #[error("unknown gain set `{name}` (expected paper, stable or auto)")]
    UnknownGainSet { name: String },
    /// Not an adaptation of ITSMAIBC's switching gain.
    #[error(
        "adaptation `{given}`: {why} (expected dead-zone, bounded:MAX, leaky:RATE or fixed:GAIN; \
         MAX and GAIN in mm/s², RATE in 1/s)"
    )]
    BadAdaptation { given: String, why: &'static str },
}

/// What the loop measured at t_k: encoder position and its backward difference.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// y_k, encoder position (mm).
    pub position_mm: f64,
    /// v_k = (y_k − y_{k−1})/Ts, v₀ = 0 (mm/s).
    pub velocity_mm_s: f64,
}

/// The desired trajectory at one instant (`crate::reference`'s, what every law tracks).
pub use crate::reference::ReferenceSample;

/// A control law: one call per sample, measured state and reference in, saturated volts out.
pub trait ControlLaw {
    /// Computes u_k (volts, saturated to ±[`U_MAX_V`]) and advances the law's internal states.
    ///
    /// `reference` must be sampled at t_k + [`Self::reference_lead_samples`]·Ts (see the module doc).
    /// A NaN anywhere yields 0 V (see [`saturate`]); the caller validates its inputs.
    fn step(&mut self, measured: Measurement, reference: ReferenceSample) -> f64;
    /// Back to the state before the first step (integrals, adaptation, observer, input history).
    fn reset(&mut self);
    /// The law's name as used on the command line and in reports (`itsmaibc`, `pid_eso`, …).
    fn name(&self) -> &'static str;
    /// Sample period the law was built for.
    fn sample_period(&self) -> SamplePeriod;
    /// How many samples after t_k the reference passed to [`Self::step`] must be taken.
    fn reference_lead_samples(&self) -> f64 {
        0.0
    }
}

/// Saturates the drive to ±10 V. NaN gives 0 V: a law fed a NaN must not command the motor.
#[inline]
pub fn saturate(u_volts: f64) -> f64 {
    if u_volts.is_nan() {
        0.0
    } else {
        u_volts.clamp(-U_MAX_V, U_MAX_V)
    }
}

/// sgn with sgn(0) = 0 (control.md), unlike `f64::signum`.
#[inline]
pub(crate) fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The nominal linear model m_n x'' + b_n x' + k_n x = T u on which the laws and the ESO are built.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct NominalPlant {
    /// m_n (the paper normalises it to 1).
    pub mass: f64,
    /// b_n (1/s with m_n = 1).
    pub damping: f64,
    /// k_n (1/s² with m_n = 1).
    pub stiffness: f64,
    /// T, the electromechanical ratio (mm/s² per volt with m_n = 1).
    pub force_constant: f64,
}

impl NominalPlant {
    /// The identified M-663 model, paper eq. (47): x'' + 248.4 x' + 202 x = 4940 u.
    pub const PAPER: NominalPlant = NominalPlant {
        mass: 1.0,
        damping: 248.4,
        stiffness: 202.0,
        force_constant: 4940.0,
    };
}

impl fmt::Display for NominalPlant {
    /// `x'' + 248.4 x' + 202 x = 4940 u` (with `m` in front when m ≠ 1), `(47)` for the paper's.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.mass != 1.0 {
            write!(f, "{} ", self.mass)?;
        }
        write!(
            f,
            "x'' + {} x' + {} x = {} u",
            round_for_display(self.damping),
            round_for_display(self.stiffness),
            round_for_display(self.force_constant)
        )?;
        if *self == Self::PAPER {
            f.write_str(" (47)")?;
        }
        Ok(())
    }
}

/// Five significant digits: enough to tell plants apart in a report line.
fn round_for_display(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let digits = 4 - x.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits);
    (x * scale).round() / scale
}

impl Default for NominalPlant {
    fn default() -> Self {
        Self::PAPER
    }
}

/// A validated sample period (seconds, positive and finite).
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
pub struct SamplePeriod(f64);

impl SamplePeriod {
    /// 1 ms: the paper's dSPACE rate and the bridge's default cycle.
    pub const DEFAULT: SamplePeriod = SamplePeriod(1e-3);

    /// A period of `ts_s` seconds.
    pub fn new(ts_s: f64) -> Result<Self, ControlError> {
        if ts_s.is_finite() && ts_s > 0.0 {
            Ok(SamplePeriod(ts_s))
        } else {
            Err(ControlError::InvalidSamplePeriod { ts_s })
        }
    }

    /// The period of a loop at `rate_hz` (e.g. 800 Hz over RS-232 at 115200 baud).
    pub fn from_rate_hz(rate_hz: f64) -> Result<Self, ControlError> {
        Self::new(1.0 / rate_hz)
    }

    /// Seconds.
    #[inline]
    pub fn seconds(self) -> f64 {
        self.0
    }

    /// Hz.
    pub fn rate_hz(self) -> f64 {
        1.0 / self.0
    }
}

impl Default for SamplePeriod {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Velocity by backward difference of the encoder position, v₀ = 0 (control.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackwardDifference {
    ts_s: f64,
    previous_mm: Option<f64>,
}

impl BackwardDifference {
    /// A differentiator at the loop's sample period.
    pub fn new(sample_period: SamplePeriod) -> Self {
        Self {
            ts_s: sample_period.seconds(),
            previous_mm: None,
        }
    }

    /// Feeds y_k, returns v_k = (y_k − y_{k−1})/Ts (0 on the first sample after new/reset).
    #[inline]
    pub fn update(&mut self, position_mm: f64) -> f64 {
        let v = match self.previous_mm {
            Some(previous) => (position_mm - previous) / self.ts_s,
            None => 0.0,
        };
        self.previous_mm = Some(position_mm);
        v
    }

    /// Feeds y_k and returns the [`Measurement`] (y_k, v_k) for the law.
    #[inline]
    pub fn measure(&mut self, position_mm: f64) -> Measurement {
        let velocity_mm_s = self.update(position_mm);
        Measurement {
            position_mm,
            velocity_mm_s,
        }
    }

    /// Forgets y_{k−1}: the next sample gives v = 0 again.
    pub fn reset(&mut self) {
        self.previous_mm = None;
    }
}

/// The four laws by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LawKind {
    /// ITSMAIBC, (46) with (45): the paper's law.
    Itsmaibc,
    /// PID + ESO, (48).
    PidEso,
    /// AIBC + ESO, (49)–(50).
    AibcEso,
    /// PIDSMC + ESO, (51).
    PidsmcEso,
}

impl LawKind {
    /// All four, in the paper's table order.
    pub const ALL: [LawKind; 4] = [
        LawKind::PidEso,
        LawKind::AibcEso,
        LawKind::PidsmcEso,
        LawKind::Itsmaibc,
    ];

    /// Command-line name: `itsmaibc`, `pid_eso`, `aibc_eso`, `pidsmc_eso`.
    pub fn name(self) -> &'static str {
        match self {
            LawKind::Itsmaibc => itsmaibc::NAME,
            LawKind::PidEso => pid_eso::NAME,
            LawKind::AibcEso => aibc_eso::NAME,
            LawKind::PidsmcEso => pidsmc_eso::NAME,
        }
    }

    /// The share of a delay that is only estimated (an upper end, as the link budget's: 0.76
    /// samples over USB at 1 kHz, where a pty makes 0.1 and a USB frame up to 1) the law
    /// compensates, so that it holds wherever in that range the real delay is. ITSMAIBC's
    /// one-step predictor tolerates over-compensation (0.03 V per sample on (47) compensating
    /// 0.76 of a real 0.1) and not under-compensation (5 V compensating 0.38 of 0.76): it takes
    /// all of it. The delay-aware ESO of the three benchmarks is the other way round: AIBC + ESO
    /// at a real 0.1 samples runs at 0.13 V per sample compensating 0.3 and chatters at 9.1 V
    /// compensating 0.38, while compensating 0.1 of a real 0.76 holds; a quarter of the estimate
    /// (0.19 samples) holds all three at both ends, on (47) and on the mock's m663 (offline grid,
    /// 1 kHz, `tests/control_closed_loop.rs`; lockstep m663 5 Hz: 0.09–0.22 V per sample). A
    /// measured delay is compensated whole by every law (ITSMAIBC in realtime: at least the
    /// estimate, see `runtime::setup`).
    pub fn share_of_estimated_delay(self) -> f64 {
        match self {
            LawKind::Itsmaibc => 1.0,
            LawKind::PidEso | LawKind::AibcEso | LawKind::PidsmcEso => 0.25,
        }
    }

    /// Whether the law holds when it compensates more delay than there is (ITSMAIBC's one-step
    /// predictor: see [`LawKind::share_of_estimated_delay`]); the delay-aware ESO does not.
    pub fn tolerates_over_compensation(self) -> bool {
        self.share_of_estimated_delay() == 1.0
    }

    /// The paper's label: `ITSMAIBC`, `PID + ESO`, `AIBC + ESO`, `PIDSMC + ESO`.
    pub fn paper_label(self) -> &'static str {
        match self {
            LawKind::Itsmaibc => "ITSMAIBC",
            LawKind::PidEso => "PID + ESO",
            LawKind::AibcEso => "AIBC + ESO",
            LawKind::PidsmcEso => "PIDSMC + ESO",
        }
    }
}

impl fmt::Display for LawKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for LawKind {
    type Err = ControlError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().replace('-', "_").as_str() {
            "itsmaibc" => Ok(LawKind::Itsmaibc),
            "pid_eso" => Ok(LawKind::PidEso),
            "aibc_eso" => Ok(LawKind::AibcEso),
            "pidsmc_eso" => Ok(LawKind::PidsmcEso),
            _ => Err(ControlError::UnknownLaw { name: s.to_owned() }),
        }
    }
}

/// Everything needed to build a [`Controller`] by name.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig {
    /// Which law.
    pub law: LawKind,
    /// Table 1 as printed, or the minimal stabilising fixes (see [`GainSet`]).
    pub gains: GainSet,
    /// Loop period (default 1 ms).
    pub sample_period: SamplePeriod,
    /// Delay between sampling y_k and u_k taking effect, in samples, to compensate (0 = none).
    /// ITSMAIBC compensates it with the one-step predictor (and then wants the reference at
    /// t_k + delay); the ESO laws feed their observer the input actually applied.
    pub delay_compensation: DelaySamples,
    /// ITSMAIBC's adaptation of Υ̂; ignored by the other laws.
    pub adaptation: Adaptation,
    /// Bandwidth of the benchmarks' ESO (Hz); the paper's 150 Hz by default. Ignored by ITSMAIBC.
    /// The forward-Euler ESO at 150 Hz is stable only down to ≈ 1 kHz (see [`eso`]): a slower
    /// loop needs [`eso::bandwidth_for_rate_hz`] or a bandwidth of its own, named in its report.
    pub eso_bandwidth_hz: f64,
    /// The nominal model the laws are built on.
    pub plant: NominalPlant,
}

impl ControllerConfig {
    /// `law` with `gains`, 1 ms, no delay compensation, adaptation (45) as printed, plant (47).
    pub fn new(law: LawKind, gains: GainSet) -> Self {
        Self {
            law,
            gains,
            sample_period: SamplePeriod::DEFAULT,
            delay_compensation: DelaySamples::ZERO,
            adaptation: Adaptation::DeadZone,
            eso_bandwidth_hz: eso::PAPER_BANDWIDTH_HZ,
            plant: NominalPlant::PAPER,
        }
    }
}

impl ControllerConfig {
    /// What `auto` gains are designed for: the law's model, the period, the compensated delay.
    pub fn design_point(&self) -> DesignPoint {
        DesignPoint {
            plant: self.plant,
            sample_period: self.sample_period,
            delay: self.delay_compensation,
        }
    }

    /// The benchmarks' observer bandwidth as it runs: `auto` designs its own, the other sets
    /// take [`ControllerConfig::eso_bandwidth_hz`].
    pub fn effective_eso_bandwidth_hz(&self) -> f64 {
        match self.gains {
            GainSet::Auto => self.design_point().eso_bandwidth_hz(),
            GainSet::Paper | GainSet::Stable => self.eso_bandwidth_hz,
        }
    }
}

impl fmt::Display for ControllerConfig {
    /// One line for logs and reports, naming every deviation from the paper.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({} gains", self.law.name(), self.gains.name())?;
        if self.gains == GainSet::Auto {
            write!(
                f,
                ": the stable set at {:.3} of its bandwidth for {} Hz and {} samples of delay",
                self.design_point().bandwidth_scale(self.law),
                self.sample_period.rate_hz(),
                self.delay_compensation.samples()
            )?;
        } else if let Some(change) = self.gains.deviation(self.law) {
            write!(f, ": {change}")?;
        }
        write!(f, "), {} Hz", self.sample_period.rate_hz())?;
        let eso_hz = self.effective_eso_bandwidth_hz();
        if self.law == LawKind::Itsmaibc {
            write!(f, ", adaptation {}", self.adaptation)?;
        } else {
            write!(f, ", ESO {eso_hz} Hz")?;
            if eso_hz != eso::PAPER_BANDWIDTH_HZ {
                write!(f, " instead of the paper's {} Hz", eso::PAPER_BANDWIDTH_HZ)?;
            }
        }
        if self.plant != NominalPlant::PAPER {
            write!(f, ", model {} instead of (47)", self.plant)?;
        }
        let delay = self.delay_compensation.samples();
        if delay > 0.0 {
            match self.law {
                LawKind::Itsmaibc => write!(f, ", one-step predictor for {delay} samples")?,
                _ => write!(f, ", delay-aware ESO for {delay} samples")?,
            }
        }
        Ok(())
    }
}

/// One of the four laws, dispatched without a trait object (no allocation in the cycle).
#[derive(Debug, Clone)]
pub enum Controller {
    /// ITSMAIBC.
    Itsmaibc(Itsmaibc),
    /// PID + ESO.
    PidEso(PidEso),
    /// AIBC + ESO.
    AibcEso(AibcEso),
    /// PIDSMC + ESO.
    PidsmcEso(PidsmcEso),
}

impl Controller {
    /// Builds the law the config names.
    pub fn new(config: &ControllerConfig) -> Self {
        let ts = config.sample_period;
        let plant = config.plant;
        let at = config.design_point();
        let eso = EsoOptions {
            bandwidth_hz: config.effective_eso_bandwidth_hz(),
            input_delay: config.delay_compensation,
        };
        match config.law {
            LawKind::Itsmaibc => Controller::Itsmaibc(Itsmaibc::new(
                config.gains.itsmaibc_at(&at),
                plant,
                ts,
                ItsmaibcOptions {
                    adaptation: config.adaptation,
                    predictor_delay: config.delay_compensation,
                },
            )),
            LawKind::PidEso => {
                Controller::PidEso(PidEso::new(config.gains.pid_eso_at(&at), plant, ts, eso))
            }
            LawKind::AibcEso => {
                Controller::AibcEso(AibcEso::new(config.gains.aibc_eso_at(&at), plant, ts, eso))
            }
            LawKind::PidsmcEso => Controller::PidsmcEso(PidsmcEso::new(
                config.gains.pidsmc_eso_at(&at),
                plant,
                ts,
                eso,
            )),
        }
    }

    /// The ITSMAIBC law, to read its σ and Υ̂ (`None` for the other laws).
    pub fn itsmaibc(&self) -> Option<&Itsmaibc> {
        match self {
            Controller::Itsmaibc(law) => Some(law),
            _ => None,
        }
    }

    /// Which law this is.
    pub fn kind(&self) -> LawKind {
        match self {
            Controller::Itsmaibc(_) => LawKind::Itsmaibc,
            Controller::PidEso(_) => LawKind::PidEso,
            Controller::AibcEso(_) => LawKind::AibcEso,
            Controller::PidsmcEso(_) => LawKind::PidsmcEso,
        }
    }
}

impl ControlLaw for Controller {
    #[inline]
    fn step(&mut self, measured: Measurement, reference: ReferenceSample) -> f64 {
        match self {
            Controller::Itsmaibc(law) => law.step(measured, reference),
            Controller::PidEso(law) => law.step(measured, reference),
            Controller::AibcEso(law) => law.step(measured, reference),
            Controller::PidsmcEso(law) => law.step(measured, reference),
        }
    }

    fn reset(&mut self) {
        match self {
            Controller::Itsmaibc(law) => law.reset(),
            Controller::PidEso(law) => law.reset(),
            Controller::AibcEso(law) => law.reset(),
            Controller::PidsmcEso(law) => law.reset(),
        }
    }

    fn name(&self) -> &'static str {
        self.kind().name()
    }

    fn sample_period(&self) -> SamplePeriod {
        match self {
            Controller::Itsmaibc(law) => law.sample_period(),
            Controller::PidEso(law) => law.sample_period(),
            Controller::AibcEso(law) => law.sample_period(),
            Controller::PidsmcEso(law) => law.sample_period(),
        }
    }

    fn reference_lead_samples(&self) -> f64 {
        match self {
            Controller::Itsmaibc(law) => law.reference_lead_samples(),
            Controller::PidEso(law) => law.reference_lead_samples(),
            Controller::AibcEso(law) => law.reference_lead_samples(),
            Controller::PidsmcEso(law) => law.reference_lead_samples(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sgn_of_zero_is_zero() {
        assert_eq!(sgn(0.0), 0.0);
        assert_eq!(sgn(-0.0), 0.0);
        assert_eq!(sgn(3.0), 1.0);
        assert_eq!(sgn(-3.0), -1.0);
    }

    #[test]
    fn saturation_and_nan() {
        assert_eq!(saturate(12.0), 10.0);
        assert_eq!(saturate(-12.0), -10.0);
        assert_eq!(saturate(f64::NAN), 0.0);
        assert_eq!(saturate(3.5), 3.5);
    }

    #[test]
    fn backward_difference_starts_at_zero() {
        let mut d = BackwardDifference::new(SamplePeriod::DEFAULT);
        assert_eq!(d.update(1.0), 0.0);
        assert!((d.update(1.001) - 1.0).abs() < 1e-9);
        d.reset();
        assert_eq!(d.update(5.0), 0.0);
    }

    #[test]
    fn names_round_trip() {
        for kind in LawKind::ALL {
            assert_eq!(kind.name().parse::<LawKind>().unwrap(), kind);
            let law = Controller::new(&ControllerConfig::new(kind, GainSet::Stable));
            assert_eq!(law.name(), kind.name());
        }
        assert!(matches!(
            "lqr".parse::<LawKind>(),
            Err(ControlError::UnknownLaw { .. })
        ));
        assert!(SamplePeriod::new(0.0).is_err());
        assert!(SamplePeriod::new(f64::NAN).is_err());
        assert!((SamplePeriod::from_rate_hz(800.0).unwrap().seconds() - 1.25e-3).abs() < 1e-18);
    }

    #[test]
    fn config_names_its_deviations() {
        let text = ControllerConfig::new(LawKind::AibcEso, GainSet::Stable).to_string();
        assert!(
            text.contains("stable") && text.contains("k1 = 700"),
            "{text}"
        );
        let text = ControllerConfig::new(LawKind::AibcEso, GainSet::Paper).to_string();
        assert!(text.contains("paper") && !text.contains("700"), "{text}");
    }
}
