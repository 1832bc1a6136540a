//! The experiments of the paper's figures on the full stack (`demo`): the runs the demo adds
//! beside Tables 2 and 3 — the amplitude sweeps, ITSMAIBC with a fixed switching gain of 20,
//! the open-loop friction — and the summary figures and tables drawn from the traces the bridge
//! recorded against the mock.
//!
//! [`extra_runs`] says what to run; the demo runs each exactly like a table cell (a fresh mock,
//! `runtime::job::run_to_folder`, the in-process simulation of the same configuration beside
//! it). [`summary`] reads the run folders' traces back and draws the same figures as
//! `paper --out` ([`super::figures`]) from them, with the tables report.md shows under them.
//!
//! What differs from `paper`: every sweep run lasts [`SWEEP_STACK_DURATION_S`] (52 runs of 5 s
//! would add a minute to the demo); the adaptive comparison reuses the `sine_5hz_itsmaibc`
//! table cell for its adaptive side; σ is recomputed from the measured error
//! ([`super::adaptive_law::sigma_from_errors`]) and Υ̂, which the trace does not hold, is not
//! drawn.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::control::{Adaptation, LawKind, SineDrive};
use crate::job::JobOutcome;
use crate::runtime::{MotionSpec, OpenLoopSpec, RunResult, TrackSpec, Wave as TrackWave};
use crate::sim::{PlantModel, SimRun};
use crate::surgery::Procedure;

use super::adaptive_law::{
    ADAPTIVE_AMPLITUDE_MM, ADAPTIVE_FREQUENCY_HZ, ChatterFigures, adaptation_label,
    adaptive_sim_run, chatter_figures, sigma_from_errors,
};
use super::amplitude_sweep::{
    SINE_AMPLITUDES_MM, SWEEP_FREQUENCY_HZ, SweepPoint, TRIANGLE_AMPLITUDES_MM,
};
use super::experiment::{PaperCell, PaperWave, RunFlags};
use super::figures::{self, Columns, NamedFigure};
use super::open_loop_friction::{
    FRICTION_AMPLITUDES_V, FRICTION_DURATION_S, FRICTION_FREQUENCY_HZ, OpenLoopFriction,
    OpenLoopTrace, friction_point, simulate_open_loop,
};
use super::published::{PAPER_FIXED_SWITCHING_GAIN, sweep_range};
use super::{FREQUENCIES_HZ, PaperOptions};

/// Length of each sweep run in the demo (s): five periods at 5 Hz, four in the metrics window.
pub const SWEEP_STACK_DURATION_S: f64 = 1.0;

/// The open-loop runs' position window, ± around the start (mm): the 4 V drive's stroke is
/// −1.7 … +2.9 mm on m663.
pub const OPEN_LOOP_WINDOW_MM: f64 = 5.0;

/// What an extra run is for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StackRunKind {
    /// A point of Fig. 12 or 16.
    Sweep(PaperCell),
    /// One side of Fig. 7.
    Adaptive(Adaptation),
    /// One amplitude of Fig. 5.
    OpenLoop(SineDrive),
}

/// One run the demo adds.
#[derive(Debug, Clone)]
pub struct StackRun {
    /// Its folder, relative to the demo's: `sweeps/sine_5hz_0.5mm_itsmaibc`,
    /// `adaptive/fixed20_sine_5hz`, `open_loop/1.5v` (one sub-folder per figure, so that the top
    /// folder stays readable).
    pub stem: String,
    /// Its report's title.
    pub title: String,
    /// What it is for.
    pub kind: StackRunKind,
    pub motion: MotionSpec,
    /// The law (an open-loop run builds one it never steps).
    pub law: LawKind,
    /// ITSMAIBC's switching gain.
    pub adaptation: Adaptation,
    /// The in-process simulation of the same configuration in stage coordinates, to compare
    /// with sample for sample (none for open loop: see [`summary`]).
    pub simulation: Option<SimRun>,
}

