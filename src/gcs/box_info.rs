//! What a connected C-867 says about itself and its stage, as `probe` reports it.

use pum_protocols::gcs::error_code;

/// The box's error register as `ERR?` answered it, with the code's meaning.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct ErrorState {
    /// The code (0 = no error; negative codes come from real firmware).
    pub code: i32,
    /// PI's symbolic name (`STOP`), or `UNKNOWN` for a code not in the table.
    pub name: &'static str,
    /// What it means.
    pub meaning: &'static str,
}

impl ErrorState {
    /// The state for a code, looked up in the GCS error table.
    pub fn from_code(code: i32) -> ErrorState {
        match error_code::lookup(code) {
            Some(info) => ErrorState {
                code,
                name: info.name,
                meaning: info.meaning,
            },
            None => ErrorState {
                code,
                name: "UNKNOWN",
                meaning: "not in the GCS error table",
            },
        }
    }

    /// True for code 0.
    pub fn is_ok(&self) -> bool {
        self.code == 0
    }
}

/// The soft travel range (`TMN?`/`TMX?`), in stage coordinates.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct TravelLimits {
    /// Lowest commandable position, mm.
    pub min_mm: f64,
    /// Highest commandable position, mm.
    pub max_mm: f64,
}

impl TravelLimits {
    /// True when `position_mm` lies inside the range (ends included).
    pub fn contains(&self, position_mm: f64) -> bool {
        (self.min_mm..=self.max_mm).contains(&position_mm)
    }
}

/// Everything `probe` reports about the box.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct BoxInfo {
    /// The port it was reached on.
    pub port: String,
    /// The link (`usb`, `rs232:115200`).
    pub link: String,
    /// `*IDN?` field 1.
    pub vendor: String,
    /// `*IDN?` field 2, e.g. `C-867.160`.
    pub model: String,
    /// `*IDN?` field 3.
    pub serial_number: String,
    /// `*IDN?` field 4.
    pub firmware: String,
    /// `CSV?`, e.g. `2.0`.
    pub syntax_version: String,
    /// `SAI?`: the axes the box has.
    pub axes: Vec<String>,
    /// The axis this driver drives (the first; a C-867 has one).
    pub axis: String,
    /// `CST?`: the stage type configured for the axis, e.g. `M-663.465`.
    pub stage: String,
    /// `TMN?`/`TMX?`.
    pub travel: TravelLimits,
    /// Parameter 0x9 (`SPA?`): the maximum motor output, a clamp on |SMO| (32766 = 10 V).
    pub max_motor_output: i32,
    /// `SVO?`: the box's own servo loop is on.
    pub servo_on: bool,
    /// `FRF?`: the axis is referenced.
    pub referenced: bool,
    /// The error register as read at connect (`ERR?` reads and clears it).
    pub error_at_connect: ErrorState,
    /// The error register after these queries.
    pub error: ErrorState,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_are_looked_up_and_unknown_ones_say_so() {
        let stop = ErrorState::from_code(10);
        assert_eq!((stop.name, stop.is_ok()), ("STOP", false));
        assert_eq!(ErrorState::from_code(4).name, "UNKNOWN");
        assert!(ErrorState::from_code(0).is_ok());
        let limits = TravelLimits {
            min_mm: 0.0,
            max_mm: 18.0,
        };
        assert!(limits.contains(18.0) && !limits.contains(-0.001));
    }
}
