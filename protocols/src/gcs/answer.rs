//! Driver side: typed parsers for complete answers, as [`AnswerAssembler`](super::AnswerAssembler)
//! yields them (a final LF is tolerated too).
//!
//! Per-axis answers (`1=5.0000000`) are matched to the requested axes by line order and each
//! line's axis is checked. A daisy-chain prefix (`0 2 1=5.0`: to host 0 from box 2) is stripped
//! from every line of a per-axis or parameter answer and from the first line of any other.
//! Nothing here allocates except the parsers of setup-time lists (`*IDN?`, `SAI?`, `HLP?`,
//! `HPA?`, `DRR?`), which return owned values.

use super::axis::{Axis, MAX_AXES, PerAxis};
use super::data_recorder::{
    DataRecorderConfig, END_HEADER, GcsArray, HDR_ADDITIONAL, HDR_PARAMETERS, HDR_RECORD_OPTIONS,
    HDR_TRIGGER_OPTIONS, REMARK, RecorderHelp, RecorderTrigger,
};
use super::help::{HelpEntry, ParameterHelp, is_mnemonic};
use super::idn::{Idn, SyntaxVersion};
use super::number::{parse_hex_u32, parse_int, parse_param_id, parse_real};
use super::status::{MotionMask, Readiness, Status};
use super::text::decode_cp1252;
use super::{AnswerError, Token};
use crate::Snippet;
use arrayvec::ArrayVec;

/// A value that can stand on the right of `axis=` or `axis 0xID=` in an answer.
pub trait AnswerValue: Sized {
    /// Parses the value text.
    fn from_answer(text: &[u8]) -> Result<Self, AnswerError>;
}

fn invalid_number(text: &[u8]) -> AnswerError {
    AnswerError::InvalidNumber {
        text: Snippet::new(text),
    }
}

impl AnswerValue for f64 {
    fn from_answer(text: &[u8]) -> Result<Self, AnswerError> {
        parse_real(text).ok_or_else(|| invalid_number(text))
    }
}

macro_rules! int_answer {
    ($($t:ty),*) => {$(
        impl AnswerValue for $t {
            fn from_answer(text: &[u8]) -> Result<Self, AnswerError> {
                parse_int(text)
                    .ok()
                    .and_then(|v| <$t>::try_from(v).ok())
                    .ok_or_else(|| invalid_number(text))
            }
        }
    )*};
}
int_answer!(i32, i64, u32, u16, u8);

impl AnswerValue for bool {
    fn from_answer(text: &[u8]) -> Result<Self, AnswerError> {
        match text {
            b"1" => Ok(true),
            b"0" => Ok(false),
            _ => Err(AnswerError::Malformed {
                expected: "0 or 1",
                text: Snippet::new(text),
            }),
        }
    }
}

impl AnswerValue for String {
    fn from_answer(text: &[u8]) -> Result<Self, AnswerError> {
        Ok(decode_cp1252(text))
    }
}

impl AnswerValue for Token {
    fn from_answer(text: &[u8]) -> Result<Self, AnswerError> {
        Token::from_bytes(text).ok_or(AnswerError::Malformed {
            expected: "a short text without spaces",
            text: Snippet::new(text),
        })
    }
}

/// The lines of an answer: split at LF, the continuation space removed from all but the last,
/// a final LF ignored. Prefixes are not touched.
pub fn raw_lines(answer: &[u8]) -> impl Iterator<Item = &[u8]> {
    let answer = answer.strip_suffix(b"\n").unwrap_or(answer);
    let mut parts = answer.split(|&b| b == b'\n').peekable();
    core::iter::from_fn(move || {
        let line = parts.next()?;
        Some(if parts.peek().is_some() {
            line.strip_suffix(b" ").unwrap_or(line)
        } else {
            line
        })
    })
}

/// Removes a daisy-chain prefix `<digits> <digits> ` if the line has one and text follows it.
pub fn strip_daisy_chain_prefix(line: &[u8]) -> &[u8] {
    fn number_then_space(s: &[u8]) -> Option<&[u8]> {
        let n = s.iter().take_while(|b| b.is_ascii_digit()).count();
        (n > 0 && s.get(n) == Some(&b' ')).then(|| &s[n + 1..])
    }
    match number_then_space(line).and_then(number_then_space) {
        Some(rest) if !rest.is_empty() => rest,
        _ => line,
    }
}

