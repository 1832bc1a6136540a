//! ITSMAIBC, the paper's law: integral terminal sliding-mode-based adaptive integral backstepping,
//! eqs. (9), (16), (18)–(26), the overall law (46) with the dead-zone adaptation (45).
//!
//! With e = y − x_d, ė = v − x_d' (measured ė, as in (16)):
//! - I = ∫|e|^α sgn e;  σ1 = k1 e + k2 I (9);  σ2 = k1 ė + k2 |e|^α sgn e (16)
//! - χ1 = ∫σ1 (19);  φ = −ξ1 σ1 − λ1 χ1 (22);  z = σ2 − φ (23);  χ2 = ∫z (26)
//! - φ' = −ξ1 σ2 − λ1 σ1 (exact, since χ1' = σ1)
//! - u = [b_n v + k_n y − Υ̂ sgn z]/T + m_n/(T k1)·[k1 x_d'' + (α k2²/k1)|e|^(2α−1) sgn e + φ'
//!   − λ2 χ2 − ξ2 z − σ1]   (46; its printed "2x−1" is 2α−1)
//! - Υ̂(0) = 0; Υ̂ += Ts γ k1/m_n |z| when |z| > κ (45).
//!
//! Υ̂ is in mm/s² (force per nominal mass): it enters u as Υ̂/T volts, so the paper's fixed gain 20
//! is 4 mV of switching. Under (45) Υ̂ never stops growing (|z| stays far above κ = 0.1) and reaches
//! volts of switching over long runs; [`Adaptation::Bounded`] and [`Adaptation::Leaky`] are the
//! named remedies, off by default.
//!
//! Delay: with [`ItsmaibcOptions::predictor_delay`] = d > 0 the law runs on the
//! [`OneStepPredictor`]'s (ŷ, v̂) at t_k + d·Ts, and the caller must pass the reference at
//! t_k + d·Ts ([`ControlLaw::reference_lead_samples`] returns d).

use std::fmt;

use super::{
    ControlError, ControlLaw, DelaySamples, Measurement, NominalPlant, OneStepPredictor,
    ReferenceSample, SamplePeriod, saturate, sgn,
};

/// Name on the command line and in reports.
pub const NAME: &str = "itsmaibc";

/// Gains of (46), (45).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct ItsmaibcGains {
    /// k1, weight of e in σ (9).
    pub k1: f64,
    /// k2, weight of ∫|e|^α sgn e in σ (9).
    pub k2: f64,
    /// α, the terminal exponent, 1/2 < α < 1.
    pub alpha: f64,
    /// λ1, weight of χ1 = ∫σ1 (20).
    pub lambda1: f64,
    /// λ2, weight of χ2 = ∫z (27).
    pub lambda2: f64,
    /// ξ1, (22).
    pub xi1: f64,
    /// ξ2, (30).
    pub xi2: f64,
    /// γ, adaptation gain (40).
    pub gamma: f64,
    /// κ, the dead zone on |z| (45).
    pub kappa: f64,
}

impl ItsmaibcGains {
    /// Table 1: 10, 2000, 0.8, 600, 500, 600, 500, 0.1, 0.1.
    pub const TABLE1: ItsmaibcGains = ItsmaibcGains {
        k1: 10.0,
        k2: 2000.0,
        alpha: 0.8,
        lambda1: 600.0,
        lambda2: 500.0,
        xi1: 600.0,
        xi2: 500.0,
        gamma: 0.1,
        kappa: 0.1,
    };
}

/// How the switching gain Υ̂ evolves (all values in mm/s², see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Adaptation {
    /// (45) as printed: Υ̂(0) = 0, Υ̂' = γ k1/m_n |z| when |z| > κ, else 0. The default.
    #[default]
    DeadZone,
    /// No adaptation: Υ = the value given (the paper's Fig. 7 compares with a fixed gain 20).
    Fixed(f64),
    /// (45), with Υ̂ clamped to `max`.
    Bounded {
        /// Upper bound of Υ̂ (mm/s²).
        max: f64,
    },
    /// (45) with σ-modification: Υ̂' = γ k1/m_n |z|·[|z| > κ] − `rate_per_s`·Υ̂.
    Leaky {
        /// Leakage rate (1/s); Υ̂ forgets with time constant 1/rate.
        rate_per_s: f64,
    },
}

