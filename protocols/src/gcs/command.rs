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
use super::data_recorder::{DataRecorderConfig, RecorderRead, RecorderTrigger};
use super::number::format_real;
use super::{CommandError, Token};
use crate::bytes::{decimal_digits, push_decimal_i64, push_hex_u64};
use arrayvec::ArrayVec;

/// Longest command line (without its LF) the encoder writes and the parser and splitter accept.
///
/// The C-867's input buffer size is not documented where we looked; 255 is far above any line
/// this project sends (`SMO 1 -32766` is 12) and a guess at what the box holds.
pub const MAX_COMMAND_LINE: usize = 255;

/// Capacity of the buffer [`encode_smo`] writes into; the longest SMO line is 25 bytes.
pub const SMO_LINE_CAPACITY: usize = 32;

/// Most whitespace-separated arguments one command line may carry (three per `SPA` item, and
/// the password of `SEP`).
pub(super) const MAX_ARGS: usize = 3 * MAX_AXES + 1;

/// Numeric ids a command names: record tables, digital lines, joysticks.
pub type Ids = ArrayVec<u32, MAX_AXES>;

/// `id 0|1` items: digital outputs (`DIO`), trigger outputs (`TRO`), joysticks (`JON`).
pub type IdFlags = ArrayVec<(u32, bool), MAX_AXES>;

/// `axis param` pairs: `SPA?`, `SEP?`, `WPA`, `RPA`.
pub type ParamIds = ArrayVec<(Axis, u32), MAX_AXES>;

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
    pub axis: Axis,
    /// The parameter id (`0x9` is the maximum motor output).
    pub param: u32,
    /// The new value.
    pub value: ParamValue,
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
    // ---------- data recorder ----------
    /// `DRC {table source option}` configure data recorder tables.
    Drc(ArrayVec<DataRecorderConfig, MAX_AXES>),
    /// `DRC? [tables]` the tables' configuration; empty = all.
    DrcQuery(Ids),
    /// `DRT {table source value}` data recorder trigger (table 0 = all tables).
    Drt(ArrayVec<RecorderTrigger, MAX_AXES>),
    /// `DRT? [tables]` the trigger of each table; empty = all.
    DrtQuery(Ids),
    /// `DRL? [tables]` points recorded since the last trigger; empty = all.
    DrlQuery(Ids),
    /// `RTR rate` record table rate in servo cycles.
    Rtr(u32),
    /// `RTR?`.
    RtrQuery,
    /// `DRR? [start count [tables]]` read recorded data (a GCS array answer).
    DrrQuery(RecorderRead),
    /// `TNR?` number of data recorder tables.
    TnrQuery,
    /// `HDR?` the record and trigger options and what else concerns the recorder.
    HdrQuery,
    // ---------- what the box says about itself ----------
    /// `VER?` versions of the firmware and its components.
    VerQuery,
    /// `TVI?` the characters an axis identifier may contain.
    TviQuery,
    /// `SSN?` serial number.
    SsnQuery,
    /// `SAI {axis new}` rename axes.
    SaiSet(PerAxis<Axis>),
    /// `LIM? [axes]` does the axis have limit switches.
    LimQuery(Axes),
    /// `TRS? [axes]` does the axis have a reference switch.
    TrsQuery(Axes),
    /// `SRG? {axis register}` a status register (register 1: the `#4` word).
    SrgQuery(ParamIds),
    // ---------- motion ----------
    /// `DFH [axes]` define the present position as home (0).
    Dfh(Axes),
    /// `DFH? [axes]` the offset of the last `DFH`.
    DfhQuery(Axes),
    /// `GOH [axes]` move to home (0).
    Goh(Axes),
    /// `STE {axis amplitude}` step response: a relative move that triggers the recorder.
    Ste(PerAxis<f64>),
    // ---------- command level ----------
    /// `CCL level [password]` set the command level (1 needs the password `advanced`).
    Ccl(CommandLevel),
    /// `CCL?` the command level.
    CclQuery,
    // ---------- interface ----------
    /// `IFC {param value}` interface settings, effective at once (volatile).
    Ifc(ArrayVec<InterfaceSetting, MAX_AXES>),
    /// `IFC? [params]` the active interface settings; empty = all.
    IfcQuery(ArrayVec<Token, MAX_AXES>),
    /// `IFS password {param value}` power-on interface settings (effective after reboot).
    Ifs(StoreInterface),
    /// `IFS? [params]` the power-on interface settings; empty = all.
    IfsQuery(ArrayVec<Token, MAX_AXES>),
    // ---------- non-volatile memory ----------
    /// `SEP password {axis param value}` set parameters in non-volatile memory.
    Sep(StoreParameters),
    /// `SEP? [axis param …]` parameters in non-volatile memory; empty = all.
    SepQuery(ParamIds),
    /// `WPA password [axis param …]` save volatile parameters to non-volatile memory.
    Wpa(SaveParameters),
    /// `RPA [axis param …]` reset volatile parameters from non-volatile memory.
    Rpa(ParamIds),
    // ---------- digital I/O and joystick ----------
    /// `TIO?` number of digital input and output lines.
    TioQuery,
    /// `DIO {line 0|1}` set digital output lines.
    Dio(IdFlags),
    /// `DIO? [lines]` read digital input lines; empty = all.
    DioQuery(Ids),
    /// `CTO {line param value}` configure trigger outputs.
    Cto(ArrayVec<TriggerSetting, MAX_AXES>),
    /// `CTO? [line param …]` the trigger output configuration; empty = all.
    CtoQuery(ArrayVec<(u32, u32), MAX_AXES>),
    /// `TRO {line 0|1}` enable trigger outputs.
    Tro(IdFlags),
    /// `TRO? [lines]` trigger output enable state; empty = all.
    TroQuery(Ids),
    /// `JON {joystick 0|1}` enable a joystick.
    Jon(IdFlags),
    /// `JON? [joysticks]` joystick enable state; empty = all.
    JonQuery(Ids),
}

