//! What a run is asked to do: where the box and the sensors are, the rate and pace, the law,
//! the delay compensation, the motion (a reference to track, a surgical procedure, or an
//! open-loop voltage), and the safety settings.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;
use std::time::Duration;

use super::realtime::RealtimeRequest;
use super::{Pace, PaceRequest};
use crate::can::{CanSpec, SensorProfile};
use crate::control::{Adaptation, GainSet, LawKind, NominalPlant, SineDrive};
use crate::gcs::SerialLink;
use crate::identify::IdentifyPlan;
use crate::plant::PlantFile;
use crate::reference::{Reference, Sine, Step, Triangle};
use crate::sim::Compensation;
use crate::surgery::Procedure;

/// The wave of `track`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Wave {
    /// A sin 2πft around the start.
    Sine,
    /// The triangle of the same phase (slope +4Af first).
    Triangle,
    /// A step of +A at half the period 1/(2f) after the start.
    Step,
}

impl Wave {
    /// `sine`, `triangle` or `step`.
    pub fn name(self) -> &'static str {
        match self {
            Wave::Sine => "sine",
            Wave::Triangle => "triangle",
            Wave::Step => "step",
        }
    }

    /// The reference around `offset_mm` (absolute stage coordinates).
    pub fn reference(self, amplitude_mm: f64, frequency_hz: f64, offset_mm: f64) -> Reference {
        match self {
            Wave::Sine => Sine {
                offset_mm,
                ..Sine::new(amplitude_mm, frequency_hz)
            }
            .into(),
            Wave::Triangle => Triangle {
                offset_mm,
                ..Triangle::new(amplitude_mm, frequency_hz)
            }
            .into(),
            Wave::Step => Step::new(
                offset_mm,
                offset_mm + amplitude_mm,
                0.5 / frequency_hz.max(f64::MIN_POSITIVE),
            )
            .into(),
        }
    }

    /// The lowest and highest position of the wave relative to its offset (mm).
    pub fn extent_mm(self, amplitude_mm: f64) -> (f64, f64) {
        match self {
            Wave::Sine | Wave::Triangle => (-amplitude_mm.abs(), amplitude_mm.abs()),
            Wave::Step => (amplitude_mm.min(0.0), amplitude_mm.max(0.0)),
        }
    }
}

impl fmt::Display for Wave {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Wave {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "sine" => Ok(Wave::Sine),
            "triangle" => Ok(Wave::Triangle),
            "step" => Ok(Wave::Step),
            _ => Err(format!(
                "unknown wave `{s}`: expected sine, triangle or step"
            )),
        }
    }
}

/// A reference to track, around the position where the run starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackSpec {
    pub wave: Wave,
    /// Its amplitude (mm).
    pub amplitude_mm: f64,
    /// Its frequency (Hz).
    pub frequency_hz: f64,
    /// How long (s).
    pub duration_s: f64,
}

/// An open-loop drive: no law, the box's output follows a voltage waveform (the paper's Fig. 5,
/// the motor's dead zone).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenLoopSpec {
    /// u(t) = A sin 2πft (V).
    pub drive: SineDrive,
    /// How long (s); the drive is 0 after it.
    pub duration_s: f64,
    /// The position window, ± this around the start (mm): nothing holds an open-loop stage, so
    /// the window is what stops a drive that pushes it too far.
    pub window_mm: f64,
}

/// What the motion is.
#[derive(Debug, Clone)]
pub enum MotionSpec {
    /// `track`.
    Track(TrackSpec),
    /// `surgery`: the sequencer supplies the reference.
    Surgery(Box<Procedure>),
    /// `identify`: the open-loop plan supplies the drive (its sample period is the run's).
    Identify(Box<IdentifyPlan>),
    /// No law: the drive follows a voltage waveform (the paper's Fig. 5).
    OpenLoop(OpenLoopSpec),
}

impl MotionSpec {
    /// `track`, `surgery`, `identify` or an open-loop drive.
    pub fn kind(&self) -> MotionKind {
        match self {
            MotionSpec::Track(_) => MotionKind::Track,
            MotionSpec::Surgery(_) => MotionKind::Surgery,
            MotionSpec::Identify(_) => MotionKind::Identify,
            MotionSpec::OpenLoop(_) => MotionKind::OpenLoop,
        }
    }
}

/// What kind of motion a run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MotionKind {
    /// A reference tracked by the law.
    Track,
    /// A procedure's sequencer tracked by the law.
    Surgery,
    /// The identification's open-loop plan: no law.
    Identify,
    /// A voltage waveform, no law.
    OpenLoop,
}

