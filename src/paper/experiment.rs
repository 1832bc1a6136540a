//! The experiment set of Sec. 5.1/5.2: sine and triangle at 1, 5 and 10 Hz, all four controllers,
//! on the mock's m663 plant at 1 kHz.

use std::fmt;

use crate::control::{ControllerConfig, LawKind};
use crate::metrics::RunMetrics;
use crate::reference::{Reference, Sine, Triangle};
use crate::sim::{SimResult, SimRun};

use super::PaperOptions;
use super::published::{FREQUENCIES_HZ, PublishedErrors};

/// The limits of the verdict flags, shared with every live run (report/verdict.rs).
pub use crate::metrics::verdict::{CHATTER_FLAG_V_PER_SAMPLE, SATURATED_FLAG_FRACTION};

/// The two test waves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PaperWave {
    /// Continuous: Sec. 5.1, Table 2.
    Sine,
    /// Discontinuous derivative: Sec. 5.2, Table 3.
    Triangle,
}

impl PaperWave {
    /// Both, in table order.
    pub const ALL: [PaperWave; 2] = [PaperWave::Sine, PaperWave::Triangle];

    /// `sine` or `triangle` (JSON, file names).
    pub fn name(self) -> &'static str {
        match self {
            PaperWave::Sine => "sine",
            PaperWave::Triangle => "triangle",
        }
    }

    /// The reference: A sin 2πft or the triangle of the same phase, starting at 0 going up.
    pub fn reference(self, amplitude_mm: f64, frequency_hz: f64) -> Reference {
        match self {
            PaperWave::Sine => Sine::new(amplitude_mm, frequency_hz).into(),
            PaperWave::Triangle => Triangle::new(amplitude_mm, frequency_hz).into(),
        }
    }
}

impl fmt::Display for PaperWave {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One cell of the tables: which wave, frequency, amplitude and law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperCell {
    pub wave: PaperWave,
    /// Its frequency (Hz).
    pub frequency_hz: f64,
    /// Its amplitude, peak deviation from 0 (mm).
    pub amplitude_mm: f64,
    /// The controller.
    pub law: LawKind,
}

impl PaperCell {
    /// The 24 runs of Tables 2 and 3 at `amplitude_mm`: wave × frequency × law.
    pub fn paper_set(amplitude_mm: f64) -> Vec<PaperCell> {
        let mut specs = Vec::with_capacity(24);
        for wave in PaperWave::ALL {
            for frequency_hz in FREQUENCIES_HZ {
                for law in LawKind::ALL {
                    specs.push(PaperCell {
                        wave,
                        frequency_hz,
                        amplitude_mm,
                        law,
                    });
                }
            }
        }
        specs
    }

    /// The simulated run for this cell under `options`.
    pub fn sim_run(&self, options: &PaperOptions) -> SimRun {
        let config = ControllerConfig {
            plant: options.law_plant,
            ..ControllerConfig::new(self.law, options.gains)
        };
        let reference = self.wave.reference(self.amplitude_mm, self.frequency_hz);
        SimRun {
            quantize_drive: options.quantize_drive,
            plant: options.plant.clone(),
            divergence_mm: super::divergence_limit_mm(self.amplitude_mm),
            ..SimRun::new(config, reference, options.duration_s)
                .with_delay(options.delay, options.compensation)
        }
    }

    /// `sine_5hz_itsmaibc`: a file-name stem.
    pub fn stem(&self) -> String {
        format!("{}_{}hz_{}", self.wave, self.frequency_hz, self.law)
    }
}

/// What was flagged about a run's drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunFlags {
    /// Mean |Δu| above [`CHATTER_FLAG_V_PER_SAMPLE`].
    pub chatter: bool,
    /// Saturated fraction above [`SATURATED_FLAG_FRACTION`].
    pub saturated: bool,
    /// Stopped for divergence.
    pub diverged: bool,
}

impl RunFlags {
    /// True if anything is flagged.
    pub fn any(self) -> bool {
        self.chatter || self.saturated || self.diverged
    }

    /// `["chatter", "saturated", "diverged"]`, the ones that apply.
    pub fn names(self) -> Vec<&'static str> {
        [
            (self.chatter, "chatter"),
            (self.saturated, "saturated"),
            (self.diverged, "diverged"),
        ]
        .into_iter()
        .filter_map(|(on, name)| on.then_some(name))
        .collect()
    }
}

/// One simulated cell.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// What ran.
    pub spec: PaperCell,
    /// The run as simulated.
    pub run: SimRun,
    /// Its trace and figures.
    pub result: SimResult,
    /// The paper's figures for the same cell.
    pub published: Option<PublishedErrors>,
}

impl RunOutcome {
    /// The figures, if the run was not stopped for divergence (a truncated window is no result).
    pub fn tracking_metrics(&self) -> Option<RunMetrics> {
        if self.result.diverged() {
            None
        } else {
            self.result.metrics
        }
    }

    /// Chatter, saturation, divergence.
    pub fn flags(&self) -> RunFlags {
        let m = self.result.metrics;
        RunFlags {
            chatter: m.is_some_and(|m| m.chatter_v_per_sample > CHATTER_FLAG_V_PER_SAMPLE),
            saturated: m.is_some_and(|m| m.saturated_fraction > SATURATED_FLAG_FRACTION),
            diverged: self.result.diverged(),
        }
    }
}
