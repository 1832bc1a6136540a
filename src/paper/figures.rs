//! The summary figures of the paper's experiments, from the simulation (`paper --out DIR`) or
//! from the full stack's traces (the demo's run folder): the four laws overlaid per experiment
//! (as the paper's Figs. 8–10 and 13–15), the amplitude sweeps (Figs. 12, 16), the adaptive law
//! (Fig. 7), the open-loop friction (Fig. 5) and the surgery (Fig. 17).
//!
//! The builders take [`Columns`] — the same columns whether they come from a [`SimResult`] or a
//! run folder's trace — so the simulation's and the full stack's figures are drawn by the same
//! code; [`write_named`] draws a set in parallel (rasterising a PNG costs more than simulating
//! its run).

use std::path::{Path, PathBuf};

use crate::control::LawKind;
use crate::record::TraceColumns;
use crate::report::PlotError;
use crate::report::adaptive_figure::{SwitchingComparison, SwitchingRun, adaptive_figure};
use crate::report::figure::{Figure, write_figure};
use crate::report::friction_figure::{FrictionData, FrictionRun, friction_figure};
use crate::report::overlay_figure::{LawRun, Overlay, overlay_figure};
use crate::report::surgery_figure::{PhaseSpanOwned, SurgeryData, surgery_figure};
use crate::report::sweep_figure::{Sweep, SweepLine, sweep_figure};
use crate::sim::SimResult;
use crate::surgery::Procedure;
use crate::surgery::offline::OfflineRun;

use super::amplitude_sweep::{SWEEP_FREQUENCY_HZ, SweepPoint, line_of};
use super::open_loop_friction::OpenLoopFriction;
use super::published::sweep_range;
use super::{FREQUENCIES_HZ, PaperError, PaperReport, PaperWave, parallel::parallel_map};

/// The periods of the experiment's end the overlays and the adaptive figure show.
pub const DETAIL_PERIODS: f64 = 2.0;

/// One run as columns over its samples (the experiment only: a track run's end is cut off).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Columns {
    /// t_k (s).
    pub t_s: Vec<f64>,
    /// x_d(t_k) (mm).
    pub reference_mm: Vec<f64>,
    /// y_k (mm).
    pub position_mm: Vec<f64>,
    /// e_k (mm).
    pub error_mm: Vec<f64>,
    /// The drive applied (V).
    pub u_volts: Vec<f64>,
    /// The force (N), when measured.
    pub force_n: Vec<f64>,
    /// ITSMAIBC's σ, when known.
    pub sigma: Vec<f64>,
    /// ITSMAIBC's Υ̂, when recorded.
    pub switching_gain: Vec<f64>,
}

impl Columns {
    /// The columns of a simulated run (σ and Υ̂ as the law recorded them).
    pub fn from_sim(result: &SimResult) -> Self {
        let t = &result.trace;
        let col = |f: fn(&crate::sim::TraceRow) -> f64| t.iter().map(f).collect::<Vec<f64>>();
        let sliding = t.iter().all(|r| r.sigma.is_some());
        Self {
            t_s: col(|r| r.t_s),
            reference_mm: col(|r| r.reference_mm),
            position_mm: col(|r| r.position_mm),
            error_mm: col(|r| r.error_mm),
            u_volts: col(|r| r.u_applied_volts),
            force_n: Vec::new(),
            sigma: if sliding {
                col(|r| r.sigma.unwrap_or(f64::NAN))
            } else {
                Vec::new()
            },
            switching_gain: if sliding {
                col(|r| r.switching_gain.unwrap_or(f64::NAN))
            } else {
                Vec::new()
            },
        }
    }

    /// The first `samples` rows of a run folder's trace (all of them with `None`).
    pub fn from_trace(trace: &TraceColumns, samples: Option<usize>) -> Self {
        let n = samples.map_or(trace.len(), |s| s.min(trace.len()));
        Self {
            t_s: trace.t_s[..n].to_vec(),
            reference_mm: trace.reference_mm[..n].to_vec(),
            position_mm: trace.position_mm[..n].to_vec(),
            error_mm: trace.error_mm[..n].to_vec(),
            u_volts: trace.u_volts[..n].to_vec(),
            force_n: trace.force_n[..n].to_vec(),
            sigma: Vec::new(),
            switching_gain: Vec::new(),
        }
    }

    /// The last `periods` of a wave of `frequency_hz` before the end of the columns (s).
    pub fn last_periods(&self, frequency_hz: f64, periods: f64) -> (f64, f64) {
        let end = self.t_s.last().copied().unwrap_or(0.0);
        let start = self.t_s.first().copied().unwrap_or(0.0);
        ((end - periods / frequency_hz).max(start), end)
    }
}

/// A figure and the file stem it is written under.
#[derive(Debug, Clone)]
pub struct NamedFigure {
    /// `overlay_sine_5hz`, `sweep_triangle_5hz`, …
    pub stem: String,
    pub figure: Figure,
}

