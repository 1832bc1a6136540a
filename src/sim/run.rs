//! What one simulated run is: the law, the reference, the plant, the delay and how it is
//! compensated, the drive quantisation, the start.

use std::fmt;
use std::str::FromStr;

use pum_device_mock::plant::PlantProfile;

use super::SimError;
use crate::control::{ControllerConfig, DelaySamples, NominalPlant};
use crate::reference::Reference;

/// A tracking error beyond this means the loop has lost the reference: half the paper's 2 mm
/// amplitude, 2.6 times the largest e_max the paper reports (0.385 mm, PID + ESO, 10 Hz
/// triangle) and 4 times the causal bound of a 10 Hz ±2 mm triangle (0.234 mm). The run is stopped
/// and reported as diverged (PIDSMC + ESO with the paper's gains passes it within 0.14 s).
pub const DEFAULT_DIVERGENCE_MM: f64 = 1.0;

/// Longest run simulated, in samples (33 min at 1 kHz; the trace is ~100 B a sample).
pub const MAX_STEPS: u64 = 2_000_000;

/// How the law compensates the delay between sampling and actuation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Compensation {
    /// The law does not know about the delay (the paper's laws as printed).
    Off,
    /// The law compensates exactly the simulated delay (predictor / delay-aware ESO).
    #[default]
    Auto,
    /// The law compensates this many samples, whatever the simulated delay is (to study a wrong
    /// estimate of the delay).
    Samples(DelaySamples),
}

impl Compensation {
    /// The delay the law is told, given the delay `simulated`.
    pub fn resolve(self, simulated: DelaySamples) -> DelaySamples {
        match self {
            Compensation::Off => DelaySamples::ZERO,
            Compensation::Auto => simulated,
            Compensation::Samples(d) => d,
        }
    }
}

impl fmt::Display for Compensation {
    /// `off`, `auto` or the number of samples.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Compensation::Off => f.write_str("off"),
            Compensation::Auto => f.write_str("auto"),
            Compensation::Samples(d) => write!(f, "{}", d.samples()),
        }
    }
}

impl FromStr for Compensation {
    type Err = SimError;
    /// `auto`, `off` or a number of samples (0 ≤ d ≤ 8).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(Compensation::Auto),
            "off" | "none" => Ok(Compensation::Off),
            text => {
                let samples: f64 = text
                    .parse()
                    .map_err(|_| SimError::UnknownCompensation { text: s.to_owned() })?;
                Ok(Compensation::Samples(DelaySamples::new(samples)?))
            }
        }
    }
}

/// The plant a run drives.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantModel {
    /// The mock's stage physics (friction, hysteresis, heat, encoder), e.g. `PlantProfile::m663()`,
    /// driven through `pum_device_mock::stage::DrivenStage`.
    Profile(PlantProfile),
    /// The linear plant the laws are built on, simulated exactly and read unquantised
    /// ([`super::NominalStage`]).
    Nominal(NominalPlant),
}

impl PlantModel {
    /// The mock's reference plant.
    pub fn m663() -> Self {
        PlantModel::Profile(PlantProfile::m663())
    }

    /// The paper's (47).
    pub fn nominal() -> Self {
        PlantModel::Nominal(NominalPlant::PAPER)
    }

    /// `m663`, `milder`, … or `nominal (47)`.
    pub fn name(&self) -> String {
        match self {
            PlantModel::Profile(p) => p.name.clone(),
            PlantModel::Nominal(p) if *p == NominalPlant::PAPER => "nominal (47)".to_owned(),
            PlantModel::Nominal(_) => "nominal (custom)".to_owned(),
        }
    }
}

/// One closed-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimRun {
    /// Law, gains, sample period (the loop rate), adaptation, ESO bandwidth. Its
    /// `delay_compensation` must stay zero: the run sets it from [`SimRun::compensation`].
    pub controller: ControllerConfig,
    /// x_d(t), absolute stage coordinates.
    pub reference: Reference,
    /// Length of the run (s); the run has round(duration/Ts) samples.
    pub duration_s: f64,
    /// The plant applies u_k at t_k + d·Ts (0 = at the sample instant).
    pub delay: DelaySamples,
    /// What the law is told about that delay.
    pub compensation: Compensation,
    /// Apply u quantised to one SMO count (the paper's 16-bit DAC; default) or exactly.
    pub quantize_drive: bool,
    pub plant: PlantModel,
    /// e₀: the plant starts at rest at x_d(0) + e₀ (mm).
    pub initial_error_mm: f64,
    /// Where the law's model is linearised (mm). 0 for the simulated plants: their spring k·x is
    /// centred at x = 0, where (47) was identified. A real run uses its start position.
    pub origin_mm: f64,
    /// The stage coordinate of the plant's x = 0 (mm); 0 (default): the run is in plant
    /// coordinates. The mock reports stage = x + its start position (9.0 mm) and its encoder node
    /// sends stage counts, which the bridge decodes as counts / 10⁴ and then works relative to its
    /// origin. With this set (to the mock's start), the simulated encoder is read the same way —
    /// round(x / 0.1 µm) plus the start's counts, decoded by `counts_to_mm` — so a run with the
    /// reference and the origin in stage coordinates does the runtime's arithmetic to the last bit
    /// (in plant coordinates the two differ in the last bit: counts × 10⁻⁴ against
    /// (counts + 90000) / 10⁴ − 9, enough to flip an SMO rounding now and then). For the mock's
    /// plant profiles only; the nominal plant ignores it.
    pub stage_zero_mm: f64,
    /// |e| above this (or a NaN) stops the run as diverged (mm).
    pub divergence_mm: f64,
    /// Start of the metrics window (s); `None` = after the first reference period (see
    /// [`SimRun::window_start_s`]).
    pub metrics_window_start_s: Option<f64>,
}

