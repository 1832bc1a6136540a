//! Typed GCS 2.0 commands: encoded by the driver, parsed by the emulated box.
//!
//! Encoding writes exactly what a C-867 expects: the mnemonic, one space between arguments, no
//! trailing space, a single LF (never CR); the single-byte commands (`#4`, `#5`, `#7`, `#8`,
//! `#24`) are one control byte with nothing after it. Reals are written by
//! [`format_real`](super::number::format_real) (shortest round trip, `1e-05` for tiny values).
//!
//! Parsing accepts what a box accepts: reals in exponent form, parameter ids in decimal or hex,
//! runs of spaces between arguments, an optional daisy-chain address in front (`2 POS?`).
//! Mnemonics are matched case-sensitively (upper case, as PI documents and PI's library sends
//! them); whether a real C-867 also takes `pos?` is not known. Every failure is a
//! [`CommandError`] that knows the GCS error code a box would set.

use super::axis::{Axes, Axis, MAX_AXES, PerAxis};
use super::number::{IntError, format_real, is_real_syntax, parse_int, parse_param_id, parse_real};
use super::{CommandError, Token};
use crate::Snippet;
use crate::bytes::{decimal_digits, push_decimal_i64, push_hex_u64};
use arrayvec::ArrayVec;

/// Longest command line (without its LF) the encoder writes and the parser and splitter accept.
///
/// The C-867's input buffer size is not documented where we looked; 255 is far above any line
/// this project sends (`SMO 1 -32766` is 12) and a guess at what the box holds.
pub const MAX_COMMAND_LINE: usize = 255;

/// Capacity of the buffer [`encode_smo`] writes into; the longest SMO line is 25 bytes.
pub const SMO_LINE_CAPACITY: usize = 32;

/// Most whitespace-separated arguments one command line may carry (three per `SPA` item).
const MAX_ARGS: usize = 3 * MAX_AXES;

/// The single-byte commands: one control byte, sent alone, no LF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum SingleByte {
    /// `#4` (0x04): request the status register; answers e.g. `0x9000`.
    StatusRegister = 0x04,
    /// `#5` (0x05): request the motion mask; answers a hex mask, `0` when nothing moves.
    MotionStatus = 0x05,
    /// `#7` (0x07): request readiness; answers the byte 0xB1 (ready) or 0xB0 (busy) and LF.
    Ready = 0x07,
    /// `#8` (0x08): is a macro running; answers an integer.
    MacroRunning = 0x08,
    /// `#24` (0x18): stop all axes at once (emergency stop); no answer, sets error 10.
    StopAll = 0x18,
}

impl SingleByte {
    /// All single-byte commands.
    pub const ALL: [SingleByte; 5] = [
        SingleByte::StatusRegister,
        SingleByte::MotionStatus,
        SingleByte::Ready,
        SingleByte::MacroRunning,
        SingleByte::StopAll,
    ];

    /// The byte on the wire.
    pub const fn byte(self) -> u8 {
        self as u8
    }

    /// The single-byte command `b` is, if any. 0x09 and 0x0B, single-byte commands on some
    /// other PI boxes, are not recognised: a C-867 is not known to have them.
    pub const fn from_byte(b: u8) -> Option<SingleByte> {
        match b {
            0x04 => Some(SingleByte::StatusRegister),
            0x05 => Some(SingleByte::MotionStatus),
            0x07 => Some(SingleByte::Ready),
            0x08 => Some(SingleByte::MacroRunning),
            0x18 => Some(SingleByte::StopAll),
            _ => None,
        }
    }

    /// PI's name for it: `#4`, `#5`, `#7`, `#8`, `#24`.
    pub const fn name(self) -> &'static str {
        match self {
            SingleByte::StatusRegister => "#4",
            SingleByte::MotionStatus => "#5",
            SingleByte::Ready => "#7",
            SingleByte::MacroRunning => "#8",
            SingleByte::StopAll => "#24",
        }
    }
}

/// A parameter value for `SPA`: an integer (written in decimal), a real, or a text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamValue {
    /// An integer, e.g. parameter 0x9 (maximum motor output) `32767`.
    Int(i64),
    /// A real number.
    Real(f64),
    /// A text value (stage names and the like).
    Text(Token),
}

/// One `axis param value` item of `SPA`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamSetting {
    /// The axis.
    pub axis: Axis,
    /// The parameter id (`0x9` is the maximum motor output).
    pub param: u32,
    /// The new value.
    pub value: ParamValue,
}

/// `DRC table source option`: what a data recorder table records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecorderConfig {
    /// Record table id (1-based).
    pub table: u32,
    /// The record source, an axis.
    pub source: Axis,
    /// The record option (what of the source is recorded, e.g. 2 = actual position).
    pub option: u32,
}

/// `DRT table source value`: what starts the recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecorderTrigger {
    /// Record table id (0 = all tables).
    pub table: u32,
    /// Trigger source id (0 = default: the next motion command).
    pub source: u32,
    /// Value whose meaning depends on the trigger source (often a dummy 0).
    pub value: i64,
}