fn nonempty(answer: &[u8]) -> Result<&[u8], AnswerError> {
    let answer = answer.strip_suffix(b"\n").unwrap_or(answer);
    if answer.is_empty() {
        Err(AnswerError::Empty)
    } else {
        Ok(answer)
    }
}

/// Lines of a list answer: the prefix stripped from the first line only.
fn list_lines(answer: &[u8]) -> Result<impl Iterator<Item = &[u8]>, AnswerError> {
    let answer = nonempty(answer)?;
    Ok(raw_lines(answer).enumerate().map(|(i, line)| {
        if i == 0 {
            strip_daisy_chain_prefix(line)
        } else {
            line
        }
    }))
}

/// The one line of a single-line answer, prefix stripped.
fn single_line(answer: &[u8]) -> Result<&[u8], AnswerError> {
    let answer = nonempty(answer)?;
    if answer.contains(&b'\n') {
        return Err(AnswerError::Malformed {
            expected: "a single-line answer",
            text: Snippet::new(answer),
        });
    }
    let line = strip_daisy_chain_prefix(answer);
    if line.is_empty() {
        Err(AnswerError::Empty)
    } else {
        Ok(line)
    }
}

fn split_axis_value(line: &[u8]) -> Result<(Axis, &[u8]), AnswerError> {
    let eq = line
        .iter()
        .position(|&b| b == b'=')
        .ok_or(AnswerError::Malformed {
            expected: "axis=value",
            text: Snippet::new(line),
        })?;
    let axis = Axis::from_bytes(&line[..eq]).ok_or(AnswerError::InvalidAxis {
        text: Snippet::new(&line[..eq]),
    })?;
    Ok((axis, &line[eq + 1..]))
}

/// Parses a per-axis answer (`1=5.0000000`, one line per axis). With `axes` non-empty the
/// lines must answer exactly those axes in that order; with `axes` empty (a query for all
/// axes) any axes are taken, up to [`MAX_AXES`].
///
/// ```
/// use pum_protocols::gcs::{Axis, answer};
/// let two = Axis::digit(2).unwrap();
/// let got = answer::axis_values::<f64>(b"1=2.5000000 \n2=-1e-05", &[Axis::ONE, two]).unwrap();
/// assert_eq!(got.as_slice(), &[(Axis::ONE, 2.5), (two, -1e-5)]);
/// ```
pub fn axis_values<T: AnswerValue>(
    answer: &[u8],
    axes: &[Axis],
) -> Result<PerAxis<T>, AnswerError> {
    let answer = nonempty(answer)?;
    let got = raw_lines(answer).count();
    if !axes.is_empty() && got != axes.len() {
        return Err(AnswerError::LineCount {
            expected: axes.len(),
            got,
        });
    }
    if got > MAX_AXES {
        return Err(AnswerError::TooManyLines { max: MAX_AXES });
    }
    let mut out = PerAxis::new();
    for (i, line) in raw_lines(answer).enumerate() {
        let (axis, value) = split_axis_value(strip_daisy_chain_prefix(line))?;
        if let Some(&expected) = axes.get(i)
            && expected != axis
        {
            return Err(AnswerError::WrongAxis {
                expected,
                got: axis,
            });
        }
        out.push((axis, T::from_answer(value)?));
    }
    Ok(out)
}

/// Parses a one-axis answer (`1=1`) for `axis`.
pub fn axis_value<T: AnswerValue>(answer: &[u8], axis: Axis) -> Result<T, AnswerError> {
    let mut values = axis_values::<T>(answer, &[axis])?;
    values.pop().map(|(_, v)| v).ok_or(AnswerError::Empty)
}

/// Parses a parameter answer (`1 0x9=32767`, one line per item). With `expected` non-empty
/// the lines must answer exactly those (axis, parameter) pairs in that order; with it empty
/// any are taken, up to [`MAX_AXES`] lines (for `SPA?` of all parameters use
/// [`all_param_values`]).
#[allow(clippy::type_complexity)]
pub fn param_values<T: AnswerValue>(
    answer: &[u8],
    expected: &[(Axis, u32)],
) -> Result<ArrayVec<(Axis, u32, T), MAX_AXES>, AnswerError> {
    let answer = nonempty(answer)?;
    let got = raw_lines(answer).count();
    if !expected.is_empty() && got != expected.len() {
        return Err(AnswerError::LineCount {
            expected: expected.len(),
            got,
        });
    }
    if got > MAX_AXES {
        return Err(AnswerError::TooManyLines { max: MAX_AXES });
    }
    let mut out = ArrayVec::new();
    for (i, line) in raw_lines(answer).enumerate() {
        let (axis, param, value) = param_line::<T>(line)?;
        if let Some(&(want_axis, want_param)) = expected.get(i) {
            if want_axis != axis {
                return Err(AnswerError::WrongAxis {
                    expected: want_axis,
                    got: axis,
                });
            }
            if want_param != param {
                return Err(AnswerError::WrongParameter {
                    expected: want_param,
                    got: param,
                });
            }
        }
        out.push((axis, param, value));
    }
    Ok(out)
}