impl SimRun {
    /// `controller` tracking `reference` for `duration_s` on m663 at rest at x_d(0): no delay,
    /// quantised drive, origin 0, divergence at 1 mm.
    pub fn new(controller: ControllerConfig, reference: Reference, duration_s: f64) -> Self {
        Self {
            controller,
            reference,
            duration_s,
            delay: DelaySamples::ZERO,
            compensation: Compensation::Auto,
            quantize_drive: true,
            plant: PlantModel::m663(),
            initial_error_mm: 0.0,
            origin_mm: 0.0,
            stage_zero_mm: 0.0,
            divergence_mm: DEFAULT_DIVERGENCE_MM,
            metrics_window_start_s: None,
        }
    }

    /// The same run with the plant applying each drive value `delay` samples late, compensated as
    /// `compensation` says.
    pub fn with_delay(mut self, delay: DelaySamples, compensation: Compensation) -> Self {
        self.delay = delay;
        self.compensation = compensation;
        self
    }

    /// The law's configuration as it runs: the delay it compensates set from the run.
    pub fn effective_controller(&self) -> ControllerConfig {
        ControllerConfig {
            delay_compensation: self.compensation.resolve(self.delay),
            ..self.controller
        }
    }

    /// Start of the metrics window: the given one, or one period of a periodic reference (sine,
    /// triangle), or 0 for the others. A run shorter than two periods is measured over its second
    /// half instead, so that a short run still has a window (the window is reported with the figures).
    pub fn window_start_s(&self) -> f64 {
        if let Some(start) = self.metrics_window_start_s {
            return start;
        }
        let period_s = reference_period_s(&self.reference).unwrap_or(0.0);
        period_s.min(0.5 * self.duration_s)
    }
}

/// One period of a periodic reference (s); `None` for the aperiodic ones or a zero frequency.
pub fn reference_period_s(reference: &Reference) -> Option<f64> {
    let frequency_hz = match reference {
        Reference::Sine(s) => s.frequency_hz,
        Reference::Triangle(t) => t.frequency_hz,
        _ => return None,
    };
    (frequency_hz > 0.0).then(|| 1.0 / frequency_hz)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{GainSet, LawKind};
    use crate::reference::{Sine, Step, Triangle};

    #[test]
    fn compensation_names() {
        assert_eq!("auto".parse::<Compensation>().unwrap(), Compensation::Auto);
        assert_eq!("OFF".parse::<Compensation>().unwrap(), Compensation::Off);
        assert_eq!(
            "1.5".parse::<Compensation>().unwrap(),
            Compensation::Samples(DelaySamples::new(1.5).unwrap())
        );
        assert!(matches!(
            "sometimes".parse::<Compensation>(),
            Err(SimError::UnknownCompensation { .. })
        ));
        assert!(matches!(
            "-1".parse::<Compensation>(),
            Err(SimError::Control(_))
        ));
        let one = DelaySamples::ONE;
        assert_eq!(Compensation::Off.resolve(one), DelaySamples::ZERO);
        assert_eq!(Compensation::Auto.resolve(one), one);
        assert_eq!(
            Compensation::Samples(DelaySamples::ZERO).resolve(one),
            DelaySamples::ZERO
        );
        assert_eq!(Compensation::Samples(one).to_string(), "1");
    }

    #[test]
    fn the_window_is_one_reference_period() {
        let config = ControllerConfig::new(LawKind::Itsmaibc, GainSet::Paper);
        let run = SimRun::new(config, Sine::new(2.0, 5.0).into(), 5.0);
        assert_eq!(run.window_start_s(), 0.2);
        let run = SimRun::new(config, Triangle::new(2.0, 1.0).into(), 1.0);
        assert_eq!(
            run.window_start_s(),
            0.5,
            "shorter than two periods: second half"
        );
        let run = SimRun::new(config, Step::new(0.0, 1.0, 0.1).into(), 1.0);
        assert_eq!(run.window_start_s(), 0.0);
        let delayed = run.with_delay(DelaySamples::ONE, Compensation::Auto);
        assert_eq!(
            delayed.effective_controller().delay_compensation,
            DelaySamples::ONE
        );
    }
}