/// `DRR? [start [count [table…]]]`: read recorded data.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecorderRead {
    /// First point to read (1-based); `None` reads everything.
    pub start: Option<u32>,
    /// Number of points; only sent with `start`.
    pub count: Option<u32>,
    /// Tables to read; empty = all. Only sent with `count`.
    pub tables: ArrayVec<u32, MAX_AXES>,
}

/// A GCS 2.0 command as a C-867 understands it.
///
/// Variants are named after the mnemonic (`Mov` is `MOV`, `PosQuery` is `POS?`). An empty
/// [`Axes`] list in a query means "all axes" (`POS?`).
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// A single-byte command (`#4`, `#5`, `#7`, `#8`, `#24`).
    Single(SingleByte),
    /// `*IDN?` identification.
    Idn,
    /// `CSV?` GCS syntax version.
    Csv,
    /// `SAI?` (connected axes) or `SAI? ALL` (all axes).
    Sai { all: bool },
    /// `CST axis name …` set stage type.
    Cst(PerAxis<Token>),
    /// `CST? [axes]` stage type.
    CstQuery(Axes),
    /// `HLP?` list of commands.
    Hlp,
    /// `HPA?` list of parameters.
    Hpa,
    /// `SVO axis 0|1 …` servo off/on.
    Svo(PerAxis<bool>),
    /// `SVO? [axes]`.
    SvoQuery(Axes),
    /// `FRF [axes]` reference move to the reference switch.
    Frf(Axes),
    /// `FNL [axes]` reference move to the negative limit.
    Fnl(Axes),
    /// `FPL [axes]` reference move to the positive limit.
    Fpl(Axes),
    /// `FRF? [axes]` is the axis referenced.
    FrfQuery(Axes),
    /// `RON axis 0|1 …` reference mode.
    Ron(PerAxis<bool>),
    /// `RON? [axes]`.
    RonQuery(Axes),
    /// `POS axis value …` set the current position (only with `RON 0`).
    Pos(PerAxis<f64>),
    /// `MOV axis target …` absolute move with the box's own servo.
    Mov(PerAxis<f64>),
    /// `MVR axis distance …` relative move.
    Mvr(PerAxis<f64>),
    /// `MOV? [axes]` commanded target.
    MovQuery(Axes),
    /// `POS? [axes]` current position.
    PosQuery(Axes),
    /// `ONT? [axes]` on target.
    OntQuery(Axes),
    /// `TMN? [axes]` soft travel minimum.
    TmnQuery(Axes),
    /// `TMX? [axes]` soft travel maximum.
    TmxQuery(Axes),
    /// `VEL axis value …` velocity.
    Vel(PerAxis<f64>),
    /// `VEL? [axes]`.
    VelQuery(Axes),
    /// `ACC axis value …` acceleration.
    Acc(PerAxis<f64>),
    /// `ACC? [axes]`.
    AccQuery(Axes),
    /// `DEC axis value …` deceleration.
    Dec(PerAxis<f64>),
    /// `DEC? [axes]`.
    DecQuery(Axes),
    /// `SPA axis param value …` set parameters (volatile memory).
    Spa(ArrayVec<ParamSetting, MAX_AXES>),
    /// `SPA? [axis param …]` parameters; empty = all.
    SpaQuery(ArrayVec<(Axis, u32), MAX_AXES>),
    /// `SMO axis value …` open-loop motor output, an integer (±32766 ≈ ±10 V).
    Smo(PerAxis<i32>),
    /// `SMO? [axes]`.
    SmoQuery(Axes),
    /// `STP` stop all axes (sets error 10).
    Stp,
    /// `HLT [axes]` halt smoothly (sets error 10).
    Hlt(Axes),
    /// `ERR?` read and clear the error register.
    Err,
    /// `RBT` reboot (no answer).
    Rbt,
    /// `DRC table source option` configure a data recorder table.
    Drc(RecorderConfig),
    /// `DRT table source value` data recorder trigger.
    Drt(RecorderTrigger),
    /// `RTR rate` record table rate in servo cycles.
    Rtr(u32),
    /// `RTR?`.
    RtrQuery,
    /// `DRR? [start [count [tables]]]` read recorded data (a GCS array answer).
    DrrQuery(RecorderRead),
}

