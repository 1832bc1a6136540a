//! Driver side: bytes from the box in arbitrary chunks → complete answers.
//!
//! An answer is complete at an LF that is not preceded by a space; every line of a multi-line
//! answer but the last ends in SPACE LF. The one-byte `#7` answers (0xB1 LF, 0xB0 LF) follow
//! the same rule. The assembler keeps the whole answer in a buffer of fixed capacity that it
//! allocates once; it never grows, so steady state allocates nothing. An answer longer than the
//! capacity yields [`AnswerError::TooLong`] once and the assembler resynchronises at the end of
//! that answer. Stray control bytes (NUL and the like, never LF) before the first byte of an
//! answer are dropped and counted, so noise after a reboot or a timeout does not wedge it.
//! A host that timed out should still [`reset`](AnswerAssembler::reset) before its next query.

use super::AnswerError;

/// Default capacity: room for the longest answer we expect (`HPA?` lists every parameter).
pub const DEFAULT_ANSWER_CAPACITY: usize = 64 * 1024;

/// Assembles complete answers from a byte stream.
///
/// ```
/// use pum_protocols::gcs::AnswerAssembler;
/// let mut asm = AnswerAssembler::new();
/// let mut input: &[u8] = b"1=5.0000000\n1 \n2\n\xb1\n";
/// let mut answers = Vec::new();
/// while let Some(answer) = asm.feed(&mut input) {
///     answers.push(answer.unwrap().to_vec());
/// }
/// assert_eq!(answers, [&b"1=5.0000000"[..], b"1 \n2", b"\xb1"]);
/// ```
/// Not `Clone`: a clone of the buffer would lose its reserved capacity and allocate later.
#[derive(Debug)]
pub struct AnswerAssembler {
    buf: Vec<u8>,
    capacity: usize,
    /// `buf` holds an answer that was handed out; clear it before taking the next byte.
    handed_out: bool,
    /// Dropping the rest of an over-long answer; the value is the last byte seen.
    skipping: Option<u8>,
    stray: u64,
}

impl Default for AnswerAssembler {
    fn default() -> Self {
        Self::new()
    }
}

impl AnswerAssembler {
    /// An assembler with [`DEFAULT_ANSWER_CAPACITY`].
    pub fn new() -> Self {
        Self::with_capacity(DEFAULT_ANSWER_CAPACITY)
    }

