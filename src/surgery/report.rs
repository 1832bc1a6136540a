//! The surgery part of a run's report (`"surgery": {...}` in `report.json`): outcome, contact,
//! peak force, and per phase its time span and tracking error.
//!
//! The runtime records the trace (t_k, e_k = y_k − x_d(t_k)) and calls
//! [`super::Sequencer::report`], which computes the phase errors with [`phase_errors`] over the
//! sequencer's timeline.

use serde::{Deserialize, Serialize};

use super::sequencer::Status;

/// How the procedure ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Every step done.
    Completed,
    /// Aborted (on_abort ran).
    Aborted,
}

/// One phase of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PhaseReport {
    /// Step name, or `on_abort.hold` / `on_abort.retract`.
    pub name: String,
    /// Start (procedure time, s).
    pub start_s: f64,
    /// End (s); None if the run stopped inside it.
    pub end_s: Option<f64>,
    /// RMS of e over the phase's samples (mm); None without samples.
    pub e_rms_mm: Option<f64>,
    /// Largest |e| over the phase's samples (mm); None without samples.
    pub e_max_mm: Option<f64>,
}

/// The surgery report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SurgeryReport {
    /// Procedure name.
    pub procedure: String,
    /// `completed` or `aborted`.
    pub outcome: Outcome,
    /// Why it was aborted, in words (with the procedure's own reason text).
    pub abort_reason: Option<String>,
    /// When the approach's trigger fired (s).
    pub contact_time_s: Option<f64>,
    /// Measured position then (mm).
    pub contact_position_mm: Option<f64>,
    /// Measured force then (N).
    pub force_at_trigger_n: Option<f64>,
    /// Largest force measured during the run (N).
    pub peak_force_n: f64,
    /// The phases, in order.
    pub phases: Vec<PhaseReport>,
}

/// A phase's name and span, as [`phase_errors`] takes them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseSpan<'a> {
    pub name: &'a str,
    /// Start (s).
    pub start_s: f64,
    /// End (s); None: to the end of the trace.
    pub end_s: Option<f64>,
}

/// Why a report cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReportError {
    /// The time and error columns differ in length.
    #[error("trace columns differ: {times} times, {errors} errors")]
    LengthMismatch {
        /// Length of the time column.
        times: usize,
        /// Length of the error column.
        errors: usize,
    },
    /// The trace's time does not increase.
    #[error("trace time does not increase at sample {index}: {t_s} s after {previous_s} s")]
    TimeNotIncreasing {
        /// The sample.
        index: usize,
        /// Its time (s).
        t_s: f64,
        /// The time before (s).
        previous_s: f64,
    },
    /// The procedure has neither completed nor aborted.
    #[error("no report while the procedure is {status:?}")]
    NotFinished {
        /// The sequencer's state.
        status: Status,
    },
}

/// e_rms and e_max of each phase over the samples with start ≤ t < end (the later phase owns a
/// shared boundary sample), from the trace columns `t_s` (increasing) and `error_mm`.
pub fn phase_errors(
    phases: &[PhaseSpan<'_>],
    t_s: &[f64],
    error_mm: &[f64],
) -> Result<Vec<PhaseReport>, ReportError> {
    if t_s.len() != error_mm.len() {
        return Err(ReportError::LengthMismatch {
            times: t_s.len(),
            errors: error_mm.len(),
        });
    }
    let increasing = |w: &[f64]| w[1].partial_cmp(&w[0]) == Some(std::cmp::Ordering::Greater);
    if let Some(index) = t_s.windows(2).position(|w| !increasing(w)) {
        return Err(ReportError::TimeNotIncreasing {
            index: index + 1,
            t_s: t_s[index + 1],
            previous_s: t_s[index],
        });
    }
    // Sample times carry rounding from k·Ts; a boundary sample belongs to the later phase.
    const EDGE_S: f64 = 1e-9;
    Ok(phases
        .iter()
        .map(|phase| {
            let first = t_s.partition_point(|&t| t < phase.start_s - EDGE_S);
            let last = phase
                .end_s
                .map_or(t_s.len(), |end| t_s.partition_point(|&t| t < end - EDGE_S));
            let errors = &error_mm[first..last.max(first)];
            let (e_rms_mm, e_max_mm) = if errors.is_empty() {
                (None, None)
            } else {
                let sum_sq: f64 = errors.iter().map(|e| e * e).sum();
                let max = errors.iter().map(|e| e.abs()).fold(0.0, f64::max);
                (Some((sum_sq / errors.len() as f64).sqrt()), Some(max))
            };
            PhaseReport {
                name: phase.name.to_owned(),
                start_s: phase.start_s,
                end_s: phase.end_s,
                e_rms_mm,
                e_max_mm,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_are_split_at_the_phase_boundaries() {
        let t: Vec<f64> = (0..10).map(|k| k as f64 * 1e-3).collect();
        let e = [1.0, -1.0, 1.0, 3.0, -4.0, 0.0, 0.0, 0.0, 2.0, 2.0];
        let phases = [
            PhaseSpan {
                name: "a",
                start_s: 0.0,
                end_s: Some(0.003),
            },
            PhaseSpan {
                name: "b",
                start_s: 0.003,
                end_s: Some(0.005),
            },
            PhaseSpan {
                name: "c",
                start_s: 0.005,
                end_s: None,
            },
            PhaseSpan {
                name: "empty",
                start_s: 0.02,
                end_s: Some(0.03),
            },
        ];
        let r = phase_errors(&phases, &t, &e).unwrap();
        assert_eq!(r[0].e_rms_mm, Some(1.0));
        assert_eq!(r[0].e_max_mm, Some(1.0));
        assert_eq!(r[1].e_max_mm, Some(4.0));
        assert!((r[1].e_rms_mm.unwrap() - (12.5f64).sqrt()).abs() < 1e-12);
        assert_eq!(r[2].e_max_mm, Some(2.0));
        assert!((r[2].e_rms_mm.unwrap() - (8.0f64 / 5.0).sqrt()).abs() < 1e-12);
        assert_eq!(r[3].e_rms_mm, None);
    }

    #[test]
    fn bad_traces_are_refused() {
        assert_eq!(
            phase_errors(&[], &[0.0, 1.0], &[0.0]),
            Err(ReportError::LengthMismatch {
                times: 2,
                errors: 1
            })
        );
        assert!(matches!(
            phase_errors(&[], &[0.0, 1.0, 1.0], &[0.0; 3]),
            Err(ReportError::TimeNotIncreasing { index: 2, .. })
        ));
    }
}
