//! Plant profiles: the parameters of the stage physics, loaded from TOML.
//!
//! Every force is per nominal mass (mm/s²), so the nominal mass m_n is 1 by definition and has no
//! key; force levels are given in volts of drive and multiplied by the force constant T
//! (`nominal.force_constant_mm_s2_per_v`). The three built-in profiles are also written out in
//! `device-mock/profiles/*.toml`; a test checks that each file parses to its built-in twin.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// Why a plant profile (or a membrane) was refused. Every variant names the offending key as a
/// dotted TOML path (`friction.breakaway_pos_v`).
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// The text is not TOML or does not fit the schema (unknown key, missing key, wrong type);
    /// toml's message names the key and the line.
    #[error("plant profile: {0}")]
    Toml(#[from] toml::de::Error),
    /// A value is NaN or infinite.
    #[error("`{key}` must be finite, got {value}")]
    NotFinite {
        /// Dotted key.
        key: &'static str,
        /// The value found.
        value: f64,
    },
    /// A value is outside its physical range.
    #[error("`{key}` = {value} must be {requirement}")]
    OutOfRange {
        /// Dotted key.
        key: &'static str,
        /// The value found.
        value: f64,
        /// The range it must lie in, in words.
        requirement: &'static str,
    },
    /// A sliding (Coulomb) friction level above its breakaway level: a Karnopp stick state would
    /// then release into a force larger than the one that held it.
    #[error("`{key}` = {value} V exceeds `{limit_key}` = {limit} V")]
    SlidingAboveBreakaway {
        /// Dotted key of the sliding level.
        key: &'static str,
        /// The sliding level, V.
        value: f64,
        /// Dotted key of the breakaway level.
        limit_key: &'static str,
        /// The breakaway level, V.
        limit: f64,
    },
    /// The profile file cannot be read.
    #[error("plant profile {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The profile file was read but refused.
    #[error("{}: {source}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// Why it was refused.
        source: Box<ProfileError>,
    },
}

/// The identified linear part, paper eq. (47): x'' + b_n x' + k_n x = T u (m_n = 1).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Nominal {
    /// b_n, 1/s.
    pub damping_per_s: f64,
    /// k_n, 1/s².
    pub stiffness_per_s2: f64,
    /// T: the acceleration 1 V of drive produces, mm/s² per V.
    pub force_constant_mm_s2_per_v: f64,
}

/// True plant over nominal (the tool load on the slider): m = mass_ratio · m_n, etc.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mismatch {
    /// m / m_n.
    pub mass_ratio: f64,
    /// b / b_n.
    pub damping_ratio: f64,
    /// k / k_n.
    pub stiffness_ratio: f64,
}

/// Karnopp stick–slip friction with a Stribeck curve, asymmetric; levels in volts of drive.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// F_s+ / T: the net force needed to start moving in +x, V.
    pub breakaway_pos_v: f64,
    /// F_s− / T: the same towards −x, given as a magnitude, V.
    pub breakaway_neg_v: f64,
    /// F_c+ / T: Coulomb level while sliding in +x, V.
    pub sliding_pos_v: f64,
    /// F_c− / T: Coulomb level while sliding in −x (magnitude), V.
    pub sliding_neg_v: f64,
    /// v_s in exp(−(v/v_s)²), mm/s.
    pub stribeck_velocity_mm_s: f64,
    /// f_v / b_n: extra viscous friction while sliding.
    pub viscous_ratio: f64,
}

/// Bouc-Wen hysteresis (n = 1) driven by slider displacement: w' = A x' − β|x'|w − γ x'|w|,
/// β = γ = 1/(2L), f_h = k_h w.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hysteresis {
    /// A.
    pub bouc_wen_a: f64,
    /// L, the width of the loop (|w| tends to L), mm.
    pub width_mm: f64,
    /// k_h L / T: the hysteresis force at saturation, V.
    pub force_v: f64,
}