impl Command {
    /// The mnemonic (`MOV`, `POS?`, `#24` for the single-byte stop).
    pub fn mnemonic(&self) -> &'static str {
        match self {
            Command::Single(b) => b.name(),
            Command::Idn => "*IDN?",
            Command::Csv => "CSV?",
            Command::Sai { .. } => "SAI?",
            Command::Cst(_) => "CST",
            Command::CstQuery(_) => "CST?",
            Command::Hlp => "HLP?",
            Command::Hpa => "HPA?",
            Command::Svo(_) => "SVO",
            Command::SvoQuery(_) => "SVO?",
            Command::Frf(_) => "FRF",
            Command::Fnl(_) => "FNL",
            Command::Fpl(_) => "FPL",
            Command::FrfQuery(_) => "FRF?",
            Command::Ron(_) => "RON",
            Command::RonQuery(_) => "RON?",
            Command::Pos(_) => "POS",
            Command::Mov(_) => "MOV",
            Command::Mvr(_) => "MVR",
            Command::MovQuery(_) => "MOV?",
            Command::PosQuery(_) => "POS?",
            Command::OntQuery(_) => "ONT?",
            Command::TmnQuery(_) => "TMN?",
            Command::TmxQuery(_) => "TMX?",
            Command::Vel(_) => "VEL",
            Command::VelQuery(_) => "VEL?",
            Command::Acc(_) => "ACC",
            Command::AccQuery(_) => "ACC?",
            Command::Dec(_) => "DEC",
            Command::DecQuery(_) => "DEC?",
            Command::Spa(_) => "SPA",
            Command::SpaQuery(_) => "SPA?",
            Command::Smo(_) => "SMO",
            Command::SmoQuery(_) => "SMO?",
            Command::Stp => "STP",
            Command::Hlt(_) => "HLT",
            Command::Err => "ERR?",
            Command::Rbt => "RBT",
            Command::Drc(_) => "DRC",
            Command::Drt(_) => "DRT",
            Command::Rtr(_) => "RTR",
            Command::RtrQuery => "RTR?",
            Command::DrrQuery(_) => "DRR?",
        }
    }

    /// True when a box answers this command (when it succeeds): every query and the
    /// single-byte commands except `#24`.
    pub fn expects_answer(&self) -> bool {
        match self {
            Command::Single(b) => *b != SingleByte::StopAll,
            _ => self.mnemonic().ends_with('?'),
        }
    }

    /// Appends the command's bytes to `out` (line + LF, or the single byte). On error nothing
    /// is appended. Allocates only if `out` must grow.
    pub fn encode(&self, out: &mut Vec<u8>) -> Result<(), CommandError> {
        self.encode_inner(None, out)
    }

    /// As [`encode`](Self::encode), with a daisy-chain address in front (`2 POS? 1`).
    /// Single-byte commands carry no address and are written alone.
    pub fn encode_addressed(&self, address: u8, out: &mut Vec<u8>) -> Result<(), CommandError> {
        self.encode_inner(Some(address), out)
    }

    /// The command's bytes in a new vector.
    pub fn to_bytes(&self) -> Result<Vec<u8>, CommandError> {
        let mut out = Vec::with_capacity(32);
        self.encode(&mut out)?;
        Ok(out)
    }

    fn encode_inner(&self, address: Option<u8>, out: &mut Vec<u8>) -> Result<(), CommandError> {
        if let Command::Single(b) = self {
            out.push(b.byte());
            return Ok(());
        }
        let start = out.len();
        let result = self.encode_line(address, out).and_then(|()| {
            let len = out.len() - start;
            if len > MAX_COMMAND_LINE {
                Err(CommandError::CommandTooLong {
                    len,
                    max: MAX_COMMAND_LINE,
                })
            } else {
                out.push(b'\n');
                Ok(())
            }
        });
        if result.is_err() {
            out.truncate(start);
        }
        result
    }

    fn encode_line(&self, address: Option<u8>, out: &mut Vec<u8>) -> Result<(), CommandError> {
        if let Some(address) = address {
            push_decimal_i64(out, i64::from(address));
            out.push(b' ');
        }
        let command = self.mnemonic();
        out.extend_from_slice(command.as_bytes());
        let mut w = ArgWriter { out, command };
        match self {
            Command::Single(_) => {}
            Command::Idn
            | Command::Csv
            | Command::Hlp
            | Command::Hpa
            | Command::Stp
            | Command::Err
            | Command::Rbt
            | Command::RtrQuery => {}
            Command::Sai { all } => {
                if *all {
                    w.arg(b"ALL");
                }
            }
            Command::CstQuery(axes)
            | Command::SvoQuery(axes)
            | Command::Frf(axes)
            | Command::Fnl(axes)
            | Command::Fpl(axes)
            | Command::FrfQuery(axes)
            | Command::RonQuery(axes)
            | Command::MovQuery(axes)
            | Command::PosQuery(axes)
            | Command::OntQuery(axes)
            | Command::TmnQuery(axes)
            | Command::TmxQuery(axes)
            | Command::VelQuery(axes)
            | Command::AccQuery(axes)
            | Command::DecQuery(axes)
            | Command::SmoQuery(axes)
            | Command::Hlt(axes) => {
                for axis in axes {
                    w.arg(axis.as_bytes());
                }
            }
            Command::Cst(items) => {
                w.require(items.len())?;
                for (axis, name) in items {
                    w.arg(axis.as_bytes());
                    w.arg(name.as_str().as_bytes());
                }
            }
            Command::Svo(items) | Command::Ron(items) => {
                w.require(items.len())?;
                for (axis, on) in items {
                    w.arg(axis.as_bytes());
                    w.arg(if *on { b"1" } else { b"0" });
                }
            }
            Command::Pos(items)
            | Command::Mov(items)
            | Command::Mvr(items)
            | Command::Vel(items)
            | Command::Acc(items)
            | Command::Dec(items) => {
                w.require(items.len())?;
                for (axis, value) in items {
                    w.arg(axis.as_bytes());
                    w.real(*value)?;
                }
            }
            Command::Smo(items) => {
                w.require(items.len())?;
                for (axis, value) in items {
                    w.arg(axis.as_bytes());
                    w.int(i64::from(*value));
                }
            }
            Command::Spa(items) => {
                w.require(items.len())?;
                for item in items {
                    w.arg(item.axis.as_bytes());
                    w.param_id(item.param);
                    match item.value {
                        ParamValue::Int(v) => w.int(v),
                        ParamValue::Real(v) => w.real(v)?,
                        ParamValue::Text(t) => w.arg(t.as_str().as_bytes()),
                    }
                }
            }
            Command::SpaQuery(items) => {
                for (axis, param) in items {
                    w.arg(axis.as_bytes());
                    w.param_id(*param);
                }
            }
            Command::Drc(c) => {
                w.int(i64::from(c.table));
                w.arg(c.source.as_bytes());
                w.int(i64::from(c.option));
            }
            Command::Drt(t) => {
                w.int(i64::from(t.table));
                w.int(i64::from(t.source));
                w.int(t.value);
            }
            Command::Rtr(rate) => w.int(i64::from(*rate)),
            Command::DrrQuery(r) => {
                match (r.start, r.count, r.tables.is_empty()) {
                    (None, None, true) | (Some(_), None, true) | (Some(_), Some(_), _) => {}
                    _ => return Err(CommandError::MissingParameter { command }),
                }
                if let Some(start) = r.start {
                    w.int(i64::from(start));
                }
                if let Some(count) = r.count {
                    w.int(i64::from(count));
                }
                for table in &r.tables {
                    w.int(i64::from(*table));
                }
            }
        }
        Ok(())
    }

    /// Parses one command line (without its LF; one trailing LF is tolerated), as a box does.
    /// A daisy-chain address in front is accepted and dropped; see
    /// [`parse_addressed`](Self::parse_addressed) to keep it. A line that is exactly one
    /// single-byte command byte parses to [`Command::Single`].
    pub fn parse(line: &[u8]) -> Result<Command, CommandError> {
        Self::parse_addressed(line).map(|(_, command)| command)
    }

    /// Parses one command line and returns the daisy-chain address it carried, if any.
    pub fn parse_addressed(line: &[u8]) -> Result<(Option<u8>, Command), CommandError> {
        let line = line.strip_suffix(b"\n").unwrap_or(line);
        if line.len() > MAX_COMMAND_LINE {
            return Err(CommandError::CommandTooLong {
                len: line.len(),
                max: MAX_COMMAND_LINE,
            });
        }
        if let [b] = line
            && let Some(single) = SingleByte::from_byte(*b)
        {
            return Ok((None, Command::Single(single)));
        }
        let mut tokens = Tokens { rest: line };
        let mut first = tokens.next().ok_or(CommandError::Empty)?;
        let mut address = None;
        if first.iter().all(u8::is_ascii_digit) {
            let value = parse_int(first).ok().and_then(|v| u8::try_from(v).ok());
            address = Some(value.ok_or(CommandError::ParameterOutOfRange {
                command: "address",
                text: Snippet::new(first),
            })?);
            first = tokens.next().ok_or(CommandError::UnknownCommand {
                text: Snippet::new(line),
            })?;
        }
        let mut args: ArrayVec<&[u8], MAX_ARGS> = ArrayVec::new();
        let mut count = 0;
        for token in tokens {
            count += 1;
            let _ = args.try_push(token);
        }
        let command = parse_command(first, &args, count)?;
        Ok((address, command))
    }
}

