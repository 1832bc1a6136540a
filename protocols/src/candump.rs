//! can-utils candump log lines: `(SSSSSSSSSS.UUUUUU) IFACE ID#DATA`.
//!
//! `(1700000000.000123) can0 181#C8000000000A0000`: 10-digit seconds, 6-digit microseconds,
//! the interface, the id as exactly 3 hex digits (standard) or 8 (extended), `#`, the data as
//! upper-case hex pairs; a remote frame is `ID#R` (with its DLC digit when not 0: `ID#R8`).
//! `canplayer` replays these logs; the bridge writes one per run.
//!
//! Parsing is a little more lenient than formatting, as can-utils is: either hex case, any
//! number of second digits, `.` between data bytes, a trailing LF or CR LF.

use crate::Snippet;
use crate::bytes::{SliceWriter, hex_value, parse_decimal_u64, parse_hex};
use crate::can::CanFrame;
use embedded_can::{ExtendedId, Frame, Id, StandardId};

/// Longest line [`format()`] writes (15-byte interface, extended id, 8 bytes), without LF.
pub const MAX_LINE: usize = 61;

/// Longest interface name (Linux `IFNAMSIZ` − 1).
pub const MAX_IFACE_LEN: usize = 15;

/// Largest seconds value [`format()`] writes (10 digits).
pub const MAX_SECS: u64 = 9_999_999_999;

/// A candump timestamp: seconds and microseconds since the epoch (or since capture start).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct Timestamp {
    /// Whole seconds.
    pub secs: u64,
    /// Microseconds, 0..=999 999.
    pub micros: u32,
}

impl Timestamp {
    /// A timestamp from a count of microseconds.
    pub const fn from_micros(micros: u64) -> Self {
        Self {
            secs: micros / 1_000_000,
            micros: (micros % 1_000_000) as u32,
        }
    }

    /// The timestamp in microseconds (saturating).
    pub const fn as_micros(self) -> u64 {
        self.secs
            .saturating_mul(1_000_000)
            .saturating_add(self.micros as u64)
    }
}

/// One parsed log line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Record<'a> {
    /// When the frame was seen.
    pub timestamp: Timestamp,
    /// The interface name (`can0`, `vcan0`, `slcan0`).
    pub iface: &'a str,
    pub frame: CanFrame,
}

/// A candump line could not be parsed, or a record could not be formatted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum CandumpError {
    /// The line lacks a field (timestamp, interface or frame).
    #[error("missing {field} in {text}")]
    MissingField { field: &'static str, text: Snippet },
    /// The timestamp is not `(digits.6digits)`.
    #[error("bad timestamp {text}")]
    BadTimestamp { text: Snippet },
    /// Seconds above 9 999 999 999 do not fit the 10-digit field.
    #[error("{secs} s does not fit 10 digits")]
    SecondsTooLarge { secs: u64 },
    /// Microseconds above 999 999.
    #[error("{micros} µs is not below one second")]
    MicrosOutOfRange { micros: u32 },
    /// The interface name is empty, longer than 15 bytes, or not printable ASCII.
    #[error("bad interface name {text}")]
    BadInterface { text: Snippet },
    /// The id is not 3 or 8 hex digits, or does not fit its width.
    #[error("bad CAN id {text}")]
    BadId { text: Snippet },
    /// The data is not hex pairs, or longer than 8 bytes, or a remote DLC above 8.
    #[error("bad frame data {text}")]
    BadData { text: Snippet },
    /// A CAN FD frame (`ID##…`); classic CAN only here.
    #[error("CAN FD frames are not supported: {text}")]
    FdUnsupported { text: Snippet },
    /// More text after the frame.
    #[error("unexpected text after the frame: {text}")]
    TrailingText { text: Snippet },
}

/// Writes one log line (without LF) into `buf` and returns it. No allocation.
pub fn format<'b, F: Frame>(
    timestamp: Timestamp,
    iface: &str,
    frame: &F,
    buf: &'b mut [u8; MAX_LINE],
) -> Result<&'b str, CandumpError> {
    if timestamp.secs > MAX_SECS {
        return Err(CandumpError::SecondsTooLarge {
            secs: timestamp.secs,
        });
    }
    if timestamp.micros > 999_999 {
        return Err(CandumpError::MicrosOutOfRange {
            micros: timestamp.micros,
        });
    }
    if !valid_iface(iface.as_bytes()) {
        return Err(CandumpError::BadInterface {
            text: Snippet::from(iface),
        });
    }
    let remote = frame.is_remote_frame();
    let dlc = if remote {
        frame.dlc()
    } else {
        frame.data().len()
    };
    if dlc > 8 {
        return Err(CandumpError::BadData {
            text: Snippet::new(frame.data()),
        });
    }
    let mut w = SliceWriter::new(buf);
    // Cannot fail: every field was checked and the longest line is exactly MAX_LINE.
    let _ = write_line(&mut w, timestamp, iface, frame, remote, dlc);
    let line = w.into_written();
    Ok(core::str::from_utf8(line).unwrap_or_default())
}