/// A simulated run in the stage coordinates the full stack works in: the plant's zero at the
/// mock's start, the reference and the law's origin around it.
fn in_stage_coordinates(
    run: SimRun,
    wave: TrackWave,
    amplitude_mm: f64,
    f: f64,
    start_mm: f64,
) -> SimRun {
    SimRun {
        reference: wave.reference(amplitude_mm, f, start_mm),
        origin_mm: start_mm,
        stage_zero_mm: start_mm,
        ..run
    }
}

fn track_wave(wave: PaperWave) -> TrackWave {
    match wave {
        PaperWave::Sine => TrackWave::Sine,
        PaperWave::Triangle => TrackWave::Triangle,
    }
}

/// The stem of the table cell whose run is Fig. 7's adaptive side.
pub const ADAPTIVE_CELL_STEM: &str = "sine_5hz_itsmaibc";

/// The runs the demo adds to the table cells `cells` under `options` (the demo's gains, delay,
/// compensation and duration), the stage starting at `start_mm`. `quick`: a reduced set for
/// tests (ITSMAIBC at 1 and 2 mm per sweep, two friction amplitudes).
pub fn extra_runs(
    options: &PaperOptions,
    cells: &[PaperCell],
    start_mm: f64,
    quick: bool,
) -> Vec<StackRun> {
    let mut runs = Vec::new();
    let sweep_options = PaperOptions {
        duration_s: SWEEP_STACK_DURATION_S.min(options.duration_s),
        ..options.clone()
    };
    let waves: [(PaperWave, &[f64]); 2] = if quick {
        [
            (PaperWave::Sine, &[1.0, 2.0]),
            (PaperWave::Triangle, &[1.0, 2.0]),
        ]
    } else {
        [
            (PaperWave::Sine, &SINE_AMPLITUDES_MM),
            (PaperWave::Triangle, &TRIANGLE_AMPLITUDES_MM),
        ]
    };
    let laws: &[LawKind] = if quick {
        &[LawKind::Itsmaibc]
    } else {
        &LawKind::ALL
    };
    for (wave, amplitudes) in waves {
        for &amplitude_mm in amplitudes {
            for &law in laws {
                let spec = PaperCell {
                    wave,
                    frequency_hz: SWEEP_FREQUENCY_HZ,
                    amplitude_mm,
                    law,
                };
                let tw = track_wave(wave);
                runs.push(StackRun {
                    stem: format!("sweeps/{wave}_{SWEEP_FREQUENCY_HZ}hz_{amplitude_mm}mm_{law}"),
                    title: format!(
                        "sweep: {wave} {SWEEP_FREQUENCY_HZ} Hz, {amplitude_mm} mm, {}",
                        law.paper_label()
                    ),
                    kind: StackRunKind::Sweep(spec),
                    motion: MotionSpec::Track(TrackSpec {
                        wave: tw,
                        amplitude_mm,
                        frequency_hz: SWEEP_FREQUENCY_HZ,
                        duration_s: sweep_options.duration_s,
                    }),
                    law,
                    adaptation: Adaptation::DeadZone,
                    simulation: Some(in_stage_coordinates(
                        spec.sim_run(&sweep_options),
                        tw,
                        amplitude_mm,
                        SWEEP_FREQUENCY_HZ,
                        start_mm,
                    )),
                });
            }
        }
    }
    let has_adaptive_cell = cells.iter().any(|c| c.stem() == ADAPTIVE_CELL_STEM);
    let fixed = Adaptation::Fixed(PAPER_FIXED_SWITCHING_GAIN);
    let sides: &[Adaptation] = if has_adaptive_cell {
        &[fixed]
    } else {
        &[Adaptation::DeadZone, fixed]
    };
    for &adaptation in sides {
        let name = match adaptation {
            Adaptation::Fixed(g) => format!("fixed{g}"),
            _ => "adaptive".to_owned(),
        };
        runs.push(StackRun {
            stem: format!("adaptive/{name}_sine_{ADAPTIVE_FREQUENCY_HZ}hz"),
            title: format!(
                "adaptive law: ITSMAIBC, {}, sine {ADAPTIVE_FREQUENCY_HZ} Hz, \
                 {ADAPTIVE_AMPLITUDE_MM} mm",
                adaptation_label(adaptation)
            ),
            kind: StackRunKind::Adaptive(adaptation),
            motion: MotionSpec::Track(TrackSpec {
                wave: TrackWave::Sine,
                amplitude_mm: ADAPTIVE_AMPLITUDE_MM,
                frequency_hz: ADAPTIVE_FREQUENCY_HZ,
                duration_s: options.duration_s,
            }),
            law: LawKind::Itsmaibc,
            adaptation,
            simulation: Some(in_stage_coordinates(
                adaptive_sim_run(options, adaptation),
                TrackWave::Sine,
                ADAPTIVE_AMPLITUDE_MM,
                ADAPTIVE_FREQUENCY_HZ,
                start_mm,
            )),
        });
    }
    let amplitudes: &[f64] = if quick {
        &[2.0, 4.0]
    } else {
        &FRICTION_AMPLITUDES_V
    };
    for &amplitude_v in amplitudes {
        let drive = SineDrive::new(amplitude_v, FRICTION_FREQUENCY_HZ);
        runs.push(StackRun {
            stem: format!("open_loop/{amplitude_v}v"),
            title: format!(
                "open-loop friction: u = {amplitude_v} sin(2π·{FRICTION_FREQUENCY_HZ}·t) V"
            ),
            kind: StackRunKind::OpenLoop(drive),
            motion: MotionSpec::OpenLoop(OpenLoopSpec {
                drive,
                duration_s: FRICTION_DURATION_S,
                window_mm: OPEN_LOOP_WINDOW_MM,
            }),
            law: LawKind::Itsmaibc,
            adaptation: Adaptation::DeadZone,
            simulation: None,
        });
    }
    runs
}