impl From<SingleByte> for Command {
    fn from(b: SingleByte) -> Self {
        Command::Single(b)
    }
}

/// Writes `SMO axis value` + LF into `buf` and returns the line: the 1 kHz drive write, with no
/// allocation, no formatting machinery and no failure (every axis and `i32` fits).
///
/// ```
/// use pum_protocols::gcs::{Axis, SMO_LINE_CAPACITY, encode_smo};
/// let mut buf = [0u8; SMO_LINE_CAPACITY];
/// assert_eq!(encode_smo(Axis::ONE, -32766, &mut buf), b"SMO 1 -32766\n");
/// ```
pub fn encode_smo(axis: Axis, value: i32, buf: &mut [u8; SMO_LINE_CAPACITY]) -> &[u8] {
    buf[..4].copy_from_slice(b"SMO ");
    let name = axis.as_bytes();
    let mut n = 4 + name.len();
    buf[4..n].copy_from_slice(name);
    buf[n] = b' ';
    n += 1;
    if value < 0 {
        buf[n] = b'-';
        n += 1;
    }
    let mut digits = [0u8; 20];
    let digits = decimal_digits(u64::from(value.unsigned_abs()), &mut digits);
    buf[n..n + digits.len()].copy_from_slice(digits);
    n += digits.len();
    buf[n] = b'\n';
    &buf[..=n]
}

