//! Why a run stopped before its end, and how fast each fault stops the motor.
//!
//! Stopping = the cycle that detects the fault hands the writer `SMO 1 0` instead of the law's
//! value, `#24` follows as soon as that zero is written (the writer serves `#24` ahead of queued
//! values, so it is sent only after the zero left), and for surgery the procedure's on_abort
//! sequence runs (hold, controlled retract when the sensors are healthy). Cycles from the
//! fault to the zero drive, at 1 kHz:
//!
//! | fault | detected | motor output 0 |
//! |---|---|---|
//! | sensor sample missing once | the cycle it is missing | no stop: the last value is held once |
//! | sensor sample missing again (`max_consecutive_misses` + 1 in a row, default 2) | that cycle | same cycle: 1 cycle after the first miss |
//! | sensor fault flag in the TPDO status | the cycle of the sample | same cycle (0) |
//! | EMCY from a node | the cycle that drains it (≤ 1 after it arrives) | same cycle |
//! | position outside the run's window or `TMN?`/`TMX?` | the cycle of the sample | same cycle (0) |
//! | the law chatters: mean \|Δu\| per sample above 4 V over 0.25 s (`chatter_watch`) | ≈ 90 cycles into chatter of 13.8 V per sample | same cycle (0) |
//! | encoder stuck: the counts stand still under a drive that moves the slider (`stuck_encoder`) | the 3rd cycle in a row (and ≥ 3 ms) whose counts equal the previous ones after a ≥ 3.5 V same-sign drive | same cycle (0) |
//! | heartbeat loss | the rx thread after 300 ms of silence (3 heartbeats) | the next cycle |
//! | serial line closed / write failed / garbage | the cycle the event arrives in (link events are drained before the law and again after the drive) | the first cycle whose law runs after the event arrived: `cycles_to_zero_drive` ≤ 1, at most one law value leaves after it (the write may be impossible: then `#24` cannot go either) |
//! | box silent (`ERR?` poll unanswered) | poll interval (100 ms) + answer timeout (500 ms) | as for the serial events (≤ 1) |
//! | `ERR?` ≠ 0 | the poll's answer, ≤ 100 ms + a few ms | as for the serial events (≤ 1) |
//! | Ctrl-C | the next cycle (the flag is read every cycle) | same cycle (≤ 1 ms) |
//! | CAN transport gone | the cycle that drains the rx thread's error, or the SYNC send fails | same cycle |
//!
//! What no host can do: a box that has stopped executing commands (`box silent`) or a line
//! that is gone (`serial line closed`) keeps the C-867's last open-loop output on the motor —
//! the zero drive and `#24` cannot reach it. The shutdown then gets no answer to its `ERR?`
//! after `SMO 1 0`, and the abort line says the stop is unconfirmed
//! ([`RunResult::stop_confirmed`](crate::runtime::RunResult::stop_confirmed)).

use std::fmt;

use crate::can::NodeIds;
use pum_protocols::Snippet;
use pum_protocols::can::Node;

use crate::surgery::RuntimeAbort;
use crate::surgery::Sensor;

/// Why the run stopped. `Copy` and heap-free: the cycle records it without allocating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopReason {
    /// A node's sample was missing on more consecutive cycles than tolerated.
    SampleLost {
        /// Which node.
        node: Node,
        /// Consecutive cycles without it.
        consecutive: u32,
    },
    /// A sample came with the sensor-fault status bit set.
    SensorFaultFlag {
        /// Which node.
        node: Node,
    },
    /// A node sent an emergency message (a fault started).
    Emcy {
        /// Which node.
        node: Node,
        /// The EMCY error code.
        code: u16,
    },
    /// A node's heartbeat stopped.
    NodeLost {
        /// Which node.
        node: Node,
        /// How long it had been silent (ms).
        silent_ms: u64,
    },
    /// The encoder's counts stood still under a drive that must move the slider
    /// (`runtime/stuck_encoder.rs`): the encoder is stuck (or the slider is blocked).
    EncoderStuck {
        /// Consecutive cycles the counts did not change.
        cycles: u32,
        /// The stage time they span (µs).
        still_us: u64,
        /// The drive applied over the last of them (V).
        drive_volts: f64,
    },
    /// The law's drive chattered: its mean |Δu| per sample over the window passed the limit
    /// (`runtime/chatter_watch.rs`).
    Chatter {
        /// The mean |u_k − u_{k−1}| (V per sample).
        mean_abs_du_v: f64,
        /// The window it is averaged over (ms).
        window_ms: u32,
        /// The limit it passed (V per sample).
        limit_v: f64,
    },
    /// The force sensor reports overload.
    ForceOverload,
    /// The measured position left the run's window.
    PositionOutsideLimits {
        /// Measured (mm).
        position_mm: f64,
        /// Window, low (mm).
        min_mm: f64,
        /// Window, high (mm).
        max_mm: f64,
    },
    /// The serial line to the box closed.
    SerialClosed {
        /// What the OS said.
        detail: Snippet,
    },
    /// A write to the box failed (the line is stuck).
    SerialWriteFailed {
        /// Which command.
        command: &'static str,
    },
    /// The box stopped answering the `ERR?` polls.
    BoxSilent {
        /// How long the poll waited (ms).
        waited_ms: u64,
    },
    /// Bytes came from the box that are not an answer.
    SerialGarbage {
        /// What came.
        got: Snippet,
    },
    /// `ERR?` answered a code other than 0.
    BoxError { code: i32 },
    /// The serial writer has ended (the line is gone).
    WriterGone,
    /// The CAN transport failed.
    CanBusError,
    /// A SYNC could not be sent.
    SyncFailed,
    /// Ctrl-C (or SIGTERM).
    Interrupted,
    /// The surgery sequencer aborted the procedure (the reason is in its report).
    ProcedureAborted,
    /// A thread of the bridge panicked (the message is in the run result).
    Panicked,
    /// The run's record could not be written (disk full, I/O error): a run without its record
    /// does not go on (`track --record-best-effort` lets it).
    RecordWriteFailed,
}