impl Adaptation {
    fn initial_upsilon(self) -> f64 {
        match self {
            Adaptation::Fixed(upsilon) => upsilon,
            _ => 0.0,
        }
    }
}

impl fmt::Display for Adaptation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Adaptation::DeadZone => f.write_str("dead-zone (45)"),
            Adaptation::Fixed(upsilon) => write!(f, "fixed Υ = {upsilon}"),
            Adaptation::Bounded { max } => write!(f, "bounded (45), Υ̂ ≤ {max}"),
            Adaptation::Leaky { rate_per_s } => write!(f, "leaky (45), {rate_per_s}/s"),
        }
    }
}

impl std::str::FromStr for Adaptation {
    type Err = ControlError;
    /// `dead-zone` (45) as printed, `bounded:MAX`, `leaky:RATE` or `fixed:GAIN` (the names of
    /// [`Adaptation`]'s `Display`, as a command line writes them).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |why| ControlError::BadAdaptation {
            given: s.to_owned(),
            why,
        };
        let t = s.trim().to_ascii_lowercase();
        let (kind, value) = match t.split_once(':') {
            Some((k, v)) => (k.trim(), Some(v.trim())),
            None => (t.as_str(), None),
        };
        let number = |v: Option<&str>| -> Result<f64, ControlError> {
            let v = v.ok_or_else(|| bad("needs a value after the colon"))?;
            let x: f64 = v.parse().map_err(|_| bad("the value is not a number"))?;
            if x.is_finite() && x > 0.0 {
                Ok(x)
            } else {
                Err(bad("the value must be finite and above 0"))
            }
        };
        match kind {
            "dead-zone" | "deadzone" if value.is_none() => Ok(Adaptation::DeadZone),
            "dead-zone" | "deadzone" => Err(bad("dead-zone takes no value")),
            "bounded" => Ok(Adaptation::Bounded {
                max: number(value)?,
            }),
            "leaky" => Ok(Adaptation::Leaky {
                rate_per_s: number(value)?,
            }),
            "fixed" => Ok(Adaptation::Fixed(number(value)?)),
            _ => Err(bad("unknown kind")),
        }
    }
}

/// Options beyond the gains.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ItsmaibcOptions {
    /// Evolution of Υ̂ (default: (45) as printed).
    pub adaptation: Adaptation,
    /// Delay compensated by the one-step predictor (0 = no predictor).
    pub predictor_delay: DelaySamples,
}

/// Integrator states after a step (golden columns `chi1, chi2, I, Y`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ItsmaibcState {
    /// χ1 = ∫σ1, including σ1_k.
    pub chi1: f64,
    /// χ2 = ∫z, including z_k.
    pub chi2: f64,
    /// I = ∫|e|^α sgn e, including e_k.
    pub integral: f64,
    /// Υ̂ after the adaptation of step k (mm/s²).
    pub upsilon: f64,
}

/// The intermediate signals of the last step, for recording and plots (Fig. 7 shows σ).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ItsmaibcSignals {
    /// The (predicted, with a predictor) state the law was evaluated on.
    pub evaluated: Measurement,
    /// e (mm).
    pub error_mm: f64,
    /// σ1 = σ (9).
    pub sigma1: f64,
    /// σ2 = σ' (16).
    pub sigma2: f64,
    /// z = σ2 − φ (23).
    pub z: f64,
    /// u before saturation (V).
    pub u_unsaturated_v: f64,
}

/// ITSMAIBC.
#[derive(Debug, Clone)]
pub struct Itsmaibc {
    gains: ItsmaibcGains,
    plant: NominalPlant,
    ts: SamplePeriod,
    adaptation: Adaptation,
    predictor: Option<OneStepPredictor>,
    // Products of constants, evaluated once in the order (46) and (45) write them.
    error_gain: f64,
    bracket_gain: f64,
    adaptation_rate: f64,
    terminal_exponent: f64,
    state: ItsmaibcState,
    signals: ItsmaibcSignals,
}