struct ArgWriter<'a> {
    out: &'a mut Vec<u8>,
    command: &'static str,
}

impl ArgWriter<'_> {
    fn arg(&mut self, bytes: &[u8]) {
        self.out.push(b' ');
        self.out.extend_from_slice(bytes);
    }

    fn int(&mut self, value: i64) {
        self.out.push(b' ');
        push_decimal_i64(self.out, value);
    }

    fn real(&mut self, value: f64) -> Result<(), CommandError> {
        let mut buf = [0; super::number::REAL_MAX_LEN];
        let text = format_real(value, &mut buf).ok_or(CommandError::NotFinite {
            command: self.command,
            value,
        })?;
        self.arg(text.as_bytes());
        Ok(())
    }

    fn param_id(&mut self, id: u32) {
        self.out.extend_from_slice(b" 0x");
        push_hex_u64(self.out, u64::from(id));
    }

    fn require(&self, items: usize) -> Result<(), CommandError> {
        if items == 0 {
            Err(CommandError::MissingParameter {
                command: self.command,
            })
        } else {
            Ok(())
        }
    }
}

/// Space-separated tokens of a line; runs of spaces count as one separator.
struct Tokens<'a> {
    rest: &'a [u8],
}

impl<'a> Iterator for Tokens<'a> {
    type Item = &'a [u8];

    fn next(&mut self) -> Option<&'a [u8]> {
        let start = self.rest.iter().position(|&b| b != b' ')?;
        let rest = &self.rest[start..];
        let end = rest.iter().position(|&b| b == b' ').unwrap_or(rest.len());
        self.rest = &rest[end..];
        Some(&rest[..end])
    }
}

fn parse_command(mnemonic: &[u8], args: &[&[u8]], count: usize) -> Result<Command, CommandError> {
    let p = |command: &'static str| Args {
        command,
        args,
        count,
    };
    Ok(match mnemonic {
        b"*IDN?" => p("*IDN?").none(Command::Idn)?,
        b"CSV?" => p("CSV?").none(Command::Csv)?,
        b"HLP?" => p("HLP?").none(Command::Hlp)?,
        b"HPA?" => p("HPA?").none(Command::Hpa)?,
        b"STP" => p("STP").none(Command::Stp)?,
        b"ERR?" => p("ERR?").none(Command::Err)?,
        b"RBT" => p("RBT").none(Command::Rbt)?,
        b"RTR?" => p("RTR?").none(Command::RtrQuery)?,
        b"SAI?" => p("SAI?").sai()?,
        b"CST" => Command::Cst(p("CST").per_axis(token)?),
        b"CST?" => Command::CstQuery(p("CST?").axes()?),
        b"SVO" => Command::Svo(p("SVO").per_axis(flag)?),
        b"SVO?" => Command::SvoQuery(p("SVO?").axes()?),
        b"FRF" => Command::Frf(p("FRF").axes()?),
        b"FNL" => Command::Fnl(p("FNL").axes()?),
        b"FPL" => Command::Fpl(p("FPL").axes()?),
        b"FRF?" => Command::FrfQuery(p("FRF?").axes()?),
        b"RON" => Command::Ron(p("RON").per_axis(flag)?),
        b"RON?" => Command::RonQuery(p("RON?").axes()?),
        b"POS" => Command::Pos(p("POS").per_axis(real)?),
        b"MOV" => Command::Mov(p("MOV").per_axis(real)?),
        b"MVR" => Command::Mvr(p("MVR").per_axis(real)?),
        b"MOV?" => Command::MovQuery(p("MOV?").axes()?),
        b"POS?" => Command::PosQuery(p("POS?").axes()?),
        b"ONT?" => Command::OntQuery(p("ONT?").axes()?),
        b"TMN?" => Command::TmnQuery(p("TMN?").axes()?),
        b"TMX?" => Command::TmxQuery(p("TMX?").axes()?),
        b"VEL" => Command::Vel(p("VEL").per_axis(real)?),
        b"VEL?" => Command::VelQuery(p("VEL?").axes()?),
        b"ACC" => Command::Acc(p("ACC").per_axis(real)?),
        b"ACC?" => Command::AccQuery(p("ACC?").axes()?),
        b"DEC" => Command::Dec(p("DEC").per_axis(real)?),
        b"DEC?" => Command::DecQuery(p("DEC?").axes()?),
        b"SPA" => Command::Spa(p("SPA").spa()?),
        b"SPA?" => Command::SpaQuery(p("SPA?").spa_query()?),
        b"SMO" => Command::Smo(p("SMO").per_axis(int32)?),
        b"SMO?" => Command::SmoQuery(p("SMO?").axes()?),
        b"HLT" => Command::Hlt(p("HLT").axes()?),
        b"DRC" => Command::Drc(p("DRC").drc()?),
        b"DRT" => Command::Drt(p("DRT").drt()?),
        b"RTR" => Command::Rtr(p("RTR").rtr()?),
        b"DRR?" => Command::DrrQuery(p("DRR?").drr()?),
        _ => {
            return Err(CommandError::UnknownCommand {
                text: Snippet::new(mnemonic),
            });
        }
    })
}

