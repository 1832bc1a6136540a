//! `t`/`T`/`r`/`R` frame lines, both directions, with the optional 4-digit timestamp.
//!
//! `tIIILDD…[SSSS]` standard data, `TIIIIIIIILDD…[SSSS]` extended data, `rIIIL[SSSS]` and
//! `RIIIIIIIIL[SSSS]` remote. Hex is written upper case and read in either case. The codec
//! works on any [`embedded_can::Frame`].

use super::SlcanError;
use crate::Snippet;
use crate::bytes::{Full, SliceWriter, hex_value, parse_hex};
use embedded_can::{ExtendedId, Frame, Id, StandardId};

/// Longest classic frame line including its CR: `T` + 8 + 1 + 16 + 4 (timestamp) + CR = 31.
pub const MAX_FRAME_LINE: usize = 31;

/// Largest timestamp an adapter sends (59999 ms; it wraps each minute).
pub const MAX_TIMESTAMP: u16 = 0xea5f;

/// Writes `frame` as an slcan line with CR into `buf` and returns it. `timestamp` (ms, with
/// `Z1`) is appended as 4 hex digits. No allocation.
pub fn encode_frame<'b, F: Frame>(
    frame: &F,
    timestamp: Option<u16>,
    buf: &'b mut [u8; MAX_FRAME_LINE],
) -> Result<&'b [u8], SlcanError> {
    let remote = frame.is_remote_frame();
    let dlc = if remote {
        frame.dlc()
    } else {
        frame.data().len()
    };
    if dlc > 8 {
        return Err(SlcanError::DlcOutOfRange { dlc });
    }
    if let Some(value) = timestamp
        && value > MAX_TIMESTAMP
    {
        return Err(SlcanError::TimestampOutOfRange { value });
    }
    let mut w = SliceWriter::new(buf);
    // Cannot fail: the longest line is exactly MAX_FRAME_LINE and dlc <= 8 was checked.
    write_line(&mut w, frame, remote, dlc, timestamp)
        .map_err(|_| SlcanError::DlcOutOfRange { dlc })?;
    Ok(w.into_written())
}

fn write_line<F: Frame>(
    w: &mut SliceWriter<'_>,
    frame: &F,
    remote: bool,
    dlc: usize,
    timestamp: Option<u16>,
) -> Result<(), Full> {
    match frame.id() {
        Id::Standard(id) => {
            w.push(if remote { b'r' } else { b't' })?;
            w.hex(u64::from(id.as_raw()), 3)?;
        }
        Id::Extended(id) => {
            w.push(if remote { b'R' } else { b'T' })?;
            w.hex(u64::from(id.as_raw()), 8)?;
        }
    }
    w.push(b'0' + dlc as u8)?;
    if !remote {
        for &b in frame.data() {
            w.hex(u64::from(b), 2)?;
        }
    }
    if let Some(ts) = timestamp {
        w.hex(u64::from(ts), 4)?;
    }
    w.push(b'\r')
}

