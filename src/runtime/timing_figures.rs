//! The timing figures of a run (the `timing` object of the report), filled in the cycle
//! without allocating ([`CycleTiming`]) and summarised after it ([`RunTiming`]).
//!
//! - **period error (jitter)**: |(w_k − w_{k−1}) − Ts| of the instants w_k the cycle woke for
//!   its deadline; the naive `thread::sleep(Ts)` loop measured in the same run gets the same
//!   definition, so the ratio compares like with like.
//! - **latency**: SYNC handed to the transport → the writer reported the `SMO` line written
//!   (`LinkEvent::DriveWritten`, matched to its cycle).
//! - **samples in**: SYNC → both samples of the cycle in (cycles that got both).

use std::time::{Duration, Instant};

use serde::Serialize;

use super::Pace;
use super::deadline::Wake;
use super::timing::{MicrosHistogram, Percentiles};
use crate::can::NodeSampleCounts;

/// The histograms and counters the cycle fills.
#[derive(Debug, Clone)]
pub struct CycleTiming {
    /// |period − Ts| of the cycle's wake-ups, µs.
    pub period_error: MicrosHistogram,
    /// SYNC → drive written, µs.
    pub latency: MicrosHistogram,
    /// SYNC → both samples in, µs.
    pub samples_in: MicrosHistogram,
    /// SYNC → drive queued (the cycle's own work), µs.
    pub compute: MicrosHistogram,
    /// The last sample of the cycle received → its `SMO` bytes written: what the bridge adds
    /// (the law, the hand-over, the writer), µs. Over a real bus the SYNC and the two TPDOs
    /// alone take ≈ 0.3 ms at 1 Mbit/s: SYNC → written is bounded by the bus, this by the bridge.
    pub bridge_added: MicrosHistogram,
    /// Deepest drive queue seen behind a write.
    pub max_queue_depth: usize,
    /// Cycles that woke more than a period after their deadline (realtime pace); each slipped
    /// the grid (deadline.rs).
    pub overruns: u64,
    /// What the overruns slipped the grid by, in all.
    pub slipped: Duration,
    last_wake: Option<Instant>,
    period: Duration,
}

fn micros(d: Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX)
}

impl CycleTiming {
    /// Empty figures for a cycle of `period` (allocates the histograms, once).
    pub fn new(period: Duration) -> Self {
        CycleTiming {
            period_error: MicrosHistogram::new(),
            latency: MicrosHistogram::new(),
            samples_in: MicrosHistogram::new(),
            compute: MicrosHistogram::new(),
            bridge_added: MicrosHistogram::new(),
            max_queue_depth: 0,
            overruns: 0,
            slipped: Duration::ZERO,
            last_wake: None,
            period,
        }
    }

    /// The cycle's wait for its deadline ended.
    #[inline]
    pub fn woke(&mut self, wake: &Wake) {
        if let Some(last) = self.last_wake {
            let period = wake.woke.saturating_duration_since(last);
            let error = period.abs_diff(self.period);
            self.period_error.record(micros(error));
        }
        if let Some(late) = wake.slipped {
            self.overruns += 1;
            self.slipped += late;
        }
        self.last_wake = Some(wake.woke);
    }

    /// SYNC at `sync`, both samples in at `samples_in`.
    #[inline]
    pub fn samples(&mut self, sync: Instant, samples_in: Instant) {
        self.samples_in
            .record(micros(samples_in.saturating_duration_since(sync)));
    }

    /// SYNC at `sync`, drive queued at `queued`.
    #[inline]
    pub fn queued(&mut self, sync: Instant, queued: Instant) {
        self.compute
            .record(micros(queued.saturating_duration_since(sync)));
    }

    /// SYNC at `sync`, the drive written at `written` with `queue_depth` values behind it.
    #[inline]
    pub fn written(&mut self, sync: Instant, written: Instant, queue_depth: usize) {
        self.latency
            .record(micros(written.saturating_duration_since(sync)));
        self.max_queue_depth = self.max_queue_depth.max(queue_depth);
    }

    /// Both samples of a cycle in at `samples_in`, its drive written at `written`.
    #[inline]
    pub fn bridge_added(&mut self, samples_in: Instant, written: Instant) {
        self.bridge_added
            .record(micros(written.saturating_duration_since(samples_in)));
    }
}

