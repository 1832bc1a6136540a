//! A short text argument (`CST 1 M-663.465`), held inline.

use super::CommandError;
use crate::Snippet;
use arrayvec::ArrayString;
use core::fmt;

/// Longest text argument a [`Token`] holds.
pub const MAX_TOKEN_LEN: usize = 32;

/// A text argument: 1..=32 bytes of printable ASCII without spaces (GCS separates arguments
/// by spaces, so a token can never contain one).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Token(ArrayString<MAX_TOKEN_LEN>);

impl Token {
    /// Checks and copies a text argument.
    pub fn new(text: &str) -> Result<Token, CommandError> {
        Self::from_bytes(text.as_bytes()).ok_or_else(|| CommandError::InvalidToken {
            text: Snippet::from(text),
        })
    }

    /// Checks and copies wire bytes; `None` if empty, too long, or not `0x21..=0x7E`.
    pub fn from_bytes(text: &[u8]) -> Option<Token> {
        if text.is_empty() || !text.iter().all(|b| (0x21..=0x7e).contains(b)) {
            return None;
        }
        let text = core::str::from_utf8(text).ok()?;
        ArrayString::from(text).ok().map(Token)
    }

    /// The text.
    pub fn as_str(&self) -> &str {
        self.0.as_str()
    }
}

impl fmt::Display for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl fmt::Debug for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Token({:?})", self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens() {
        assert_eq!(Token::new("M-663.465").unwrap().as_str(), "M-663.465");
        for bad in ["", "a b", "x\n", "é", &"x".repeat(33)] {
            assert!(Token::new(bad).is_err(), "{bad:?}");
        }
    }
}