/// Decodes a frame line (without its CR; one trailing CR is tolerated) into any frame type,
/// with the timestamp if the line has one. No allocation.
pub fn decode_frame<F: Frame>(line: &[u8]) -> Result<(F, Option<u16>), SlcanError> {
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    let text = || Snippet::new(line);
    let (&kind, rest) = line.split_first().ok_or(SlcanError::Empty)?;
    let (extended, remote) = match kind {
        b't' => (false, false),
        b'T' => (true, false),
        b'r' => (false, true),
        b'R' => (true, true),
        b'd' | b'D' | b'b' | b'B' => return Err(SlcanError::FdUnsupported { text: text() }),
        _ => return Err(SlcanError::NotAFrame { text: text() }),
    };
    let id_len = if extended { 8 } else { 3 };
    let bad_length = || SlcanError::BadLength {
        len: line.len(),
        text: text(),
    };
    if rest.len() < id_len + 1 {
        return Err(bad_length());
    }
    let raw =
        parse_hex(&rest[..id_len]).ok_or_else(|| SlcanError::InvalidHex { text: text() })? as u32;
    let id: Id = if extended {
        ExtendedId::new(raw)
            .ok_or(SlcanError::IdOutOfRange { id: raw, extended })?
            .into()
    } else {
        StandardId::new(raw as u16)
            .ok_or(SlcanError::IdOutOfRange { id: raw, extended })?
            .into()
    };
    let dlc = usize::from(
        hex_value(rest[id_len]).ok_or_else(|| SlcanError::InvalidHex { text: text() })?,
    );
    if dlc > 8 {
        return Err(SlcanError::DlcOutOfRange { dlc });
    }
    let rest = &rest[id_len + 1..];
    let data_len = if remote { 0 } else { 2 * dlc };
    let timestamp = match rest.len().checked_sub(data_len) {
        Some(0) => None,
        Some(4) => {
            let value = parse_hex(&rest[data_len..])
                .ok_or_else(|| SlcanError::InvalidHex { text: text() })?
                as u16;
            if value > MAX_TIMESTAMP {
                return Err(SlcanError::TimestampOutOfRange { value });
            }
            Some(value)
        }
        _ => return Err(bad_length()),
    };
    let frame = if remote {
        F::new_remote(id, dlc)
    } else {
        let mut data = [0u8; 8];
        for (i, pair) in rest[..data_len].chunks_exact(2).enumerate() {
            let byte = match (hex_value(pair[0]), hex_value(pair[1])) {
                (Some(hi), Some(lo)) => (hi << 4) | lo,
                _ => return Err(SlcanError::InvalidHex { text: text() }),
            };
            data[i] = byte;
        }
        F::new(id, &data[..dlc])
    };
    // Frame types accept every classic frame; a stricter one is reported as a bad DLC.
    let frame = frame.ok_or(SlcanError::DlcOutOfRange { dlc })?;
    Ok((frame, timestamp))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::CanFrame;

    fn enc(f: &CanFrame, ts: Option<u16>) -> Vec<u8> {
        encode_frame(f, ts, &mut [0; MAX_FRAME_LINE])
            .unwrap()
            .to_vec()
    }

    #[test]
    fn encodes_upper_case() {
        let f = CanFrame::standard(0x181, &[0xc8, 0, 0, 0, 0, 0x0a, 0, 0]).unwrap();
        assert_eq!(enc(&f, None), b"t1818C8000000000A0000\r");
        assert_eq!(enc(&f, Some(0xea5f)), b"t1818C8000000000A0000EA5F\r");
        let ext = CanFrame::extended(0x1fff_ffff, &[0xab; 8]).unwrap();
        let line = enc(&ext, Some(0));
        assert_eq!(line.len(), MAX_FRAME_LINE);
        assert_eq!(line, b"T1FFFFFFF8ABABABABABABABAB0000\r");
        let r = CanFrame::new_remote(StandardId::new(0x7ff).unwrap(), 3).unwrap();
        assert_eq!(enc(&r, None), b"r7FF3\r");
        assert!(matches!(
            encode_frame(&f, Some(0xea60), &mut [0; MAX_FRAME_LINE]),
            Err(SlcanError::TimestampOutOfRange { value: 0xea60 })
        ));
    }

    #[test]
    fn decodes_either_case_with_or_without_timestamp() {
        let (f, ts) = decode_frame::<CanFrame>(b"t1818c8000000000a0000").unwrap();
        assert_eq!(
            f,
            CanFrame::standard(0x181, &[0xc8, 0, 0, 0, 0, 0x0a, 0, 0]).unwrap()
        );
        assert_eq!(ts, None);
        let (f, ts) = decode_frame::<CanFrame>(b"t0800\r").unwrap();
        assert_eq!((f.raw_id(), f.dlc(), ts), (0x80, 0, None));
        let (f, ts) = decode_frame::<CanFrame>(b"R1234567851234").unwrap();
        assert!(f.is_remote_frame() && f.is_extended());
        assert_eq!((f.raw_id(), f.dlc(), ts), (0x1234_5678, 5, Some(0x1234)));
    }

    #[test]
    fn refuses_malformed_lines() {
        for (line, want) in [
            (&b""[..], "Empty"),
            (b"x123", "NotAFrame"),
            (b"d1230", "FdUnsupported"),
            (b"t12", "BadLength"),
            (b"t1g30", "InvalidHex"),
            (b"t8000", "IdOutOfRange"),
            (b"T200000000", "IdOutOfRange"),
            (b"t1239", "DlcOutOfRange"),
            (b"t1231A", "BadLength"),
            (b"t1231AB1", "BadLength"),
            (b"t1231ZZ", "InvalidHex"),
            (b"t1230EA60", "TimestampOutOfRange"),
        ] {
            let err = decode_frame::<CanFrame>(line).unwrap_err();
            assert!(format!("{err:?}").starts_with(want), "{line:?}: {err:?}");
        }
    }
}
