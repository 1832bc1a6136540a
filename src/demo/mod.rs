//! The demo, the main job with no hardware and no setup (`pum-bridge demo` parses its options,
//! calls [`run`] and maps the outcome to an exit status). It starts the mock in-process on a pty
//! and an slcan pty (lockstep by default; realtime for the mock's realtime mode and realtime
//! pace), connects the bridge to them exactly as to a box — by path, through the same code as
//! `track` ([`crate::job::run_to_folder`]) — and runs:
//!
//! - the paper's experiments: sine and triangle at 1, 5 and 10 Hz, 2 mm, all four controllers,
//!   `stable` gains, 5 s each; every experiment on a fresh mock (a cold stage at rest at 9.0 mm,
//!   as the in-process simulation starts), beside the in-process simulation of the same
//!   configuration (`sim::simulate`) and the paper's figures;
//! - the experiments of the paper's figures ([`crate::paper::full_stack`]): the 5 Hz amplitude
//!   sweeps, ITSMAIBC with a fixed switching gain of 20, the open-loop friction;
//! - the ventilation-tube procedure (`scripts/vta-surgery.toml`) on the mock's membrane.
//!
//! It writes the run folder: a sub-folder per experiment with its trace, logs, plots and
//! reports, and at the top the summary figures (the four laws overlaid, the sweeps, the adaptive
//! law, the friction, the surgery), `report.md` showing them, then the tables ([`tables`]), and
//! `report.json` ([`DemoReport`](crate::report::run_report::DemoReport)).

mod error;
mod tables;

pub use self::error::DemoError;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use pum_device_mock::{MockConfig, Mode, Scenario};

use self::tables::{comparison_table, demo_spec, markdown_table};
use crate::control::{Adaptation, DelaySamples, GainSet, LawKind};
use crate::job::{JobOutcome, Output, run_to_folder};
use crate::paper::full_stack::{self, StackDone};
use crate::paper::{PaperCell, PaperOptions, PaperWave, published};
use crate::plant::PlantFile;
use crate::record::{LiveFeed, RunFolder};
use crate::report::markdown::surgery_section;
use crate::report::run_report::{DemoFigures, DemoReport, MockTruth, RunEntry, write_json};
use crate::runtime::{MotionSpec, Pace, REALTIME_MISSES_HELD, RunSpec, TrackSpec, Wave, interrupt};
use crate::sim::{Compensation, SimResult, simulate};
use crate::surgery::Procedure;

/// What a demo runs.
#[derive(Debug, Clone)]
pub struct DemoConfig {
    /// The run folder.
    pub out: PathBuf,
    /// Replace an earlier demo's folder there.
    pub overwrite: bool,
    /// The mock in its realtime mode, the bridge in realtime pace.
    pub realtime: bool,
    /// Two experiments of 1 s and the procedure (for tests).
    pub quick: bool,
    /// Only the experiments whose name contains this.
    pub only: Option<String>,
    /// Each experiment's length, s.
    pub duration_s: f64,
    /// Run the procedure too.
    pub with_surgery: bool,
    /// Lockstep: the mock's apply delay, compensated by the bridge and the simulation.
    pub delay: DelaySamples,
    /// The laws' plant file (None: the paper's (47)).
    pub plant: Option<PlantFile>,
}

/// How a demo went.
#[derive(Debug, Clone)]
pub struct DemoOutcome {
    /// Its run folder.
    pub folder: PathBuf,
    /// Ctrl-C ended it.
    pub interrupted: bool,
    /// The experiments that did not complete, a line each.
    pub failed: Vec<String>,
    /// The procedure did not complete.
    pub surgery_failed: bool,
}

/// One experiment of the demo, done.
pub(crate) struct Done {
    pub(crate) cell: PaperCell,
    pub(crate) outcome: JobOutcome,
}

