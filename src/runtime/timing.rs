//! Timing figures of a run: histograms with 1 µs bins, filled in the cycle without allocating,
//! summarised as p50/p99/max at the end. Memory is fixed (a 10-minute soak at 1 kHz uses the
//! same few hundred kB as a 5-second run), and percentiles are exact to the bin width.

use serde::Serialize;

/// Bins of 1 µs up to 20 ms; slower values land in the overflow bin and still count in `max`.
const BINS: usize = 20_000;

/// A histogram of durations in whole microseconds.
#[derive(Clone)]
pub struct MicrosHistogram {
    bins: Box<[u32]>,
    overflow: u64,
    count: u64,
    max_us: u64,
    sum_us: u128,
}

impl std::fmt::Debug for MicrosHistogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MicrosHistogram")
            .field("count", &self.count)
            .field("max_us", &self.max_us)
            .finish_non_exhaustive()
    }
}

impl Default for MicrosHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl MicrosHistogram {
    /// An empty histogram (allocates once, here).
    pub fn new() -> Self {
        MicrosHistogram {
            bins: vec![0; BINS].into_boxed_slice(),
            overflow: 0,
            count: 0,
            max_us: 0,
            sum_us: 0,
        }
    }

    /// Adds one value (no allocation).
    pub fn record(&mut self, micros: u64) {
        match self.bins.get_mut(micros as usize) {
            Some(bin) => *bin = bin.saturating_add(1),
            None => self.overflow += 1,
        }
        self.count += 1;
        self.max_us = self.max_us.max(micros);
        self.sum_us += u128::from(micros);
    }

    /// Number of values.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The value at quantile `q` (0–1): the smallest bin with at least q·count values at or
    /// below it; values in the overflow bin report as the maximum.
    pub fn quantile_us(&self, q: f64) -> Option<u64> {
        if self.count == 0 {
            return None;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (us, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= rank {
                return Some(us as u64);
            }
        }
        Some(self.max_us)
    }

    /// The summary for reports.
    pub fn summary(&self) -> Percentiles {
        Percentiles {
            count: self.count,
            p50_us: self.quantile_us(0.5),
            p99_us: self.quantile_us(0.99),
            p999_us: self.quantile_us(0.999),
            max_us: (self.count > 0).then_some(self.max_us),
            mean_us: (self.count > 0).then(|| self.sum_us as f64 / self.count as f64),
        }
    }
}

/// p50/p99/max of one timing figure (None when nothing was measured).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Percentiles {
    /// How many values.
    pub count: u64,
    /// Median, µs.
    pub p50_us: Option<u64>,
    /// 99th percentile, µs.
    pub p99_us: Option<u64>,
    /// 99.9th percentile, µs.
    pub p999_us: Option<u64>,
    /// Maximum, µs.
    pub max_us: Option<u64>,
    /// Mean, µs.
    pub mean_us: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut h = MicrosHistogram::new();
        for us in 1..=100 {
            h.record(us);
        }
        let s = h.summary();
        assert_eq!(s.count, 100);
        assert_eq!(s.p50_us, Some(50));
        assert_eq!(s.p99_us, Some(99));
        assert_eq!(s.max_us, Some(100));
        assert_eq!(s.mean_us, Some(50.5));
    }

    #[test]
    fn overflow_values_count_and_report_as_the_maximum() {
        let mut h = MicrosHistogram::new();
        h.record(5);
        h.record(1_000_000);
        assert_eq!(h.quantile_us(0.5), Some(5));
        assert_eq!(h.quantile_us(1.0), Some(1_000_000));
        assert_eq!(h.summary().max_us, Some(1_000_000));
    }

    #[test]
    fn an_empty_histogram_reports_nothing() {
        let s = MicrosHistogram::new().summary();
        assert_eq!((s.count, s.p50_us, s.max_us), (0, None, None));
    }
}
