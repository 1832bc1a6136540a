//! The offending bytes of a rejected input, copied inline into an error.
//!
//! Decoders in the hot paths must not allocate, not even to report what they choked on, so every
//! error that names bad text carries a [`Snippet`]: the first [`Snippet::CAPACITY`] bytes and the
//! original length. It prints with control and non-ASCII bytes escaped (`\x04`, `\xb1`, `\r`), so
//! a log line shows exactly what came over the wire.

use core::fmt;

/// Up to [`Snippet::CAPACITY`] bytes of offending input plus its full length, held without heap.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct Snippet {
    bytes: [u8; Snippet::CAPACITY],
    kept: u8,
    len: usize,
}

impl Snippet {
    /// How many bytes of the input are kept.
    pub const CAPACITY: usize = 40;

    /// Copies the start of `text`.
    pub fn new(text: &[u8]) -> Self {
        let kept = text.len().min(Self::CAPACITY);
        let mut bytes = [0; Self::CAPACITY];
        bytes[..kept].copy_from_slice(&text[..kept]);
        Self {
            bytes,
            kept: kept as u8,
            len: text.len(),
        }
    }

    /// The kept bytes (all of the input unless [`is_truncated`](Self::is_truncated)).
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..usize::from(self.kept)]
    }

    /// Length of the original input.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True for an empty input.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// True when the input was longer than [`Snippet::CAPACITY`].
    pub fn is_truncated(&self) -> bool {
        self.len > usize::from(self.kept)
    }
}

impl From<&[u8]> for Snippet {
    fn from(text: &[u8]) -> Self {
        Self::new(text)
    }
}

impl From<&str> for Snippet {
    fn from(text: &str) -> Self {
        Self::new(text.as_bytes())
    }
}

impl fmt::Display for Snippet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for &b in self.as_bytes() {
            match b {
                b'\n' => f.write_str("\\n")?,
                b'\r' => f.write_str("\\r")?,
                b'\t' => f.write_str("\\t")?,
                b'\\' => f.write_str("\\\\")?,
                b'"' => f.write_str("\\\"")?,
                0x20..=0x7e => fmt::Write::write_char(f, char::from(b))?,
                _ => write!(f, "\\x{b:02x}")?,
            }
        }
        if self.is_truncated() {
            write!(f, "…({} bytes)", self.len)?;
        }
        Ok(())
    }
}

impl fmt::Debug for Snippet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "\"{self}\"")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_control_and_high_bytes() {
        let s = Snippet::new(b"POS? 1\r\x04\xb1\"");
        assert_eq!(s.to_string(), "POS? 1\\r\\x04\\xb1\\\"");
        assert_eq!(format!("{s:?}"), "\"POS? 1\\r\\x04\\xb1\\\"\"");
    }

    #[test]
    fn truncates_long_input_and_keeps_length() {
        let long = [b'A'; 100];
        let s = Snippet::new(&long);
        assert!(s.is_truncated());
        assert_eq!(s.len(), 100);
        assert_eq!(s.as_bytes().len(), Snippet::CAPACITY);
        assert!(s.to_string().ends_with("…(100 bytes)"));
    }
}