/// Parses the answer to `SPA?` without arguments: every parameter of every axis, one
/// `axis 0xID=value` line each (a real box lists dozens, more than [`param_values`] holds).
/// Allocates: a setup-time query.
pub fn all_param_values<T: AnswerValue>(answer: &[u8]) -> Result<Vec<(Axis, u32, T)>, AnswerError> {
    raw_lines(nonempty(answer)?).map(param_line::<T>).collect()
}

/// One `axis 0xID=value` line (daisy-chain prefix allowed).
fn param_line<T: AnswerValue>(line: &[u8]) -> Result<(Axis, u32, T), AnswerError> {
    let line = strip_daisy_chain_prefix(line);
    let malformed = || AnswerError::Malformed {
        expected: "axis 0xID=value",
        text: Snippet::new(line),
    };
    let space = line.iter().position(|&b| b == b' ').ok_or_else(malformed)?;
    let axis = Axis::from_bytes(&line[..space]).ok_or(AnswerError::InvalidAxis {
        text: Snippet::new(&line[..space]),
    })?;
    let rest = &line[space + 1..];
    let eq = rest.iter().position(|&b| b == b'=').ok_or_else(malformed)?;
    let param = parse_param_id(&rest[..eq]).ok_or_else(malformed)?;
    Ok((axis, param, T::from_answer(&rest[eq + 1..])?))
}

/// Parses a one-parameter answer (`1 0x9=32767`).
pub fn param_value<T: AnswerValue>(
    answer: &[u8],
    axis: Axis,
    param: u32,
) -> Result<T, AnswerError> {
    let mut values = param_values::<T>(answer, &[(axis, param)])?;
    values.pop().map(|(_, _, v)| v).ok_or(AnswerError::Empty)
}

/// Parses the `ERR?` answer: a signed integer (negative codes come from real firmware).
pub fn error_code(answer: &[u8]) -> Result<i32, AnswerError> {
    i32::from_answer(single_line(answer)?)
}

/// Parses a single integer answer (`#8`, `RTR?`).
pub fn integer(answer: &[u8]) -> Result<i64, AnswerError> {
    i64::from_answer(single_line(answer)?)
}

/// Parses the `#4` answer: the status register in hex (`0x9000`; the `0x` is optional).
pub fn status(answer: &[u8]) -> Result<Status, AnswerError> {
    let line = single_line(answer)?;
    parse_hex_u32(line)
        .map(Status::from_bits_retain)
        .ok_or_else(|| invalid_number(line))
}

/// Parses the `#5` answer: the motion mask in hex (`0`, `1`; a `0x` is accepted).
pub fn motion_mask(answer: &[u8]) -> Result<MotionMask, AnswerError> {
    let line = single_line(answer)?;
    parse_hex_u32(line)
        .map(MotionMask)
        .ok_or_else(|| invalid_number(line))
}

/// Parses the `#7` answer: the single byte 0xB1 (ready) or 0xB0 (busy).
pub fn ready(answer: &[u8]) -> Result<Readiness, AnswerError> {
    let line = single_line(answer)?;
    match line {
        [b] => Readiness::from_byte(*b),
        _ => None,
    }
    .ok_or(AnswerError::Malformed {
        expected: "the ready byte 0xB1 or 0xB0",
        text: Snippet::new(line),
    })
}

