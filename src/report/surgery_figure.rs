//! A surgery as the paper's Fig. 17: (a) the reference and the position with every phase shaded
//! and named and the contact trigger marked, (b) the contact force with the trigger threshold and
//! the abort limit drawn, (c) the tracking error, the phases shaded in every panel.
//!
//! It replaces the old per-run "phases" plot (phase numbers on a y axis). The phases come either
//! from a trace's phase column ([`phase_spans`]) or from the sequencer's timeline.

use super::figure::{
    Figure, Layout, Line, Panel, REFERENCE_COLOUR, Rule, RuleAt, SERIES_COLOURS, Span, Stroke,
};
use super::run_plots::reduce_to;

/// Size of the figure (px).
pub const SURGERY_SIZE_PX: (u32, u32) = (1400, 1200);

/// Points per line at most.
const MAX_POINTS: usize = 4000;

/// A phase's name and its stretch of time (s).
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseSpanOwned {
    pub name: String,
    /// Start (s).
    pub start_s: f64,
    /// End (s).
    pub end_s: f64,
}

/// What a run knows about its procedure beside the trace: when the contact trigger fired and
/// the force then (s, N), the trigger's threshold and the abort limit (N).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SurgeryMarks {
    /// (t, force) of the contact trigger.
    pub contact: Option<(f64, f64)>,
    /// The approach's trigger threshold (N).
    pub trigger_n: Option<f64>,
    /// The abort limit (N).
    pub abort_n: Option<f64>,
}

/// What the figure shows; the columns are over the same samples.
#[derive(Debug, Clone)]
pub struct SurgeryData<'a> {
    /// The figure's title.
    pub title: String,
    /// t_k (s).
    pub t_s: &'a [f64],
    /// The reference (mm).
    pub reference_mm: &'a [f64],
    /// The measured position (mm).
    pub position_mm: &'a [f64],
    /// The measured force (N).
    pub force_n: &'a [f64],
    /// e_k (mm).
    pub error_mm: &'a [f64],
    /// The phases, in order.
    pub phases: Vec<PhaseSpanOwned>,
    /// When the contact trigger fired and the force then (s, N).
    pub contact: Option<(f64, f64)>,
    /// The approach's trigger threshold (N).
    pub trigger_n: Option<f64>,
    /// The abort limit (N).
    pub abort_n: Option<f64>,
}

/// The contiguous runs of equal names in a trace's phase column, as spans from the first sample
/// of a run to the first sample of the next (the last to the last sample).
pub fn phase_spans(t_s: &[f64], phase: &[String]) -> Vec<PhaseSpanOwned> {
    let n = t_s.len().min(phase.len());
    let mut spans: Vec<PhaseSpanOwned> = Vec::new();
    for k in 0..n {
        match spans.last_mut() {
            Some(last) if last.name == phase[k] => last.end_s = t_s[k],
            _ => {
                if let Some(last) = spans.last_mut() {
                    last.end_s = t_s[k];
                }
                spans.push(PhaseSpanOwned {
                    name: phase[k].clone(),
                    start_s: t_s[k],
                    end_s: t_s[k],
                });
            }
        }
    }
    spans
}

/// The figure of `data`.
pub fn surgery_figure(data: &SurgeryData<'_>) -> Figure {
    let spans = |named: bool| -> Vec<Span> {
        data.phases
            .iter()
            .enumerate()
            .map(|(i, p)| Span {
                x0: p.start_s,
                x1: p.end_s,
                label: if named { p.name.clone() } else { String::new() },
                colour: SERIES_COLOURS[i % SERIES_COLOURS.len()],
            })
            .collect()
    };
    let line = |y: &[f64], scale: f64| {
        let scaled: Vec<f64> = y.iter().map(|v| v * scale).collect();
        reduce_to(data.t_s, &scaled, MAX_POINTS)
    };
    let contact_rule = |labelled: bool| {
        data.contact.map(|(t, f)| Rule {
            at: RuleAt::X(t),
            label: if labelled {
                format!("contact trigger: {f:.4} N at {t:.3} s")
            } else {
                String::new()
            },
            colour: RGB_CONTACT,
        })
    };
    let mut force_rules: Vec<Rule> = Vec::new();
    if let Some(f) = data.trigger_n {
        force_rules.push(Rule {
            at: RuleAt::Y(f),
            label: format!("contact trigger {f} N"),
            colour: RGB_CONTACT,
        });
    }
    if let Some(f) = data.abort_n {
        force_rules.push(Rule {
            at: RuleAt::Y(f),
            label: format!("abort limit {f} N"),
            colour: RGB_ABORT,
        });
    }
    force_rules.extend(contact_rule(false));
    Figure {
        title: data.title.clone(),
        size_px: SURGERY_SIZE_PX,
        layout: Layout::Rows(vec![5, 4, 4]),
        panels: vec![
            Panel {
                title: Some("(a) reference and position, phases shaded".into()),
                x_label: "t (s)".into(),
                y_label: "position (mm)".into(),
                spans: spans(true),
                lines: vec![
                    Line::new(
                        "position (encoder)",
                        line(data.position_mm, 1.0),
                        SERIES_COLOURS[0],
                    )
                    .stroke(Stroke::Solid(2)),
                    Line::new("reference", line(data.reference_mm, 1.0), REFERENCE_COLOUR)
                        .stroke(Stroke::Dashed(2)),
                ],
                rules: contact_rule(true).into_iter().collect(),
                ..Panel::default()
            },
            Panel {
                title: Some("(b) contact force".into()),
                x_label: "t (s)".into(),
                y_label: "force (N)".into(),
                spans: spans(false),
                lines: vec![
                    Line::new("force (sensor)", line(data.force_n, 1.0), SERIES_COLOURS[1])
                        .stroke(Stroke::Solid(2)),
                ],
                rules: force_rules,
                ..Panel::default()
            },
            Panel {
                title: Some("(c) tracking error".into()),
                x_label: "t (s)".into(),
                y_label: "e = y − x_d (µm)".into(),
                spans: spans(false),
                lines: vec![Line::new(
                    "error",
                    line(data.error_mm, 1e3),
                    SERIES_COLOURS[2],
                )],
                rules: contact_rule(false).into_iter().collect(),
                ..Panel::default()
            },
        ],
    }
}

/// The contact trigger's colour.
const RGB_CONTACT: plotters::style::RGBColor = plotters::style::RGBColor(0, 0, 0);
/// The abort limit's colour.
const RGB_ABORT: plotters::style::RGBColor = plotters::style::RGBColor(200, 30, 30);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_from_a_phase_column() {
        let t = [0.0, 0.1, 0.2, 0.3, 0.4];
        let p: Vec<String> = ["a", "a", "b", "b", "c"].map(String::from).to_vec();
        let spans = phase_spans(&t, &p);
        let got: Vec<(&str, f64, f64)> = spans
            .iter()
            .map(|s| (s.name.as_str(), s.start_s, s.end_s))
            .collect();
        assert_eq!(got, [("a", 0.0, 0.2), ("b", 0.2, 0.4), ("c", 0.4, 0.4)]);
        assert!(phase_spans(&[], &[]).is_empty());
    }
}
