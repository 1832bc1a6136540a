//! The one error enum of the runtime: what stops a run *before* any motion (the checks of
//! DESIGN.md "Safety"), or breaks the machinery around it. A fault *during* motion is not an
//! error: the run stops safely and reports its [`StopReason`](super::StopReason).

use crate::can::{CanError, NodeIds};
use crate::control::ClosedLoopError;
use crate::gcs::DriverError;
use crate::surgery::{SequencerError, ValidationError};
use pum_protocols::can::Node;

/// Why the first samples (the start position and force) could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum FirstSamplesError {
    /// The transport failed while the runtime waited for the nodes.
    #[error("the CAN transport failed while waiting for heartbeats: {detail}")]
    BusFailed {
        /// The transport's own words (the rx thread's error).
        detail: String,
    },
    /// A node's first sample carries its sensor-fault flag.
    #[error("the {} reports a sensor fault", ids.name(*node))]
    SensorFault {
        /// Which node.
        node: Node,
        /// The nodes' ids, to name it.
        ids: NodeIds,
    },
    /// The force sensor's first sample carries its overload flag.
    #[error("the {} reports overload", ids.name(Node::ForceSensor))]
    Overload {
        /// The nodes' ids, to name it.
        ids: NodeIds,
    },
    /// A node sent no sample to any of the SYNCs.
    #[error(
        "no sample from the {} in {syncs} SYNCs ({wait_ms} ms each): is it operational and \
         mapped to TPDO1 on SYNC?",
        missing.iter().map(|n| ids.name(*n)).collect::<Vec<_>>().join(" and the ")
    )]
    NoSample {
        /// The silent nodes.
        missing: Vec<Node>,
        /// The nodes' ids, to name them.
        ids: NodeIds,
        /// SYNCs sent.
        syncs: u32,
        /// The wait after each (ms).
        wait_ms: u64,
    },
}

/// A run parameter out of its range: which, its value, and what it must be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParameterError {
    /// The control rate.
    #[error("--rate {rate_hz} Hz: expected 1…10000 Hz (the paper runs 1000)")]
    Rate {
        /// As given (Hz).
        rate_hz: f64,
    },
    /// An open-loop voltage sine.
    #[error(
        "open-loop drive {amplitude_v} V at {frequency_hz} Hz: expected an amplitude in (0, 10] V \
         and a positive frequency of at most a tenth of the rate ({max_frequency_hz} Hz)"
    )]
    OpenLoopDrive {
        /// V.
        amplitude_v: f64,
        /// Hz.
        frequency_hz: f64,
        /// A tenth of the rate (Hz).
        max_frequency_hz: f64,
    },
    /// An open-loop run's length.
    #[error("open-loop duration {duration_s} s: expected at least one cycle and at most {max_s} s")]
    OpenLoopDuration {
        /// s.
        duration_s: f64,
        /// The longest run (s).
        max_s: f64,
    },
    /// An open-loop run's position window.
    #[error("open-loop window ±{window_mm} mm: expected a positive distance")]
    OpenLoopWindow {
        /// mm.
        window_mm: f64,
    },
    /// A track's amplitude.
    #[error(
        "--amp {amplitude_mm} mm: expected a positive amplitude of at most 9 mm (half the \
         M-663's travel)"
    )]
    Amplitude {
        /// mm.
        amplitude_mm: f64,
    },
    /// A track's frequency.
    #[error(
        "--freq {frequency_hz} Hz: expected a positive frequency of at most a tenth of the rate \
         ({max_frequency_hz} Hz)"
    )]
    Frequency {
        /// Hz.
        frequency_hz: f64,
        /// A tenth of the rate (Hz).
        max_frequency_hz: f64,
    },
    /// A track's length.
    #[error("--duration {duration_s} s: expected at least one cycle and at most {max_s} s")]
    Duration {
        /// s.
        duration_s: f64,
        /// The longest run (s).
        max_s: f64,
    },
    /// The law's period or delay compensation.
    #[error(transparent)]
    Control(#[from] crate::control::ControlError),
    /// The identification's plan or drive.
    #[error(transparent)]
    Identify(#[from] crate::identify::IdentifyError),
}

/// A run could not start, or its machinery failed.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// The link cannot carry the rate (the link budget's numbers and what to do).
    #[error("link budget: {}", .0.refusal_message())]
    RateTooHigh(Box<crate::gcs::LinkBudget>),
    /// The box could not be reached or refused a setup command.
    #[error("box: {0}")]
    Box(#[from] DriverError),
    /// The CAN bus could not be opened or the master could not send.
    #[error("CAN: {0}")]
    Can(#[from] CanError),
    /// A sensor node sent no heartbeat within the wait.
    #[error(
        "no heartbeat from the {nodes} within {waited_ms} ms after NMT start: check the node's \
         power, the bus termination (120 Ω at both ends), the bit rate (1 Mbit/s) and the node id"
    )]
    NoHeartbeat {
        /// Which node(s): `encoder node (id 1)`, `force node (id 2)`.
        nodes: String,
        /// How long the runtime waited.
        waited_ms: u64,
    },
    /// The first samples did not come, or came with a fault flag.
    #[error("first samples: {0}")]
    FirstSamples(#[from] FirstSamplesError),
    /// The start position, or the motion around it, does not fit the stage's travel.
    #[error(
        "travel: {what} spans {low_mm:.4}…{high_mm:.4} mm (with a {margin_mm} mm margin), outside \
         the box's travel {tmn_mm}…{tmx_mm} mm (TMN?/TMX?)"
    )]
    Travel {
        /// What does not fit (`the reference around the start at 9.0000 mm`).
        what: String,
        /// Lowest position needed (mm).
        low_mm: f64,
        /// Highest position needed (mm).
        high_mm: f64,
        /// The margin added on both sides (mm).
        margin_mm: f64,
        /// `TMN?` (mm).
        tmn_mm: f64,
        /// `TMX?` (mm).
        tmx_mm: f64,
    },
    /// The procedure does not fit the stage's travel.
    #[error("procedure: {0}")]
    ProcedureTravel(#[from] ValidationError),
    /// The sequencer refused the procedure from the measured start.
    #[error("procedure: {0}")]
    Sequencer(#[from] SequencerError),
    /// The box's error register is not 0 after the setup.
    #[error("the box reports error {code} {name} ({meaning}) after the setup; nothing moved")]
    BoxError {
        code: i32,
        /// Its symbolic name.
        name: &'static str,
        /// Its meaning.
        meaning: &'static str,
    },
    /// A run parameter is out of range (rate, duration, amplitude, compensation).
    #[error("{0}")]
    BadParameter(#[from] ParameterError),
    /// The law could not be built.
    #[error("law: {0}")]
    Law(#[from] ClosedLoopError),
    /// `--pace` does not fit the box (a free loop against a box on the wall clock, or a
    /// realtime loop against a lockstep mock).
    #[error("pace: {0}")]
    Pace(#[from] super::PaceMismatch),
    /// The output guard could not be started: no motion without it.
    #[error("{0}")]
    Guard(#[from] super::output_guard::GuardError),
    /// The pre-flight simulation predicts divergence, saturation or chatter (its figures and
    /// what to do).
    #[error("{}", .0.refusal())]
    Preflight(Box<super::preflight::PreflightReport>),
    /// The pre-flight simulation could not be made.
    #[error("{0}; --no-preflight runs without it")]
    PreflightSimulation(#[from] super::preflight::PreflightError),
    /// Ctrl-C before the motion began.
    #[error("interrupted (Ctrl-C) before the motion began; nothing moved")]
    InterruptedBeforeMotion,
}
