//! What a box says about itself: the `*IDN?` identification and the `CSV?` syntax version.

use core::fmt;

/// The `*IDN?` answer: `vendor, model, serial, firmware`.
///
/// The model is the second comma field (`C-867.160`). Fields are trimmed of spaces; if a box
/// sends more than four fields, everything after the third comma is the firmware field.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Idn {
    /// The vendor, e.g. `Physik Instrumente`.
    pub vendor: String,
    /// The model, e.g. `C-867.160`.
    pub model: String,
    /// The serial number, e.g. `0119012345`.
    pub serial: String,
    /// The firmware version, e.g. `01.300`.
    pub firmware: String,
}

impl fmt::Display for Idn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}, {}, {}, {}",
            self.vendor, self.model, self.serial, self.firmware
        )
    }
}

/// The `CSV?` answer: the GCS syntax version, `2.0` on a C-867.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SyntaxVersion {
    /// Major version.
    pub major: u16,
    /// Minor version.
    pub minor: u16,
}

impl SyntaxVersion {
    /// GCS 2.0, what a C-867 speaks.
    pub const GCS_2_0: SyntaxVersion = SyntaxVersion { major: 2, minor: 0 };
}

impl fmt::Display for SyntaxVersion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.major, self.minor)
    }
}
