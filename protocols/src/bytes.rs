//! Small byte helpers shared by the codecs: a writer over a caller's fixed buffer, hex digits,
//! decimal integers. Crate-private; nothing here allocates.

use core::fmt;

/// Upper-case hex digits, the spelling slcan, candump and PI's `0x` values use on output.
pub(crate) const HEX_UPPER: &[u8; 16] = b"0123456789ABCDEF";

/// The buffer given to a [`SliceWriter`] is too small for what is being written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Full;

/// Writes into a caller's fixed buffer and knows how much it wrote.
pub(crate) struct SliceWriter<'a> {
    buf: &'a mut [u8],
    len: usize,
}

impl<'a> SliceWriter<'a> {
    pub(crate) fn new(buf: &'a mut [u8]) -> Self {
        Self { buf, len: 0 }
    }

    pub(crate) fn push(&mut self, b: u8) -> Result<(), Full> {
        let slot = self.buf.get_mut(self.len).ok_or(Full)?;
        *slot = b;
        self.len += 1;
        Ok(())
    }

    pub(crate) fn extend(&mut self, bytes: &[u8]) -> Result<(), Full> {
        let end = self.len.checked_add(bytes.len()).ok_or(Full)?;
        self.buf
            .get_mut(self.len..end)
            .ok_or(Full)?
            .copy_from_slice(bytes);
        self.len = end;
        Ok(())
    }

    /// Writes the low `digits` nibbles of `value`, most significant first, upper case.
    pub(crate) fn hex(&mut self, value: u64, digits: u32) -> Result<(), Full> {
        for i in (0..digits).rev() {
            let nibble = (value >> (4 * i)) & 0xf;
            self.push(HEX_UPPER[nibble as usize])?;
        }
        Ok(())
    }

    /// Writes `value` in decimal, zero-padded to at least `width` digits.
    pub(crate) fn decimal(&mut self, value: u64, width: usize) -> Result<(), Full> {
        let mut digits = [0u8; 20];
        let text = decimal_digits(value, &mut digits);
        for _ in text.len()..width {
            self.push(b'0')?;
        }
        self.extend(text)
    }

    /// The bytes written so far, with the lifetime of the underlying buffer.
    pub(crate) fn into_written(self) -> &'a [u8] {
        &self.buf[..self.len]
    }
}

impl fmt::Write for SliceWriter<'_> {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.extend(s.as_bytes()).map_err(|_| fmt::Error)
    }
}

/// Decimal digits of `value` in `buf`, returned as the used tail.
pub(crate) fn decimal_digits(mut value: u64, buf: &mut [u8; 20]) -> &[u8] {
    let mut i = buf.len();
    loop {
        i -= 1;
        buf[i] = b'0' + (value % 10) as u8;
        value /= 10;
        if value == 0 {
            break;
        }
    }
    &buf[i..]
}

/// Appends `value` in decimal to `out` (signed).
pub(crate) fn push_decimal_i64(out: &mut Vec<u8>, value: i64) {
    if value < 0 {
        out.push(b'-');
    }
    let mut digits = [0u8; 20];
    out.extend_from_slice(decimal_digits(value.unsigned_abs(), &mut digits));
}

/// Appends `value` in upper-case hex without leading zeros (at least one digit).
pub(crate) fn push_hex_u64(out: &mut Vec<u8>, value: u64) {
    let digits = (64 - value.leading_zeros()).div_ceil(4).max(1);
    for i in (0..digits).rev() {
        out.push(HEX_UPPER[((value >> (4 * i)) & 0xf) as usize]);
    }
}

/// The value of one hex digit, either case.
pub(crate) const fn hex_value(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

/// Parses 1..=16 hex digits (either case) into a `u64`; `None` on any other byte or length.
pub(crate) fn parse_hex(text: &[u8]) -> Option<u64> {
    if text.is_empty() || text.len() > 16 {
        return None;
    }
    text.iter()
        .try_fold(0u64, |acc, &b| Some((acc << 4) | u64::from(hex_value(b)?)))
}

/// Parses 1..=19 decimal digits (no sign) into a `u64`; `None` on anything else.
pub(crate) fn parse_decimal_u64(text: &[u8]) -> Option<u64> {
    if text.is_empty() || text.len() > 19 {
        return None;
    }
    text.iter().try_fold(0u64, |acc, &b| {
        b.is_ascii_digit().then(|| acc * 10 + u64::from(b - b'0'))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writer_refuses_to_overrun() {
        let mut buf = [0u8; 3];
        let mut w = SliceWriter::new(&mut buf);
        assert_eq!(w.extend(b"ab"), Ok(()));
        assert_eq!(w.extend(b"cd"), Err(Full));
        assert_eq!(w.push(b'c'), Ok(()));
        assert_eq!(w.push(b'd'), Err(Full));
        assert_eq!(w.into_written(), b"abc");
    }

    #[test]
    fn hex_and_decimal() {
        let mut v = Vec::new();
        push_hex_u64(&mut v, 0x9000);
        v.push(b' ');
        push_hex_u64(&mut v, 0);
        v.push(b' ');
        push_decimal_i64(&mut v, i64::MIN);
        assert_eq!(v, b"9000 0 -9223372036854775808");
        assert_eq!(parse_hex(b"1fFf"), Some(0x1fff));
        assert_eq!(parse_hex(b""), None);
        assert_eq!(parse_hex(b"0x1"), None);
        assert_eq!(parse_decimal_u64(b"0042"), Some(42));
        assert_eq!(parse_decimal_u64(b"-1"), None);
    }
}
