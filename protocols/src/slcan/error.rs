//! Errors of the slcan codec.

use crate::Snippet;

/// An slcan line could not be decoded, or a frame or command could not be encoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SlcanError {
    /// The line is empty where a frame was expected.
    #[error("empty line, expected a frame")]
    Empty,
    /// The line does not start with `t`, `T`, `r` or `R`.
    #[error("not a frame line: {text}")]
    NotAFrame { text: Snippet },
    /// A CAN FD line (`d`, `D`, `b`, `B`); this project uses classic CAN only.
    #[error("CAN FD frame lines are not supported: {text}")]
    FdUnsupported { text: Snippet },
    /// A byte where a hex digit belongs is not one.
    #[error("invalid hex digit in {text}")]
    InvalidHex { text: Snippet },
    /// The id does not fit its width (11 bits for `t`/`r`, 29 bits for `T`/`R`).
    #[error("id 0x{id:X} out of range for a{} id", if *.extended { "n extended" } else { " standard" })]
    IdOutOfRange { id: u32, extended: bool },
    /// The DLC digit is above 8.
    #[error("DLC {dlc} above 8")]
    DlcOutOfRange { dlc: usize },
    /// The line's length does not match its DLC (with or without a 4-digit timestamp).
    #[error("line of {len} bytes does not match its DLC: {text}")]
    BadLength { len: usize, text: Snippet },
    /// A timestamp above 0xEA5F (59999 ms, they wrap each minute).
    #[error("timestamp 0x{value:04X} above 0xEA5F")]
    TimestampOutOfRange { value: u16 },
    /// A line longer than the splitter holds arrived; it was dropped.
    #[error("line longer than {max} bytes")]
    LineTooLong { max: usize },
    /// A host line that is no slcan command.
    #[error("unknown slcan command {text}")]
    UnknownCommand { text: Snippet },
    /// `S` with a digit other than 0..=8.
    #[error("unknown bit rate code in {text}")]
    UnknownBitrate { text: Snippet },
    /// An adapter line that is no slcan reply.
    #[error("unexpected slcan reply {text}")]
    UnexpectedReply { text: Snippet },
    /// A version or serial field has the wrong characters.
    #[error("malformed field in {text}")]
    Malformed { text: Snippet },
}