impl Itsmaibc {
    /// The law with `gains` on `plant` at `sample_period`.
    pub fn new(
        gains: ItsmaibcGains,
        plant: NominalPlant,
        sample_period: SamplePeriod,
        options: ItsmaibcOptions,
    ) -> Self {
        let ts = sample_period.seconds();
        let predictor = (!options.predictor_delay.is_zero())
            .then(|| OneStepPredictor::new(plant, sample_period, options.predictor_delay));
        Self {
            gains,
            plant,
            ts: sample_period,
            adaptation: options.adaptation,
            predictor,
            error_gain: gains.alpha * gains.k2 * gains.k2 / gains.k1,
            bracket_gain: plant.mass / (plant.force_constant * gains.k1),
            adaptation_rate: ts * gains.gamma * gains.k1 / plant.mass,
            terminal_exponent: 2.0 * gains.alpha - 1.0,
            state: ItsmaibcState {
                upsilon: options.adaptation.initial_upsilon(),
                ..ItsmaibcState::default()
            },
            signals: ItsmaibcSignals::default(),
        }
    }

    /// Table 1 gains, plant (47), 1 ms, adaptation (45), no predictor.
    pub fn paper() -> Self {
        Self::new(
            ItsmaibcGains::TABLE1,
            NominalPlant::PAPER,
            SamplePeriod::DEFAULT,
            ItsmaibcOptions::default(),
        )
    }

    /// The gains in use.
    pub fn gains(&self) -> ItsmaibcGains {
        self.gains
    }

    /// The adaptation in use.
    pub fn adaptation(&self) -> Adaptation {
        self.adaptation
    }

    /// The predictor's delay (0 without predictor).
    pub fn delay_compensation(&self) -> DelaySamples {
        self.predictor.map_or(DelaySamples::ZERO, |p| p.delay())
    }

    /// Integrator states after the last step.
    pub fn state(&self) -> ItsmaibcState {
        self.state
    }

    /// Signals of the last step.
    pub fn signals(&self) -> ItsmaibcSignals {
        self.signals
    }
}

impl ControlLaw for Itsmaibc {
    #[inline]
    fn step(&mut self, measured: Measurement, reference: ReferenceSample) -> f64 {
        let ItsmaibcGains {
            k1,
            k2,
            alpha,
            lambda1,
            lambda2,
            xi1,
            xi2,
            kappa,
            ..
        } = self.gains;
        let NominalPlant {
            damping: bn,
            stiffness: kn,
            force_constant: t,
            ..
        } = self.plant;
        let evaluated = match &self.predictor {
            Some(predictor) => predictor.predict(measured),
            None => measured,
        };
        let (y, v) = (evaluated.position_mm, evaluated.velocity_mm_s);
        let ItsmaibcState {
            chi1,
            chi2,
            integral,
            upsilon,
        } = self.state;

        let e = y - reference.position_mm;
        let e_dot = v - reference.velocity_mm_s;
        let e_alpha = e.abs().powf(alpha) * sgn(e);
        let sigma1 = k1 * e + k2 * integral;
        let sigma2 = k1 * e_dot + k2 * e_alpha;
        let phi = -xi1 * sigma1 - lambda1 * chi1;
        let z = sigma2 - phi;
        let phi_dot = -xi1 * sigma2 - lambda1 * sigma1;
        let e_terminal = e.abs().powf(self.terminal_exponent) * sgn(e);
        let u_unsaturated = (bn * v + kn * y - upsilon * sgn(z)) / t
            + self.bracket_gain
                * (k1 * reference.acceleration_mm_s2 + self.error_gain * e_terminal + phi_dot
                    - lambda2 * chi2
                    - xi2 * z
                    - sigma1);
        let u = saturate(u_unsaturated);

        let ts = self.ts.seconds();
        let outside_dead_zone = z.abs() > kappa;
        let upsilon = match self.adaptation {
            Adaptation::DeadZone if outside_dead_zone => upsilon + self.adaptation_rate * z.abs(),
            Adaptation::DeadZone | Adaptation::Fixed(_) => upsilon,
            Adaptation::Bounded { max } if outside_dead_zone => {
                (upsilon + self.adaptation_rate * z.abs()).min(max)
            }
            Adaptation::Bounded { .. } => upsilon,
            Adaptation::Leaky { rate_per_s } => {
                let growth = if outside_dead_zone {
                    self.adaptation_rate * z.abs()
                } else {
                    0.0
                };
                upsilon + growth - ts * rate_per_s * upsilon
            }
        };
        self.state = ItsmaibcState {
            chi1: chi1 + ts * sigma1,
            chi2: chi2 + ts * z,
            integral: integral + ts * e_alpha,
            upsilon,
        };
        self.signals = ItsmaibcSignals {
            evaluated,
            error_mm: e,
            sigma1,
            sigma2,
            z,
            u_unsaturated_v: u_unsaturated,
        };
        if let Some(predictor) = &mut self.predictor {
            predictor.commit(u);
        }
        u
    }