/// `CCL level [password]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CommandLevel {
    /// The level (0 = default, 1 = advanced).
    pub level: u32,
    /// The password, if given.
    pub password: Option<Token>,
}

/// One `param value` item of `IFC`/`IFS` (`RSBAUD 115200`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InterfaceSetting {
    /// The interface parameter (`RSBAUD`).
    pub param: Token,
    /// Its new value, as text.
    pub value: Token,
}

/// `IFS password {param value}`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StoreInterface {
    /// The password (`100` on PI's boxes).
    pub password: Token,
    pub settings: ArrayVec<InterfaceSetting, MAX_AXES>,
}

/// `SEP password {axis param value}`.
#[derive(Debug, Clone, PartialEq)]
pub struct StoreParameters {
    /// The password (`100` on PI's boxes).
    pub password: Token,
    pub settings: ArrayVec<ParamSetting, MAX_AXES>,
}

/// `WPA password [axis param …]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SaveParameters {
    /// The password (`100` on PI's boxes).
    pub password: Token,
    /// The parameters to save; empty = all.
    pub items: ParamIds,
}

/// One `line param value` item of `CTO`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriggerSetting {
    /// The digital output line.
    pub line: u32,
    /// The CTO parameter (1 trigger step, 2 axis, 3 trigger mode, …).
    pub param: u32,
    /// Its value.
    pub value: ParamValue,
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
            Command::DrcQuery(_) => "DRC?",
            Command::Drt(_) => "DRT",
            Command::DrtQuery(_) => "DRT?",
            Command::DrlQuery(_) => "DRL?",
            Command::Rtr(_) => "RTR",
            Command::RtrQuery => "RTR?",
            Command::DrrQuery(_) => "DRR?",
            Command::TnrQuery => "TNR?",
            Command::HdrQuery => "HDR?",
            Command::VerQuery => "VER?",
            Command::TviQuery => "TVI?",
            Command::SsnQuery => "SSN?",
            Command::SaiSet(_) => "SAI",
            Command::LimQuery(_) => "LIM?",
            Command::TrsQuery(_) => "TRS?",
            Command::SrgQuery(_) => "SRG?",
            Command::Dfh(_) => "DFH",
            Command::DfhQuery(_) => "DFH?",
            Command::Goh(_) => "GOH",
            Command::Ste(_) => "STE",
            Command::Ccl(_) => "CCL",
            Command::CclQuery => "CCL?",
            Command::Ifc(_) => "IFC",
            Command::IfcQuery(_) => "IFC?",
            Command::Ifs(_) => "IFS",
            Command::IfsQuery(_) => "IFS?",
            Command::Sep(_) => "SEP",
            Command::SepQuery(_) => "SEP?",
            Command::Wpa(_) => "WPA",
            Command::Rpa(_) => "RPA",
            Command::TioQuery => "TIO?",
            Command::Dio(_) => "DIO",
            Command::DioQuery(_) => "DIO?",
            Command::Cto(_) => "CTO",
            Command::CtoQuery(_) => "CTO?",
            Command::Tro(_) => "TRO",
            Command::TroQuery(_) => "TRO?",
            Command::Jon(_) => "JON",
            Command::JonQuery(_) => "JON?",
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
            | Command::RtrQuery
            | Command::TnrQuery
            | Command::HdrQuery
            | Command::VerQuery
            | Command::TviQuery
            | Command::SsnQuery
            | Command::CclQuery
            | Command::TioQuery => {}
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
            | Command::Hlt(axes)
            | Command::LimQuery(axes)
            | Command::TrsQuery(axes)
            | Command::Dfh(axes)
            | Command::DfhQuery(axes)
            | Command::Goh(axes) => {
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
            Command::SaiSet(items) => {
                w.require(items.len())?;
                for (axis, name) in items {
                    w.arg(axis.as_bytes());
                    w.arg(name.as_bytes());
                }
            }
            Command::Svo(items) | Command::Ron(items) => {
                w.require(items.len())?;
                for (axis, on) in items {
                    w.arg(axis.as_bytes());
                    w.flag(*on);
                }
            }
            Command::Pos(items)
            | Command::Mov(items)
            | Command::Mvr(items)
            | Command::Vel(items)
            | Command::Acc(items)
            | Command::Dec(items)
            | Command::Ste(items) => {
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
                w.param_settings(items)?;
            }
            Command::Sep(s) => {
                w.require(s.settings.len())?;
                w.arg(s.password.as_str().as_bytes());
                w.param_settings(&s.settings)?;
            }
            Command::SpaQuery(items)
            | Command::SepQuery(items)
            | Command::Rpa(items)
            | Command::SrgQuery(items) => {
                for (axis, param) in items {
                    w.arg(axis.as_bytes());
                    if matches!(self, Command::SrgQuery(_)) {
                        w.int(i64::from(*param));
                    } else {
                        w.param_id(*param);
                    }
                }
            }
            Command::Wpa(s) => {
                w.arg(s.password.as_str().as_bytes());
                for (axis, param) in &s.items {
                    w.arg(axis.as_bytes());
                    w.param_id(*param);
                }
            }
            Command::Drc(items) => {
                w.require(items.len())?;
                for c in items {
                    w.int(i64::from(c.table));
                    w.arg(c.source.as_bytes());
                    w.int(i64::from(c.option));
                }
            }
            Command::Drt(items) => {
                w.require(items.len())?;
                for t in items {
                    w.int(i64::from(t.table));
                    w.int(i64::from(t.source));
                    w.int(t.value);
                }
            }
            Command::DrcQuery(ids)
            | Command::DrtQuery(ids)
            | Command::DrlQuery(ids)
            | Command::DioQuery(ids)
            | Command::TroQuery(ids)
            | Command::JonQuery(ids) => {
                for id in ids {
                    w.int(i64::from(*id));
                }
            }
            Command::Dio(items) | Command::Tro(items) | Command::Jon(items) => {
                w.require(items.len())?;
                for (id, on) in items {
                    w.int(i64::from(*id));
                    w.flag(*on);
                }
            }
            Command::Rtr(rate) => w.int(i64::from(*rate)),
            Command::DrrQuery(r) => {
                match (r.start, r.count, r.tables.is_empty()) {
                    (None, None, true) | (Some(_), Some(_), _) => {}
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
            Command::Ccl(c) => {
                w.int(i64::from(c.level));
                if let Some(p) = c.password {
                    w.arg(p.as_str().as_bytes());
                }
            }
            Command::Ifc(items) => {
                w.require(items.len())?;
                w.interface_settings(items);
            }
            Command::Ifs(s) => {
                w.require(s.settings.len())?;
                w.arg(s.password.as_str().as_bytes());
                w.interface_settings(&s.settings);
            }
            Command::IfcQuery(params) | Command::IfsQuery(params) => {
                for p in params {
                    w.arg(p.as_str().as_bytes());
                }
            }
            Command::Cto(items) => {
                w.require(items.len())?;
                for t in items {
                    w.int(i64::from(t.line));
                    w.int(i64::from(t.param));
                    w.param_value(t.value)?;
                }
            }
            Command::CtoQuery(items) => {
                for (line, param) in items {
                    w.int(i64::from(*line));
                    w.int(i64::from(*param));
                }
            }
        }
        Ok(())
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

    fn flag(&mut self, on: bool) {
        self.arg(if on { b"1" } else { b"0" });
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

    fn param_value(&mut self, value: ParamValue) -> Result<(), CommandError> {
        match value {
            ParamValue::Int(v) => self.int(v),
            ParamValue::Real(v) => self.real(v)?,
            ParamValue::Text(t) => self.arg(t.as_str().as_bytes()),
        }
        Ok(())
    }

    fn param_settings(&mut self, items: &[ParamSetting]) -> Result<(), CommandError> {
        for item in items {
            self.arg(item.axis.as_bytes());
            self.param_id(item.param);
            self.param_value(item.value)?;
        }
        Ok(())
    }

    fn interface_settings(&mut self, items: &[InterfaceSetting]) {
        for s in items {
            self.arg(s.param.as_str().as_bytes());
            self.arg(s.value.as_str().as_bytes());
        }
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
    fn parses_what_pipython_sends_to_the_recorder_memory_and_interface() {
        let Command::Drt(t) = Command::parse(b"DRT 0 2 0").unwrap() else {
            panic!()
        };
        assert_eq!((t[0].table, t[0].source, t[0].value), (0, 2, 0));
        let Command::Drc(c) = Command::parse(b"DRC 1 1 2 2 1 1").unwrap() else {
            panic!()
        };
        assert_eq!(c.len(), 2);
        assert_eq!((c[1].table, c[1].source, c[1].option), (2, Axis::ONE, 1));
        let Command::DrrQuery(r) = Command::parse(b"DRR? 1 20 1 2").unwrap() else {
            panic!()
        };
        assert_eq!(
            (r.start, r.count, r.tables.as_slice()),
            (Some(1), Some(20), &[1, 2][..])
        );
        assert_eq!(
            Command::parse(b"DRR?").unwrap(),
            Command::DrrQuery(RecorderRead::default())
        );
        let Command::Ifs(s) = Command::parse(b"IFS 100 RSBAUD 9600").unwrap() else {
            panic!()
        };
        assert_eq!(s.password.as_str(), "100");
        assert_eq!(
            (s.settings[0].param.as_str(), s.settings[0].value.as_str()),
            ("RSBAUD", "9600")
        );
        let Command::Wpa(w) = Command::parse(b"WPA 100").unwrap() else {
            panic!()
        };
        assert!(w.items.is_empty());
        let Command::Sep(s) = Command::parse(b"SEP 100 1 0x49 5").unwrap() else {
            panic!()
        };
        assert_eq!(
            (s.settings[0].param, s.settings[0].value),
            (0x49, ParamValue::Int(5))
        );
        assert_eq!(
            Command::parse(b"CCL 1 advanced").unwrap(),
            Command::Ccl(CommandLevel {
                level: 1,
                password: Some(Token::new("advanced").unwrap())
            })
        );
        for (line, code) in [
            (&b"DRR? 5"[..], error_code::PARAM_NR),
            (b"DRT 0 2", error_code::PARAM_NR),
            (b"DRC", error_code::MISSING_PARAM),
            (b"WPA", error_code::MISSING_PARAM),
            (b"SEP 100", error_code::MISSING_PARAM),
            (b"SEP 100 1 0x49", error_code::PARAM_NR),
            (b"CCL", error_code::MISSING_PARAM),
            (b"CCL 1 a b", error_code::PARAM_NR),
            (b"RTR x", error_code::PARAM_SYNTAX),
            (b"RTR -1", error_code::PARAM_OUT_OF_RANGE),
            (b"TNR? 1", error_code::PARAM_NR),
            (b"SAI 1 a=b", error_code::PARAM_SYNTAX),
            (b"DIO 1 2", error_code::PARAM_OUT_OF_RANGE),
            (b"WGO? 1", error_code::UNKNOWN_COMMAND),
            (b"OVF? 1", error_code::UNKNOWN_COMMAND),
            (b"CTV? 1", error_code::UNKNOWN_COMMAND),
        ] {
            let err = Command::parse(line).unwrap_err();
            assert_eq!(err.gcs_error_code(), code, "{line:?}: {err}");
        }
    }

    #[test]
    fn answers_expected() {
        assert!(Command::Idn.expects_answer());
        assert!(Command::Single(SingleByte::Ready).expects_answer());
        assert!(!Command::Single(SingleByte::StopAll).expects_answer());
        assert!(!Command::Smo(Axis::ONE.with(0)).expects_answer());
    }
}
