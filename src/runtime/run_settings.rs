//! The run's settings as the live view's and run.mcap's `/run` message carries them, once,
//! just before the motion: what runs (the motion, the law, its gains, the nominal plant it is
//! built on), on what (the box as found, the link and its budget, the bus), how (rate, pace,
//! compensation, safety, the real-time settings granted or refused) and the names of the
//! phases that `/cycle`'s `phase_index` counts.

use serde::Serialize;

use super::run_result::CompensationReport;
use super::setup::RunContext;
use super::{MotionSpec, Pace, RunSpec, Wave};
use crate::can::BusInfo;
use crate::control::{
    AibcEsoGains, ControllerConfig, ItsmaibcGains, LawKind, NominalPlant, PidEsoGains,
    PidsmcEsoGains,
};
use crate::gcs::{BoxInfo, LinkBudget};
use crate::runtime::realtime::RealtimeReport;

/// What moves.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum MotionSettings {
    /// `track`.
    Track {
        wave: Wave,
        /// Its amplitude (mm).
        amplitude_mm: f64,
        /// Its frequency (Hz).
        frequency_hz: f64,
        /// The experiment's length (s).
        duration_s: f64,
    },
    /// `surgery`.
    Surgery {
        /// The procedure's name.
        procedure: String,
        /// Its steps, in order.
        steps: Vec<String>,
    },
    /// An open-loop voltage waveform (the paper's Fig. 5).
    #[serde(rename = "open_loop")]
    OpenLoop {
        /// u = A sin 2πft: A (V).
        amplitude_v: f64,
        /// f (Hz).
        frequency_hz: f64,
        /// How long (s).
        duration_s: f64,
        /// The position window, ± this around the start (mm).
        window_mm: f64,
    },
    /// `identify`: open loop.
    Identify {
        /// Half-width of the travel window around the start (mm).
        window_mm: f64,
        /// Square-wave amplitude (V).
        square_v: f64,
        /// Frequencies of the estimation square wave (Hz).
        square_frequencies_hz: Vec<f64>,
        /// Peak voltages of the sweeps (V).
        sweep_amplitudes_v: Vec<f64>,
    },
}

/// The gains the law runs with.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum GainValues {
    /// ITSMAIBC.
    Itsmaibc(ItsmaibcGains),
    /// PID + ESO.
    PidEso(PidEsoGains),
    /// AIBC + ESO.
    AibcEso(AibcEsoGains),
    /// PIDSMC + ESO.
    PidsmcEso(PidsmcEsoGains),
}

impl GainValues {
    /// The gains `c`'s law runs with.
    pub fn of(c: &ControllerConfig) -> GainValues {
        match c.law {
            LawKind::Itsmaibc => GainValues::Itsmaibc(c.gains.itsmaibc()),
            LawKind::PidEso => GainValues::PidEso(c.gains.pid_eso()),
            LawKind::AibcEso => GainValues::AibcEso(c.gains.aibc_eso()),
            LawKind::PidsmcEso => GainValues::PidsmcEso(c.gains.pidsmc_eso()),
        }
    }
}

/// The safety settings of the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SafetySettings {
    /// Missing samples in a row held per node before the run stops.
    pub max_consecutive_misses: u32,
    /// The window's margin around the reference's extent (mm).
    pub window_margin_mm: f64,
    /// The position window (mm).
    pub window_mm: [f64; 2],
}

/// `/run`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSettings {
    /// `pum-bridge VERSION`.
    pub bridge: &'static str,
    /// The git revision it was built from (`unknown` outside a checkout; build.rs).
    pub git_revision: &'static str,
    /// What moves.
    pub motion: MotionSettings,
    /// The cycle rate (Hz).
    pub rate_hz: f64,
    pub pace: Pace,
    /// The box as found (`*IDN?`, the stage, its travel, the output limit).
    #[serde(rename = "box")]
    pub box_info: BoxInfo,
    /// The box's line.
    pub link: String,
    /// What the line carries at the rate.
    pub link_budget: LinkBudget,
    /// The sensors' bus (`--can`).
    pub can: String,
    /// The bus as opened.
    pub bus: Option<BusInfo>,
    pub law: &'static str,
    /// The gain set.
    pub gains: &'static str,
    /// The gains themselves.
    pub gain_values: GainValues,
    /// The law in one line, every deviation from the paper named.
    pub controller: String,
    /// The nominal plant the law is built on (paper eq. 47).
    pub plant: NominalPlant,
    /// The delay compensation, and why.
    pub compensation: CompensationReport,
    /// Where the motion starts (mm).
    pub start_position_mm: f64,
    /// The cycles planned.
    pub planned_cycles: u64,
    pub safety: SafetySettings,
    /// Real-time settings, granted or refused.
    pub realtime: RealtimeReport,
    /// The names of `/cycle`'s `phase_index`es.
    pub phases: Vec<String>,
}

impl RunSettings {
    /// The settings of `spec` as set up in `context`.
    pub fn new(spec: &RunSpec, context: &RunContext) -> RunSettings {
        let c = &context.controller;
        let gain_values = GainValues::of(c);
        let motion = match &spec.motion {
            MotionSpec::Track(t) => MotionSettings::Track {
                wave: t.wave,
                amplitude_mm: t.amplitude_mm,
                frequency_hz: t.frequency_hz,
                duration_s: t.duration_s,
            },
            MotionSpec::Surgery(p) => MotionSettings::Surgery {
                procedure: p.name.clone(),
                steps: p.steps.iter().map(|s| s.name.clone()).collect(),
            },
            MotionSpec::OpenLoop(o) => MotionSettings::OpenLoop {
                amplitude_v: o.drive.amplitude_v,
                frequency_hz: o.drive.frequency_hz,
                duration_s: o.duration_s,
                window_mm: o.window_mm,
            },
            MotionSpec::Identify(plan) => MotionSettings::Identify {
                window_mm: plan.window_mm,
                square_v: plan.square_v,
                square_frequencies_hz: plan.square_frequencies_hz.clone(),
                sweep_amplitudes_v: plan.sweep_amplitudes_v.clone(),
            },
        };
        RunSettings {
            bridge: concat!("pum-bridge ", env!("CARGO_PKG_VERSION")),
            git_revision: env!("PUM_GIT_REVISION"),
            motion,
            rate_hz: spec.rate_hz,
            pace: context.pace,
            box_info: context.box_info.clone(),
            link: spec.link.to_string(),
            link_budget: context.budget.clone(),
            can: spec.can.to_string(),
            bus: context.bus.clone(),
            law: c.law.name(),
            gains: c.gains.name(),
            gain_values,
            controller: c.to_string(),
            plant: c.plant,
            compensation: context.compensation.clone(),
            start_position_mm: context.start_position_mm,
            planned_cycles: context.planned_cycles,
            safety: SafetySettings {
                max_consecutive_misses: spec.safety.misses_held(context.pace),
                window_margin_mm: spec.safety.window_margin_mm,
                window_mm: [context.window_mm.0, context.window_mm.1],
            },
            realtime: context.realtime.clone(),
            phases: spec.phase_names(),
        }
    }
}