/// The naive `thread::sleep(Ts)` loop's period error, measured before the run.
pub fn measure_naive_sleep(
    period: Duration,
    duration: Duration,
    mut go_on: impl FnMut() -> bool,
) -> MicrosHistogram {
    let mut h = MicrosHistogram::new();
    let cycles = (duration.as_secs_f64() / period.as_secs_f64()).round() as usize;
    super::deadline::naive_sleep_periods(period, cycles, |actual| {
        let error = actual.abs_diff(period);
        h.record(micros(error));
        if go_on() {
            std::ops::ControlFlow::Continue(())
        } else {
            std::ops::ControlFlow::Break(())
        }
    });
    h
}

/// Samples of one node over the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub struct NodeTiming {
    /// On time, missing (the cycle closed without it), late (it came after its cycle).
    #[serde(flatten)]
    pub counts: NodeSampleCounts,
}

/// The `timing` object of a run's report.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct RunTiming {
    /// `realtime` or `free`.
    pub pace: Pace,
    /// False in free pace: the figures then say nothing about real time.
    pub real_time: bool,
    /// One line on what the figures mean for this pace.
    pub note: String,
    /// Period error p50 (µs).
    pub period_jitter_us_p50: Option<u64>,
    /// Period error p99 (µs).
    pub period_jitter_us_p99: Option<u64>,
    /// Period error max (µs).
    pub period_jitter_us_max: Option<u64>,
    /// Cycles that woke more than a period after their deadline: each moved the later deadlines
    /// to its wake-up rather than run the missed ones at once.
    pub overruns: u64,
    /// What the overruns moved the deadlines by, in all (ms): the run's time (k·period) is this
    /// far behind the wall clock at its end.
    pub slipped_ms: f64,
    /// SYNC → drive written p50 (µs).
    pub latency_us_p50: Option<u64>,
    /// SYNC → drive written p99 (µs).
    pub latency_us_p99: Option<u64>,
    /// SYNC → drive written max (µs).
    pub latency_us_max: Option<u64>,
    /// SYNC → drive written p99.9 (µs).
    pub latency_us_p999: Option<u64>,
    /// Last sample in → drive written (what the bridge adds) p50 (µs).
    pub bridge_added_us_p50: Option<u64>,
    /// … p99 (µs).
    pub bridge_added_us_p99: Option<u64>,
    /// … p99.9 (µs).
    pub bridge_added_us_p999: Option<u64>,
    /// … max (µs).
    pub bridge_added_us_max: Option<u64>,
    /// SYNC → both samples in p50 (µs).
    pub samples_in_us_p50: Option<u64>,
    /// SYNC → both samples in p99 (µs).
    pub samples_in_us_p99: Option<u64>,
    /// SYNC → both samples in max (µs).
    pub samples_in_us_max: Option<u64>,
    /// SYNC → both samples p99.9 (µs).
    pub samples_in_us_p999: Option<u64>,
    /// SYNC → drive queued p99 (µs): the cycle's own work, samples included.
    pub compute_us_p99: Option<u64>,
    /// Samples that came after their cycle closed, both nodes.
    pub late_samples: u64,
    /// Cycles that closed without a node's sample, both nodes.
    pub missing_samples: u64,
    /// The encoder node.
    pub encoder: NodeTiming,
    /// The force node.
    pub force: NodeTiming,
    /// Bytes written to the box per cycle (drives and polls), measured.
    pub serial_bytes_per_cycle: f64,
    /// What the link budget allows per cycle at this rate (bytes).
    pub serial_budget_bytes_per_cycle: f64,
    /// Deepest drive queue behind a write.
    pub output_queue_depth_max: usize,
    /// Drive values the queue refused (the link did not keep up).
    pub drives_refused: u64,
    /// Cycle records the recorder's channel refused (must be 0).
    pub recorder_dropped: u64,
    /// CAN bus load over the run, % of 1 Mbit/s (worst-case stuffing).
    pub can_bus_load_percent: f64,
    /// The naive `thread::sleep` loop's period error p99, measured before the run (µs).
    pub naive_sleep_jitter_us_p99: Option<u64>,
    /// The naive loop's p50 (µs).
    pub naive_sleep_jitter_us_p50: Option<u64>,
    /// runtime p99 / naive p99 (below 1: the runtime is steadier).
    pub jitter_ratio_vs_naive: Option<f64>,
    /// The delay the link is expected to add (link budget), samples.
    pub expected_delay_samples: f64,
    /// The effective delay from sampling to the drive at the box: measured SYNC → written p50
    /// plus the link's expected transfer, samples (None in free pace: virtual there).
    pub effective_delay_samples: Option<f64>,
    /// The full percentiles, for readers who want more.
    pub period_error: Percentiles,
    /// SYNC → written.
    pub latency: Percentiles,
    /// SYNC → samples.
    pub samples_in: Percentiles,
}
