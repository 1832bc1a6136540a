//! The open-loop drive value of `SMO`: an integer in −32766…+32766, roughly linear in drive
//! voltage, ±32766 ≈ ±10 V (gcs-c867.md, "Driving the motor from an external loop").
//!
//! The full scale is fixed by the output stage. Parameter 0x9 (maximum motor output) is a
//! *clamp*, not a scale: lowering it limits the voltage the box will apply, it does not change
//! what one SMO count is worth. A law that computes volts for a plant with T = 4940 mm/s² per
//! volt would otherwise be wrong by the ratio of the two.

/// SMO value that corresponds to [`FULL_SCALE_VOLTS`].
pub const SMO_FULL_SCALE: i32 = 32766;
/// Drive voltage at [`SMO_FULL_SCALE`], V.
pub const FULL_SCALE_VOLTS: f64 = 10.0;
/// Parameter id of the maximum motor output.
pub const MAX_MOTOR_OUTPUT_PARAM: u32 = 0x9;

/// Volts for an SMO value (no clamping: the value is what it is).
pub fn volts_from_smo(smo: i32) -> f64 {
    f64::from(smo) * FULL_SCALE_VOLTS / f64::from(SMO_FULL_SCALE)
}

/// The largest |SMO| the box accepts given parameter 0x9.
pub fn smo_bound(max_output: i32) -> i32 {
    max_output.clamp(0, SMO_FULL_SCALE)
}

/// The SMO value for `volts`: rounded to the nearest count, clamped to ±[`smo_bound`]. NaN
/// gives 0 (no drive), never a full-scale kick.
pub fn smo_from_volts(volts: f64, max_output: i32) -> i32 {
    let bound = smo_bound(max_output);
    if volts.is_nan() {
        return 0;
    }
    let counts = (volts * f64::from(SMO_FULL_SCALE) / FULL_SCALE_VOLTS).round();
    counts.clamp(-f64::from(bound), f64::from(bound)) as i32
}

/// `volts` as the box will apply it: quantised to one SMO count and clamped.
pub fn quantize_volts(volts: f64, max_output: i32) -> f64 {
    volts_from_smo(smo_from_volts(volts, max_output))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_scale_is_ten_volts_both_ways() {
        assert_eq!(smo_from_volts(10.0, 32767), 32766);
        assert_eq!(smo_from_volts(-10.0, 32767), -32766);
        assert_eq!(volts_from_smo(32766), 10.0);
        assert_eq!(volts_from_smo(-16383), -5.0);
    }

    #[test]
    fn parameter_0x9_clamps_but_does_not_scale() {
        assert_eq!(smo_from_volts(10.0, 16383), 16383);
        assert_eq!(smo_from_volts(2.0, 16383), 6553);
        assert_eq!(smo_from_volts(-12.0, 40000), -32766);
        assert_eq!(smo_from_volts(1.0, -5), 0);
    }

    #[test]
    fn rounding_is_to_the_nearest_count_and_nan_is_no_drive() {
        let one_count = FULL_SCALE_VOLTS / f64::from(SMO_FULL_SCALE);
        assert_eq!(smo_from_volts(0.49 * one_count, 32766), 0);
        assert_eq!(smo_from_volts(0.51 * one_count, 32766), 1);
        assert_eq!(smo_from_volts(-0.51 * one_count, 32766), -1);
        assert_eq!(smo_from_volts(f64::NAN, 32766), 0);
        assert_eq!(smo_from_volts(f64::INFINITY, 32766), 32766);
        assert!((quantize_volts(1.23456, 32767) - 1.23456).abs() <= one_count / 2.0);
    }
}