/// Missing samples in a row a realtime run holds per node before it stops, unless told.
///
/// A sample misses its cycle when it comes later than 80 % of the period after the SYNC
/// ([`RunSpec::SAMPLE_DEADLINE_FRACTION`]). On a stock kernel that is the sensor side's (or the
/// mock's) wake-up latency: on the 2-core development VM, 60 s soaks measured 62–120 late
/// samples, in runs of up to 3 (both nodes at once: a 2–3 ms stall of the host, beside
/// cyclictest's own maximum of 0.6–2.5 ms per minute there). Holding one sample stopped one
/// 60 s `track` in three. Five at 1 kHz is 5 ms on the last position: at the 12.6 mm/s of a
/// 2 mm, 1 Hz sine that is 63 µm of travel the law does not see; every real sample is still
/// checked against the position window and the force limits.
pub const REALTIME_MISSES_HELD: u32 = 5;

/// The same in free pace: a lockstep mock waits for the SYNC, so a missing sample is a
/// silent node (400 ms without it), never latency.
pub const FREE_PACE_MISSES_HELD: u32 = 1;

/// Safety settings of the cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// Missing samples in a row held per node before the run stops; `None`: by the pace
    /// ([`REALTIME_MISSES_HELD`], [`FREE_PACE_MISSES_HELD`]).
    pub max_consecutive_misses: Option<u32>,
    /// The run's position window extends the reference's extent by this on both sides (mm):
    /// the offline simulation's divergence limit (`sim::DEFAULT_DIVERGENCE_MM`).
    pub window_margin_mm: f64,
}

impl SafetyConfig {
    /// Missing samples in a row held at `pace`.
    pub fn misses_held(&self, pace: Pace) -> u32 {
        self.max_consecutive_misses.unwrap_or(match pace {
            Pace::Realtime => REALTIME_MISSES_HELD,
            Pace::Free => FREE_PACE_MISSES_HELD,
        })
    }
}

impl Default for SafetyConfig {
    fn default() -> Self {
        SafetyConfig {
            max_consecutive_misses: None,
            window_margin_mm: crate::sim::DEFAULT_DIVERGENCE_MM,
        }
    }
}

/// Everything a run needs.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// The box's serial port.
    pub port: PathBuf,
    /// USB or RS-232 at a baud.
    pub link: SerialLink,
    /// The sensor nodes' bus.
    pub can: CanSpec,
    /// How to read and configure the sensor nodes (`--sensors FILE`); `None`: the bridge's
    /// own catalogue.
    pub sensors: Option<std::sync::Arc<SensorProfile>>,
    /// Cycle rate (Hz).
    pub rate_hz: f64,
    /// Wall clock, lockstep mock, or whichever the box is (resolved at connect).
    pub pace: PaceRequest,
    /// `auto`, `off` or a number of samples.
    pub compensate: Compensation,
    /// Run even if the link budget refuses the rate.
    pub force_rate: bool,
    /// SCHED_FIFO for the chain, mlockall, the cycle's CPU; `None`: the default for the pace
    /// (realtime: [`RealtimeRequest::LIVE_DEFAULT`], its refusals only warned of; free: none).
    pub realtime: Option<RealtimeRequest>,
    pub law: LawKind,
    /// Its gains.
    pub gains: GainSet,
    /// The plant file the laws are built on (`--plant`); `None`: the paper's (47).
    pub plant: Option<PlantFile>,
    /// Run even if the pre-flight simulation predicts divergence, saturation or chatter
    /// (`--no-preflight`; the prediction is still reported).
    pub no_preflight: bool,
    /// ITSMAIBC's switching gain: (45) as printed (`Adaptation::DeadZone`), fixed, bounded or
    /// leaky; ignored by the other laws.
    pub adaptation: Adaptation,
    /// What moves.
    pub motion: MotionSpec,
    /// Sample rules.
    pub safety: SafetyConfig,
    /// How long to measure the naive `thread::sleep` loop before the run (realtime pace only).
    pub naive_baseline: Duration,
    /// How long to wait for both heartbeats after NMT start.
    pub heartbeat_wait: Duration,
    /// The `pum-bridge` binary whose hidden `guard` subcommand watches the box's output
    /// (runtime/output_guard.rs; the CLI gives its own binary). `None` runs without a guard: only
    /// for in-process tests and benchmarks, where no separate binary exists.
    pub guard: Option<PathBuf>,
    /// Go on when the run's record cannot be written (`track --record-best-effort`); by default
    /// a write failure stops the motor — a surgery never goes on without its record.
    pub record_best_effort: bool,
}

