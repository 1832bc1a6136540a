//! Box side: bytes from the host in arbitrary chunks → complete commands.
//!
//! Lines end at LF. The single-byte commands (0x04, 0x05, 0x07, 0x08, 0x18) are recognised the
//! moment they arrive, also between the bytes of a partial line, which they leave untouched.
//! CR is not a terminator: a `\r` is part of the line and makes it fail to parse, as on a real
//! box. A line longer than [`MAX_COMMAND_LINE`] yields
//! [`CommandError::ReceiveBufferOverflow`] once and is dropped up to the next LF.

use super::{CommandError, MAX_COMMAND_LINE, SingleByte};

/// One thing received from the host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Received<'a> {
    /// A single-byte command.
    Single(SingleByte),
    /// A complete line, without its LF; parse it with
    /// [`Command::parse`](super::Command::parse).
    Line(&'a [u8]),
}

/// Splits the host's byte stream into commands, with a fixed inline buffer.
///
/// ```
/// use pum_protocols::gcs::{CommandSplitter, Received, SingleByte};
/// let mut splitter = CommandSplitter::new();
/// let mut input: &[u8] = b"POS\x07? 1\n";
/// assert_eq!(splitter.feed(&mut input), Some(Ok(Received::Single(SingleByte::Ready))));
/// assert_eq!(splitter.feed(&mut input), Some(Ok(Received::Line(b"POS? 1"))));
/// assert_eq!(splitter.feed(&mut input), None);
/// ```
#[derive(Debug, Clone)]
pub struct CommandSplitter {
    buf: [u8; MAX_COMMAND_LINE],
    len: usize,
    /// `buf` holds a line that was handed out; clear it before the next byte.
    handed_out: bool,
    /// Dropping the rest of an over-long line.
    skipping: bool,
}

impl Default for CommandSplitter {
    fn default() -> Self {
        Self::new()
    }
}

impl CommandSplitter {
    /// An empty splitter.
    pub const fn new() -> Self {
        Self {
            buf: [0; MAX_COMMAND_LINE],
            len: 0,
            handed_out: false,
            skipping: false,
        }
    }

    /// Consumes bytes from the front of `input` until a command is complete or an over-long
    /// line is detected; `None` when `input` is used up.
    pub fn feed(&mut self, input: &mut &[u8]) -> Option<Result<Received<'_>, CommandError>> {
        if self.handed_out {
            self.len = 0;
            self.handed_out = false;
        }
        while let Some((&b, rest)) = input.split_first() {
            *input = rest;
            if let Some(single) = SingleByte::from_byte(b) {
                return Some(Ok(Received::Single(single)));
            }
            if b == b'\n' {
                if self.skipping {
                    self.skipping = false;
                    self.len = 0;
                    continue;
                }
                self.handed_out = true;
                return Some(Ok(Received::Line(&self.buf[..self.len])));
            }
            if self.skipping {
                continue;
            }
            if self.len == MAX_COMMAND_LINE {
                self.skipping = true;
                self.len = 0;
                return Some(Err(CommandError::ReceiveBufferOverflow {
                    max: MAX_COMMAND_LINE,
                }));
            }
            self.buf[self.len] = b;
            self.len += 1;
        }
        None
    }

    /// The partial line received so far.
    pub fn pending(&self) -> &[u8] {
        if self.handed_out {
            &[]
        } else {
            &self.buf[..self.len]
        }
    }

    /// Drops any partial line (e.g. after the inter-character timeout, GCS error 307).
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

    fn all(s: &mut CommandSplitter, mut input: &[u8]) -> Vec<Result<String, CommandError>> {
        let mut out = Vec::new();
        while let Some(r) = s.feed(&mut input) {
            out.push(r.map(|r| match r {
                Received::Single(b) => b.name().to_owned(),
                Received::Line(l) => String::from_utf8_lossy(l).into_owned(),
            }));
        }
        out
    }

    #[test]
    fn single_bytes_do_not_disturb_a_partial_line() {
        let mut s = CommandSplitter::new();
        assert_eq!(all(&mut s, b"SMO 1 \x18-12"), [Ok("#24".to_owned())]);
        assert_eq!(s.pending(), b"SMO 1 -12");
        assert_eq!(
            all(&mut s, b"\n\x04\x05ERR?\r\n"),
            [
                Ok("SMO 1 -12".to_owned()),
                Ok("#4".to_owned()),
                Ok("#5".to_owned()),
                Ok("ERR?\r".to_owned())
            ]
        );
    }

    #[test]
    fn overlong_line_errors_once() {
        let mut s = CommandSplitter::new();
        let mut stream = vec![b'A'; MAX_COMMAND_LINE * 3];
        stream.extend_from_slice(b"\x07\nERR?\n");
        let got = all(&mut s, &stream);
        assert_eq!(
            got,
            [
                Err(CommandError::ReceiveBufferOverflow {
                    max: MAX_COMMAND_LINE
                }),
                Ok("#7".to_owned()),
                Ok("ERR?".to_owned())
            ]
        );
        let exact = [b'B'; MAX_COMMAND_LINE];
        let mut line = exact.to_vec();
        line.push(b'\n');
        assert_eq!(all(&mut s, &line), [Ok("B".repeat(MAX_COMMAND_LINE))]);
    }
}