    /// An assembler that holds answers of up to `capacity` bytes (without the final LF).
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            buf: Vec::with_capacity(capacity),
            capacity,
            handed_out: false,
            skipping: None,
            stray: 0,
        }
    }

    /// Consumes bytes from the front of `input` until an answer is complete (returned without
    /// its final LF; internal lines keep their SPACE LF) or an over-long answer is detected, or
    /// `input` is used up (`None`: call again with more bytes).
    pub fn feed(&mut self, input: &mut &[u8]) -> Option<Result<&[u8], AnswerError>> {
        if self.handed_out {
            self.buf.clear();
            self.handed_out = false;
        }
        loop {
            if let Some(last) = self.skipping
                && !self.skip_overflow(input, last)
            {
                return None;
            }
            if self.buf.is_empty() {
                let stray = input
                    .iter()
                    .take_while(|&&b| b < 0x20 && b != b'\n')
                    .count();
                self.stray += stray as u64;
                *input = &input[stray..];
            }
            if input.is_empty() {
                return None;
            }
            let (chunk, lf) = match memchr::memchr(b'\n', input) {
                Some(i) => (&input[..i], true),
                None => (&input[..], false),
            };
            let consumed = chunk.len() + usize::from(lf);
            if self.buf.len() + chunk.len() > self.capacity {
                let last = chunk.last().or(self.buf.last()).copied().unwrap_or(0);
                *input = &input[consumed..];
                self.buf.clear();
                self.skipping = match (lf, last) {
                    (true, b' ') => Some(b'\n'),
                    (true, _) => None,
                    (false, last) => Some(last),
                };
                return Some(Err(AnswerError::TooLong { max: self.capacity }));
            }
            self.buf.extend_from_slice(chunk);
            *input = &input[consumed..];
            if !lf {
                return None;
            }
            if self.buf.last() != Some(&b' ') {
                self.handed_out = true;
                return Some(Ok(&self.buf));
            }
            if self.buf.len() == self.capacity {
                self.buf.clear();
                self.skipping = Some(b'\n');
                return Some(Err(AnswerError::TooLong { max: self.capacity }));
            }
            self.buf.push(b'\n');
        }
    }

    /// Drops bytes of an over-long answer up to its end. Returns true when the end was found,
    /// false when `input` ran out first.
    fn skip_overflow(&mut self, input: &mut &[u8], mut last: u8) -> bool {
        while let Some(i) = memchr::memchr(b'\n', input) {
            let before = if i > 0 { input[i - 1] } else { last };
            *input = &input[i + 1..];
            if before != b' ' {
                self.skipping = None;
                return true;
            }
            last = b'\n';
        }
        if let Some(&b) = input.last() {
            last = b;
        }
        *input = &[];
        self.skipping = Some(last);
        false
    }

    /// Drops any partial answer (after a timeout, before a query) and returns how many bytes
    /// it held.
    pub fn reset(&mut self) -> usize {
        let dropped = self.pending().len();
        self.buf.clear();
        self.handed_out = false;
        self.skipping = None;
        dropped
    }

    /// The bytes of the answer collected so far (empty if none is in progress).
    pub fn pending(&self) -> &[u8] {
        if self.handed_out { &[] } else { &self.buf }
    }

    /// True if no partial answer is held (nothing to drain).
    pub fn is_idle(&self) -> bool {
        self.pending().is_empty() && self.skipping.is_none()
    }

    /// How many stray control bytes were dropped before answers since creation.
    pub fn stray_bytes(&self) -> u64 {
        self.stray
    }

    /// The capacity this assembler was made with.
    pub fn capacity(&self) -> usize {
        self.capacity
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all(asm: &mut AnswerAssembler, mut input: &[u8]) -> Vec<Result<Vec<u8>, AnswerError>> {
        let mut out = Vec::new();
        while let Some(r) = asm.feed(&mut input) {
            out.push(r.map(<[u8]>::to_vec));
        }
        out
    }

    #[test]
    fn continuation_rule_across_chunks() {
        let mut asm = AnswerAssembler::new();
        let stream = b"1 \n2\n10\n";
        let mut got = Vec::new();
        for b in stream {
            got.extend(all(&mut asm, &[*b]));
        }
        assert_eq!(got, [Ok(b"1 \n2".to_vec()), Ok(b"10".to_vec())]);
    }

    #[test]
    fn empty_answer_and_stray_bytes() {
        let mut asm = AnswerAssembler::new();
        assert_eq!(
            all(&mut asm, b"\n\0\0\x130\n"),
            [Ok(vec![]), Ok(b"0".to_vec())]
        );
        assert_eq!(asm.stray_bytes(), 3);
    }

    #[test]
    fn overlong_answer_errors_once_then_resyncs() {
        let mut asm = AnswerAssembler::with_capacity(8);
        let got = all(&mut asm, b"0123456789 \nABCDEFGHIJ \nend\n1=1\n");
        assert_eq!(
            got,
            [Err(AnswerError::TooLong { max: 8 }), Ok(b"1=1".to_vec())]
        );
        // Split at every point, also when the SPACE and the LF arrive apart.
        let stream = b"0123456789 \nAB\n1=1\n";
        for cut in 0..stream.len() {
            let mut asm = AnswerAssembler::with_capacity(8);
            let mut got = all(&mut asm, &stream[..cut]);
            got.extend(all(&mut asm, &stream[cut..]));
            assert_eq!(
                got,
                [Err(AnswerError::TooLong { max: 8 }), Ok(b"1=1".to_vec())],
                "cut {cut}"
            );
        }
    }

    #[test]
    fn exactly_full_is_fine() {
        let mut asm = AnswerAssembler::with_capacity(4);
        assert_eq!(all(&mut asm, b"1234\n"), [Ok(b"1234".to_vec())]);
        assert_eq!(
            all(&mut asm, b"123 \n4\n5\n"),
            [Err(AnswerError::TooLong { max: 4 }), Ok(b"5".to_vec())]
        );
    }

    #[test]
    fn reset_drops_partial() {
        let mut asm = AnswerAssembler::new();
        assert!(all(&mut asm, b"1=5.00").is_empty());
        assert!(!asm.is_idle());
        assert_eq!(asm.pending(), b"1=5.00");
        assert_eq!(asm.reset(), 6);
        assert!(asm.is_idle());
        assert_eq!(all(&mut asm, b"0\n"), [Ok(b"0".to_vec())]);
    }
}
