//! What the emulated box says about itself.
//!
//! `*IDN?` follows the layout of PI's boxes (vendor, model, serial, firmware; the model is the
//! second comma field, which is what a host checks). The serial number and firmware version are
//! invented: the mock is not any particular unit, and a host should not act on them.

use pum_protocols::gcs::{Axis, Idn, SyntaxVersion};

/// Vendor field of `*IDN?`.
pub(crate) const VENDOR: &str = "(c)2015 Physik Instrumente (PI) GmbH & Co. KG";
/// Model field of `*IDN?`: the C-867 with USB and RS-232.
pub(crate) const MODEL: &str = "C-867.160";
/// Serial number field (invented).
pub(crate) const SERIAL: &str = "0123456789";
/// Firmware field (invented).
pub(crate) const FIRMWARE: &str = "00.042";

/// The `*IDN?` answer.
pub(crate) fn idn() -> Idn {
    Idn {
        vendor: VENDOR.to_owned(),
        model: MODEL.to_owned(),
        serial: SERIAL.to_owned(),
        firmware: FIRMWARE.to_owned(),
    }
}

/// `CSV?`: GCS 2.0.
pub(crate) const SYNTAX: SyntaxVersion = SyntaxVersion::GCS_2_0;

/// The one axis of a C-867.
pub(crate) const AXIS: Axis = Axis::ONE;

/// The daisy-chain address of the box (PI's default controller number).
pub(crate) const ADDRESS: u8 = 1;