/// The arguments of one command line, checked against its syntax.
struct Args<'a, 'b> {
    command: &'static str,
    args: &'b [&'a [u8]],
    /// All arguments on the line; more than `args` holds when the line had too many.
    count: usize,
}

type ValueParser<T> = fn(&'static str, &[u8]) -> Result<T, CommandError>;

impl Args<'_, '_> {
    fn wrong_count(&self) -> CommandError {
        CommandError::WrongParameterCount {
            command: self.command,
            got: self.count,
        }
    }

    fn too_many(&self, got: usize) -> CommandError {
        CommandError::TooManyItems {
            command: self.command,
            got,
            max: MAX_AXES,
        }
    }

    fn missing(&self) -> CommandError {
        CommandError::MissingParameter {
            command: self.command,
        }
    }

    fn none(&self, command: Command) -> Result<Command, CommandError> {
        if self.count == 0 {
            Ok(command)
        } else {
            Err(self.wrong_count())
        }
    }

    fn sai(&self) -> Result<Command, CommandError> {
        match self.args {
            [] => Ok(Command::Sai { all: false }),
            [b"ALL"] if self.count == 1 => Ok(Command::Sai { all: true }),
            [other] if self.count == 1 => Err(CommandError::ParameterSyntax {
                command: self.command,
                text: Snippet::new(other),
            }),
            _ => Err(self.wrong_count()),
        }
    }

    fn axes(&self) -> Result<Axes, CommandError> {
        if self.count > MAX_AXES {
            return Err(self.too_many(self.count));
        }
        self.args.iter().map(|t| axis(t)).collect()
    }

    fn per_axis<T>(&self, value: ValueParser<T>) -> Result<PerAxis<T>, CommandError> {
        self.groups(2)?
            .map(|pair| Ok((axis(pair[0])?, value(self.command, pair[1])?)))
            .collect()
    }

    /// The arguments in groups of `n`, after the count checks every multi-item command shares.
    fn groups(&self, n: usize) -> Result<core::slice::ChunksExact<'_, &[u8]>, CommandError> {
        if self.count == 0 {
            return Err(self.missing());
        }
        if !self.count.is_multiple_of(n) {
            return Err(self.wrong_count());
        }
        if self.count / n > MAX_AXES {
            return Err(self.too_many(self.count / n));
        }
        Ok(self.args.chunks_exact(n))
    }

    fn spa(&self) -> Result<ArrayVec<ParamSetting, MAX_AXES>, CommandError> {
        self.groups(3)?
            .map(|t| {
                Ok(ParamSetting {
                    axis: axis(t[0])?,
                    param: param_id(self.command, t[1])?,
                    value: param_value(self.command, t[2])?,
                })
            })
            .collect()
    }

    fn spa_query(&self) -> Result<ArrayVec<(Axis, u32), MAX_AXES>, CommandError> {
        if self.count == 0 {
            return Ok(ArrayVec::new());
        }
        self.groups(2)?
            .map(|t| Ok((axis(t[0])?, param_id(self.command, t[1])?)))
            .collect()
    }

    fn exactly(&self, n: usize) -> Result<(), CommandError> {
        match self.count {
            0 => Err(self.missing()),
            c if c == n => Ok(()),
            _ => Err(self.wrong_count()),
        }
    }

    fn drc(&self) -> Result<RecorderConfig, CommandError> {
        self.exactly(3)?;
        Ok(RecorderConfig {
            table: uint(self.command, self.args[0])?,
            source: axis(self.args[1])?,
            option: uint(self.command, self.args[2])?,
        })
    }

    fn drt(&self) -> Result<RecorderTrigger, CommandError> {
        self.exactly(3)?;
        Ok(RecorderTrigger {
            table: uint(self.command, self.args[0])?,
            source: uint(self.command, self.args[1])?,
            value: int64(self.command, self.args[2])?,
        })
    }

    fn rtr(&self) -> Result<u32, CommandError> {
        self.exactly(1)?;
        uint(self.command, self.args[0])
    }

    fn drr(&self) -> Result<RecorderRead, CommandError> {
        if self.count > 2 + MAX_AXES {
            return Err(self.too_many(self.count - 2));
        }
        let mut read = RecorderRead::default();
        for (i, t) in self.args.iter().enumerate() {
            let value = uint(self.command, t)?;
            match i {
                0 => read.start = Some(value),
                1 => read.count = Some(value),
                _ => read.tables.push(value),
            }
        }
        Ok(read)
    }
}

fn axis(text: &[u8]) -> Result<Axis, CommandError> {
    Axis::from_bytes(text).ok_or(CommandError::InvalidAxis {
        text: Snippet::new(text),
    })
}

