//! `--gains auto`: the gains of each law designed from (plant, rate, expected delay), so that
//! the loop stays well damped from 500 Hz to 1 kHz and from 0 to 2 samples of delay.
//!
//! # The rule
//! Every law keeps the structure and the ratios of its `stable` set (Table 1 with the minimal
//! fixes) and has its bandwidth scaled by one factor s:
//!
//! ```text
//! s = min(1, M / (0.34 + 0.60·Ts/ms + 0.24·√d))      Ts the period, d the delay in samples
//! M = 0.90 for ITSMAIBC, 0.75 for the three ESO laws
//! ```
//!
//! - **ITSMAIBC**: ξ1, ξ2, λ1, λ2 and k2 × s (k1, α, γ, κ as Table 1): every rate of the
//!   backstepping (ξ), of its integral action (λ/ξ stays 1 /s) and of the terminal manifold
//!   (k2/k1) scales with s; the one-step predictor compensates d as before.
//! - **PID + ESO**: K_d × s, K_p × s², K_i × s³ (a PID's zeros scale with the bandwidth).
//! - **AIBC + ESO**: k1, k2 × s; λ1, λ2 × s²; γ as Table 1.
//! - **PIDSMC + ESO**: m_c, P_c × s; I_c × s²; D_c = 0 (the `stable` fix).
//! - **the ESO** of the three benchmarks: 150 Hz × s, delay-aware for d (instead of the
//!   rate-only rule of [`super::eso::bandwidth_for_rate_hz`]).
//! - **the plant**: ITSMAIBC, AIBC and the ESO divide by the model's T themselves; the gains of
//!   PID and PIDSMC are volts per error, so they are scaled by 4940/T of the plant in use, which
//!   keeps the loop gain T·K of the paper's design on a stage of another force constant.
//!
//! # Where the numbers come from
//! The denominator is the bandwidth at which ITSMAIBC starts to chatter (mean |Δu| above
//! 0.05 V on a 1 Hz, 2 mm sine), measured in the offline simulation on the mock's m663 plant with
//! the law built on the plant's true linear part, over 500, 650, 800 and 1000 Hz and 0, 0.5, 1,
//! 1.5 and 2 samples of compensated delay: 1/s_onset = 0.34 + 0.60·Ts/ms + 0.24·√d fits those 20
//! points within ±7 % (the delay enters less than linearly: the predictor removes most of it).
//! The onset is the same within ±10 % on the stronger, heavy-tool, incline and milder profiles
//! (the law cancels the model, so the loop hardly depends on the plant when the model is right).
//! The three ESO laws, with their observer scaled alike, chatter at about the same s (the
//! forward-Euler observer at ω·Ts ≈ 1.1).
//!
//! # The margins
//! The ESO laws use 0.75 of the onset (a gain margin of 1.33): at 0.94, PID + ESO at 500 Hz
//! without delay chatters (72 % of the run at the rails, 13.6 V per sample).
//!
//! ITSMAIBC uses 0.90. What a margin buys it is robustness to a delay longer than compensated,
//! and ITSMAIBC's predictor does not need it there: it holds over-compensated (m663, 1 kHz, one
//! sample compensated: 2.18 µm on a 1 Hz sine with a real 0.1 samples, 2.26 with the real 1)
//! and fails under-compensated (a real 1.5: 8.6 µm; at 0.94 heavy-tool saturates half of the
//! run), so the bridge compensates the upper end of the delay for it in realtime (the link
//! budget's, even over a shorter delay a plant file measured) and spends the margin on
//! bandwidth. At 0.75 plant + auto lost to (47)'s `stable` set at 1 kHz (0.94 against 0.66 µm,
//! 1 Hz, 2 mm); at 0.90 it is 0.61 µm. 0.94 (Table 1 exactly at 1 kHz) rings a 10 Hz triangle at
//! 500 Hz with 2 samples at 1.75 V per sample. The grid of `tests/control_auto_gains.rs` shows
//! all of it.
//!
//! The cap at 1: the paper's gains are the most this design asks for (above ≈ 1.3 kHz).

use super::{
    AibcEsoGains, DelaySamples, ItsmaibcGains, LawKind, NominalPlant, PidEsoGains, PidsmcEsoGains,
    SamplePeriod, eso,
};

/// Share of the chatter onset ITSMAIBC's design uses (see the module doc: it is held by
/// compensating the upper end of the delay, and 0.94 rings a 10 Hz triangle at 500 Hz).
pub const ITSMAIBC_MARGIN: f64 = 0.90;
/// Share of the chatter onset the three ESO laws' design uses (their forward-Euler observer
/// leaves no room above it: PID + ESO at 0.94 chatters at 500 Hz).
pub const ESO_MARGIN: f64 = 0.75;
/// The onset's fixed part, in units of Table 1's bandwidth.
const ONSET_FIXED: f64 = 0.34;
/// Its part per millisecond of sample period.
const ONSET_PER_MS: f64 = 0.60;
/// Its part per √sample of compensated delay.
const ONSET_PER_ROOT_SAMPLE: f64 = 0.24;

/// What a design is for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignPoint {
    /// The model the laws are built on.
    pub plant: NominalPlant,
    /// The loop period.
    pub sample_period: SamplePeriod,
    /// The delay the loop expects (and compensates).
    pub delay: DelaySamples,
}

impl DesignPoint {
    /// The paper's conditions: (47), 1 kHz, no delay.
    pub const PAPER: DesignPoint = DesignPoint {
        plant: NominalPlant::PAPER,
        sample_period: SamplePeriod::DEFAULT,
        delay: DelaySamples::ZERO,
    };

