//! PI GCS 2.0 as a C-867 speaks it over serial: commands, answers, framing, error codes.
//!
//! | direction | host (driver) | box (mock) |
//! |---|---|---|
//! | command | [`Command::encode`], [`encode_smo`] | [`CommandSplitter`] → [`Command::parse`] |
//! | answer | [`AnswerAssembler`] → [`answer`] parsers | [`reply`] encoders |
//! | drive value | [`drive::smo_from_volts`] | [`drive::volts_from_smo`] |
//!
//! Framing facts (see `docs/reference/gcs-c867.md`): LF ends a command, never CR; the
//! single-byte commands have no LF; multi-line answers continue with SPACE LF; text is cp1252.

pub mod answer;
mod answer_assembler;
mod axis;
mod command;
mod command_parse;
mod command_splitter;
pub mod data_recorder;
pub mod drive;
mod error;
pub mod error_code;
pub mod help;
mod idn;
pub mod message_end;
pub mod number;
pub mod reply;
mod status;
pub mod text;
mod token;

pub use answer_assembler::{AnswerAssembler, DEFAULT_ANSWER_CAPACITY};
pub use axis::{Axes, Axis, MAX_AXES, MAX_AXIS_LEN, PerAxis};
pub use command::{
    Command, CommandLevel, IdFlags, Ids, InterfaceSetting, MAX_COMMAND_LINE, ParamIds,
    ParamSetting, ParamValue, SMO_LINE_CAPACITY, SaveParameters, SingleByte, StoreInterface,
    StoreParameters, TriggerSetting, encode_smo,
};
pub use command_splitter::{CommandSplitter, Received};
pub use data_recorder::{
    DataRecorderConfig, GcsArray, RecorderHelp, RecorderRead, RecorderTrigger,
};
pub use error::{AnswerError, CommandError};
pub use error_code::{ErrorInfo, lookup};
pub use help::{HelpEntry, ParameterHelp};
pub use idn::{Idn, MOCK_FIRMWARE_PREFIX, MockClock, SyntaxVersion};
pub use status::{MotionMask, Readiness, Status};
pub use token::{MAX_TOKEN_LEN, Token};