fn write_line<F: Frame>(
    w: &mut SliceWriter<'_>,
    timestamp: Timestamp,
    iface: &str,
    frame: &F,
    remote: bool,
    dlc: usize,
) -> Result<(), crate::bytes::Full> {
    w.push(b'(')?;
    w.decimal(timestamp.secs, 10)?;
    w.push(b'.')?;
    w.decimal(u64::from(timestamp.micros), 6)?;
    w.extend(b") ")?;
    w.extend(iface.as_bytes())?;
    w.push(b' ')?;
    match frame.id() {
        Id::Standard(id) => w.hex(u64::from(id.as_raw()), 3)?,
        Id::Extended(id) => w.hex(u64::from(id.as_raw()), 8)?,
    }
    w.push(b'#')?;
    if remote {
        w.push(b'R')?;
        if dlc > 0 {
            w.push(b'0' + dlc as u8)?;
        }
    } else {
        for &b in frame.data() {
            w.hex(u64::from(b), 2)?;
        }
    }
    Ok(())
}

fn valid_iface(name: &[u8]) -> bool {
    !name.is_empty()
        && name.len() <= MAX_IFACE_LEN
        && name.iter().all(|b| (0x21..=0x7e).contains(b))
}

/// Parses one log line (a trailing LF or CR LF is ignored). No allocation.
pub fn parse(line: &[u8]) -> Result<Record<'_>, CandumpError> {
    let line = line.strip_suffix(b"\n").unwrap_or(line);
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    let mut fields = line.split(|&b| b == b' ').filter(|f| !f.is_empty());
    let missing = |field| CandumpError::MissingField {
        field,
        text: Snippet::new(line),
    };
    let ts = fields.next().ok_or_else(|| missing("timestamp"))?;
    let iface = fields.next().ok_or_else(|| missing("interface"))?;
    let frame = fields.next().ok_or_else(|| missing("frame"))?;
    if let Some(extra) = fields.next() {
        return Err(CandumpError::TrailingText {
            text: Snippet::new(extra),
        });
    }
    Ok(Record {
        timestamp: parse_timestamp(ts)?,
        iface: core::str::from_utf8(iface)
            .ok()
            .filter(|_| valid_iface(iface))
            .ok_or(CandumpError::BadInterface {
                text: Snippet::new(iface),
            })?,
        frame: parse_frame(frame)?,
    })
}

fn parse_timestamp(field: &[u8]) -> Result<Timestamp, CandumpError> {
    let bad = || CandumpError::BadTimestamp {
        text: Snippet::new(field),
    };
    let inner = field
        .strip_prefix(b"(")
        .and_then(|f| f.strip_suffix(b")"))
        .ok_or_else(bad)?;
    let dot = inner.iter().position(|&b| b == b'.').ok_or_else(bad)?;
    let (secs, micros) = (&inner[..dot], &inner[dot + 1..]);
    if micros.len() != 6 {
        return Err(bad());
    }
    Ok(Timestamp {
        secs: parse_decimal_u64(secs).ok_or_else(bad)?,
        micros: parse_decimal_u64(micros).ok_or_else(bad)? as u32,
    })
}