    fn reset(&mut self) {
        self.state = ItsmaibcState {
            upsilon: self.adaptation.initial_upsilon(),
            ..ItsmaibcState::default()
        };
        self.signals = ItsmaibcSignals::default();
        if let Some(predictor) = &mut self.predictor {
            predictor.reset();
        }
    }

    fn name(&self) -> &'static str {
        NAME
    }

    fn sample_period(&self) -> SamplePeriod {
        self.ts
    }

    fn reference_lead_samples(&self) -> f64 {
        self.delay_compensation().samples()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn upsilon_after(adaptation: Adaptation, steps: usize) -> (f64, Itsmaibc) {
        let options = ItsmaibcOptions {
            adaptation,
            ..ItsmaibcOptions::default()
        };
        let mut law = Itsmaibc::new(
            ItsmaibcGains::TABLE1,
            NominalPlant::PAPER,
            SamplePeriod::DEFAULT,
            options,
        );
        let measured = Measurement {
            position_mm: 0.0,
            velocity_mm_s: 0.0,
        };
        let reference = ReferenceSample {
            position_mm: 0.0,
            velocity_mm_s: 5.0,
            acceleration_mm_s2: 0.0,
        };
        for _ in 0..steps {
            law.step(measured, reference);
        }
        (law.state().upsilon, law)
    }

    #[test]
    fn adaptation_modes() {
        let (dead_zone, _) = upsilon_after(Adaptation::DeadZone, 200);
        let (bounded, _) = upsilon_after(Adaptation::Bounded { max: 3.0 }, 200);
        let (leaky, _) = upsilon_after(Adaptation::Leaky { rate_per_s: 50.0 }, 200);
        let (fixed, mut law) = upsilon_after(Adaptation::Fixed(20.0), 200);
        assert!(dead_zone > 3.0);
        assert_eq!(bounded, 3.0);
        assert!(leaky > 0.0 && leaky < dead_zone);
        assert_eq!(fixed, 20.0);
        law.reset();
        assert_eq!(
            law.state(),
            ItsmaibcState {
                upsilon: 20.0,
                ..ItsmaibcState::default()
            }
        );
    }

    #[test]
    fn adaptations_parse_as_the_command_line_writes_them() {
        let parse = |s: &str| s.parse::<Adaptation>();
        assert_eq!(parse("dead-zone").unwrap(), Adaptation::DeadZone);
        assert_eq!(
            parse(" Leaky:0.5 ").unwrap(),
            Adaptation::Leaky { rate_per_s: 0.5 }
        );
        assert_eq!(
            parse("bounded:40").unwrap(),
            Adaptation::Bounded { max: 40.0 }
        );
        assert_eq!(parse("fixed:20").unwrap(), Adaptation::Fixed(20.0));
        for (bad, why) in [
            ("leaky", "needs a value"),
            ("leaky:", "not a number"),
            ("bounded:-1", "above 0"),
            ("fixed:nan", "finite"),
            ("dead-zone:3", "takes no value"),
            ("sigma:1", "unknown kind"),
        ] {
            let e = parse(bad).unwrap_err().to_string();
            assert!(e.contains(bad) && e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn dead_zone_holds_upsilon_when_z_is_small() {
        let mut law = Itsmaibc::paper();
        let at_rest = Measurement::default();
        for _ in 0..10 {
            assert_eq!(law.step(at_rest, ReferenceSample::default()), 0.0);
        }
        assert_eq!(law.state(), ItsmaibcState::default());
        assert_eq!(law.signals().z, 0.0);
    }

    #[test]
    fn output_is_saturated_and_nan_safe() {
        let mut law = Itsmaibc::paper();
        let far = Measurement {
            position_mm: -5.0,
            velocity_mm_s: 0.0,
        };
        assert_eq!(law.step(far, ReferenceSample::default()), 10.0);
        assert!(law.signals().u_unsaturated_v > 10.0);
        let nan = Measurement {
            position_mm: f64::NAN,
            velocity_mm_s: 0.0,
        };
        assert_eq!(law.step(nan, ReferenceSample::default()), 0.0);
    }
}