/// A finished extra run.
#[derive(Debug)]
pub struct StackDone {
    /// What ran.
    pub run: StackRun,
    /// What it left.
    pub outcome: JobOutcome,
}

/// The summary of the full stack's runs: the figures written and report.md's sections.
#[derive(Debug, Default)]
pub struct Summary {
    /// The figure files written (SVG and PNG).
    pub files: Vec<PathBuf>,
    /// report.md: the figures inline.
    pub figures_markdown: String,
    /// report.md: the tables of the sweeps, the adaptive law and the friction.
    pub tables_markdown: String,
    /// Figures that could not be drawn (the runs are unaffected).
    pub problems: Vec<String>,
}

fn completed(outcome: &JobOutcome) -> Option<&RunResult> {
    outcome.result.as_ref().ok().filter(|r| r.completed())
}

fn experiment_columns(outcome: &JobOutcome) -> Option<Columns> {
    let r = outcome.result.as_ref().ok()?;
    let trace = outcome.trace.as_ref()?;
    Some(Columns::from_trace(
        trace,
        Some(r.experiment_cycles as usize),
    ))
}

/// The run's verdict (report/verdict.rs) as the sweep's flags.
fn flags_of(r: &RunResult) -> RunFlags {
    let v = r.verdict();
    RunFlags {
        chatter: v.chatter,
        saturated: v.saturated,
        diverged: v.diverged,
    }
}

fn link(stem: &str) -> String {
    format!("[{stem}]({stem}/report.md)")
}