/// Frictional heating: θ' = (|x'|/velocity_scale − θ)/time_constant; it biases the motor by
/// f_ed = bias_v·T·θ and weakens it, T_eff = T(1 − force_constant_loss·θ).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Heat {
    /// Thermal time constant, s.
    pub time_constant_s: f64,
    /// The sliding speed at which θ settles at 1, mm/s.
    pub velocity_scale_mm_s: f64,
    /// Bias force per unit θ, V.
    pub bias_v: f64,
    /// Relative loss of force constant per unit θ.
    pub force_constant_loss: f64,
}

/// Linear encoder.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Encoder {
    /// One count, µm.
    pub resolution_um: f64,
}

/// The C-867 output stage and the motor seen from outside.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// The output stage saturates the drive at ±limit_v.
    pub limit_v: f64,
    /// Motor force per volt of drive, N/V: converts an external force (membrane) to volts.
    pub force_constant_n_per_v: f64,
}

/// Time base of the integration.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Integration {
    /// One sample of [`Plant::step`](super::Plant::step), s.
    pub sample_period_s: f64,
    /// RK4 substeps per sample; the input is held over the sample (ZOH).
    pub substeps_per_sample: u32,
}

/// All parameters of the stage physics. Load with [`PlantProfile::from_toml_str`] or
/// [`PlantProfile::from_path`] (both validate), or take a built-in one.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantProfile {
    /// A short name for logs and reports.
    pub name: String,
    /// Linear nominal model (47).
    pub nominal: Nominal,
    /// True plant over nominal.
    pub mismatch: Mismatch,
    /// Stick–slip friction.
    pub friction: Friction,
    /// Bouc-Wen hysteresis.
    pub hysteresis: Hysteresis,
    /// Frictional heating.
    pub heat: Heat,
    pub encoder: Encoder,
    /// Output stage and motor constant.
    pub drive: Drive,
    /// Time base.
    pub integration: Integration,
}

impl PlantProfile {
    /// The mock's reference plant `m663` (docs/reference/control.md, "Reference plant for the
    /// mock"), equal to `profiles/m663.toml`.
    pub fn m663() -> Self {
        PlantProfile {
            name: "m663".to_owned(),
            nominal: Nominal {
                damping_per_s: 248.4,
                stiffness_per_s2: 202.0,
                force_constant_mm_s2_per_v: 4940.0,
            },
            mismatch: Mismatch {
                mass_ratio: 1.15,
                damping_ratio: 1.10,
                stiffness_ratio: 0.85,
            },
            friction: Friction {
                breakaway_pos_v: 1.00,
                breakaway_neg_v: 0.75,
                sliding_pos_v: 0.70,
                sliding_neg_v: 0.55,
                stribeck_velocity_mm_s: 1.0,
                viscous_ratio: 0.05,
            },
            hysteresis: Hysteresis {
                bouc_wen_a: 1.0,
                width_mm: 0.05,
                force_v: 0.2,
            },
            heat: Heat {
                time_constant_s: 1.5,
                velocity_scale_mm_s: 100.0,
                bias_v: 0.2,
                force_constant_loss: 0.05,
            },
            encoder: Encoder { resolution_um: 0.1 },
            drive: Drive {
                limit_v: 10.0,
                force_constant_n_per_v: 0.2,
            },
            integration: Integration {
                sample_period_s: 0.001,
                substeps_per_sample: 20,
            },
        }
    }

    /// `m663-milder`: the m663 mismatch pattern (+15 % m, +10 % b, −15 % k) scaled so that its
    /// largest deviation is 10 % (factor 2/3), and every friction level scaled by 0.5 so that the
    /// +x breakaway is 0.5 V (control.md: "mismatch 10 %, breakaway 0.5 V"). Scaling all four
    /// levels together is the physics of a lighter stator preload: static and sliding friction
    /// are both proportional to the normal force. Hysteresis, heat and everything else as m663.
    pub fn milder() -> Self {
        let mut p = Self::m663();
        p.name = "m663-milder".to_owned();
        p.mismatch = Mismatch {
            mass_ratio: 1.10,
            damping_ratio: 1.0666666666666667, // 1 + 0.10 · 2/3
            stiffness_ratio: 0.90,
        };
        p.friction.breakaway_pos_v = 0.5;
        p.friction.breakaway_neg_v = 0.375;
        p.friction.sliding_pos_v = 0.35;
        p.friction.sliding_neg_v = 0.275;
        p
    }