impl StopReason {
    /// What the surgery sequencer is told when the runtime stops on its own; `None` for the
    /// sequencer's own aborts.
    pub fn runtime_abort(&self) -> Option<RuntimeAbort> {
        let sensor = |node: &Node| match node {
            Node::Encoder => Sensor::Encoder,
            Node::ForceSensor => Sensor::Force,
        };
        Some(match self {
            StopReason::SampleLost { node, .. }
            | StopReason::SensorFaultFlag { node }
            | StopReason::Emcy { node, .. }
            | StopReason::NodeLost { node, .. } => RuntimeAbort::SensorFault {
                sensor: sensor(node),
            },
            StopReason::EncoderStuck { .. } => RuntimeAbort::SensorFault {
                sensor: Sensor::Encoder,
            },
            StopReason::ForceOverload => RuntimeAbort::SensorFault {
                sensor: Sensor::Force,
            },
            StopReason::CanBusError | StopReason::SyncFailed => RuntimeAbort::SensorFault {
                sensor: Sensor::Encoder,
            },
            StopReason::PositionOutsideLimits { .. } => RuntimeAbort::Overrun,
            StopReason::Chatter { .. } => RuntimeAbort::Chatter,
            StopReason::SerialClosed { .. }
            | StopReason::SerialWriteFailed { .. }
            | StopReason::BoxSilent { .. }
            | StopReason::SerialGarbage { .. }
            | StopReason::WriterGone => RuntimeAbort::SerialError,
            StopReason::BoxError { code } => RuntimeAbort::ControllerError { code: *code },
            StopReason::Interrupted => RuntimeAbort::Interrupted,
            StopReason::Panicked | StopReason::RecordWriteFailed => RuntimeAbort::HostFault,
            StopReason::ProcedureAborted => return None,
        })
    }

    /// True when the box can still be driven: the surgery's on_abort may retract. After a
    /// serial fault the line (or the box) cannot be trusted with a motion.
    pub fn allows_retract(&self) -> bool {
        !matches!(
            self,
            StopReason::SerialClosed { .. }
                | StopReason::SerialWriteFailed { .. }
                | StopReason::BoxSilent { .. }
                | StopReason::SerialGarbage { .. }
                | StopReason::BoxError { .. }
                | StopReason::WriterGone
                | StopReason::PositionOutsideLimits { .. }
                // A retract steered by a stuck encoder runs away the other way.
                | StopReason::EncoderStuck { .. }
                // The law that would steer the retract is the one that chatters.
                | StopReason::Chatter { .. }
                | StopReason::CanBusError
                | StopReason::SyncFailed
                // Nothing is known of a state a panic left behind.
                | StopReason::Panicked
        )
    }

    /// A short machine name (`sample_lost`, `box_silent`, ...), for report.json.
    pub fn kind(&self) -> &'static str {
        match self {
            StopReason::SampleLost { .. } => "sample_lost",
            StopReason::SensorFaultFlag { .. } => "sensor_fault_flag",
            StopReason::Emcy { .. } => "emcy",
            StopReason::NodeLost { .. } => "node_lost",
            StopReason::EncoderStuck { .. } => "encoder_stuck",
            StopReason::Chatter { .. } => "chatter",
            StopReason::ForceOverload => "force_overload",
            StopReason::PositionOutsideLimits { .. } => "position_outside_limits",
            StopReason::SerialClosed { .. } => "serial_closed",
            StopReason::SerialWriteFailed { .. } => "serial_write_failed",
            StopReason::BoxSilent { .. } => "box_silent",
            StopReason::SerialGarbage { .. } => "serial_garbage",
            StopReason::BoxError { .. } => "box_error",
            StopReason::WriterGone => "writer_gone",
            StopReason::CanBusError => "can_bus_error",
            StopReason::SyncFailed => "sync_failed",
            StopReason::Interrupted => "interrupted",
            StopReason::ProcedureAborted => "procedure_aborted",
            StopReason::Panicked => "panicked",
            StopReason::RecordWriteFailed => "record_write_failed",
        }
    }
}