/// Parses the `CSV?` answer (`2.0`).
pub fn syntax_version(answer: &[u8]) -> Result<SyntaxVersion, AnswerError> {
    let line = single_line(answer)?;
    let malformed = || AnswerError::Malformed {
        expected: "major.minor",
        text: Snippet::new(line),
    };
    let dot = line.iter().position(|&b| b == b'.').ok_or_else(malformed)?;
    let part = |t: &[u8]| {
        u16::from_answer(t)
            .ok()
            .filter(|_| t.iter().all(u8::is_ascii_digit))
    };
    Ok(SyntaxVersion {
        major: part(&line[..dot]).ok_or_else(malformed)?,
        minor: part(&line[dot + 1..]).ok_or_else(malformed)?,
    })
}

/// Parses the `*IDN?` answer: `vendor, model, serial, firmware` (model is the 2nd field).
pub fn idn(answer: &[u8]) -> Result<Idn, AnswerError> {
    let line = single_line(answer)?;
    let text = decode_cp1252(line);
    let mut fields = text.splitn(4, ',').map(str::trim);
    let mut next = || fields.next().map(str::to_owned);
    match (next(), next(), next(), next()) {
        (Some(vendor), Some(model), Some(serial), Some(firmware)) => Ok(Idn {
            vendor,
            model,
            serial,
            firmware,
        }),
        _ => Err(AnswerError::IdnFields {
            got: text.split(',').count(),
            text: Snippet::new(line),
        }),
    }
}

/// Parses the `SAI?` answer: one axis identifier per line.
pub fn axes(answer: &[u8]) -> Result<Vec<Axis>, AnswerError> {
    list_lines(answer)?
        .map(|line| {
            Axis::from_bytes(line).ok_or(AnswerError::InvalidAxis {
                text: Snippet::new(line),
            })
        })
        .collect()
}

/// The lines of any multi-line answer as text (cp1252), continuation spaces removed.
pub fn text_lines(answer: &[u8]) -> Result<Vec<String>, AnswerError> {
    Ok(list_lines(answer)?.map(decode_cp1252).collect())
}

/// Parses the `HLP?` answer: the lines that start with a mnemonic (headers and footers are
/// skipped; see [`help`](super::help)).
pub fn help(answer: &[u8]) -> Result<Vec<HelpEntry>, AnswerError> {
    Ok(list_lines(answer)?
        .filter_map(|line| {
            let text = decode_cp1252(line);
            let text = text.trim();
            let (command, description) = text.split_once([' ', '\t']).unwrap_or((text, ""));
            is_mnemonic(command).then(|| HelpEntry {
                command: command.to_owned(),
                description: description.trim().to_owned(),
            })
        })
        .collect())
}

/// Parses the `HPA?` answer: the lines `0xID=…` (others are skipped; see
/// [`help`](super::help)).
pub fn parameter_help(answer: &[u8]) -> Result<Vec<ParameterHelp>, AnswerError> {
    let mut out = Vec::new();
    for line in list_lines(answer)? {
        if !line.starts_with(b"0x") && !line.starts_with(b"0X") {
            continue;
        }
        let malformed = || AnswerError::Malformed {
            expected: "0xID=description",
            text: Snippet::new(line),
        };
        let eq = line.iter().position(|&b| b == b'=').ok_or_else(malformed)?;
        let id = parse_param_id(&line[..eq]).ok_or_else(malformed)?;
        let rest = &line[eq + 1..];
        out.push(ParameterHelp {
            id,
            description: decode_cp1252(rest.strip_prefix(b"\t").unwrap_or(rest)),
        });
    }
    Ok(out)
}

/// Parses a `DRR?` answer (a GCS array): `# REM` remarks, `# KEY = VALUE` header lines up to
/// `# END_HEADER`, then one row of reals per line.
pub fn gcs_array(answer: &[u8]) -> Result<GcsArray, AnswerError> {
    let mut array = GcsArray::default();
    let mut in_header = true;
    for line in list_lines(answer)? {
        if in_header && line.first() == Some(&b'#') {
            let text = decode_cp1252(line);
            if text.trim() == END_HEADER {
                in_header = false;
                continue;
            }
            let body = text[1..].trim();
            if let Some(remark) = body
                .strip_prefix(REMARK)
                .filter(|r| r.is_empty() || r.starts_with(' '))
            {
                array.remarks.push(remark.trim().to_owned());
                continue;
            }
            let (key, value) = body.split_once('=').unwrap_or((body, ""));
            array
                .header
                .push((key.trim().to_owned(), value.trim().to_owned()));
            continue;
        }
        in_header = false;
        let row = line
            .split(|b| b.is_ascii_whitespace())
            .filter(|t| !t.is_empty())
            .map(f64::from_answer)
            .collect::<Result<Vec<_>, _>>()?;
        if !row.is_empty() {
            array.rows.push(row);
        }
    }
    Ok(array)
}