    /// `m663-stronger`: the m663 mismatch pattern scaled to a largest deviation of 20 % (factor
    /// 4/3) and every friction level scaled by 1.5 (+x breakaway 1.5 V), as [`Self::milder`] but
    /// the other way. Hysteresis, heat and everything else as m663.
    pub fn stronger() -> Self {
        let mut p = Self::m663();
        p.name = "m663-stronger".to_owned();
        p.mismatch = Mismatch {
            mass_ratio: 1.20,
            damping_ratio: 1.1333333333333333, // 1 + 0.10 · 4/3
            stiffness_ratio: 0.80,
        };
        p.friction.breakaway_pos_v = 1.5;
        p.friction.breakaway_neg_v = 1.125;
        p.friction.sliding_pos_v = 1.05;
        p.friction.sliding_neg_v = 0.825;
        p
    }

    /// `m663-heavy-tool`: the m663 stage carrying a tool three times as heavy as m663's (an
    /// applicator with its camera and holder instead of the bare tube tool). Why each number:
    /// - mass 1.45 m_n: m663's tool adds 0.15 of the nominal moving mass; three times that;
    /// - damping 1.10 b_n, stiffness 0.85 k_n, as m663: the motor's damping is the stator–slider
    ///   contact's and the stiffness its preload spring and cable — neither depends on the payload;
    /// - every friction level × 1.1: the friction contact's normal force is the stator preload,
    ///   which the payload does not change, but the payload's weight loads the slider's guide,
    ///   whose rolling friction grows with it — a tenth more in all;
    /// - hysteresis, heat, encoder and drive as m663 (properties of the motor and the box).
    pub fn heavy_tool() -> Self {
        let mut p = Self::m663();
        p.name = "m663-heavy-tool".to_owned();
        p.mismatch.mass_ratio = 1.45;
        p.friction.breakaway_pos_v = 1.10;
        p.friction.breakaway_neg_v = 0.825;
        p.friction.sliding_pos_v = 0.77;
        p.friction.sliding_neg_v = 0.605;
        p
    }

    /// `m663-incline`: stronger and far more asymmetric friction — the `stronger` preload (every
    /// m663 level × 1.5) on a stage mounted on a 9° incline, +x uphill. Gravity along the travel
    /// is a constant force towards −x, G = m g sin 9° = 1.15 × 9.81 m/s² × 0.156 = 1.76 m/s² per
    /// nominal mass, 0.357 V of drive at T = 4.94 m/s² per V. In the Karnopp model a constant
    /// force is exactly an asymmetry of the levels (stuck: −(F_s− − G) < T u < F_s+ + G; sliding:
    /// F_c + G uphill, F_c − G downhill), so the friction levels carry it: breakaway
    /// 1.5 + 0.357 = 1.857 V / 1.125 − 0.357 = 0.768 V (ratio 2.4, m663's 1.33), sliding
    /// 1.05 + 0.357 = 1.407 V / 0.825 − 0.357 = 0.468 V. G < F_s−: at 0 V the slider stays put.
    /// Mismatch, hysteresis, heat and the rest as m663.
    pub fn incline() -> Self {
        let mut p = Self::m663();
        p.name = "m663-incline".to_owned();
        p.friction.breakaway_pos_v = 1.857;
        p.friction.breakaway_neg_v = 0.768;
        p.friction.sliding_pos_v = 1.407;
        p.friction.sliding_neg_v = 0.468;
        p
    }

    /// Parses and validates a profile. Unknown keys are refused.
    pub fn from_toml_str(text: &str) -> Result<Self, ProfileError> {
        let p: PlantProfile = toml::from_str(text)?;
        p.validate()?;
        Ok(p)
    }