fn parse_frame(field: &[u8]) -> Result<CanFrame, CandumpError> {
    let text = || Snippet::new(field);
    let hash = field
        .iter()
        .position(|&b| b == b'#')
        .ok_or(CandumpError::BadId { text: text() })?;
    let (id_text, rest) = (&field[..hash], &field[hash + 1..]);
    let raw = parse_hex(id_text).ok_or(CandumpError::BadId { text: text() })?;
    let id: Id = match id_text.len() {
        3 => StandardId::new(raw as u16).map(Id::Standard),
        8 => u32::try_from(raw)
            .ok()
            .and_then(ExtendedId::new)
            .map(Id::Extended),
        _ => None,
    }
    .ok_or(CandumpError::BadId { text: text() })?;
    let bad_data = || CandumpError::BadData { text: text() };
    match rest.first() {
        Some(b'#') => return Err(CandumpError::FdUnsupported { text: text() }),
        Some(b'R' | b'r') => {
            let dlc = match &rest[1..] {
                [] => 0,
                [d] if d.is_ascii_digit() && *d <= b'8' => usize::from(d - b'0'),
                _ => return Err(bad_data()),
            };
            return CanFrame::new_remote(id, dlc).ok_or_else(bad_data);
        }
        _ => {}
    }
    let mut data = [0u8; 8];
    let mut len = 0;
    let mut digits = rest.iter().filter(|&&b| b != b'.');
    while let Some(&hi) = digits.next() {
        let lo = *digits.next().ok_or_else(bad_data)?;
        let byte = match (hex_value(hi), hex_value(lo)) {
            (Some(hi), Some(lo)) => (hi << 4) | lo,
            _ => return Err(bad_data()),
        };
        *data.get_mut(len).ok_or_else(bad_data)? = byte;
        len += 1;
    }
    CanFrame::new(id, &data[..len]).ok_or_else(bad_data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_the_reference_example() {
        let frame = CanFrame::standard(0x181, &[0xc8, 0, 0, 0, 0, 0x0a, 0, 0]).unwrap();
        let ts = Timestamp {
            secs: 1_700_000_000,
            micros: 123,
        };
        let mut buf = [0; MAX_LINE];
        let line = format(ts, "can0", &frame, &mut buf).unwrap();
        assert_eq!(line, "(1700000000.000123) can0 181#C8000000000A0000");
        let rec = parse(line.as_bytes()).unwrap();
        assert_eq!((rec.timestamp, rec.iface, rec.frame), (ts, "can0", frame));
    }

    #[test]
    fn remote_extended_and_empty() {
        let mut buf = [0; MAX_LINE];
        let r = CanFrame::new_remote(ExtendedId::MAX, 8).unwrap();
        let line = format(Timestamp::default(), "vcan15-padding!", &r, &mut buf).unwrap();
        assert_eq!(line, "(0000000000.000000) vcan15-padding! 1FFFFFFF#R8");
        let e = CanFrame::extended(0x1fff_ffff, &[0xff; 8]).unwrap();
        assert_eq!(
            format(Timestamp::default(), "vcan15-padding!", &e, &mut buf)
                .unwrap()
                .len(),
            MAX_LINE
        );
        assert!(
            parse(b"(1.000000) can0 080#")
                .unwrap()
                .frame
                .data()
                .is_empty()
        );
        assert_eq!(parse(b"(1.000000) can0 080#R\n").unwrap().frame.dlc(), 0);
        assert_eq!(
            parse(b"(1.000000) can0 181#c8.00.00\r\n")
                .unwrap()
                .frame
                .data(),
            &[0xc8, 0, 0]
        );
    }

    #[test]
    fn refusals_are_named() {
        for (line, want) in [
            (&b""[..], "MissingField"),
            (b"(1.000000) can0", "MissingField"),
            (b"1.000000 can0 080#", "BadTimestamp"),
            (b"(1.00) can0 080#", "BadTimestamp"),
            (b"(x.000000) can0 080#", "BadTimestamp"),
            (b"(1.000000) can0 80#", "BadId"),
            (b"(1.000000) can0 800#", "BadId"),
            (b"(1.000000) can0 20000000#", "BadId"),
            (b"(1.000000) can0 080#1", "BadData"),
            (b"(1.000000) can0 080#GG", "BadData"),
            (b"(1.000000) can0 080#000000000000000000", "BadData"),
            (b"(1.000000) can0 080#R9", "BadData"),
            (b"(1.000000) can0 080##0", "FdUnsupported"),
            (b"(1.000000) can0 080# R", "TrailingText"),
            (b"(1.000000) can\xff 080#", "BadInterface"),
        ] {
            let err = parse(line).unwrap_err();
            assert!(format!("{err:?}").starts_with(want), "{line:?}: {err:?}");
        }
        let f = CanFrame::standard(1, &[]).unwrap();
        let mut buf = [0; MAX_LINE];
        let ts = Timestamp::default();
        assert!(
            format(
                Timestamp {
                    secs: MAX_SECS + 1,
                    micros: 0
                },
                "can0",
                &f,
                &mut buf
            )
            .is_err()
        );
        assert!(
            format(
                Timestamp {
                    secs: 0,
                    micros: 1_000_000
                },
                "can0",
                &f,
                &mut buf
            )
            .is_err()
        );
        assert!(format(ts, "", &f, &mut buf).is_err());
        assert!(format(ts, "a b", &f, &mut buf).is_err());
        assert!(format(ts, "sixteen-chars-xx", &f, &mut buf).is_err());
    }
}
