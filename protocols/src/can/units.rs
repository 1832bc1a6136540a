//! Counts ↔ physical units, the one place these factors live.
//!
//! Position: 1 count = 0.1 µm = 1e-4 mm (encoder TPDO, `Position` signal).
//! Force: 1 count = 1 µN = 1e-6 N, compression positive (force TPDO, `Force` signal).
//!
//! Counts → units is exact to the last bit (division by a power of ten). Units → counts rounds
//! to the nearest count (halves away from zero); a value outside the i32 range is an error
//! ([`mm_to_counts`]) or clamps to `i32::MIN`/`i32::MAX` ([`mm_to_counts_saturating`], NaN → 0)
//! for callers that prefer a bounded value to a failure.

use super::CatalogueError;

/// Millimetres per encoder count (the DBC factor of `Position`).
pub const MM_PER_COUNT: f64 = 1e-4;
/// Newtons per force count (the DBC factor of `Force`).
pub const N_PER_COUNT: f64 = 1e-6;

const COUNTS_PER_MM: f64 = 1e4;
const COUNTS_PER_N: f64 = 1e6;

/// Encoder counts → mm.
pub fn counts_to_mm(counts: i32) -> f64 {
    f64::from(counts) / COUNTS_PER_MM
}

/// mm → encoder counts, rounded to nearest; error if not finite or outside the i32 range.
pub fn mm_to_counts(mm: f64) -> Result<i32, CatalogueError> {
    to_counts(mm, COUNTS_PER_MM, "mm")
}

/// mm → encoder counts, rounded to nearest, clamped to the i32 range (NaN → 0).
pub fn mm_to_counts_saturating(mm: f64) -> i32 {
    (mm * COUNTS_PER_MM).round() as i32
}

/// Force counts (µN) → N.
pub fn micronewtons_to_n(micronewtons: i32) -> f64 {
    f64::from(micronewtons) / COUNTS_PER_N
}

/// N → force counts (µN), rounded to nearest; error if not finite or outside the i32 range.
pub fn n_to_micronewtons(n: f64) -> Result<i32, CatalogueError> {
    to_counts(n, COUNTS_PER_N, "N")
}

/// N → force counts (µN), rounded to nearest, clamped to the i32 range (NaN → 0).
pub fn n_to_micronewtons_saturating(n: f64) -> i32 {
    (n * COUNTS_PER_N).round() as i32
}

fn to_counts(value: f64, per_unit: f64, unit: &'static str) -> Result<i32, CatalogueError> {
    if !value.is_finite() {
        return Err(CatalogueError::NotFinite { value });
    }
    let counts = (value * per_unit).round();
    if counts < f64::from(i32::MIN) || counts > f64::from(i32::MAX) {
        return Err(CatalogueError::OutOfRange { value, unit });
    }
    Ok(counts as i32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions() {
        assert_eq!(counts_to_mm(200), 0.02);
        assert_eq!(counts_to_mm(-1), -0.0001);
        assert_eq!(mm_to_counts(0.02), Ok(200));
        assert_eq!(mm_to_counts(0.00005), Ok(1));
        assert_eq!(mm_to_counts(-0.00005), Ok(-1));
        assert_eq!(mm_to_counts(214_748.364_7), Ok(i32::MAX));
        assert!(matches!(
            mm_to_counts(214_748.364_8),
            Err(CatalogueError::OutOfRange { unit: "mm", .. })
        ));
        assert!(matches!(
            mm_to_counts(f64::NAN),
            Err(CatalogueError::NotFinite { .. })
        ));
        assert_eq!(mm_to_counts_saturating(1e9), i32::MAX);
        assert_eq!(mm_to_counts_saturating(f64::NAN), 0);
        assert_eq!(micronewtons_to_n(1_500_000), 1.5);
        assert_eq!(n_to_micronewtons(-0.25), Ok(-250_000));
        assert_eq!(n_to_micronewtons_saturating(-1e9), i32::MIN);
    }

    #[test]
    fn every_count_round_trips() {
        for counts in [i32::MIN, -1, 0, 1, 12_345_678, i32::MAX] {
            assert_eq!(mm_to_counts(counts_to_mm(counts)), Ok(counts));
            assert_eq!(n_to_micronewtons(micronewtons_to_n(counts)), Ok(counts));
        }
    }
}
