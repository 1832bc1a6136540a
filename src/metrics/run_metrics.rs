//! The figures of a run: e_rms, e_max, how much of the time the drive sat at its limit, and how
//! much it jumped from sample to sample.
//!
//! The paper's Tables 2 and 3 give e_rms and e_max of the tracking error; we compute them over
//! the window after the first reference period (the start-up transient is not tracking). e_rms and
//! e_max alone can deceive: AIBC + ESO with the paper's gains keeps a small error while its drive
//! chatters at ±10 V (control.md), so every run also reports the saturated fraction and the mean
//! |u_k − u_{k−1}|. The offline simulation and the runtime compute their figures with this one
//! accumulator ([`MetricsAccumulator`]), which allocates nothing and can run inside the cycle.

use serde::Serialize;

use crate::control::CycleOutput;

/// A sample is inside the window from `window_start_s − WINDOW_TOLERANCE_S` on: t_k = k·Ts is
/// rounded (1000 × 0.001 may land a few ulps either side of 1.0) and must not drop the first sample.
pub const WINDOW_TOLERANCE_S: f64 = 1e-9;

/// A drive within this much of the limit counts as saturated (the law clamps to exactly ±10 V, and
/// ±32766 SMO counts are exactly ±10 V, so only rounding needs absorbing).
pub const SATURATION_TOLERANCE_V: f64 = 1e-9;

/// One sample as the metrics see it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MetricSample {
    /// t_k (s).
    pub t_s: f64,
    /// e_k = y_k − x_d(t_k), measured (mm).
    pub error_mm: f64,
    /// The drive applied for this sample (V).
    pub u_volts: f64,
}

impl From<&CycleOutput> for MetricSample {
    /// The cycle's measured error and the drive the box applies (quantised).
    fn from(out: &CycleOutput) -> Self {
        MetricSample {
            t_s: out.t_s,
            error_mm: out.error_mm,
            u_volts: out.u_applied_volts,
        }
    }
}

/// The figures of one run over its window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunMetrics {
    /// √(mean e²) over the window (mm).
    pub e_rms_mm: f64,
    /// max |e| over the window (mm).
    pub e_max_mm: f64,
    /// Fraction of the window's samples with |u| at the drive limit.
    pub saturated_fraction: f64,
    /// Mean |u_k − u_{k−1}| over the window (V per sample); a ±10 V chatter shows as volts.
    pub chatter_v_per_sample: f64,
    /// Samples in the window.
    pub samples: usize,
    /// Where the window starts (s).
    pub window_start_s: f64,
}

impl RunMetrics {
    /// The figures of `samples` (in time order) from `window_start_s` on, with the drive limit
    /// `drive_limit_v`; `None` if no sample lies in the window.
    pub fn compute(
        samples: impl IntoIterator<Item = MetricSample>,
        window_start_s: f64,
        drive_limit_v: f64,
    ) -> Option<RunMetrics> {
        let mut acc = MetricsAccumulator::new(window_start_s, drive_limit_v);
        for s in samples {
            acc.push(s);
        }
        acc.finish()
    }
}

/// Streaming form of [`RunMetrics::compute`]: push every sample of the run, in order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricsAccumulator {
    window_start_s: f64,
    drive_limit_v: f64,
    /// The drive before the run: 0 V (the motor rests), so the first |Δu| is |u_0|.
    previous_u_v: f64,
    sum_e2: f64,
    max_e: f64,
    saturated: usize,
    sum_du: f64,
    samples: usize,
}

impl MetricsAccumulator {
    /// Figures from `window_start_s` on; |u| ≥ `drive_limit_v` counts as saturated.
    pub fn new(window_start_s: f64, drive_limit_v: f64) -> Self {
        Self {
            window_start_s,
            drive_limit_v,
            previous_u_v: 0.0,
            sum_e2: 0.0,
            max_e: 0.0,
            saturated: 0,
            sum_du: 0.0,
            samples: 0,
        }
    }

    /// Adds the next sample (the samples before the window only provide u_{k−1}).
    #[inline]
    pub fn push(&mut self, s: MetricSample) {
        let du = (s.u_volts - self.previous_u_v).abs();
        self.previous_u_v = s.u_volts;
        if s.t_s < self.window_start_s - WINDOW_TOLERANCE_S {
            return;
        }
        let e = s.error_mm.abs();
        self.sum_e2 += e * e;
        // NaN-propagating max: a NaN error must not vanish from e_max.
        self.max_e = if e > self.max_e || e.is_nan() {
            e
        } else {
            self.max_e
        };
        if s.u_volts.abs() >= self.drive_limit_v - SATURATION_TOLERANCE_V {
            self.saturated += 1;
        }
        self.sum_du += du;
        self.samples += 1;
    }

