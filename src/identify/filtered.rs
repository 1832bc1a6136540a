//! A recording filtered once for the fits: the smoothed position, velocity and acceleration at
//! every sample, where the slider was stuck, and the intervals of motion in each direction.

use super::signals::Kernel;

/// A velocity below this is no sliding (mm/s): three Stribeck velocities of the mock (1 mm/s),
/// where its friction is within e⁻⁹ of the Coulomb level; below it the friction is not the
/// sliding friction the fit models.
pub const STICK_VELOCITY_MM_S: f64 = 3.0;

/// This many samples in a row below [`STICK_VELOCITY_MM_S`] are a stick; fewer are a reversal
/// passing through zero (at 3 V the slider reverses through ±3 mm/s in well under a sample).
pub const STICK_SAMPLES: usize = 3;

/// Half-width of the smoothing kernel (s): 10 ms, eight samples at least (cos⁸ is narrow for
/// its support: about 2 ms of standard deviation at W = 10 ms).
pub fn kernel_half_width_s(ts_s: f64) -> f64 {
    (10e-3f64).max(8.0 * ts_s)
}

/// The recording's smoothed signals.
#[derive(Debug, Clone)]
pub struct Filtered {
    pub kernel: Kernel,
    /// Sample period (s).
    pub ts_s: f64,
    /// g∗y (mm); NaN within the kernel's reach of either end.
    pub y: Vec<f64>,
    /// g'∗y (mm/s).
    pub v: Vec<f64>,
    /// g''∗y (mm/s²).
    pub a: Vec<f64>,
    /// (y_k − y_{k−1})/Ts, the encoder's raw velocity over the interval before sample k (mm/s;
    /// 0 for the first sample).
    pub raw_v: Vec<f64>,
    /// Sample k is within the kernel's reach of a stick (or of either end).
    pub near_stick: Vec<bool>,
    /// Intervals of motion in +x (s), from the encoder's raw differences.
    pub positive: Vec<(f64, f64)>,
    /// Intervals of motion in −x (s).
    pub negative: Vec<(f64, f64)>,
}

impl Filtered {
    /// Filters the encoder record `y_mm` taken every `ts_s`.
    pub fn new(y_mm: &[f64], ts_s: f64) -> Self {
        let kernel = Kernel::new(kernel_half_width_s(ts_s), ts_s);
        let n = y_mm.len();
        let reach = kernel.reach();
        let (mut y, mut v, mut a) = (vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n]);
        for k in reach..n.saturating_sub(reach) {
            (y[k], v[k], a[k]) = kernel.derivatives(y_mm, k);
        }
        // The raw velocity: the mean over [t_{k−1}, t_k] of the encoder's differences. Why not
        // the smoothed one: at a reversal the friction flips with the velocity's sign, and the
        // velocity is kinked there (friction helps the deceleration and resists the new
        // acceleration), so the smoothed velocity crosses zero late — ≈ 0.4 ms with this kernel
        // on m663 at 3 V, which made the fitted b and T 5 % low. The differences locate the
        // crossing within a fraction of a sample.
        let raw: Vec<f64> = (0..n)
            .map(|k| {
                if k == 0 {
                    0.0
                } else {
                    (y_mm[k] - y_mm[k - 1]) / ts_s
                }
            })
            .collect();
        // Sticks: runs of slow raw samples; everything within the kernel's reach of one is out,
        // and so are both ends of the record.
        let slow: Vec<bool> = raw.iter().map(|r| r.abs() < STICK_VELOCITY_MM_S).collect();
        let mut near_stick = vec![false; n];
        let mut mark = |lo: usize, hi: usize| {
            near_stick[lo.saturating_sub(reach)..(hi + reach).min(n)]
                .iter_mut()
                .for_each(|s| *s = true)
        };
        mark(0, reach.min(n));
        mark(n.saturating_sub(reach), n);
        let mut k = 1;
        while k < n {
            if !slow[k] {
                k += 1;
                continue;
            }
            let start = k;
            while k < n && slow[k] {
                k += 1;
            }
            if k - start >= STICK_SAMPLES || k == n {
                mark(start - 1, k);
            }
        }
        // Motion intervals: raw sample k covers [t_{k−1}, t_k]; between a + and a − sample the
        // switch is at the interpolated zero crossing of the raw velocity (each value placed
        // at the middle of its interval), next to a still sample at the interval's border.
        let (mut positive, mut negative) = (Vec::new(), Vec::new());
        let sign = |r: f64| {
            if r > 0.0 {
                1.0
            } else if r < 0.0 {
                -1.0
            } else {
                0.0
            }
        };
        let mut current = (sign(raw.get(1).copied().unwrap_or(0.0)), 0.0);
        for k in 2..n {
            let s = sign(raw[k]);
            if s == current.0 {
                continue;
            }
            let border = (k - 1) as f64 * ts_s;
            let at = if s != 0.0 && current.0 != 0.0 {
                let (r0, r1) = (raw[k - 1], raw[k]);
                border - 0.5 * ts_s + ts_s * r0 / (r0 - r1)
            } else {
                border
            };
            match current.0 {
                x if x > 0.0 => positive.push((current.1, at)),
                x if x < 0.0 => negative.push((current.1, at)),
                _ => {}
            }
            current = (s, at);
        }
        let end = n as f64 * ts_s;
        match current.0 {
            x if x > 0.0 => positive.push((current.1, end)),
            x if x < 0.0 => negative.push((current.1, end)),
            _ => {}
        }
        Self {
            kernel,
            ts_s,
            y,
            v,
            a,
            raw_v: raw,
            near_stick,
            positive,
            negative,
        }
    }

    /// (g∗s₊, g∗s₋) at sample k: the filtered indicators of motion in +x and −x.
    pub fn signs(&self, k: usize) -> (f64, f64) {
        (
            self.kernel.indicator(&self.positive, k),
            self.kernel.indicator(&self.negative, k),
        )
    }

    /// Sample k can be regressed on: filtered, and far from any stick.
    pub fn sliding(&self, k: usize) -> bool {
        !self.near_stick[k] && self.a[k].is_finite()
    }
}