/// Draws the summary figures into `dir` from the table cells `cells`, the extra runs `extra` and
/// the surgery (its outcome and procedure), and writes the tables; `source` names the stack
/// ("full stack, lockstep mock").
pub fn summary(
    dir: &Path,
    cells: &[(PaperCell, &JobOutcome)],
    extra: &[StackDone],
    surgery: Option<(&JobOutcome, &Procedure)>,
    options: &PaperOptions,
    source: &str,
) -> Summary {
    let mut named: Vec<NamedFigure> = Vec::new();
    let mut tables = String::new();
    let source = format!("{source}, {} gains", options.gains);

    // The overlays: one per wave and frequency among the cells.
    for wave in PaperWave::ALL {
        for f in FREQUENCIES_HZ {
            let columns: Vec<(LawKind, Columns)> = LawKind::ALL
                .iter()
                .filter_map(|&law| {
                    let (_, o) = cells
                        .iter()
                        .find(|(c, _)| c.wave == wave && c.frequency_hz == f && c.law == law)?;
                    experiment_columns(o).map(|c| (law, c))
                })
                .filter(|(_, c)| !c.t_s.is_empty())
                .collect();
            let amplitude = cells.first().map_or(2.0, |(c, _)| c.amplitude_mm);
            let runs: Vec<(LawKind, &Columns)> = columns.iter().map(|(l, c)| (*l, c)).collect();
            if !runs.is_empty() {
                named.push(figures::overlay(wave, f, amplitude, &runs, &source));
            }
        }
    }

    // The sweeps.
    let points: Vec<(SweepPoint, &StackDone)> = extra
        .iter()
        .filter_map(|d| match d.run.kind {
            StackRunKind::Sweep(spec) => {
                let r = d.outcome.result.as_ref().ok()?;
                Some((
                    SweepPoint {
                        spec,
                        metrics: completed(&d.outcome).and(r.metrics),
                        partial_metrics: r.metrics,
                        diverged_at_s: r.stop.map(|s| s.t_s),
                        flags: flags_of(r),
                    },
                    d,
                ))
            }
            _ => None,
        })
        .collect();
    if !points.is_empty() {
        let only: Vec<SweepPoint> = points.iter().map(|(p, _)| p.clone()).collect();
        named.extend(figures::sweeps(
            &only,
            &format!("{source}, {SWEEP_STACK_DURATION_S} s per run"),
        ));
        sweep_tables(&mut tables, &points);
    }

    // The adaptive law: the table cell and the fixed-gain run.
    let adaptive_side = cells
        .iter()
        .find(|(c, _)| c.stem() == ADAPTIVE_CELL_STEM)
        .map(|(_, o)| (Adaptation::DeadZone, *o, ADAPTIVE_CELL_STEM.to_owned()))
        .into_iter()
        .chain(extra.iter().filter_map(|d| match d.run.kind {
            StackRunKind::Adaptive(a) => Some((a, &d.outcome, d.run.stem.clone())),
            _ => None,
        }));
    let gains = options.gains.itsmaibc();
    let mut sides: Vec<(String, String, Columns, Option<ChatterFigures>)> = Vec::new();
    for (adaptation, outcome, stem) in adaptive_side {
        let Some(mut c) = experiment_columns(outcome) else {
            continue;
        };
        let ts = outcome.result.as_ref().map_or(1e-3, |r| 1.0 / r.rate_hz);
        c.sigma = sigma_from_errors(&c.error_mm, &gains, ts);
        let window = 1.0 / ADAPTIVE_FREQUENCY_HZ;
        let f = completed(outcome)
            .and_then(|_| chatter_figures(&c.t_s, &c.error_mm, &c.u_volts, &c.sigma, window));
        sides.push((adaptation_label(adaptation), stem, c, f));
    }
    if sides.len() == 2 {
        let runs: Vec<(String, &Columns)> =
            sides.iter().map(|(l, _, c, _)| (l.clone(), c)).collect();
        let compensated = options.compensation.resolve(options.delay).samples() > 0.0;
        named.push(figures::adaptive(
            &runs,
            ADAPTIVE_FREQUENCY_HZ,
            &format!(
                "{source}{}",
                if compensated {
                    "; σ from the measured error, not the predictor's"
                } else {
                    ""
                }
            ),
        ));
        adaptive_table(&mut tables, &sides);
    }

    // The friction: the stack's traces and the simulation of the same drive.
    let friction_runs: Vec<(SineDrive, &StackDone, OpenLoopTrace)> = extra
        .iter()
        .filter_map(|d| match d.run.kind {
            StackRunKind::OpenLoop(drive) => {
                let c = experiment_columns(&d.outcome)?;
                let start = c.position_mm.first().copied().unwrap_or(0.0);
                Some((
                    drive,
                    d,
                    OpenLoopTrace {
                        position_mm: c.position_mm.iter().map(|y| y - start).collect(),
                        t_s: c.t_s,
                        u_volts: c.u_volts,
                    },
                ))
            }
            _ => None,
        })
        .collect();
    if !friction_runs.is_empty() {
        let plant = PlantModel::m663();
        let points = friction_runs
            .iter()
            .map(|(drive, _, trace)| {
                friction_point(drive.amplitude_v, drive.frequency_hz, trace.clone())
            })
            .collect();
        let stack = OpenLoopFriction::of(&plant, points);
        named.push(figures::friction(&stack, &source));
        friction_table(&mut tables, &stack, &friction_runs, &plant, options);
    }

    // The surgery.
    if let Some((outcome, procedure)) = surgery
        && let (Ok(_), Some(trace)) = (&outcome.result, &outcome.trace)
    {
        let columns = Columns::from_trace(trace, None);
        let phases = crate::report::surgery_figure::phase_spans(&trace.t_s, &trace.phase);
        let contact = outcome
            .surgery
            .as_ref()
            .and_then(|s| s.contact_time_s.zip(s.force_at_trigger_n));
        named.push(figures::surgery(
            &columns, phases, contact, procedure, &source,
        ));
        if let Some((rms, max)) = super::surgery::whole_operation_errors(&columns.error_mm) {
            let _ = writeln!(
                tables,
                "## Surgery, the whole operation (as the paper's Fig. 17)\n\n| | e_rms mm | e_max mm |\n|---|---|---|\n| full stack ({}) | {rms:.5} | {max:.5} |\n| paper | {:.4} | {:.4} |\n",
                link("surgery_vta"),
                super::published::PAPER_SURGERY_E_RMS_MM,
                super::published::PAPER_SURGERY_E_MAX_MM,
            );
        }
    }

    let mut summary = Summary {
        tables_markdown: tables,
        ..Summary::default()
    };
    match figures::write_named(dir, &named) {
        Ok(files) => summary.files = files,
        Err(e) => summary.problems.push(format!("summary figures: {e}")),
    }
    for f in &named {
        let _ = writeln!(
            summary.figures_markdown,
            "![{stem}]({stem}.svg)\n",
            stem = f.stem
        );
    }
    summary
}

