//! The one error enum of the driver: everything that can go wrong talking to a C-867.

use pum_protocols::Snippet;
use pum_protocols::gcs::{AnswerError, CommandError};

use crate::serial_port::PortError;

/// A C-867 operation failed. Each variant names the command (as sent, e.g. `SVO 1 1`) and
/// carries what explains the failure.
#[derive(Debug, thiserror::Error)]
pub enum DriverError {
    /// The serial line could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// No complete answer came in time, and the following `ERR?` said 0 (or did not answer
    /// either): the box is silent, the baud is wrong, or the line was cut.
    #[error(
        "{command}: no answer within {waited_ms} ms{}; check the cable, the baud and the box's power",
        partial_text(partial)
    )]
    Timeout {
        command: String,
        waited_ms: u64,
        partial: Snippet,
    },
    /// An answer came but does not parse as the answer to the command; the line was drained.
    #[error("{command}: garbled answer {got:?} ({reason})")]
    Garbled {
        command: String,
        got: Snippet,
        reason: Box<AnswerError>,
    },
    /// The box refused the command (or failed the query): `ERR?` answered a nonzero code.
    #[error("{command}: the box reports error {code} {name}: {meaning}")]
    Box {
        command: String,
        code: i32,
        name: &'static str,
        meaning: &'static str,
    },
    /// The line is gone: the pty closed or the USB device vanished (EIO, broken pipe, EOF).
    #[error("{command}: the serial line closed ({detail}); is the box still connected?")]
    Closed { command: String, detail: String },
    /// Any other I/O failure on the line.
    #[error("{command}: serial I/O failed: {source}")]
    Io {
        command: String,
        source: std::io::Error,
    },
    /// A value could not be encoded as a GCS command (NaN, an empty list, ...).
    #[error("cannot encode the command: {0}")]
    Encode(#[from] CommandError),
    /// `*IDN?` names another model than a C-867.
    #[error(
        "the box at {port} is a {model} ({identification}), not a C-867; this driver knows only the C-867"
    )]
    NotAC867 {
        port: String,
        model: String,
        identification: String,
    },
    /// The port answered like an slcan (USB-CAN) adapter: it ignored `ERR?` but answered an
    /// slcan version query.
    #[error(
        "{port} answers like an slcan adapter (USB-CAN), not a C-867: it did not answer ERR? but \
         replied {reply:?} to an slcan version query; are --port and --can swapped?"
    )]
    SlcanAdapterNotBox { port: String, reply: Snippet },
    /// `CSV?` answered a GCS syntax other than 2.x.
    #[error("the box speaks GCS {version}, this driver speaks GCS 2.0")]
    UnsupportedSyntax { version: String },
    /// `SAI?` listed no axis.
    #[error("SAI?: the box reports no axis; is a stage connected?")]
    NoAxis,
    /// `#7` kept answering busy.
    #[error(
        "#7: the box was still busy after {waited_ms} ms (a reference move that does not end?)"
    )]
    NotReady { waited_ms: u64 },
    /// `ONT?` did not report on target in time.
    #[error("ONT?: axis {axis} not on target after {waited_ms} ms (at {position_mm} mm)")]
    NotOnTarget {
        axis: String,
        waited_ms: u64,
        position_mm: f64,
    },
    /// The run link's threads could not be started or did not stop.
    #[error("run link: {0}")]
    RunLink(#[from] RunLinkError),
    /// A cycle rate the link cannot carry, refused by the link budget.
    #[error("{message}")]
    RateTooHigh {
        rate_hz: f64,
        ceiling_hz: f64,
        message: String,
    },
}

fn partial_text(partial: &Snippet) -> String {
    if partial.is_empty() {
        String::new()
    } else {
        format!(" (got only {partial:?})")
    }
}

impl DriverError {
    /// The GCS error code, if the box reported one.
    pub fn box_code(&self) -> Option<i32> {
        match self {
            DriverError::Box { code, .. } => Some(*code),
            _ => None,
        }
    }

    /// True when the line is gone (the caller cannot recover by retrying).
    pub fn is_closed(&self) -> bool {
        matches!(self, DriverError::Closed { .. })
    }
}

/// Why the run link could not start or stop.
#[derive(Debug, thiserror::Error)]
pub enum RunLinkError {
    /// A duplicate of the line for one of its threads could not be made.
    #[error("cannot duplicate the line for the {thread}: {source}")]
    Duplicate {
        /// `writer` or `reader`.
        thread: &'static str,
        /// The error.
        source: std::io::Error,
    },
    /// One of its threads could not be started.
    #[error("cannot start the {thread} thread: {source}")]
    Spawn {
        /// `writer` or `reader`.
        thread: &'static str,
        /// The error.
        source: std::io::Error,
    },
    /// [`RunLink::finish`](super::RunLink::finish) was called twice.
    #[error("finished twice")]
    FinishedTwice,
    /// A thread panicked.
    #[error("the {threads} thread panicked")]
    Panicked {
        /// `writer`, `reader` or `writer and reader`.
        threads: &'static str,
    },
}
