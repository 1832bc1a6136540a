//! The figures of a run and the verdict on them, computed alike by the live cycle
//! (`runtime`), the pre-flight and the offline simulation (`sim`), and presented by `report`:
//! [`run_metrics`] (e_rms, e_max, the saturated fraction and the chatter of the drive over the
//! window after the first reference period, with an accumulator that allocates nothing and runs
//! inside the cycle) and [`verdict`] (the flags every run carries, with their limits).

pub mod run_metrics;
pub mod verdict;

pub use run_metrics::{MetricSample, MetricsAccumulator, RunMetrics};
pub use verdict::Verdict;