/// Parses `key=value` lines (`IFC?`, `TIO?`, `CTO?`): each line split at its first `=`, both
/// sides trimmed. Allocates: a setup-time query.
pub fn key_values(answer: &[u8]) -> Result<Vec<(String, String)>, AnswerError> {
    list_lines(answer)?
        .map(|line| {
            let text = decode_cp1252(line);
            match text.split_once('=') {
                Some((k, v)) => Ok((k.trim().to_owned(), v.trim().to_owned())),
                None => Err(AnswerError::Malformed {
                    expected: "key=value",
                    text: Snippet::new(line),
                }),
            }
        })
        .collect()
}

/// Parses `id=value` lines keyed by a number (`DRL?`, `DIO?`, `TRO?`, `JON?`).
pub fn id_values<T: AnswerValue>(answer: &[u8]) -> Result<Vec<(u32, T)>, AnswerError> {
    list_lines(answer)?.map(id_line::<T>).collect()
}

fn id_line<T: AnswerValue>(line: &[u8]) -> Result<(u32, T), AnswerError> {
    let eq = line
        .iter()
        .position(|&b| b == b'=')
        .ok_or(AnswerError::Malformed {
            expected: "id=value",
            text: Snippet::new(line),
        })?;
    Ok((
        u32::from_answer(&line[..eq])?,
        T::from_answer(&line[eq + 1..])?,
    ))
}

/// The two space-separated words of a `DRC?`/`DRT?` value (`1 2`).
fn two_words(line: &[u8]) -> Result<(u32, &[u8], &[u8]), AnswerError> {
    let malformed = || AnswerError::Malformed {
        expected: "table=word word",
        text: Snippet::new(line),
    };
    let eq = line.iter().position(|&b| b == b'=').ok_or_else(malformed)?;
    let table = u32::from_answer(&line[..eq])?;
    let mut words = line[eq + 1..]
        .split(|&b| b == b' ')
        .filter(|w| !w.is_empty());
    match (words.next(), words.next(), words.next()) {
        (Some(a), Some(b), None) => Ok((table, a, b)),
        _ => Err(malformed()),
    }
}

/// Parses the `DRC?` answer: `table=source option` per table.
pub fn recorder_configs(answer: &[u8]) -> Result<Vec<DataRecorderConfig>, AnswerError> {
    list_lines(answer)?
        .map(|line| {
            let (table, source, option) = two_words(line)?;
            Ok(DataRecorderConfig {
                table,
                source: Axis::from_bytes(source).ok_or(AnswerError::InvalidAxis {
                    text: Snippet::new(source),
                })?,
                option: u32::from_answer(option)?,
            })
        })
        .collect()
}

/// Parses the `DRT?` answer: `table=source value` per table.
pub fn recorder_triggers(answer: &[u8]) -> Result<Vec<RecorderTrigger>, AnswerError> {
    list_lines(answer)?
        .map(|line| {
            let (table, source, value) = two_words(line)?;
            Ok(RecorderTrigger {
                table,
                source: u32::from_answer(source)?,
                value: i64::from_answer(value)?,
            })
        })
        .collect()
}