/// Runs the demo into `top` (the run folder made at `config.out`), publishing to `live` if
/// given.
pub fn run(
    config: &DemoConfig,
    top: RunFolder,
    live: Option<&LiveFeed>,
) -> Result<DemoOutcome, DemoError> {
    let started = Instant::now();
    let provenance = crate::record::Provenance::of_this_process(crate::record::UnixTime::now());
    let plant = config.plant.clone();
    let duration_s = if config.quick { 1.0 } else { config.duration_s };
    let out = config.out.clone();
    let mut cells = PaperCell::paper_set(crate::paper::published::PAPER_AMPLITUDE_MM);
    if config.quick {
        cells.retain(|c| {
            let s = c.stem();
            s == "sine_5hz_itsmaibc" || s == "triangle_5hz_pid_eso"
        });
    }
    if let Some(only) = &config.only {
        cells.retain(|c| c.stem().contains(only.as_str()));
    }
    let with_surgery = config.with_surgery;
    let total = cells.len() as u64 + u64::from(with_surgery);
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{elapsed:>4} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let delay = config.delay;
    let mode = if config.realtime {
        Mode::Realtime
    } else {
        Mode::Lockstep {
            apply_delay_samples: delay.samples(),
        }
    };
    let compensate = if delay.is_zero() {
        Compensation::Auto
    } else {
        Compensation::Samples(delay)
    };
    let pace = if config.realtime {
        Pace::Realtime
    } else {
        Pace::Free
    };
    let options = PaperOptions {
        law_plant: plant
            .as_ref()
            .map_or(crate::control::NominalPlant::PAPER, |p| p.nominal),
        duration_s,
        delay,
        compensation: Compensation::Auto,
        ..PaperOptions::new(GainSet::Stable)
    };
    let start_mm = MockConfig::DEFAULT_START_POSITION_MM;
    let mut extra = full_stack::extra_runs(&options, &cells, start_mm, config.quick);
    if let Some(only) = &config.only {
        extra.retain(|r| r.stem.contains(only.as_str()));
    }
    bar.set_length(total + extra.len() as u64);
    // One experiment on a fresh mock, as a box: the same for the table cells and the others.
    let run_one = |motion: MotionSpec,
                   law: LawKind,
                   adaptation: Adaptation,
                   dir: &Path,
                   title: &str,
                   sim: Option<&SimResult>,
                   paper: Option<(f64, f64)>|
     -> Result<JobOutcome, DemoError> {
        let mock = pum_device_mock::start(MockConfig {
            mode,
            rt_priority: config.realtime.then_some(crate::soak::MOCK_RT_PRIORITY),
            ..MockConfig::default()
        })?;
        let spec = RunSpec {
            adaptation,
            ..demo_spec(&mock, pace, compensate, motion, law, plant.clone())?
        };
        let outcome = run_to_folder(
            &spec,
            Output::new(dir).live(live),
            title,
            sim.map(|s| (s, 0.0)),
            paper,
        )?;
        let stats = mock.shutdown();
        if stats.lockstep_wait_timeouts > 0 && !config.realtime {
            log::warn!(
                "{}: the mock's lockstep waited out {} times: that run was not deterministic",
                dir.display(),
                stats.lockstep_wait_timeouts
            );
        }
        Ok(outcome)
    };
    let mut done = Vec::new();
    for cell in cells {
        if interrupt::interrupts() > 0 {
            break;
        }
        bar.set_message(cell.stem());
        // The simulation of the same configuration, in the stage coordinates the full stack
        // works in: the plant's zero at the mock's start, the reference and the law's origin
        // around it (sim::SimRun::stage_zero_mm).
        let wave = match cell.wave {
            PaperWave::Sine => Wave::Sine,
            PaperWave::Triangle => Wave::Triangle,
        };
        let sim = simulate(&crate::sim::SimRun {
            reference: wave.reference(cell.amplitude_mm, cell.frequency_hz, start_mm),
            origin_mm: start_mm,
            stage_zero_mm: start_mm,
            ..cell.sim_run(&options)
        })?;
        let paper =
            published(cell.wave, cell.law, cell.frequency_hz).map(|p| (p.e_rms_mm, p.e_max_mm));
        let title = format!(
            "{} {} Hz, {} mm, {}",
            cell.wave,
            cell.frequency_hz,
            cell.amplitude_mm,
            cell.law.paper_label()
        );
        let outcome = run_one(
            MotionSpec::Track(TrackSpec {
                wave,
                amplitude_mm: cell.amplitude_mm,
                frequency_hz: cell.frequency_hz,
                duration_s,
            }),
            cell.law,
            Adaptation::DeadZone,
            &out.join(cell.stem()),
            &title,
            Some(&sim),
            paper,
        )?;
        bar.inc(1);
        done.push(Done { cell, outcome });
    }
    let extra_started = Instant::now();
    let mut extra_done = Vec::new();
    for run in extra {
        if interrupt::interrupts() > 0 {
            break;
        }
        bar.set_message(run.stem.clone());
        let sim = run.simulation.as_ref().map(simulate).transpose()?;
        let outcome = run_one(
            run.motion.clone(),
            run.law,
            run.adaptation,
            &out.join(&run.stem),
            &run.title,
            sim.as_ref(),
            None,
        )?;
        bar.inc(1);
        extra_done.push(StackDone { run, outcome });
    }
    let extra_s = extra_started.elapsed().as_secs_f64();
    let surgery = if with_surgery && interrupt::interrupts() == 0 {
        bar.set_message("vta surgery");
        let procedure = Procedure::vta()?;
        let mock = pum_device_mock::start(MockConfig {
            mode,
            scenario: Scenario::default_membrane(),
            rt_priority: config.realtime.then_some(crate::soak::MOCK_RT_PRIORITY),
            ..MockConfig::default()
        })?;
        let law = crate::control::LawKind::Itsmaibc;
        let spec = demo_spec(
            &mock,
            pace,
            compensate,
            MotionSpec::Surgery(Box::new(procedure.clone())),
            law,
            plant.clone(),
        )?;
        let outcome = run_to_folder(
            &spec,
            Output::new(&out.join("surgery_vta")).live(live),
            "ventilation-tube procedure (ITSMAIBC)",
            None,
            None,
        )?;
        let truth = mock.truth();
        let _ = mock.shutdown();
        bar.inc(1);
        Some((outcome, truth, procedure))
    } else {
        None
    };
    bar.finish_and_clear();
    let cell_outcomes: Vec<(PaperCell, &JobOutcome)> =
        done.iter().map(|d| (d.cell, &d.outcome)).collect();
    let figures_started = Instant::now();
    let summary = full_stack::summary(
        &out,
        &cell_outcomes,
        &extra_done,
        surgery.as_ref().map(|(o, _, p)| (o, p)),
        &options,
        &format!(
            "full stack, {} mock",
            if config.realtime {
                "realtime"
            } else {
                "lockstep"
            }
        ),
    );
    for p in &summary.problems {
        log::warn!("{p}");
    }
    let figures_s = figures_started.elapsed().as_secs_f64();
    let wall_s = started.elapsed().as_secs_f64();

    // The tables, the top report.
    let table = comparison_table(&done);
    print!("{table}");
    let mut md = format!(
        "# pum-bridge demo\n\n{}The bridge against the mock ({} mock, {} pace), connected by path \
         exactly as to a box: a C-867 emulation on a pty (GCS 2.0) and both sensor nodes behind \
         an emulated slcan adapter on a second pty. Each experiment ran on a fresh mock: a cold \
         stage at rest at 9.0 mm, as the in-process simulation starts. {} experiments of {} s \
         (Tables 2 and 3) and {} runs for the paper's figures (sweeps of {} s per run, the fixed \
         switching gain, open-loop drives), `stable` gains; {}; wall time {wall_s:.1} s.{}\n\n",
        crate::report::markdown::provenance_section(&provenance, None, None, None),
        if config.realtime {
            "realtime"
        } else {
            "lockstep"
        },
        pace,
        done.len(),
        duration_s,
        extra_done.len(),
        full_stack::SWEEP_STACK_DURATION_S.min(duration_s),
        if delay.samples() == 0.0 {
            "the mock applies each drive value at its sample instant (no delay)".to_owned()
        } else {
            format!(
                "the mock applies each drive value {} samples after its sample, and the bridge \
                 and the simulation compensate exactly that",
                delay.samples()
            )
        },
        if config.realtime {
            format!(
                " Realtime: the mock's plant on the wall clock, the bridge on real deadlines; \
                 up to {REALTIME_MISSES_HELD} missing samples in a row are held (the realtime \
                 default) because a stock kernel misses sample deadlines in bursts; the timing \
                 figures of each run say how often."
            )
        } else {
            String::new()
        }
    );
    if !summary.figures_markdown.is_empty() {
        md.push_str("## Figures\n\n");
        md.push_str(&summary.figures_markdown);
    }
    md.push_str("## Tracking: full stack, in-process simulation, paper\n\n");
    md.push_str(&markdown_table(&done));
    md.push_str(&summary.tables_markdown);
    let mut entries = Vec::new();
    for d in &done {
        entries.push(d.outcome.entry.clone().named(&d.cell.stem()));
    }
    for d in &extra_done {
        entries.push(d.outcome.entry.clone().named(&d.run.stem));
    }
    let mut surgery_report = None;
    if let Some((outcome, truth, _)) = &surgery {
        let mut entry = outcome.entry.clone().named("surgery_vta");
        // The mock's ground truth: when the true force crossed the trigger threshold.
        let crossing = truth
            .iter()
            .find(|t| t.force_n >= 0.03)
            .map(|t| t.t_s - truth[0].t_s);
        if let RunEntry::Ran(ran) = &mut entry {
            ran.mock_truth = Some(MockTruth {
                force_crossed_0_03_n_at_s: crossing,
            });
        }
        entries.push(entry);
        match &outcome.surgery {
            Some(r) => {
                md.push_str(&surgery_section("##", r, &[]));
                println!(
                    "surgery {}: {:?}{}{}",
                    r.procedure,
                    r.outcome,
                    r.abort_reason
                        .as_deref()
                        .map(|a| format!(" — {a}"))
                        .unwrap_or_default(),
                    r.contact_time_s
                        .map(|t| format!(
                            ", contact at {t:.3} s, {:.6} N",
                            r.force_at_trigger_n.unwrap_or(f64::NAN)
                        ))
                        .unwrap_or_default()
                );
                surgery_report = Some(r.clone());
            }
            None => {
                let line = outcome.failure_line().unwrap_or_default();
                let _ = writeln!(md, "## Surgery\n\nNo report: {line}\n");
                println!("surgery: {line}");
            }
        }
        let _ = writeln!(
            md,
            "The procedure's own page: [surgery_vta](surgery_vta/report.md).\n"
        );
    }
    // A run that aborted or failed fails the demo; a flagged verdict is a finding, shown in the
    // verdict column (the 10 Hz triangles saturate by necessity: the causal bound of `paper`).
    let failed: Vec<String> = done
        .iter()
        .map(|d| (d.cell.stem(), &d.outcome))
        .chain(extra_done.iter().map(|d| (d.run.stem.clone(), &d.outcome)))
        .filter_map(|(stem, o)| o.failure_line().map(|line| format!("{stem}: {line}")))
        .collect();
    let flagged = done
        .iter()
        .filter(|d| {
            d.outcome
                .result
                .as_ref()
                .is_ok_and(|r| r.completed() && !r.verdict().well_behaved())
        })
        .count();
    if !failed.is_empty() {
        let _ = writeln!(md, "## Runs that did not complete\n");
        for f in &failed {
            let _ = writeln!(md, "- {f}");
        }
        md.push('\n');
    }
    let report = DemoReport {
        provenance,
        runs: entries,
        surgery: surgery_report,
        demo: DemoFigures {
            mock_mode: if config.realtime {
                "realtime"
            } else {
                "lockstep"
            },
            pace,
            duration_s,
            wall_time_s: wall_s,
            figures_runs: extra_done.len(),
            figures_runs_wall_time_s: extra_s,
            summary_figures_wall_time_s: figures_s,
            gains: "stable",
            apply_delay_samples: delay.samples(),
            note: "each experiment on a fresh mock: a cold stage at rest at 9.0 mm, as the \
                   in-process simulation starts",
        },
    };
    let (json, md_path) = (top.report_json(), top.report_md());
    write_json(&json, &report).map_err(|source| DemoError::Write { path: json, source })?;
    crate::record::atomic_file::write_atomically(&md_path, md.as_bytes()).map_err(|source| {
        DemoError::Write {
            path: md_path,
            source,
        }
    })?;
    println!(
        "demo wall time {wall_s:.1} s (the figures' {} runs {extra_s:.1} s, drawing the summary \
         figures {figures_s:.1} s)",
        extra_done.len()
    );
    println!("run folder: {}", top.dir().display());
    if flagged > 0 {
        println!(
            "{flagged} of {} experiments completed with a verdict flag (the verdict column: \
             saturated > 5 % or mean |Δu| > 1 V per sample)",
            done.len()
        );
    }
    let surgery_ok = surgery
        .as_ref()
        .is_none_or(|(o, _, _)| o.failure_line().is_none());
    Ok(DemoOutcome {
        folder: top.dir().to_path_buf(),
        interrupted: interrupt::interrupts() > 0,
        failed,
        surgery_failed: !surgery_ok,
    })
}