/// The paper's figure number of the overlay of `wave` at `frequency_hz`.
pub fn overlay_figure_number(wave: PaperWave, frequency_hz: f64) -> Option<u32> {
    let i = FREQUENCIES_HZ.iter().position(|&f| f == frequency_hz)? as u32;
    Some(match wave {
        PaperWave::Sine => 8 + i,
        PaperWave::Triangle => 13 + i,
    })
}

/// The four laws overlaid on `wave` at `frequency_hz`, ±`amplitude_mm`; `source` says where the
/// traces come from ("simulation on m663, stable gains").
pub fn overlay(
    wave: PaperWave,
    frequency_hz: f64,
    amplitude_mm: f64,
    runs: &[(LawKind, &Columns)],
    source: &str,
) -> NamedFigure {
    let as_paper = overlay_figure_number(wave, frequency_hz)
        .map(|n| format!(" (as the paper's Fig. {n})"))
        .unwrap_or_default();
    let window_s = runs.first().map_or((0.0, 0.0), |(_, c)| {
        c.last_periods(frequency_hz, DETAIL_PERIODS)
    });
    let overlay = Overlay {
        title: format!(
            "{wave} {frequency_hz} Hz ±{amplitude_mm} mm, all four laws{as_paper}: {source}"
        ),
        runs: runs
            .iter()
            .map(|(law, c)| LawRun {
                law: *law,
                t_s: &c.t_s,
                reference_mm: &c.reference_mm,
                position_mm: &c.position_mm,
                error_mm: &c.error_mm,
            })
            .collect(),
        window_s,
    };
    NamedFigure {
        stem: format!("overlay_{wave}_{frequency_hz}hz"),
        figure: overlay_figure(&overlay),
    }
}

/// The sweep figures of `points` (one per wave present), `source` as for [`overlay`].
pub fn sweeps(points: &[SweepPoint], source: &str) -> Vec<NamedFigure> {
    PaperWave::ALL
        .iter()
        .filter(|&&w| points.iter().any(|p| p.spec.wave == w))
        .map(|&wave| {
            let range = sweep_range(wave);
            let sweep = Sweep {
                title: format!(
                    "e_rms against amplitude, {SWEEP_FREQUENCY_HZ} Hz {wave} (as the paper's {}): \
                     {source}",
                    range.figure
                ),
                lines: LawKind::ALL
                    .iter()
                    .map(|&law| SweepLine {
                        law,
                        points: line_of(points, wave, law)
                            .iter()
                            .map(|p| (p.spec.amplitude_mm, p.metrics.map(|m| m.e_rms_mm)))
                            .collect(),
                    })
                    .collect(),
                paper_range: Some((
                    range.e_rms_min_mm,
                    range.e_rms_max_mm,
                    range.figure.to_owned(),
                )),
            };
            NamedFigure {
                stem: format!("sweep_{wave}_{SWEEP_FREQUENCY_HZ}hz"),
                figure: sweep_figure(&sweep),
            }
        })
        .collect()
}

/// The adaptive-law figure of two runs (label, columns), the adaptive one first.
pub fn adaptive(runs: &[(String, &Columns)], frequency_hz: f64, source: &str) -> NamedFigure {
    let window_s = runs.first().map_or((0.0, 0.0), |(_, c)| {
        c.last_periods(frequency_hz, DETAIL_PERIODS)
    });
    let comparison = SwitchingComparison {
        title: format!(
            "ITSMAIBC, adaptive switching gain (45) vs fixed Υ = 20, {frequency_hz} Hz sine ±2 mm \
             (as the paper's Fig. 7): {source}"
        ),
        runs: runs
            .iter()
            .map(|(label, c)| SwitchingRun {
                label,
                t_s: &c.t_s,
                error_mm: &c.error_mm,
                sigma: &c.sigma,
                u_volts: &c.u_volts,
                switching_gain: (!c.switching_gain.is_empty()).then_some(&c.switching_gain[..]),
            })
            .collect(),
        window_s,
    };
    NamedFigure {
        stem: "adaptive_law".into(),
        figure: adaptive_figure(&comparison),
    }
}

/// The friction figure of `friction` (its points' traces).
pub fn friction(friction: &OpenLoopFriction, source: &str) -> NamedFigure {
    let frequency = friction.points.first().map_or(0.0, |p| p.frequency_hz);
    let data = FrictionData {
        title: format!(
            "open-loop friction, u = A sin 2π·{frequency}t (as the paper's Fig. 5): {source}"
        ),
        runs: friction
            .points
            .iter()
            .map(|p| FrictionRun {
                amplitude_v: p.amplitude_v,
                t_s: &p.trace.t_s,
                position_mm: &p.trace.position_mm,
                u_volts: &p.trace.u_volts,
                breakaway_pos_v: p.breakaway_pos_v,
                breakaway_neg_v: p.breakaway_neg_v,
                first_breakaway_v: p.first_breakaway_v,
            })
            .collect(),
        model_breakaway_v: friction.model_breakaway_v,
    };
    NamedFigure {
        stem: "open_loop_friction".into(),
        figure: friction_figure(&data),
    }
}