    /// Samples in the window so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The figures so far; `None` while the window is empty.
    pub fn finish(&self) -> Option<RunMetrics> {
        if self.samples == 0 {
            return None;
        }
        let n = self.samples as f64;
        Some(RunMetrics {
            e_rms_mm: (self.sum_e2 / n).sqrt(),
            e_max_mm: self.max_e,
            saturated_fraction: self.saturated as f64 / n,
            chatter_v_per_sample: self.sum_du / n,
            samples: self.samples,
            window_start_s: self.window_start_s,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(k: usize, error_mm: f64, u_volts: f64) -> MetricSample {
        MetricSample {
            t_s: k as f64 * 1e-3,
            error_mm,
            u_volts,
        }
    }

    #[test]
    fn a_sine_error_has_rms_peak_over_root_two() {
        // e = 0.01 sin(2π·5t) over whole periods after 0.2 s: rms 0.01/√2, max 0.01 (at t = 0.25 s).
        let trace = (0..1200).map(|k| {
            let t = k as f64 * 1e-3;
            sample(k, 0.01 * (2.0 * std::f64::consts::PI * 5.0 * t).sin(), 1.0)
        });
        let m = RunMetrics::compute(trace, 0.2, 10.0).unwrap();
        assert_eq!(m.samples, 1000);
        assert!((m.e_rms_mm - 0.01 / 2f64.sqrt()).abs() < 1e-12, "{m:?}");
        assert!((m.e_max_mm - 0.01).abs() < 1e-12);
        assert_eq!(m.saturated_fraction, 0.0);
        assert_eq!(m.chatter_v_per_sample, 0.0);
        assert_eq!(m.window_start_s, 0.2);
    }

    #[test]
    fn the_window_drops_the_transient_but_keeps_its_last_drive() {
        // A 1 mm error before the window must not count; the drive jump into the window does.
        let mut trace: Vec<MetricSample> = (0..100).map(|k| sample(k, 1.0, 0.0)).collect();
        trace.extend((100..200).map(|k| sample(k, if k == 150 { -0.003 } else { 0.001 }, 2.0)));
        let m = RunMetrics::compute(trace, 0.1, 10.0).unwrap();
        assert_eq!(m.samples, 100);
        assert_eq!(m.e_max_mm, 0.003);
        let rms = ((99.0 * 1e-6 + 9e-6) / 100.0f64).sqrt();
        assert!((m.e_rms_mm - rms).abs() < 1e-15);
        // One jump of 2 V (k = 99 → 100) over 100 samples.
        assert!((m.chatter_v_per_sample - 0.02).abs() < 1e-15);
    }

    #[test]
    fn bang_bang_drive_is_saturated_chatter() {
        // ±10 V alternating every sample, a quarter of the time at 5 V: the deceptive AIBC case.
        let trace = (0..400).map(|k| {
            let u = if k % 4 == 3 {
                5.0
            } else if k % 2 == 0 {
                10.0
            } else {
                -10.0
            };
            sample(k, 1e-4, u)
        });
        let m = RunMetrics::compute(trace, 0.0, 10.0).unwrap();
        assert_eq!(m.saturated_fraction, 0.75);
        // u = 10, −10, 10, 5, …: per 4 samples |Δu| = 5 (10 from the 0 V before the run), 20, 20, 5.
        let expected = (10.0 + 20.0 + 20.0 + 5.0 + 99.0 * (5.0 + 20.0 + 20.0 + 5.0)) / 400.0;
        assert!((m.chatter_v_per_sample - expected).abs() < 1e-12, "{m:?}");
        assert!(
            m.e_rms_mm < 2e-4,
            "a small error does not make the run good"
        );
    }

    #[test]
    fn empty_window_and_nan() {
        assert!(RunMetrics::compute((0..10).map(|k| sample(k, 0.0, 0.0)), 1.0, 10.0).is_none());
        let m = RunMetrics::compute(
            [
                sample(0, 0.1, 0.0),
                sample(1, f64::NAN, 0.0),
                sample(2, 0.2, 0.0),
            ],
            0.0,
            10.0,
        )
        .unwrap();
        assert!(m.e_max_mm.is_nan() && m.e_rms_mm.is_nan());
    }

    #[test]
    fn the_boundary_sample_is_inside_despite_rounding() {
        // 1000 × 0.001 and 0.1 × 10 are not the same double as every printed boundary.
        let m = RunMetrics::compute(
            [MetricSample {
                t_s: 1.0 - 1e-15,
                error_mm: 0.5,
                u_volts: 0.0,
            }],
            1.0,
            10.0,
        )
        .unwrap();
        assert_eq!(m.samples, 1);
    }
}
