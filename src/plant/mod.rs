//! Plant files: what the bridge knows about the stage it drives — the linear model in the
//! structure of (47), x'' + b x' + k x = T u with m = 1, the friction levels per direction and
//! the input delay — as `pum-bridge identify` writes it and `--plant FILE` reads it.
//!
//! The schema is the mock's profile schema (`device-mock/profiles/*.toml`), the same tables and
//! keys:
//!
//! ```toml
//! name = "my-rig"                        # optional
//! [nominal]                              # required: x'' + b x' + k x = T u, m = 1
//! damping_per_s = 237.6                  # b > 0, 1/s
//! stiffness_per_s2 = 149.3               # k ≥ 0, 1/s²
//! force_constant_mm_s2_per_v = 4295.7    # T > 0, mm/s² per V
//! [friction]                             # optional: levels in volts of drive, ≥ 0
//! breakaway_pos_v = 1.0                  # sliding ≤ breakaway in each direction
//! breakaway_neg_v = 0.75
//! sliding_pos_v = 0.7
//! sliding_neg_v = 0.55
//! stribeck_velocity_mm_s = 1.0           # optional, > 0 (default 1.0, the m663's)
//! viscous_ratio = 0.0                    # optional, ≥ 0 (default 0: b holds all the damping)
//! [hysteresis]                           # optional: Bouc-Wen n = 1, as the mock's
//! bouc_wen_a = 1.0
//! width_mm = 0.05
//! force_v = 0.2
//! [heat]                                 # optional: frictional heating, as the mock's
//! time_constant_s = 1.5
//! velocity_scale_mm_s = 100.0
//! bias_v = 0.2
//! force_constant_loss = 0.05
//! [delay]                                # optional: the input delay as measured
//! samples = 1.0                          # 0…8 samples …
//! rate_hz = 800.0                        # … of a loop at this rate (> 0)
//! [identification]                       # optional: how good the model is (identify writes it)
//! fit_percent = 97.1
//! validation_fit_percent = 96.4
//! samples = 12000
//! ```
//!
//! A complete mock profile (with `[mismatch]`, `[encoder]`, `[drive]` and `[integration]` as
//! well, and `[hysteresis]` and `[heat]`) is a plant file too: the laws take its `[nominal]` — the
//! identified linear part, as for the paper's stage — and the offline simulation its whole
//! physics. Validation is that of a procedure file: an unknown key, a NaN, a value ≤ 0 where it
//! cannot be → [`PlantFileError`] naming the dotted key and its line (exit 2 on the command
//! line). Without a plant file every law runs on (47), [`NominalPlant::PAPER`].

mod error;
mod load;
mod write;

use std::path::{Path, PathBuf};

pub use error::PlantFileError;
use pum_device_mock::plant::{Friction, Heat, Hysteresis, Mismatch, Nominal, PlantProfile};

use crate::control::NominalPlant;

/// The Stribeck velocity a plant file without one gets: the m663's 1 mm/s (control.md).
pub const DEFAULT_STRIBECK_VELOCITY_MM_S: f64 = 1.0;

/// The input delay as measured: `samples` sample periods of a loop at `rate_hz`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct MeasuredDelay {
    /// Samples between sampling y_k and u_k taking effect.
    pub samples: f64,
    /// The loop rate they were measured at, Hz.
    pub rate_hz: f64,
}

impl MeasuredDelay {
    /// The delay in seconds.
    pub fn seconds(&self) -> f64 {
        self.samples / self.rate_hz
    }

    /// The same delay in samples of a loop at `rate_hz`.
    pub fn samples_at(&self, rate_hz: f64) -> f64 {
        self.seconds() * rate_hz
    }
}

/// How good an identified model is (written by `identify`, carried along, not used by the laws).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct IdentificationSummary {
    /// MATLAB-`compare` fit on the estimation data, %.
    pub fit_percent: f64,
    /// The same on the validation segment, %.
    pub validation_fit_percent: f64,
    /// Samples used.
    pub samples: u64,
}

/// A validated plant file.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantFile {
    /// Where it was read from (None when built in memory).
    pub path: Option<PathBuf>,
    /// Its `name`, if any.
    pub name: Option<String>,
    /// The linear model the laws are built on (m = 1).
    pub nominal: NominalPlant,
    /// The friction levels, if the file has them.
    pub friction: Option<Friction>,
    /// The hysteresis (the mock's Bouc-Wen table), if the file has one.
    pub hysteresis: Option<Hysteresis>,
    /// The frictional heating (the mock's table), if the file has one.
    pub heat: Option<Heat>,
    /// The input delay, if measured.
    pub delay: Option<MeasuredDelay>,
    /// The fit of the identification, if any.
    pub identification: Option<IdentificationSummary>,
    /// The complete mock profile, when the file is one.
    pub profile: Option<PlantProfile>,
}