/// The class of an EMCY error code, in the operator's words: CiA 301's classes by the high
/// nibble, and 0x73xx "sensor" (CiA 402/404), which the sensor nodes send on a sensor fault.
fn emcy_class(code: u16) -> &'static str {
    match code >> 8 {
        0x73 => "sensor error",
        _ => match code >> 12 {
            0x0 => "error reset",
            0x1 => "generic error",
            0x2 => "current error",
            0x3 => "voltage error",
            0x4 => "temperature error",
            0x5 => "device hardware error",
            0x6 => "device software error",
            0x7 => "additional module error",
            0x8 => "monitoring/communication error",
            0x9 => "external error",
            0xF if code >> 8 == 0xF0 => "additional functions error",
            0xF if code >> 8 == 0xFF => "device-specific error",
            _ => "error class not defined by CiA 301",
        },
    }
}

/// A stop reason in words, with the nodes named by their ids.
pub struct StopText<'a> {
    reason: &'a StopReason,
    ids: NodeIds,
}

impl StopReason {
    /// The reason in words, naming the nodes by `ids` (a shelf device's id, not the
    /// catalogue's).
    pub fn describe(&self, ids: NodeIds) -> StopText<'_> {
        StopText { reason: self, ids }
    }
}

/// With the catalogue's node ids (1 and 2); [`StopReason::describe`] names others.
impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.describe(NodeIds::CATALOGUE).fmt(f)
    }
}

impl fmt::Display for StopText<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self.reason {
            StopReason::SampleLost { node, consecutive } => write!(
                f,
                "no sample from the {} on {consecutive} consecutive cycles",
                self.ids.name(node)
            ),
            StopReason::SensorFaultFlag { node } => {
                write!(
                    f,
                    "the {} reports a sensor fault (status bit 0)",
                    self.ids.name(node)
                )
            }
            StopReason::Emcy { node, code } => write!(
                f,
                "the {} sent EMCY 0x{code:04X} ({})",
                self.ids.name(node),
                emcy_class(code)
            ),
            StopReason::NodeLost { node, silent_ms } => write!(
                f,
                "the {} sent no heartbeat for {silent_ms} ms",
                self.ids.name(node)
            ),
            StopReason::EncoderStuck {
                cycles,
                still_us,
                drive_volts,
            } => write!(
                f,
                "the {} is stuck: its position did not change by one count on {cycles} \
                 consecutive cycles ({:.1} ms) under a drive of {drive_volts:.2} V, which moves \
                 the slider",
                self.ids.name(Node::Encoder),
                still_us as f64 / 1000.0
            ),
            StopReason::Chatter {
                mean_abs_du_v,
                window_ms,
                limit_v,
            } => write!(
                f,
                "the control chattered: the drive changed by {mean_abs_du_v:.2} V per sample on \
                 average over {window_ms} ms (limit {limit_v:.0} V; a well-damped law: below \
                 1 V) — identify the stage (`pum-bridge identify`) and run with --plant and \
                 --gains auto",
            ),
            StopReason::ForceOverload => f.write_str("the force sensor reports overload"),
            StopReason::PositionOutsideLimits {
                position_mm,
                min_mm,
                max_mm,
            } => write!(
                f,
                "position {position_mm:.4} mm outside the run's window {min_mm:.4}…{max_mm:.4} mm"
            ),
            StopReason::SerialClosed { detail } => {
                write!(f, "the serial line to the box closed ({detail:?})")
            }
            StopReason::SerialWriteFailed { command } => {
                write!(f, "writing {command} to the box failed (the line is stuck)")
            }
            StopReason::BoxSilent { waited_ms } => write!(
                f,
                "the box stopped answering: an ERR? poll got no answer in {waited_ms} ms"
            ),
            StopReason::SerialGarbage { got } => {
                write!(f, "the box sent bytes that are not an answer: {got:?}")
            }
            StopReason::BoxError { code } => {
                let e = crate::gcs::ErrorState::from_code(code);
                write!(f, "the box reports error {code} {}: {}", e.name, e.meaning)
            }
            StopReason::WriterGone => f.write_str("the serial writer has stopped"),
            StopReason::CanBusError => f.write_str("the CAN transport failed"),
            StopReason::SyncFailed => f.write_str("a SYNC could not be sent on the CAN transport"),
            StopReason::Interrupted => f.write_str("interrupted (Ctrl-C)"),
            StopReason::ProcedureAborted => f.write_str("the procedure aborted"),
            StopReason::Panicked => f.write_str("the bridge panicked"),
            StopReason::RecordWriteFailed => f.write_str("the run's record could not be written"),
        }
    }
}
