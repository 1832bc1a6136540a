//! The two error enums of the GCS side: [`CommandError`] (a command line, either direction) and
//! [`AnswerError`] (an answer, either direction).

use super::Axis;
use super::error_code;
use crate::Snippet;

/// A command could not be encoded (host side) or parsed (box side).
///
/// On the box side every variant maps to the error code a box would set
/// ([`gcs_error_code`](Self::gcs_error_code)), so the mock can answer a later `ERR?` truthfully.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// The line is empty.
    #[error("empty command line")]
    Empty,
    /// The mnemonic is not one this crate (or a C-867) knows.
    #[error("unknown command {text}")]
    UnknownCommand { text: Snippet },
    /// An argument has the wrong form (not an integer, not 0/1, not a parameter id).
    #[error("{command}: parameter syntax error in {text}")]
    ParameterSyntax {
        command: &'static str,
        text: Snippet,
    },
    /// An argument that must be a real number is not one (or overflows to infinity).
    #[error("{command}: invalid real number {text}")]
    InvalidNumber {
        command: &'static str,
        text: Snippet,
    },
    /// An axis identifier is not 1..=8 bytes of `[A-Za-z0-9_-]`.
    #[error("invalid axis identifier {text}")]
    InvalidAxis { text: Snippet },
    /// The command got a number of arguments its syntax does not allow.
    #[error("{command}: wrong number of parameters ({got})")]
    WrongParameterCount { command: &'static str, got: usize },
    /// The command needs arguments and got none.
    #[error("{command}: missing parameter")]
    MissingParameter { command: &'static str },
    /// An argument is well formed but outside its range (a flag not 0/1, an integer overflow).
    #[error("{command}: parameter out of range: {text}")]
    ParameterOutOfRange {
        command: &'static str,
        text: Snippet,
    },
    /// More axis/value items than [`MAX_AXES`](super::MAX_AXES) in one command.
    #[error("{command}: {got} items, at most {max} supported")]
    TooManyItems {
        command: &'static str,
        got: usize,
        max: usize,
    },
    /// The line is longer than [`MAX_COMMAND_LINE`](super::MAX_COMMAND_LINE).
    #[error("command line of {len} bytes, at most {max} allowed")]
    CommandTooLong { len: usize, max: usize },
    /// The command splitter's buffer overflowed: a line longer than `max` bytes arrived.
    #[error("received command longer than {max} bytes")]
    ReceiveBufferOverflow { max: usize },
    /// A real argument to encode is NaN or infinite.
    #[error("{command}: {value} is not a finite number")]
    NotFinite { command: &'static str, value: f64 },
    /// A text argument to encode is empty, too long, or not printable ASCII without spaces.
    #[error("invalid text argument {text}")]
    InvalidToken { text: Snippet },
}

impl CommandError {
    /// The GCS error code a box sets for this failure (see `gcs-error-codes.tsv`).
    pub fn gcs_error_code(&self) -> i32 {
        match self {
            Self::Empty | Self::UnknownCommand { .. } => error_code::UNKNOWN_COMMAND,
            Self::ParameterSyntax { .. } | Self::InvalidToken { .. } => error_code::PARAM_SYNTAX,
            Self::InvalidNumber { .. } | Self::NotFinite { .. } => error_code::INVALID_REAL_NR,
            Self::InvalidAxis { .. } => error_code::INVALID_AXIS_IDENTIFIER,
            Self::WrongParameterCount { .. } | Self::TooManyItems { .. } => error_code::PARAM_NR,
            Self::MissingParameter { .. } => error_code::MISSING_PARAM,
            Self::ParameterOutOfRange { .. } => error_code::PARAM_OUT_OF_RANGE,
            Self::CommandTooLong { .. } => error_code::COMMAND_TOO_LONG,
            Self::ReceiveBufferOverflow { .. } => error_code::RECEIVING_BUFFER_OVERFLOW,
        }
    }
}

/// An answer could not be assembled or parsed (host side), or encoded (box side).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum AnswerError {
    /// The answer has no text (a bare LF).
    #[error("empty answer")]
    Empty,
    /// A line does not have the expected form.
    #[error("expected {expected}, got {text}")]
    Malformed {
        expected: &'static str,
        text: Snippet,
    },
    /// An axis identifier in the answer is not a valid identifier.
    #[error("invalid axis identifier {text} in answer")]
    InvalidAxis { text: Snippet },
    /// A line answers for another axis than the one requested at its position.
    #[error("answer for axis {got}, expected axis {expected}")]
    WrongAxis { expected: Axis, got: Axis },
    /// A parameter line answers for another parameter than the one requested.
    #[error("answer for parameter 0x{got:X}, expected 0x{expected:X}")]
    WrongParameter { expected: u32, got: u32 },
    /// The answer has another number of lines than axes (or parameters) were asked for.
    #[error("{got} answer lines, expected {expected}")]
    LineCount { expected: usize, got: usize },
    /// More lines than [`MAX_AXES`](super::MAX_AXES) in a per-axis answer.
    #[error("more than {max} lines in a per-axis answer")]
    TooManyLines { max: usize },
    /// A value is not a number of the expected kind.
    #[error("invalid number {text} in answer")]
    InvalidNumber { text: Snippet },
    /// `*IDN?` answered fewer than four comma-separated fields.
    #[error("identification has {got} fields, expected 4: {text}")]
    IdnFields { got: usize, text: Snippet },
    /// The assembler's buffer overflowed: an answer longer than `max` bytes arrived.
    #[error("answer longer than {max} bytes")]
    TooLong { max: usize },
    /// A real value to encode is NaN or infinite.
    #[error("{value} is not a finite number")]
    NotFinite { value: f64 },
    /// A text to encode has a character cp1252 cannot represent.
    #[error("character {ch:?} has no cp1252 encoding")]
    NotCp1252 { ch: char },
    /// A text to encode would break the framing (an LF inside, a trailing space, empty).
    #[error("text {text} cannot be sent in an answer: {reason}")]
    InvalidText { text: Snippet, reason: &'static str },
}

impl AnswerError {
    /// The host-side GCS code PI's library uses for this failure: `-1004` unexpected response.
    pub fn gcs_error_code(&self) -> i32 {
        error_code::UNEXPECTED_RESPONSE
    }
}
