//! Axis identifiers and the fixed-capacity lists commands and answers carry them in.

use super::CommandError;
use crate::Snippet;
use arrayvec::ArrayVec;
use core::fmt;
use core::str::FromStr;

/// Longest axis identifier accepted (GCS 2.0 allows renaming axes with short ASCII names).
pub const MAX_AXIS_LEN: usize = 8;

/// Most axes (or axis/value items) one command or answer carries. A C-867 has one axis.
pub const MAX_AXES: usize = 8;

/// Axes named in a command; empty means "all axes" where GCS allows that (`POS?`).
pub type Axes = ArrayVec<Axis, MAX_AXES>;

/// One value per axis, in the order they appear on the line (`MOV 1 2.5 2 3.0`).
pub type PerAxis<T> = ArrayVec<(Axis, T), MAX_AXES>;

/// A GCS axis identifier: 1..=8 bytes of `[A-Za-z0-9_-]`, held inline (no heap, `Copy`).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Axis {
    bytes: [u8; MAX_AXIS_LEN],
    len: u8,
}

impl Axis {
    /// Axis `1`, the only axis of a C-867.
    pub const ONE: Axis = Axis::single_digit(1);

    /// Axis `n` for a single digit 1..=9 (`Axis::digit(2)` is axis `2`); `None` otherwise.
    pub const fn digit(n: u8) -> Option<Axis> {
        if n >= 1 && n <= 9 {
            Some(Axis::single_digit(n))
        } else {
            None
        }
    }

    const fn single_digit(n: u8) -> Axis {
        let mut bytes = [0; MAX_AXIS_LEN];
        bytes[0] = b'0' + n;
        Axis { bytes, len: 1 }
    }

    /// Checks and copies an identifier.
    pub fn new(name: &str) -> Result<Axis, CommandError> {
        Self::from_bytes(name.as_bytes()).ok_or_else(|| CommandError::InvalidAxis {
            text: Snippet::from(name),
        })
    }

    /// Checks and copies an identifier from wire bytes; `None` if empty, too long or not
    /// `[A-Za-z0-9_-]`.
    pub fn from_bytes(name: &[u8]) -> Option<Axis> {
        if name.is_empty()
            || name.len() > MAX_AXIS_LEN
            || !name
                .iter()
                .all(|b| b.is_ascii_alphanumeric() || *b == b'_' || *b == b'-')
        {
            return None;
        }
        let mut bytes = [0; MAX_AXIS_LEN];
        bytes[..name.len()].copy_from_slice(name);
        Some(Axis {
            bytes,
            len: name.len() as u8,
        })
    }

    /// A list of just this axis (`POS? 1`).
    pub fn only(self) -> Axes {
        let mut axes = Axes::new();
        axes.push(self);
        axes
    }

    /// A one-item per-axis list (`MOV 1 2.5`).
    pub fn with<T>(self, value: T) -> PerAxis<T> {
        let mut items = PerAxis::new();
        items.push((self, value));
        items
    }

    /// The identifier as text.
    pub fn as_str(&self) -> &str {
        // Only ASCII is ever stored.
        core::str::from_utf8(self.as_bytes()).unwrap_or("")
    }

    /// The identifier as wire bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..usize::from(self.len)]
    }
}

impl Default for Axis {
    fn default() -> Self {
        Axis::ONE
    }
}

impl FromStr for Axis {
    type Err = CommandError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Axis::new(s)
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl fmt::Debug for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Axis({})", self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_short_ascii_names() {
        assert_eq!(Axis::new("1").unwrap(), Axis::ONE);
        assert_eq!(Axis::digit(2).unwrap().as_str(), "2");
        assert_eq!(Axis::digit(0), None);
        assert_eq!(Axis::digit(10), None);
        assert_eq!(Axis::new("X_axis-2").unwrap().as_str(), "X_axis-2");
        assert_eq!(format!("{:?}", Axis::ONE), "Axis(1)");
    }

    #[test]
    fn refuses_bad_names() {
        for bad in ["", "123456789", "1=", "a b", "ä", "1\n", "ALL?"] {
            assert!(Axis::new(bad).is_err(), "{bad:?}");
        }
    }
}