/// Parses the `HDR?` answer into its sections (see [`RecorderHelp`]); lines under an unknown
/// heading and the `end of help` line are skipped.
pub fn recorder_help(answer: &[u8]) -> Result<RecorderHelp, AnswerError> {
    #[derive(Clone, Copy, PartialEq)]
    enum Section {
        None,
        Record,
        Trigger,
        Parameters,
        Additional,
    }
    let mut help = RecorderHelp::default();
    let mut section = Section::None;
    for line in list_lines(answer)? {
        let text = decode_cp1252(line);
        let text = text.trim();
        if text.starts_with('#') {
            section = match text {
                t if t.starts_with(HDR_RECORD_OPTIONS) => Section::Record,
                t if t.starts_with(HDR_TRIGGER_OPTIONS) => Section::Trigger,
                t if t.starts_with(HDR_PARAMETERS) => Section::Parameters,
                t if t.starts_with(HDR_ADDITIONAL) => Section::Additional,
                _ => Section::None,
            };
            continue;
        }
        if text == super::help::HELP_FOOTER {
            continue;
        }
        let option = || -> Result<(u32, String), AnswerError> {
            let (id, rest) = text.split_once('=').ok_or(AnswerError::Malformed {
                expected: "id=description",
                text: Snippet::from(text),
            })?;
            let id = parse_param_id(id.trim().as_bytes())
                .ok_or_else(|| invalid_number(id.as_bytes()))?;
            Ok((id, rest.trim().to_owned()))
        };
        match section {
            Section::None => {}
            Section::Record => help.record_options.push(option()?),
            Section::Trigger => help.trigger_options.push(option()?),
            Section::Parameters => help.parameters.push(option()?),
            Section::Additional => help.additional.push(text.to_owned()),
        }
    }
    Ok(help)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recorder_answers_as_a_c867_writes_them() {
        let c = recorder_configs(b"1=1 1 \n2=1 2 \n4=1 73").unwrap();
        assert_eq!(
            c.iter().map(|c| (c.table, c.option)).collect::<Vec<_>>(),
            [(1, 1), (2, 2), (4, 73)]
        );
        let t = recorder_triggers(b"1=2 0").unwrap();
        assert_eq!((t[0].table, t[0].source, t[0].value), (1, 2, 0));
        assert!(matches!(
            recorder_configs(b"1=1"),
            Err(AnswerError::Malformed { .. })
        ));
        assert!(matches!(
            recorder_triggers(b"1=2 0 5"),
            Err(AnswerError::Malformed { .. })
        ));
        assert_eq!(
            id_values::<u32>(b"1=3000 \n2=3000").unwrap(),
            [(1, 3000), (2, 3000)]
        );
        assert!(id_values::<u32>(b"x=1").is_err());
        assert_eq!(
            key_values(b"I=4 \nO=4").unwrap(),
            [
                ("I".to_owned(), "4".to_owned()),
                ("O".to_owned(), "4".to_owned())
            ]
        );
        assert!(key_values(b"RSBAUD").is_err());
        let a = gcs_array(
            b"# REM C-867.160 \n# DIM = 1 \n# NAME0 = Actual position of axis 1 \n# END_HEADER \n1.5 \n2",
        )
        .unwrap();
        assert_eq!(a.remarks, ["C-867.160"]);
        assert_eq!(a.header_value("NAME0"), Some("Actual position of axis 1"));
        assert_eq!(a.column(0), [1.5, 2.0]);
        let h = recorder_help(
            b"#RecordOptions \n0=Nothing is recorded \n2=Actual position of axis \n#TriggerOptions \n1=Any command \n#Additional information \n8192 datapoints per table \nend of help",
        )
        .unwrap();
        assert_eq!(
            h.record_options[1],
            (2, "Actual position of axis".to_owned())
        );
        assert_eq!(h.trigger_options, [(1, "Any command".to_owned())]);
        assert_eq!(h.additional, ["8192 datapoints per table"]);
    }

    #[test]
    fn all_parameters_of_a_box_are_more_than_eight_lines() {
        let mut text = Vec::new();
        for id in 1..=26u32 {
            text.extend_from_slice(format!("1 0x{id:x}={}", id * 10).as_bytes());
            text.extend_from_slice(if id < 26 { b" \n" } else { b"\n" });
        }
        let answer = text.strip_suffix(b"\n").unwrap();
        assert_eq!(
            param_values::<i64>(answer, &[]),
            Err(AnswerError::TooManyLines { max: MAX_AXES })
        );
        let all = all_param_values::<i64>(answer).unwrap();
        assert_eq!(all.len(), 26);
        assert_eq!(all[8], (Axis::ONE, 9, 90));
        assert!(matches!(
            all_param_values::<i64>(b"1 0x9=3 \n1 9"),
            Err(AnswerError::Malformed { .. })
        ));
    }

    #[test]
    fn per_axis_checks_axes_and_count() {
        let one = Axis::ONE;
        let two = Axis::digit(2).unwrap();
        assert_eq!(axis_value::<f64>(b"1=5.0000000", one), Ok(5.0));
        assert_eq!(axis_value::<bool>(b"1=1\n", one), Ok(true));
        assert_eq!(
            axis_value::<f64>(b"2=5.0", one),
            Err(AnswerError::WrongAxis {
                expected: one,
                got: two
            })
        );
        assert_eq!(
            axis_values::<f64>(b"1=5.0", &[one, two]),
            Err(AnswerError::LineCount {
                expected: 2,
                got: 1
            })
        );
        let all = axis_values::<i32>(b"1=3 \n2=-4", &[]).unwrap();
        assert_eq!(all.as_slice(), &[(one, 3), (two, -4)]);
        assert!(matches!(
            axis_value::<f64>(b"1=5.0\r", one),
            Err(AnswerError::InvalidNumber { .. })
        ));
        assert!(matches!(
            axis_value::<f64>(b"15.0", one),
            Err(AnswerError::Malformed { .. })
        ));
        assert_eq!(axis_value::<f64>(b"", one), Err(AnswerError::Empty));
        assert_eq!(
            axis_value::<String>(b"1=M-663.465", one).unwrap(),
            "M-663.465"
        );
    }

    #[test]
    fn daisy_chain_prefix_is_stripped() {
        assert_eq!(axis_value::<f64>(b"0 2 1=5.0", Axis::ONE), Ok(5.0));
        assert_eq!(
            axis_values::<f64>(b"0 2 1=5.0 \n0 2 2=1.0", &[])
                .unwrap()
                .len(),
            2
        );
        assert_eq!(error_code(b"0 2 10"), Ok(10));
        assert_eq!(
            param_value::<i64>(b"0 2 1 0x9=32767", Axis::ONE, 9),
            Ok(32767)
        );
        assert_eq!(strip_daisy_chain_prefix(b"1 0x9=1"), b"1 0x9=1");
        assert_eq!(strip_daisy_chain_prefix(b"0 2 "), b"0 2 ");
    }

    #[test]
    fn params() {
        assert_eq!(param_value::<i64>(b"1 0x9=32767", Axis::ONE, 9), Ok(32767));
        assert_eq!(
            param_value::<i64>(b"1 0xA=32767", Axis::ONE, 9),
            Err(AnswerError::WrongParameter {
                expected: 9,
                got: 10
            })
        );
        assert!(param_value::<i64>(b"1=32767", Axis::ONE, 9).is_err());
    }

    #[test]
    fn singles() {
        assert_eq!(error_code(b"-1008"), Ok(-1008));
        assert!(error_code(b"1 \n2").is_err());
        assert_eq!(status(b"0x9000"), Ok(Status::SERVO_ON | Status::ON_TARGET));
        assert_eq!(motion_mask(b"0"), Ok(MotionMask(0)));
        assert_eq!(ready(b"\xb1"), Ok(Readiness::Ready));
        assert_eq!(ready(b"\xb0\n"), Ok(Readiness::Busy));
        assert!(ready(b"1").is_err());
        assert_eq!(syntax_version(b"2.0"), Ok(SyntaxVersion::GCS_2_0));
        assert!(syntax_version(b"2.+0").is_err());
    }

    #[test]
    fn identification() {
        let idn = idn(
            b"(c)2019 Physik Instrumente (PI) GmbH & Co. KG, C-867.160, 0119012345, 01.300, extra",
        )
        .unwrap();
        assert_eq!(idn.model, "C-867.160");
        assert_eq!(idn.serial, "0119012345");
        assert_eq!(idn.firmware, "01.300, extra");
        assert!(matches!(
            super::idn(b"PI, C-867"),
            Err(AnswerError::IdnFields { got: 2, .. })
        ));
    }

    #[test]
    fn lists() {
        assert_eq!(
            axes(b"1 \n2").unwrap(),
            [Axis::ONE, Axis::digit(2).unwrap()]
        );
        let h = help(b"The following commands are valid: \n#4 Request Status Register \nMOV Set Target Position \nend of help").unwrap();
        assert_eq!(h.len(), 2);
        assert_eq!(h[1].command, "MOV");
        assert_eq!(h[1].description, "Set Target Position");
        let p =
            parameter_help(b"header \n0x9=\t0\t1\tINT\tmotor\tMaximum motor output \nend of help")
                .unwrap();
        assert_eq!(p[0].id, 9);
        assert_eq!(p[0].description, "0\t1\tINT\tmotor\tMaximum motor output");
    }

    #[test]
    fn gcs_arrays() {
        let a = gcs_array(b"# TYPE = 1 \n# NDATA = 2 \n# END_HEADER \n1.0 2.0 \n3 4").unwrap();
        assert_eq!(a.header_value("NDATA"), Some("2"));
        assert_eq!(a.rows, [vec![1.0, 2.0], vec![3.0, 4.0]]);
    }
}
