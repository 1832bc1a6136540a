//! Box side of [`Command`]: one command line → a typed command, or the [`CommandError`] whose
//! GCS code a box would set.
//!
//! What a box accepts: reals in exponent form, parameter ids in decimal or hex, runs of spaces
//! between arguments, an optional daisy-chain address in front (`2 POS?`). Mnemonics are matched
//! case-sensitively (upper case, as PI documents and PI's library sends them). The argument
//! checks are the syntax's only (count, form, range of the type); what a value means for the
//! box (an axis that exists, a table it has) is the box's to check.

use super::axis::{Axes, Axis, MAX_AXES, PerAxis};
use super::command::{
    Command, CommandLevel, IdFlags, Ids, InterfaceSetting, MAX_ARGS, MAX_COMMAND_LINE, ParamIds,
    ParamSetting, ParamValue, SaveParameters, SingleByte, StoreInterface, StoreParameters,
    TriggerSetting,
};
use super::data_recorder::{DataRecorderConfig, RecorderRead, RecorderTrigger};
use super::number::{IntError, is_real_syntax, parse_int, parse_param_id, parse_real};
use super::{CommandError, Token};
use crate::Snippet;
use arrayvec::ArrayVec;

impl Command {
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
        b"TNR?" => p("TNR?").none(Command::TnrQuery)?,
        b"HDR?" => p("HDR?").none(Command::HdrQuery)?,
        b"VER?" => p("VER?").none(Command::VerQuery)?,
        b"TVI?" => p("TVI?").none(Command::TviQuery)?,
        b"SSN?" => p("SSN?").none(Command::SsnQuery)?,
        b"CCL?" => p("CCL?").none(Command::CclQuery)?,
        b"TIO?" => p("TIO?").none(Command::TioQuery)?,
        b"SAI?" => p("SAI?").sai()?,
        b"SAI" => Command::SaiSet(p("SAI").per_axis(new_axis)?),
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
        b"STE" => Command::Ste(p("STE").per_axis(real)?),
        b"MOV?" => Command::MovQuery(p("MOV?").axes()?),
        b"POS?" => Command::PosQuery(p("POS?").axes()?),
        b"ONT?" => Command::OntQuery(p("ONT?").axes()?),
        b"TMN?" => Command::TmnQuery(p("TMN?").axes()?),
        b"TMX?" => Command::TmxQuery(p("TMX?").axes()?),
        b"LIM?" => Command::LimQuery(p("LIM?").axes()?),
        b"TRS?" => Command::TrsQuery(p("TRS?").axes()?),
        b"DFH" => Command::Dfh(p("DFH").axes()?),
        b"DFH?" => Command::DfhQuery(p("DFH?").axes()?),
        b"GOH" => Command::Goh(p("GOH").axes()?),
        b"VEL" => Command::Vel(p("VEL").per_axis(real)?),
        b"VEL?" => Command::VelQuery(p("VEL?").axes()?),
        b"ACC" => Command::Acc(p("ACC").per_axis(real)?),
        b"ACC?" => Command::AccQuery(p("ACC?").axes()?),
        b"DEC" => Command::Dec(p("DEC").per_axis(real)?),
        b"DEC?" => Command::DecQuery(p("DEC?").axes()?),
        b"SPA" => Command::Spa(p("SPA").param_settings(0)?),
        b"SPA?" => Command::SpaQuery(p("SPA?").param_ids(0)?),
        b"SEP" => p("SEP").sep()?,
        b"SEP?" => Command::SepQuery(p("SEP?").param_ids(0)?),
        b"WPA" => p("WPA").wpa()?,
        b"RPA" => Command::Rpa(p("RPA").param_ids(0)?),
        b"SRG?" => Command::SrgQuery(p("SRG?").srg()?),
        b"SMO" => Command::Smo(p("SMO").per_axis(int32)?),
        b"SMO?" => Command::SmoQuery(p("SMO?").axes()?),
        b"HLT" => Command::Hlt(p("HLT").axes()?),
        b"DRC" => Command::Drc(p("DRC").drc()?),
        b"DRC?" => Command::DrcQuery(p("DRC?").ids()?),
        b"DRT" => Command::Drt(p("DRT").drt()?),
        b"DRT?" => Command::DrtQuery(p("DRT?").ids()?),
        b"DRL?" => Command::DrlQuery(p("DRL?").ids()?),
        b"RTR" => Command::Rtr(p("RTR").rtr()?),
        b"DRR?" => Command::DrrQuery(p("DRR?").drr()?),
        b"CCL" => Command::Ccl(p("CCL").ccl()?),
        b"IFC" => Command::Ifc(p("IFC").interface_settings(0)?),
        b"IFC?" => Command::IfcQuery(p("IFC?").tokens()?),
        b"IFS" => p("IFS").ifs()?,
        b"IFS?" => Command::IfsQuery(p("IFS?").tokens()?),
        b"DIO" => Command::Dio(p("DIO").id_flags()?),
        b"DIO?" => Command::DioQuery(p("DIO?").ids()?),
        b"CTO" => Command::Cto(p("CTO").cto()?),
        b"CTO?" => Command::CtoQuery(p("CTO?").cto_query()?),
        b"TRO" => Command::Tro(p("TRO").id_flags()?),
        b"TRO?" => Command::TroQuery(p("TRO?").ids()?),
        b"JON" => Command::Jon(p("JON").id_flags()?),
        b"JON?" => Command::JonQuery(p("JON?").ids()?),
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