impl RunSpec {
    /// The linear model the laws are built on: the plant file's, or (47).
    pub fn law_plant(&self) -> NominalPlant {
        self.plant
            .as_ref()
            .map_or(NominalPlant::PAPER, |p| p.nominal)
    }

    /// The share of the period a cycle waits for its samples in realtime pace (DESIGN.md: a
    /// short sample deadline). After the samples the cycle needs a few µs for the law and the
    /// hand-over, and the next deadline's last 200 µs are spun: 80 % leaves that. Measured
    /// against the realtime mock over ptys on the 2-core development VM: SYNC → both samples
    /// p50 ≈ 220 µs, p99 ≈ 650 µs (a 60 % deadline missed 1–3 % of the samples).
    pub const SAMPLE_DEADLINE_FRACTION: f64 = 0.8;
    /// How long a cycle waits for its first sample in free pace: a lockstep mock stands still
    /// until the samples are taken, so a long wait loses nothing and keeps the run deterministic
    /// on a loaded machine. Longer than the mock's own wait for a drive value (250 ms), so a box
    /// that stops executing drives shows up as a silent box, not as lost samples.
    pub const FREE_PACE_SAMPLE_WAIT: Duration = Duration::from_millis(400);
    /// In free pace, once one node's sample is in, how long the other's may take: a lockstep
    /// mock sends both TPDOs of a SYNC back to back, so a sample that is not there by then is
    /// missing (and the hold-once rule, not the 300 ms heartbeat timeout, sees a lost node).
    pub const FREE_PACE_PARTNER_WAIT: Duration = Duration::from_millis(20);

    /// The most cycles the run can take (its record is sized for this before it starts): a
    /// `track`'s experiment, its end (at most a period to rest and back, the hold) and the
    /// settle; a surgery's total-time limit plus its on_abort sequence; an open-loop drive's
    /// duration.
    pub fn cycles_upper_bound(&self) -> u64 {
        let seconds = match &self.motion {
            MotionSpec::Track(t) => t.duration_s + (1.0 / t.frequency_hz.max(1e-3)).min(10.0) + 1.0,
            MotionSpec::Surgery(p) => p.limits.total_time_s + p.on_abort_worst_case_s() + 1.0,
            // Every step of the plan to its full length, at the run's rate.
            MotionSpec::Identify(plan) => {
                let at_rate = IdentifyPlan {
                    sample_period_s: 1.0 / self.rate_hz,
                    ..(**plan).clone()
                };
                at_rate.max_cycles() as f64 / self.rate_hz + 1.0
            }
            MotionSpec::OpenLoop(o) => o.duration_s,
        };
        (seconds.max(0.0) * self.rate_hz).ceil() as u64 + super::cycle::MAX_SETTLE_CYCLES
    }

    /// The names of the phase indices of the run's records (trace.csv's `phase`, `/cycle`'s
    /// `phase_index`).
    pub fn phase_names(&self) -> Vec<String> {
        match &self.motion {
            // Indices TRACK_PHASE, TRACK_STOPPED_PHASE, TRACK_END_PHASE, TRACK_SETTLE_PHASE
            // (cycle.rs).
            MotionSpec::Track(_) => vec![
                "track".into(),
                "stopped".into(),
                "end".into(),
                "settle".into(),
            ],
            MotionSpec::Surgery(p) => {
                let mut names: Vec<String> = p.steps.iter().map(|s| s.name.clone()).collect();
                names.extend(
                    ["on_abort.hold", "on_abort.retract", "done", "stopped"].map(String::from),
                );
                names
            }
            // The open-loop plan's phases by index (identify/plan.rs), then IDENTIFY_STOPPED_PHASE and
            // IDENTIFY_SETTLE_PHASE (setup.rs).
            MotionSpec::Identify(_) | MotionSpec::OpenLoop(_) => crate::identify::Phase::ALL
                .iter()
                .map(|p| p.name().to_owned())
                .chain(["stopped".to_owned(), "settle".to_owned()])
                .collect(),
        }
    }

    /// The sample deadline after the SYNC, at `pace`.
    pub fn sample_wait(&self, pace: Pace) -> Duration {
        match pace {
            Pace::Realtime => {
                Duration::from_secs_f64(Self::SAMPLE_DEADLINE_FRACTION / self.rate_hz)
            }
            Pace::Free => Self::FREE_PACE_SAMPLE_WAIT,
        }
    }

    /// How long the second sample of a cycle may take after the first, at `pace`.
    pub fn partner_wait(&self, pace: Pace) -> Duration {
        match pace {
            Pace::Realtime => self.sample_wait(pace),
            Pace::Free => Self::FREE_PACE_PARTNER_WAIT,
        }
    }
}