    /// The bandwidth factor s of the rule for `law` (see the module doc).
    pub fn bandwidth_scale(&self, law: LawKind) -> f64 {
        let margin = match law {
            LawKind::Itsmaibc => ITSMAIBC_MARGIN,
            LawKind::PidEso | LawKind::AibcEso | LawKind::PidsmcEso => ESO_MARGIN,
        };
        (margin * self.chatter_onset()).min(1.0)
    }

    /// Where ITSMAIBC starts to chatter, in units of Table 1's bandwidth (the fit of the doc).
    fn chatter_onset(&self) -> f64 {
        let ts_ms = self.sample_period.seconds() * 1e3;
        1.0 / (ONSET_FIXED
            + ONSET_PER_MS * ts_ms
            + ONSET_PER_ROOT_SAMPLE * self.delay.samples().sqrt())
    }

    /// 4940/T: how much more drive per error a PID-type law needs on this plant than on (47).
    fn volts_scale(&self) -> f64 {
        NominalPlant::PAPER.force_constant / self.plant.force_constant
    }

    /// ITSMAIBC's gains.
    pub fn itsmaibc(&self) -> ItsmaibcGains {
        let s = self.bandwidth_scale(LawKind::Itsmaibc);
        let g = ItsmaibcGains::TABLE1;
        ItsmaibcGains {
            k2: g.k2 * s,
            lambda1: g.lambda1 * s,
            lambda2: g.lambda2 * s,
            xi1: g.xi1 * s,
            xi2: g.xi2 * s,
            ..g
        }
    }

    /// PID + ESO's gains.
    pub fn pid_eso(&self) -> PidEsoGains {
        let (s, v) = (self.bandwidth_scale(LawKind::PidEso), self.volts_scale());
        let g = PidEsoGains::TABLE1;
        PidEsoGains {
            kp: g.kp * s * s * v,
            ki: g.ki * s * s * s * v,
            kd: g.kd * s * v,
        }
    }

    /// AIBC + ESO's gains.
    pub fn aibc_eso(&self) -> AibcEsoGains {
        let s = self.bandwidth_scale(LawKind::AibcEso);
        let g = AibcEsoGains::STABLE;
        AibcEsoGains {
            k1: g.k1 * s,
            k2: g.k2 * s,
            lambda1: g.lambda1 * s * s,
            lambda2: g.lambda2 * s * s,
            gamma: g.gamma,
        }
    }

    /// PIDSMC + ESO's gains.
    pub fn pidsmc_eso(&self) -> PidsmcEsoGains {
        let (s, v) = (self.bandwidth_scale(LawKind::PidsmcEso), self.volts_scale());
        let g = PidsmcEsoGains::STABLE;
        PidsmcEsoGains {
            mc: g.mc * s,
            pc: g.pc * s * v,
            ic: g.ic * s * s * v,
            dc: 0.0,
        }
    }

    /// The benchmarks' observer bandwidth (Hz).
    pub fn eso_bandwidth_hz(&self) -> f64 {
        eso::PAPER_BANDWIDTH_HZ * self.bandwidth_scale(LawKind::PidEso)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(rate_hz: f64, delay: f64) -> DesignPoint {
        DesignPoint {
            sample_period: SamplePeriod::from_rate_hz(rate_hz).unwrap(),
            delay: DelaySamples::new(delay).unwrap(),
            ..DesignPoint::PAPER
        }
    }

    #[test]
    fn the_bandwidth_falls_with_the_period_and_the_delay_and_never_exceeds_table_1() {
        let s = |r, d| at(r, d).bandwidth_scale(LawKind::AibcEso);
        assert!((s(1000.0, 0.0) - 0.75 / 0.94).abs() < 1e-12);
        assert!((s(800.0, 1.0) - 0.75 / (0.34 + 0.75 + 0.24)).abs() < 1e-12);
        let itsmaibc = |r, d| at(r, d).bandwidth_scale(LawKind::Itsmaibc);
        assert!((itsmaibc(1000.0, 0.0) - 0.90 / 0.94).abs() < 1e-12);
        assert!((itsmaibc(800.0, 1.0) - 0.90 / (0.34 + 0.75 + 0.24)).abs() < 1e-12);
        assert!(s(500.0, 2.0) < s(500.0, 0.0) && s(500.0, 0.0) < s(800.0, 0.0));
        assert_eq!(s(5000.0, 0.0), 1.0);
        let g = at(800.0, 1.0).itsmaibc();
        let t = ItsmaibcGains::TABLE1;
        assert_eq!(
            (g.k1, g.alpha, g.gamma, g.kappa),
            (t.k1, t.alpha, t.gamma, t.kappa)
        );
        assert!((g.lambda1 / g.xi1 - t.lambda1 / t.xi1).abs() < 1e-12);
    }

    #[test]
    fn pid_type_gains_keep_the_loop_gain_on_another_force_constant() {
        let weak = DesignPoint {
            plant: NominalPlant {
                force_constant: 2470.0,
                ..NominalPlant::PAPER
            },
            ..DesignPoint::PAPER
        };
        let (a, b) = (DesignPoint::PAPER.pid_eso(), weak.pid_eso());
        assert!((b.kp / a.kp - 2.0).abs() < 1e-12 && (b.kd / a.kd - 2.0).abs() < 1e-12);
        assert_eq!(weak.itsmaibc(), DesignPoint::PAPER.itsmaibc());
        assert_eq!(weak.pidsmc_eso().dc, 0.0);
    }
}