fn sweep_tables(out: &mut String, points: &[(SweepPoint, &StackDone)]) {
    for wave in PaperWave::ALL {
        let of_wave: Vec<&(SweepPoint, &StackDone)> =
            points.iter().filter(|(p, _)| p.spec.wave == wave).collect();
        if of_wave.is_empty() {
            continue;
        }
        let mut amplitudes: Vec<f64> = of_wave.iter().map(|(p, _)| p.spec.amplitude_mm).collect();
        amplitudes.sort_by(f64::total_cmp);
        amplitudes.dedup();
        let range = sweep_range(wave);
        let _ = writeln!(
            out,
            "## Sweep: e_rms (mm) of a {SWEEP_FREQUENCY_HZ} Hz {wave} against its amplitude (as \
             the paper's {}, whose ITSMAIBC range is {:.4}–{:.4} mm)\n\nFull stack, \
             {SWEEP_STACK_DURATION_S} s per run; each cell links its run; = : identical to the \
             in-process simulation sample for sample; * chatter or saturation.\n",
            range.figure, range.e_rms_min_mm, range.e_rms_max_mm
        );
        let _ = write!(out, "| law |");
        for a in &amplitudes {
            let _ = write!(out, " {a} mm |");
        }
        let _ = writeln!(out, "\n|---|{}", "---|".repeat(amplitudes.len()));
        for law in LawKind::ALL {
            let row: Vec<String> = amplitudes
                .iter()
                .map(|&a| {
                    of_wave
                        .iter()
                        .find(|(p, _)| p.spec.law == law && p.spec.amplitude_mm == a)
                        .map_or_else(String::new, |(p, d)| {
                            let value = p.metrics.map_or_else(
                                || "aborted".to_owned(),
                                |m| format!("{:.5}", m.e_rms_mm),
                            );
                            let same = d
                                .outcome
                                .simulated
                                .is_some_and(|s| s.identical_trace == Some(true));
                            let flag = if p.flags.chatter || p.flags.saturated {
                                "*"
                            } else {
                                ""
                            };
                            format!(
                                "[{value}]({}/report.md){flag}{}",
                                d.run.stem,
                                if same { " =" } else { "" }
                            )
                        })
                })
                .collect();
            if row.iter().all(String::is_empty) {
                continue;
            }
            let _ = writeln!(out, "| {} | {} |", law.paper_label(), row.join(" | "));
        }
        let _ = writeln!(out);
    }
}

