//! Bytes in arbitrary chunks → slcan lines, each with the terminator that ended it (CR or BEL).
//!
//! Bounded by a fixed inline buffer; a line longer than [`LINE_CAPACITY`] yields
//! [`SlcanError::LineTooLong`] once and is dropped up to the next CR or BEL.

use super::SlcanError;

/// Longest line held. Classic frame lines are at most 30 bytes before the CR; the room above
/// that lets a CAN FD line (up to 142) through whole, so it is refused by name
/// ([`SlcanError::FdUnsupported`]) rather than as over-long.
pub const LINE_CAPACITY: usize = 160;

/// What ended a line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Terminator {
    /// CR (0x0D): end of a command, frame or OK reply.
    Cr,
    /// BEL (0x07): the adapter's error reply.
    Bel,
}

/// One line, without its terminator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Line<'a> {
    /// The bytes before the terminator (empty for a bare CR or BEL).
    pub text: &'a [u8],
    /// CR or BEL.
    pub terminator: Terminator,
}

/// Splits an slcan byte stream into lines.
///
/// ```
/// use pum_protocols::slcan::{LineSplitter, Terminator};
/// let mut s = LineSplitter::new();
/// let mut input: &[u8] = b"C\rS8\r\rO\rO\r";
/// let mut lines = Vec::new();
/// while let Some(line) = s.feed(&mut input) {
///     lines.push(line.unwrap().text.to_vec());
/// }
/// assert_eq!(lines, [&b"C"[..], b"S8", b"", b"O", b"O"]);
/// ```
#[derive(Debug, Clone)]
pub struct LineSplitter {
    buf: [u8; LINE_CAPACITY],
    len: usize,
    handed_out: bool,
    skipping: bool,
}

impl Default for LineSplitter {
    fn default() -> Self {
        Self::new()
    }
}

impl LineSplitter {
    /// An empty splitter.
    pub const fn new() -> Self {
        Self {
            buf: [0; LINE_CAPACITY],
            len: 0,
            handed_out: false,
            skipping: false,
        }
    }

    /// Consumes bytes from the front of `input` until a line is complete or an over-long line
    /// is detected; `None` when `input` is used up.
    pub fn feed(&mut self, input: &mut &[u8]) -> Option<Result<Line<'_>, SlcanError>> {
        if self.handed_out {
            self.len = 0;
            self.handed_out = false;
        }
        loop {
            if input.is_empty() {
                return None;
            }
            let end = memchr::memchr2(b'\r', 0x07, input);
            let chunk = &input[..end.unwrap_or(input.len())];
            let terminator = end.map(|i| {
                if input[i] == b'\r' {
                    Terminator::Cr
                } else {
                    Terminator::Bel
                }
            });
            *input = &input[chunk.len() + usize::from(end.is_some())..];
            if self.skipping {
                if terminator.is_some() {
                    self.skipping = false;
                }
                continue;
            }
            if self.len + chunk.len() > LINE_CAPACITY {
                self.len = 0;
                self.skipping = terminator.is_none();
                return Some(Err(SlcanError::LineTooLong { max: LINE_CAPACITY }));
            }
            self.buf[self.len..self.len + chunk.len()].copy_from_slice(chunk);
            self.len += chunk.len();
            if let Some(terminator) = terminator {
                self.handed_out = true;
                return Some(Ok(Line {
                    text: &self.buf[..self.len],
                    terminator,
                }));
            }
        }
    }

    /// The partial line received so far.
    pub fn pending(&self) -> &[u8] {
        if self.handed_out {
            &[]
        } else {
            &self.buf[..self.len]
        }
    }

    /// Drops any partial line; returns how many bytes it held.
    pub fn reset(&mut self) -> usize {
        let dropped = self.pending().len();
        self.len = 0;
        self.handed_out = false;
        self.skipping = false;
        dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(
        s: &mut LineSplitter,
        mut input: &[u8],
    ) -> Vec<Result<(Vec<u8>, Terminator), SlcanError>> {
        let mut out = Vec::new();
        while let Some(r) = s.feed(&mut input) {
            out.push(r.map(|l| (l.text.to_vec(), l.terminator)));
        }
        out
    }

    #[test]
    fn cr_and_bel_end_lines() {
        let mut s = LineSplitter::new();
        assert_eq!(
            all(&mut s, b"\x07t0800\rV10"),
            [
                Ok((vec![], Terminator::Bel)),
                Ok((b"t0800".to_vec(), Terminator::Cr))
            ]
        );
        assert_eq!(s.pending(), b"V10");
        assert_eq!(
            all(&mut s, b"13\r"),
            [Ok((b"V1013".to_vec(), Terminator::Cr))]
        );
    }

    #[test]
    fn overlong_lines_resync() {
        let mut s = LineSplitter::new();
        let mut stream = vec![b'x'; LINE_CAPACITY * 2 + 3];
        stream.extend_from_slice(b"\rO\r");
        for cut in [
            0,
            1,
            LINE_CAPACITY,
            LINE_CAPACITY + 1,
            stream.len() - 3,
            stream.len() - 2,
        ] {
            let mut got = all(&mut s, &stream[..cut]);
            got.extend(all(&mut s, &stream[cut..]));
            assert_eq!(
                got,
                [
                    Err(SlcanError::LineTooLong { max: LINE_CAPACITY }),
                    Ok((b"O".to_vec(), Terminator::Cr))
                ],
                "cut {cut}"
            );
        }
        let exact = [b'y'; LINE_CAPACITY];
        let mut line = exact.to_vec();
        line.push(b'\r');
        assert_eq!(all(&mut s, &line), [Ok((exact.to_vec(), Terminator::Cr))]);
    }
}