    /// A list of numeric ids (`DRC? 1 2`); empty = all.
    fn ids(&self) -> Result<Ids, CommandError> {
        if self.count > MAX_AXES {
            return Err(self.too_many(self.count));
        }
        self.args.iter().map(|t| uint(self.command, t)).collect()
    }

    /// A list of text items (`IFC? RSBAUD`); empty = all.
    fn tokens(&self) -> Result<ArrayVec<Token, MAX_AXES>, CommandError> {
        if self.count > MAX_AXES {
            return Err(self.too_many(self.count));
        }
        self.args.iter().map(|t| token(self.command, t)).collect()
    }

    fn per_axis<T>(&self, value: ValueParser<T>) -> Result<PerAxis<T>, CommandError> {
        self.groups(0, 2)?
            .map(|pair| Ok((axis(pair[0])?, value(self.command, pair[1])?)))
            .collect()
    }

    fn id_flags(&self) -> Result<IdFlags, CommandError> {
        self.groups(0, 2)?
            .map(|pair| Ok((uint(self.command, pair[0])?, flag(self.command, pair[1])?)))
            .collect()
    }

    /// The arguments after `skip` leading ones in groups of `n`, after the count checks every
    /// multi-item command shares.
    fn groups(
        &self,
        skip: usize,
        n: usize,
    ) -> Result<core::slice::ChunksExact<'_, &[u8]>, CommandError> {
        let items = self.count.saturating_sub(skip);
        if items == 0 {
            return Err(self.missing());
        }
        if !items.is_multiple_of(n) {
            return Err(self.wrong_count());
        }
        if items / n > MAX_AXES {
            return Err(self.too_many(items / n));
        }
        Ok(self.args[skip..].chunks_exact(n))
    }

    /// Optional groups of `n` after `skip` leading arguments (`SPA? [axis param …]`).
    fn optional_groups(
        &self,
        skip: usize,
        n: usize,
    ) -> Result<core::slice::ChunksExact<'_, &[u8]>, CommandError> {
        if self.count <= skip {
            return Ok(self.args[self.args.len().min(skip)..].chunks_exact(n));
        }
        self.groups(skip, n)
    }

    fn param_settings(
        &self,
        skip: usize,
    ) -> Result<ArrayVec<ParamSetting, MAX_AXES>, CommandError> {
        self.groups(skip, 3)?
            .map(|t| {
                Ok(ParamSetting {
                    axis: axis(t[0])?,
                    param: param_id(self.command, t[1])?,
                    value: param_value(self.command, t[2])?,
                })
            })
            .collect()
    }

    fn param_ids(&self, skip: usize) -> Result<ParamIds, CommandError> {
        self.optional_groups(skip, 2)?
            .map(|t| Ok((axis(t[0])?, param_id(self.command, t[1])?)))
            .collect()
    }

    fn password(&self) -> Result<Token, CommandError> {
        let first = self.args.first().ok_or_else(|| self.missing())?;
        token(self.command, first)
    }

    fn sep(&self) -> Result<Command, CommandError> {
        Ok(Command::Sep(StoreParameters {
            password: self.password()?,
            settings: self.param_settings(1)?,
        }))
    }

    fn wpa(&self) -> Result<Command, CommandError> {
        Ok(Command::Wpa(SaveParameters {
            password: self.password()?,
            items: self.param_ids(1)?,
        }))
    }

    fn srg(&self) -> Result<ParamIds, CommandError> {
        self.groups(0, 2)?
            .map(|t| Ok((axis(t[0])?, uint(self.command, t[1])?)))
            .collect()
    }

    fn interface_settings(
        &self,
        skip: usize,
    ) -> Result<ArrayVec<InterfaceSetting, MAX_AXES>, CommandError> {
        self.groups(skip, 2)?
            .map(|t| {
                Ok(InterfaceSetting {
                    param: token(self.command, t[0])?,
                    value: token(self.command, t[1])?,
                })
            })
            .collect()
    }

    fn ifs(&self) -> Result<Command, CommandError> {
        Ok(Command::Ifs(StoreInterface {
            password: self.password()?,
            settings: self.interface_settings(1)?,
        }))
    }

    fn ccl(&self) -> Result<CommandLevel, CommandError> {
        match self.count {
            0 => Err(self.missing()),
            1 | 2 => Ok(CommandLevel {
                level: uint(self.command, self.args[0])?,
                password: self
                    .args
                    .get(1)
                    .map(|t| token(self.command, t))
                    .transpose()?,
            }),
            _ => Err(self.wrong_count()),
        }
    }

    fn drc(&self) -> Result<ArrayVec<DataRecorderConfig, MAX_AXES>, CommandError> {
        self.groups(0, 3)?
            .map(|t| {
                Ok(DataRecorderConfig {
                    table: uint(self.command, t[0])?,
                    source: axis(t[1])?,
                    option: uint(self.command, t[2])?,
                })
            })
            .collect()
    }

    fn drt(&self) -> Result<ArrayVec<RecorderTrigger, MAX_AXES>, CommandError> {
        self.groups(0, 3)?
            .map(|t| {
                Ok(RecorderTrigger {
                    table: uint(self.command, t[0])?,
                    source: uint(self.command, t[1])?,
                    value: int64(self.command, t[2])?,
                })
            })
            .collect()
    }

    fn cto(&self) -> Result<ArrayVec<TriggerSetting, MAX_AXES>, CommandError> {
        self.groups(0, 3)?
            .map(|t| {
                Ok(TriggerSetting {
                    line: uint(self.command, t[0])?,
                    param: uint(self.command, t[1])?,
                    value: param_value(self.command, t[2])?,
                })
            })
            .collect()
    }

    fn cto_query(&self) -> Result<ArrayVec<(u32, u32), MAX_AXES>, CommandError> {
        self.optional_groups(0, 2)?
            .map(|t| Ok((uint(self.command, t[0])?, uint(self.command, t[1])?)))
            .collect()
    }

    fn rtr(&self) -> Result<u32, CommandError> {
        match self.count {
            0 => Err(self.missing()),
            1 => uint(self.command, self.args[0]),
            _ => Err(self.wrong_count()),
        }
    }

    /// `DRR? [start count [tables]]`: start and count come together.
    fn drr(&self) -> Result<RecorderRead, CommandError> {
        if self.count == 1 {
            return Err(self.wrong_count());
        }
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

/// A new axis identifier of `SAI`: a malformed one is a syntax error, not an unknown axis.
fn new_axis(command: &'static str, text: &[u8]) -> Result<Axis, CommandError> {
    Axis::from_bytes(text).ok_or(CommandError::ParameterSyntax {
        command,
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