    /// Reads, parses and validates a profile file; errors name the file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ProfileError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_toml_str(&text).map_err(|e| ProfileError::InFile {
            path: path.to_owned(),
            source: Box::new(e),
        })
    }

    /// Checks every value: finite, and positive or non-negative where the physics needs it.
    pub fn validate(&self) -> Result<(), ProfileError> {
        let n = &self.nominal;
        positive("nominal.damping_per_s", n.damping_per_s)?;
        non_negative("nominal.stiffness_per_s2", n.stiffness_per_s2)?;
        positive(
            "nominal.force_constant_mm_s2_per_v",
            n.force_constant_mm_s2_per_v,
        )?;
        let m = &self.mismatch;
        positive("mismatch.mass_ratio", m.mass_ratio)?;
        non_negative("mismatch.damping_ratio", m.damping_ratio)?;
        non_negative("mismatch.stiffness_ratio", m.stiffness_ratio)?;
        let f = &self.friction;
        non_negative("friction.breakaway_pos_v", f.breakaway_pos_v)?;
        non_negative("friction.breakaway_neg_v", f.breakaway_neg_v)?;
        non_negative("friction.sliding_pos_v", f.sliding_pos_v)?;
        non_negative("friction.sliding_neg_v", f.sliding_neg_v)?;
        sliding_within(
            ("friction.sliding_pos_v", f.sliding_pos_v),
            ("friction.breakaway_pos_v", f.breakaway_pos_v),
        )?;
        sliding_within(
            ("friction.sliding_neg_v", f.sliding_neg_v),
            ("friction.breakaway_neg_v", f.breakaway_neg_v),
        )?;
        positive("friction.stribeck_velocity_mm_s", f.stribeck_velocity_mm_s)?;
        non_negative("friction.viscous_ratio", f.viscous_ratio)?;
        let h = &self.hysteresis;
        non_negative("hysteresis.bouc_wen_a", h.bouc_wen_a)?;
        positive("hysteresis.width_mm", h.width_mm)?;
        non_negative("hysteresis.force_v", h.force_v)?;
        let q = &self.heat;
        positive("heat.time_constant_s", q.time_constant_s)?;
        positive("heat.velocity_scale_mm_s", q.velocity_scale_mm_s)?;
        finite("heat.bias_v", q.bias_v)?;
        non_negative("heat.force_constant_loss", q.force_constant_loss)?;
        positive("encoder.resolution_um", self.encoder.resolution_um)?;
        positive("drive.limit_v", self.drive.limit_v)?;
        positive(
            "drive.force_constant_n_per_v",
            self.drive.force_constant_n_per_v,
        )?;
        let i = &self.integration;
        positive("integration.sample_period_s", i.sample_period_s)?;
        if !(1..=100_000).contains(&i.substeps_per_sample) {
            return Err(ProfileError::OutOfRange {
                key: "integration.substeps_per_sample",
                value: f64::from(i.substeps_per_sample),
                requirement: "between 1 and 100000",
            });
        }
        Ok(())
    }
}

impl Default for PlantProfile {
    /// [`PlantProfile::m663`].
    fn default() -> Self {
        Self::m663()
    }
}

pub(crate) fn finite(key: &'static str, value: f64) -> Result<(), ProfileError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ProfileError::NotFinite { key, value })
    }
}

pub(crate) fn positive(key: &'static str, value: f64) -> Result<(), ProfileError> {
    finite(key, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(ProfileError::OutOfRange {
            key,
            value,
            requirement: "positive",
        })
    }
}

pub(crate) fn non_negative(key: &'static str, value: f64) -> Result<(), ProfileError> {
    finite(key, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(ProfileError::OutOfRange {
            key,
            value,
            requirement: "zero or positive",
        })
    }
}

fn sliding_within(
    (key, value): (&'static str, f64),
    (limit_key, limit): (&'static str, f64),
) -> Result<(), ProfileError> {
    if value <= limit {
        Ok(())
    } else {
        Err(ProfileError::SlidingAboveBreakaway {
            key,
            value,
            limit_key,
            limit,
        })
    }
}