/// The surgery figure of a run's columns, its phases and contact, for `procedure`.
pub fn surgery(
    columns: &Columns,
    phases: Vec<PhaseSpanOwned>,
    contact: Option<(f64, f64)>,
    procedure: &Procedure,
    source: &str,
) -> NamedFigure {
    let data = SurgeryData {
        title: format!(
            "ventilation-tube procedure `{}` (as the paper's Fig. 17): {source}",
            procedure.name
        ),
        t_s: &columns.t_s,
        reference_mm: &columns.reference_mm,
        position_mm: &columns.position_mm,
        force_n: &columns.force_n,
        error_mm: &columns.error_mm,
        phases,
        contact,
        trigger_n: procedure.contact_threshold_n(),
        abort_n: Some(procedure.limits.force_max_n),
    };
    NamedFigure {
        stem: "surgery".into(),
        figure: surgery_figure(&data),
    }
}

/// The columns and phases of an offline surgery run.
pub fn offline_surgery_columns(run: &OfflineRun) -> (Columns, Vec<PhaseSpanOwned>) {
    let s = &run.samples;
    let columns = Columns {
        t_s: s.iter().map(|x| x.t_s).collect(),
        reference_mm: s.iter().map(|x| x.reference.position_mm).collect(),
        position_mm: s.iter().map(|x| x.position_mm).collect(),
        error_mm: s.iter().map(|x| x.error_mm).collect(),
        u_volts: s.iter().map(|x| x.volts).collect(),
        force_n: s.iter().map(|x| x.force_n).collect(),
        sigma: Vec::new(),
        switching_gain: Vec::new(),
    };
    let end = columns.t_s.last().copied().unwrap_or(0.0);
    let phases = run
        .sequencer
        .timeline()
        .iter()
        .map(|p| PhaseSpanOwned {
            name: run.sequencer.phase_name(p.phase).to_owned(),
            start_s: p.start_s,
            end_s: p.end_s.unwrap_or(end),
        })
        .collect();
    (columns, phases)
}

/// Draws every figure of `figures` under `dir` (SVG and PNG each), in parallel.
pub fn write_named(dir: &Path, figures: &[NamedFigure]) -> Result<Vec<PathBuf>, PlotError> {
    let written = parallel_map(figures, |f| write_figure(&dir.join(&f.stem), &f.figure));
    let mut files = Vec::with_capacity(2 * written.len());
    for w in written {
        let w = w?;
        files.push(w.svg);
        files.push(w.png);
    }
    Ok(files)
}

/// The summary figures of a simulated report.
pub fn paper_figures(report: &PaperReport) -> Vec<NamedFigure> {
    let o = &report.options;
    let source = format!("simulation on {}, {} gains", o.plant.name(), o.gains);
    let mut figures = Vec::new();
    for wave in PaperWave::ALL {
        for f in FREQUENCIES_HZ {
            let columns: Vec<(LawKind, Columns)> = LawKind::ALL
                .iter()
                .filter_map(|&law| {
                    report
                        .run(wave, f, law)
                        .map(|r| (law, Columns::from_sim(&r.result)))
                })
                .collect();
            let runs: Vec<(LawKind, &Columns)> = columns.iter().map(|(l, c)| (*l, c)).collect();
            if !runs.is_empty() {
                figures.push(overlay(wave, f, o.amplitude_mm, &runs, &source));
            }
        }
    }
    figures.extend(sweeps(&report.amplitude_sweeps, &source));
    let a = &report.adaptive_law;
    let (adaptive_columns, fixed_columns) = (
        Columns::from_sim(&a.adaptive.result),
        Columns::from_sim(&a.fixed.result),
    );
    figures.push(adaptive(
        &[
            (a.adaptive.label(), &adaptive_columns),
            (a.fixed.label(), &fixed_columns),
        ],
        super::adaptive_law::ADAPTIVE_FREQUENCY_HZ,
        &source,
    ));
    figures.push(friction(&report.open_loop_friction, &source));
    let s = &report.surgery;
    let (columns, phases) = offline_surgery_columns(&s.run);
    let contact = s
        .run
        .report
        .contact_time_s
        .zip(s.run.report.force_at_trigger_n);
    figures.push(surgery(
        &columns,
        phases,
        contact,
        &s.procedure,
        &format!("offline on {}, {}", s.plant, s.controller),
    ));
    figures
}

/// Writes the summary figures of `report` under `dir`; returns the files (SVG and PNG of each).
pub fn write_figures(report: &PaperReport, dir: &Path) -> Result<Vec<PathBuf>, PaperError> {
    Ok(write_named(dir, &paper_figures(report))?)
}