fn real(command: &'static str, text: &[u8]) -> Result<f64, CommandError> {
    parse_real(text).ok_or(CommandError::InvalidNumber {
        command,
        text: Snippet::new(text),
    })
}

fn int64(command: &'static str, text: &[u8]) -> Result<i64, CommandError> {
    parse_int(text).map_err(|e| match e {
        IntError::Range => CommandError::ParameterOutOfRange {
            command,
            text: Snippet::new(text),
        },
        IntError::Syntax => CommandError::ParameterSyntax {
            command,
            text: Snippet::new(text),
        },
    })
}

fn int32(command: &'static str, text: &[u8]) -> Result<i32, CommandError> {
    i32::try_from(int64(command, text)?).map_err(|_| CommandError::ParameterOutOfRange {
        command,
        text: Snippet::new(text),
    })
}

fn uint(command: &'static str, text: &[u8]) -> Result<u32, CommandError> {
    u32::try_from(int64(command, text)?).map_err(|_| CommandError::ParameterOutOfRange {
        command,
        text: Snippet::new(text),
    })
}

fn flag(command: &'static str, text: &[u8]) -> Result<bool, CommandError> {
    match int64(command, text)? {
        0 => Ok(false),
        1 => Ok(true),
        _ => Err(CommandError::ParameterOutOfRange {
            command,
            text: Snippet::new(text),
        }),
    }
}

fn token(command: &'static str, text: &[u8]) -> Result<Token, CommandError> {
    Token::from_bytes(text).ok_or(CommandError::ParameterSyntax {
        command,
        text: Snippet::new(text),
    })
}

fn param_id(command: &'static str, text: &[u8]) -> Result<u32, CommandError> {
    parse_param_id(text).ok_or(CommandError::ParameterSyntax {
        command,
        text: Snippet::new(text),
    })
}