impl PlantFile {
    /// Reads and validates a plant file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, PlantFileError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| PlantFileError::Io {
            path: path.to_owned(),
            source,
        })?;
        let mut file = Self::from_toml_str(&text, path)?;
        file.path = Some(path.to_owned());
        Ok(file)
    }

    /// Parses and validates plant file text; `path` names it in messages.
    pub fn from_toml_str(text: &str, path: impl AsRef<Path>) -> Result<Self, PlantFileError> {
        load::load(text, path.as_ref())
    }

    /// A plant file holding just a linear model.
    pub fn linear(nominal: NominalPlant) -> Self {
        Self {
            path: None,
            name: None,
            nominal,
            friction: None,
            hysteresis: None,
            heat: None,
            delay: None,
            identification: None,
            profile: None,
        }
    }

    /// The TOML text of this plant file (the schema above, commented), which reads back equal.
    pub fn to_toml(&self) -> String {
        write::to_toml(self)
    }

    /// The file's name for reports: its `name`, else its path, else "plant file".
    pub fn label(&self) -> String {
        match (&self.name, &self.path) {
            (Some(name), Some(path)) => format!("{name} ({})", path.display()),
            (Some(name), None) => name.clone(),
            (None, Some(path)) => path.display().to_string(),
            (None, None) => "plant file".to_owned(),
        }
    }

    /// The measured delay in samples of a loop at `rate_hz`, if the file has one.
    pub fn delay_samples_at(&self, rate_hz: f64) -> Option<f64> {
        self.delay.map(|d| d.samples_at(rate_hz))
    }

    /// The plant the offline simulation drives for this file: the complete mock profile, or the
    /// file's model as stage physics — the linear part as given (no mismatch), its friction
    /// levels, hysteresis and heating (none of each the file does not have); the M-663's 0.1 µm
    /// encoder and ±10 V output stage.
    pub fn simulation_profile(&self) -> PlantProfile {
        if let Some(profile) = &self.profile {
            return profile.clone();
        }
        let reference = PlantProfile::m663();
        PlantProfile {
            name: self.name.clone().unwrap_or_else(|| "plant file".to_owned()),
            nominal: Nominal {
                damping_per_s: self.nominal.damping,
                stiffness_per_s2: self.nominal.stiffness,
                force_constant_mm_s2_per_v: self.nominal.force_constant,
            },
            mismatch: Mismatch {
                mass_ratio: 1.0,
                damping_ratio: 1.0,
                stiffness_ratio: 1.0,
            },
            friction: self.friction.clone().unwrap_or(Friction {
                breakaway_pos_v: 0.0,
                breakaway_neg_v: 0.0,
                sliding_pos_v: 0.0,
                sliding_neg_v: 0.0,
                stribeck_velocity_mm_s: DEFAULT_STRIBECK_VELOCITY_MM_S,
                viscous_ratio: 0.0,
            }),
            hysteresis: self.hysteresis.clone().unwrap_or(Hysteresis {
                force_v: 0.0,
                ..reference.hysteresis
            }),
            heat: self.heat.clone().unwrap_or(Heat {
                bias_v: 0.0,
                force_constant_loss: 0.0,
                ..reference.heat
            }),
            encoder: reference.encoder,
            drive: reference.drive,
            integration: reference.integration,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_measured_delay_converts_between_rates() {
        let d = MeasuredDelay {
            samples: 1.0,
            rate_hz: 800.0,
        };
        assert!((d.seconds() - 1.25e-3).abs() < 1e-15);
        assert!((d.samples_at(1000.0) - 1.25).abs() < 1e-12);
    }

    #[test]
    fn the_simulation_plant_of_a_linear_file_is_that_model_and_nothing_else() {
        let file = PlantFile::linear(NominalPlant {
            mass: 1.0,
            damping: 240.0,
            stiffness: 150.0,
            force_constant: 4300.0,
        });
        let p = file.simulation_profile();
        p.validate().unwrap();
        assert_eq!(p.nominal.damping_per_s, 240.0);
        assert_eq!(p.mismatch.mass_ratio, 1.0);
        assert_eq!(p.friction.breakaway_pos_v, 0.0);
        assert_eq!(p.hysteresis.force_v, 0.0);
        assert_eq!((p.heat.bias_v, p.heat.force_constant_loss), (0.0, 0.0));
        assert_eq!(p.encoder.resolution_um, 0.1);
    }
}