fn adaptive_table(out: &mut String, sides: &[(String, String, Columns, Option<ChatterFigures>)]) {
    let _ = writeln!(
        out,
        "## Adaptive law (as the paper's Fig. 7): ITSMAIBC, {ADAPTIVE_FREQUENCY_HZ} Hz sine, \
         {ADAPTIVE_AMPLITUDE_MM} mm\n\nFull stack; σ recomputed from the measured error.\n\n| \
         switching gain | run | e_rms mm | e_max mm | mean \\|Δu\\| V | mean \\|Δ²u\\| V | σ rms \
         |\n|---|---|---|---|---|---|---|"
    );
    for (label, stem, _, f) in sides {
        match f {
            Some(f) => {
                let _ = writeln!(
                    out,
                    "| {label} | {} | {:.5} | {:.5} | {:.4} | {:.4} | {:.4} |",
                    link(stem),
                    f.e_rms_mm,
                    f.e_max_mm,
                    f.mean_abs_du_v,
                    f.mean_abs_d2u_v,
                    f.sigma_rms
                );
            }
            None => {
                let _ = writeln!(out, "| {label} | {} | aborted | | | | |", link(stem));
            }
        }
    }
    let _ = writeln!(out);
}

fn friction_table(
    out: &mut String,
    stack: &OpenLoopFriction,
    runs: &[(SineDrive, &StackDone, OpenLoopTrace)],
    plant: &PlantModel,
    options: &PaperOptions,
) {
    let v = |x: Option<f64>| x.map_or_else(|| "-".to_owned(), |x| format!("{x:+.3}"));
    let _ = writeln!(
        out,
        "## Open-loop friction (as the paper's Fig. 5): u = A sin(2π·{FRICTION_FREQUENCY_HZ}·t), \
         {FRICTION_DURATION_S} s\n\nBreakaway voltages read from the encoder of the full stack, \
         beside the in-process simulation of the same drive on {} (the mock's plant); the \
         plant's static breakaway is {}.\n\n| A (V) | run | first V | +x V | −x V | +x/\\|−x\\| \
         | stroke mm | simulation +x / −x V | traces |\n|---|---|---|---|---|---|---|---|---|",
        plant.name(),
        stack
            .model_breakaway_v
            .map_or_else(|| "-".to_owned(), |(p, n)| format!("{p:+.2} / {n:+.2} V"))
    );
    for (p, (drive, done, trace)) in stack.points.iter().zip(runs) {
        let sim = simulate_open_loop(plant, *drive, FRICTION_DURATION_S, options.quantize_drive)
            .ok()
            .map(|t| {
                (
                    friction_point(drive.amplitude_v, drive.frequency_hz, t.clone()),
                    t,
                )
            });
        let (sim_text, same) = match &sim {
            Some((sp, st)) => {
                let counts = |y: f64| (y * 1e4).round() as i64;
                let n = st.position_mm.len().min(trace.position_mm.len());
                let max_diff = (0..n)
                    .map(|k| (counts(st.position_mm[k]) - counts(trace.position_mm[k])).abs())
                    .max()
                    .unwrap_or(0);
                (
                    format!("{} / {}", v(sp.breakaway_pos_v), v(sp.breakaway_neg_v)),
                    if max_diff == 0 && n == trace.position_mm.len() {
                        "identical".to_owned()
                    } else {
                        format!("differ by up to {max_diff} counts")
                    },
                )
            }
            None => ("-".to_owned(), "-".to_owned()),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {:+.3} … {:+.3} | {sim_text} | {same} |",
            p.amplitude_v,
            link(&done.run.stem),
            v(p.first_breakaway_v),
            v(p.breakaway_pos_v),
            v(p.breakaway_neg_v),
            p.asymmetry
                .map_or_else(|| "-".to_owned(), |a| format!("{a:.2}")),
            p.stroke_mm.0,
            p.stroke_mm.1,
        );
    }
    let _ = writeln!(out);
}
