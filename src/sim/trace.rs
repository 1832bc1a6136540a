//! What a simulated run records: one row per sample and the run's figures.

use crate::metrics::{MetricSample, RunMetrics};

/// One sample of a run, recorded after the cycle computed u_k.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TraceRow {
    /// t_k (s).
    pub t_s: f64,
    /// x_d(t_k) (mm).
    pub reference_mm: f64,
    /// x_d'(t_k) (mm/s).
    pub reference_velocity_mm_s: f64,
    /// y_k, the position the loop measured: the encoder (m663) or the exact position (nominal) (mm).
    pub position_mm: f64,
    /// The true slider position at t_k (mm).
    pub true_position_mm: f64,
    /// e_k = y_k − x_d(t_k) (mm).
    pub error_mm: f64,
    /// v_k, backward difference of y (mm/s).
    pub velocity_mm_s: f64,
    /// u_k from the law, saturated (V).
    pub u_volts: f64,
    /// The SMO value for u_k.
    pub smo: i32,
    /// The drive handed to the plant for u_k: quantised to `smo` or exactly `u_volts`, as the run
    /// says. It takes effect at t_k + delay.
    pub u_applied_volts: f64,
    /// ITSMAIBC only: its sliding variable σ = σ1 = k1 e + k2 ∫|e|^α sgn e (9) at step k, on the
    /// (predicted, with a predictor) state the law was evaluated on. `None` for the other laws.
    pub sigma: Option<f64>,
    /// ITSMAIBC only: its switching gain Υ̂ after step k (mm/s²; Υ̂/T volts of switching).
    pub switching_gain: Option<f64>,
}

impl From<&TraceRow> for MetricSample {
    fn from(row: &TraceRow) -> Self {
        MetricSample {
            t_s: row.t_s,
            error_mm: row.error_mm,
            u_volts: row.u_applied_volts,
        }
    }
}

/// The outcome of [`super::simulate`].
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// Every sample simulated, in order (up to the divergence, if any).
    pub trace: Vec<TraceRow>,
    /// The figures over the metrics window; `None` if the run ended before the window began.
    /// For a diverged run they cover the samples up to the divergence only.
    pub metrics: Option<RunMetrics>,
    /// t_k of the first sample whose |e| exceeded the divergence limit or was NaN.
    pub diverged_at_s: Option<f64>,
    /// One line naming the law, its gains and every deviation from the paper, the plant, the
    /// delay and its compensation, and the drive quantisation.
    pub description: String,
}

impl SimResult {
    /// True if the run was stopped for divergence.
    pub fn diverged(&self) -> bool {
        self.diverged_at_s.is_some()
    }
}
