//! The least e_max a causal controller can reach on a triangle wave with |u| ≤ 10 V on (47).
//!
//! Assumption (the best case for a controller without preview of the reference): it tracks
//! perfectly up to a corner — x = A, x' = s = 4Af, held there by u = (b_n s + k_n A)/T — and at the
//! corner instant it reverses with full drive, u = −10 V, which it keeps until the slider moves at
//! the new slope −s. Until then e' = x' + s > 0, so the error grows; it peaks exactly when x' = −s,
//! and no admissible input makes it peak lower (any u > −10 V decelerates less). Nothing can act
//! before the corner without knowing it is coming. The bottom corner is the mirror image
//! ((x, x', u) → (−x, −x', −u) maps (47) onto itself), so one corner gives the bound.
//!
//! The reversal is propagated with the exact discretisation of (47) ([`ZohModel`]) over the
//! elapsed time, and the instant x' = −s is found by bisection to 1e-15 s: the figure has no
//! integration error. control.md quotes ≈ 0.061 mm at 5 Hz and 0.234 mm at 10 Hz for ±2 mm.
//!
//! The assumption matters: a controller that lags by a steady δ on the flanks (also causal) meets
//! the corner δ short and overshoots by about bound − δ, so max |e| can be split to about half
//! the bound ([`triangle_lag_split_bound_mm`]). Both are reported. Both bound the continuous error;
//! an error sampled at 1 kHz can read up to ½·|x''|·(Ts/2)² ≈ 4–5 µm lower at its peak.

use crate::control::{NominalPlant, U_MAX_V, ZohModel};

/// The bound for a triangle of amplitude `amplitude_mm` (peak deviation, ±A) at `frequency_hz` on
/// `plant` with the drive limited to ±10 V (mm), for a controller that tracks perfectly up to the
/// corner. `None` if the wave cannot be tracked at all: its slope needs more than 10 V, or the
/// slider cannot reverse within half a period.
pub fn triangle_error_bound_mm(
    plant: NominalPlant,
    amplitude_mm: f64,
    frequency_hz: f64,
) -> Option<f64> {
    Corner::new(plant, amplitude_mm, frequency_hz)?.peak_error_mm(0.0)
}

/// The least max |e| of a controller that may also *lag* by a steady δ on the flanks (still no
/// preview): it arrives at the corner δ short (e = −δ), so the overshoot peaks at about
/// bound − δ, while the flanks cost δ. The best δ balances the two, max(δ, peak(δ)) with
/// peak(δ) = δ, found by bisection: about half of [`triangle_error_bound_mm`]. This is the bound on
/// max |e| over every causal controller of this kind; the perfect-tracking bound is the one a
/// controller that does not lag must respect.
pub fn triangle_lag_split_bound_mm(
    plant: NominalPlant,
    amplitude_mm: f64,
    frequency_hz: f64,
) -> Option<f64> {
    let corner = Corner::new(plant, amplitude_mm, frequency_hz)?;
    let peak0 = corner.peak_error_mm(0.0)?;
    let (mut lo, mut hi) = (0.0, peak0);
    while hi - lo > 1e-12 {
        let lag = 0.5 * (lo + hi);
        if corner.peak_error_mm(lag)? > lag {
            lo = lag;
        } else {
            hi = lag;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The top corner of a triangle on (47): x = A, slope s = 4Af.
struct Corner {
    plant: NominalPlant,
    amplitude_mm: f64,
    slope_mm_s: f64,
    half_period_s: f64,
}

impl Corner {
    fn new(plant: NominalPlant, amplitude_mm: f64, frequency_hz: f64) -> Option<Self> {
        let a = amplitude_mm.abs();
        let s = 4.0 * a * frequency_hz.abs();
        // Perfect tracking up to the corner needs this drive on the rising flank (peak at x = A).
        let hold_v = (plant.damping * s + plant.stiffness * a) / plant.force_constant;
        if hold_v > U_MAX_V {
            return None;
        }
        Some(Self {
            plant,
            amplitude_mm: a,
            slope_mm_s: s,
            half_period_s: if s > 0.0 {
                0.5 / frequency_hz.abs()
            } else {
                0.0
            },
        })
    }

    /// (x, x') `elapsed_s` after the corner under −10 V, from x = A − lag, x' = s.
    fn reverse(&self, lag_mm: f64, elapsed_s: f64) -> (f64, f64) {
        ZohModel::new(self.plant, elapsed_s).propagate(
            self.amplitude_mm - lag_mm,
            self.slope_mm_s,
            -U_MAX_V,
        )
    }

    /// The peak of e = x − x_d after the corner, where x' = −s; `None` if the slider cannot
    /// reverse within half a period.
    fn peak_error_mm(&self, lag_mm: f64) -> Option<f64> {
        let s = self.slope_mm_s;
        if s.is_nan() || s <= 0.0 {
            return Some(0.0);
        }
        if self.reverse(lag_mm, self.half_period_s).1 > -s {
            return None;
        }
        let (mut lo, mut hi) = (0.0, self.half_period_s);
        while hi - lo > 1e-15 {
            let mid = 0.5 * (lo + hi);
            if self.reverse(lag_mm, mid).1 > -s {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (x, _) = self.reverse(lag_mm, hi);
        Some(x - (self.amplitude_mm - s * hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_control_md_for_two_millimetres() {
        let at = |f| triangle_error_bound_mm(NominalPlant::PAPER, 2.0, f).unwrap();
        assert!((at(5.0) - 0.061).abs() < 0.001, "{}", at(5.0));
        assert!((at(10.0) - 0.234).abs() < 0.001, "{}", at(10.0));
        assert!(at(1.0) < at(5.0) && at(1.0) > 0.0);
    }

    #[test]
    fn matches_a_brute_force_integration() {
        // Independent check: fine forward steps of the exact model, max of e along the way.
        let plant = NominalPlant::PAPER;
        let (a, f) = (1.0, 10.0);
        let s = 4.0 * a * f;
        let step = ZohModel::new(plant, 1e-7);
        let (mut x, mut v, mut t, mut e_max) = (a, s, 0.0, 0.0f64);
        while v > -s - 1.0 {
            (x, v) = step.propagate(x, v, -10.0);
            t += 1e-7;
            e_max = e_max.max(x - (a - s * t));
        }
        let bound = triangle_error_bound_mm(plant, a, f).unwrap();
        assert!((bound - e_max).abs() < 1e-9, "{bound} vs {e_max}");
    }

    #[test]
    fn lagging_splits_the_error_about_in_half() {
        for f in [1.0, 5.0, 10.0] {
            let full = triangle_error_bound_mm(NominalPlant::PAPER, 2.0, f).unwrap();
            let split = triangle_lag_split_bound_mm(NominalPlant::PAPER, 2.0, f).unwrap();
            // The spring k_n·x makes the start δ lower matter slightly less than 1:1.
            assert!(
                (split - full / 2.0).abs() < 0.01 * full,
                "{f} Hz: {split} vs {full}"
            );
        }
    }

    #[test]
    fn untrackable_waves_have_no_bound() {
        // 20 mm at 10 Hz is 800 mm/s: the slider's top speed at 10 V is 4940·10/248.4 ≈ 199 mm/s.
        assert_eq!(
            triangle_error_bound_mm(NominalPlant::PAPER, 20.0, 10.0),
            None
        );
        assert_eq!(
            triangle_lag_split_bound_mm(NominalPlant::PAPER, 20.0, 10.0),
            None
        );
        assert_eq!(
            triangle_error_bound_mm(NominalPlant::PAPER, 0.0, 10.0),
            Some(0.0)
        );
    }
}