/// An integer (decimal or `0x` hex) is `Int`, a real is `Real`; anything that starts like a
/// number but is not one is an invalid number; any other token is `Text`.
fn param_value(command: &'static str, text: &[u8]) -> Result<ParamValue, CommandError> {
    if let Ok(v) = parse_int(text) {
        return Ok(ParamValue::Int(v));
    }
    if let [b'0', b'x' | b'X', ..] = text {
        return parse_param_id(text)
            .map(|v| ParamValue::Int(i64::from(v)))
            .ok_or(CommandError::ParameterSyntax {
                command,
                text: Snippet::new(text),
            });
    }
    if is_real_syntax(text) {
        return real(command, text).map(ParamValue::Real);
    }
    if matches!(text.first(), Some(b'0'..=b'9' | b'+' | b'-' | b'.')) {
        return Err(CommandError::InvalidNumber {
            command,
            text: Snippet::new(text),
        });
    }
    token(command, text).map(ParamValue::Text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gcs::error_code;

    fn bytes(c: &Command) -> Vec<u8> {
        c.to_bytes().unwrap()
    }

    fn axes(list: &[Axis]) -> Axes {
        list.iter().copied().collect()
    }

    #[test]
    fn encodes_exactly() {
        let one = Axis::ONE;
        let two = Axis::digit(2).unwrap();
        assert_eq!(bytes(&Command::Idn), b"*IDN?\n");
        assert_eq!(bytes(&Command::Sai { all: true }), b"SAI? ALL\n");
        assert_eq!(bytes(&Command::PosQuery(Axes::new())), b"POS?\n");
        assert_eq!(bytes(&Command::PosQuery(axes(&[one, two]))), b"POS? 1 2\n");
        assert_eq!(
            bytes(&Command::Mov(
                [(one, 2.5), (two, 3.0)].into_iter().collect()
            )),
            b"MOV 1 2.5 2 3.0\n"
        );
        assert_eq!(bytes(&Command::Mvr(one.with(1e-5))), b"MVR 1 1e-05\n");
        assert_eq!(bytes(&Command::Svo(one.with(false))), b"SVO 1 0\n");
        assert_eq!(bytes(&Command::Smo(one.with(-32766))), b"SMO 1 -32766\n");
        let spa = ParamSetting {
            axis: one,
            param: 0x9,
            value: ParamValue::Int(32767),
        };
        assert_eq!(
            bytes(&Command::Spa([spa].into_iter().collect())),
            b"SPA 1 0x9 32767\n"
        );
        assert_eq!(
            bytes(&Command::SpaQuery([(one, 0x3c)].into_iter().collect())),
            b"SPA? 1 0x3C\n"
        );
        assert_eq!(
            bytes(&Command::Cst(one.with(Token::new("M-663.465").unwrap()))),
            b"CST 1 M-663.465\n"
        );
        assert_eq!(bytes(&Command::Single(SingleByte::StopAll)), [0x18]);
        assert_eq!(bytes(&Command::Single(SingleByte::Ready)), [0x07]);
        let mut out = Vec::new();
        Command::PosQuery(one.only())
            .encode_addressed(2, &mut out)
            .unwrap();
        assert_eq!(out, b"2 POS? 1\n");
    }

    #[test]
    fn refuses_to_encode_nonsense() {
        let mut out = b"keep".to_vec();
        assert!(matches!(
            Command::Mov(Axis::ONE.with(f64::NAN)).encode(&mut out),
            Err(CommandError::NotFinite { command: "MOV", .. })
        ));
        assert!(matches!(
            Command::Mov(PerAxis::new()).encode(&mut out),
            Err(CommandError::MissingParameter { command: "MOV" })
        ));
        let bad_drr = RecorderRead {
            start: None,
            count: Some(3),
            tables: ArrayVec::new(),
        };
        assert!(Command::DrrQuery(bad_drr).encode(&mut out).is_err());
        assert_eq!(out, b"keep");
    }

    #[test]
    fn smo_fast_path_matches_the_encoder() {
        let mut buf = [0; SMO_LINE_CAPACITY];
        for v in [0, 1, -1, 32766, -32766, i32::MIN, i32::MAX] {
            let axis = Axis::new("LONGAXIS").unwrap();
            let line = encode_smo(axis, v, &mut buf).to_vec();
            assert_eq!(line, bytes(&Command::Smo(axis.with(v))));
        }
    }

    #[test]
    fn parses_what_a_box_accepts() {
        assert_eq!(
            Command::parse(b"POS?").unwrap(),
            Command::PosQuery(Axes::new())
        );
        assert_eq!(
            Command::parse(b"MOV 1 1e-05\n").unwrap(),
            Command::Mov(Axis::ONE.with(1e-5))
        );
        assert_eq!(
            Command::parse(b"SPA? 1 9").unwrap(),
            Command::parse(b"SPA? 1 0x9").unwrap()
        );
        assert_eq!(
            Command::parse_addressed(b"2 POS? 1").unwrap(),
            (Some(2), Command::PosQuery(Axis::ONE.only()))
        );
        assert_eq!(
            Command::parse(b"SMO  1   -32766").unwrap(),
            Command::Smo(Axis::ONE.with(-32766))
        );
        assert_eq!(
            Command::parse(b"\x18").unwrap(),
            Command::Single(SingleByte::StopAll)
        );
        let Command::Spa(items) = Command::parse(b"SPA 1 0x3C M-663 1 0xA 2.5 1 9 0x7FFF").unwrap()
        else {
            panic!()
        };
        assert_eq!(
            items[0].value,
            ParamValue::Text(Token::new("M-663").unwrap())
        );
        assert_eq!(items[1].value, ParamValue::Real(2.5));
        assert_eq!(items[2].value, ParamValue::Int(0x7fff));
    }

    #[test]
    fn parse_errors_carry_gcs_codes() {
        for (line, code) in [
            (&b""[..], error_code::UNKNOWN_COMMAND),
            (b"FOO 1", error_code::UNKNOWN_COMMAND),
            (b"POS? 1\r", error_code::INVALID_AXIS_IDENTIFIER),
            (b"*IDN?\r", error_code::UNKNOWN_COMMAND),
            (b"pos? 1", error_code::UNKNOWN_COMMAND),
            (b"SVO 1 x", error_code::PARAM_SYNTAX),
            (b"SVO 1 2", error_code::PARAM_OUT_OF_RANGE),
            (b"MOV 1", error_code::PARAM_NR),
            (b"*IDN? 1", error_code::PARAM_NR),
            (b"MOV 1 abc", error_code::INVALID_REAL_NR),
            (b"MOV 1 inf", error_code::INVALID_REAL_NR),
            (b"MOV 1 1e999", error_code::INVALID_REAL_NR),
            (b"MOV", error_code::MISSING_PARAM),
            (b"SMO 1 1.5", error_code::PARAM_SYNTAX),
            (b"SMO 1 99999999999", error_code::PARAM_OUT_OF_RANGE),
            (b"SPA 1 0xZZ 1", error_code::PARAM_SYNTAX),
            (b"SPA 1 9 1.2.3", error_code::INVALID_REAL_NR),
            (b"SAI? SOME", error_code::PARAM_SYNTAX),
            (b"POS? 1 2 3 4 5 6 7 8 9", error_code::PARAM_NR),
            (b"999 POS?", error_code::PARAM_OUT_OF_RANGE),
        ] {
            let err = Command::parse(line).unwrap_err();
            assert_eq!(err.gcs_error_code(), code, "{line:?}: {err}");
        }
        let long = [b'A'; MAX_COMMAND_LINE + 1];
        assert_eq!(
            Command::parse(&long).unwrap_err().gcs_error_code(),
            error_code::COMMAND_TOO_LONG
        );
    }

    #[test]
    fn answers_expected() {
        assert!(Command::Idn.expects_answer());
        assert!(Command::Single(SingleByte::Ready).expects_answer());
        assert!(!Command::Single(SingleByte::StopAll).expects_answer());
        assert!(!Command::Smo(Axis::ONE.with(0)).expects_answer());
    }
}
