//! `pum-bridge demo`: the main job, with no hardware and no setup. Starts the mock in-process
//! on a pty and an slcan pty (lockstep by default; `--realtime` for the mock's realtime mode and
//! realtime pace), connects the bridge to them exactly as to a box — by path, through the same
//! code as `track` ([`crate::job::run_to_folder`]) — and runs:
//!
//! - the paper's experiments: sine and triangle at 1, 5 and 10 Hz, 2 mm, all four controllers,
//!   `stable` gains, 5 s each; every experiment on a fresh mock (a cold stage at rest at 9.0 mm,
//!   as the in-process simulation starts), beside the in-process simulation of the same
//!   configuration (`sim::simulate`) and the paper's figures;
//! - the experiments of the paper's figures ([`crate::paper::full_stack`]): the 5 Hz amplitude
//!   sweeps, ITSMAIBC with a fixed switching gain of 20, the open-loop friction;
//! - the ventilation-tube procedure (`scripts/vta-surgery.toml`) on the mock's membrane.
//!
//! It writes `runs/<timestamp>/` (or `--out DIR`): a sub-folder per experiment with its trace,
//! logs, plots and reports, and at the top the summary figures (the four laws overlaid, the
//! sweeps, the adaptive law, the friction, the surgery), `report.md` showing them, then the
//! tables, and `report.json`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use pum_device_mock::{MockConfig, Mode, Scenario};

use super::CliResult;
use crate::can::CanSpec;
use crate::control::{Adaptation, DelaySamples, GainSet, LawKind};
use crate::gcs::SerialLink;
use crate::job::{JobOutcome, Output, run_to_folder};
use crate::paper::full_stack::{self, StackDone};
use crate::paper::{PaperOptions, RunSpec as PaperCell, Wave as PaperWave, published};
use crate::record::RunFolder;
use crate::report::markdown::surgery_section;
use crate::report::run_report::{
    DemoFigures, DemoReport, MockTruth, RunEntry, relative, write_json,
};
use crate::runtime::{
    MotionSpec, Pace, REALTIME_MISSES_HELD, RunSpec, SafetyConfig, TrackSpec, Wave, interrupt,
};
use crate::sim::{Compensation, SimResult, simulate};
use crate::surgery::Procedure;

/// Arguments of `pum-bridge demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The run folder (default `runs/<UTC timestamp>/`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace the folder of an earlier demo at `--out` (a folder that holds no run is never
    /// deleted).
    #[arg(long)]
    pub overwrite: bool,
    /// The mock in its realtime mode and the bridge in realtime pace (wall-clock deadlines);
    /// default: lockstep mock, free pace (deterministic, faster than real time).
    #[arg(long)]
    pub realtime: bool,
    /// A short run for tests: two experiments of 1 s and the procedure.
    #[arg(long, hide = true)]
    pub quick: bool,
    /// Only the experiments whose name contains this (e.g. `sine_5hz`).
    #[arg(long, hide = true, value_name = "TEXT")]
    pub only: Option<String>,
    /// Length of each experiment, s.
    #[arg(long, hide = true, default_value_t = crate::paper::DEFAULT_DURATION_S, value_name = "S")]
    pub duration: f64,
    /// Skip the procedure.
    #[arg(long, hide = true)]
    pub no_surgery: bool,
    /// Lockstep: the mock applies each drive value this many samples after its sample; the
    /// bridge compensates exactly that (`--compensate SAMPLES`) and the simulation runs the same
    /// delay, compensated.
    #[arg(long, default_value_t = 0.0, value_name = "SAMPLES")]
    pub apply_delay: f64,
    /// The live view: every experiment and the procedure, one after the other.
    #[command(flatten)]
    pub live: super::live_args::LiveArgs,
    /// A plant file (`identify` writes one, or a mock profile): the laws — on the full stack and
    /// in the simulation beside it — are built on its model instead of (47). The mock stays m663.
    #[arg(long, value_name = "FILE")]
    pub plant: Option<PathBuf>,
}

/// One experiment of the demo, done.
struct Done {
    cell: PaperCell,
    outcome: JobOutcome,
}

/// Runs the demo.
pub fn run(args: DemoArgs) -> CliResult {
    if let Err(e) = interrupt::install_handler() {
        log::warn!("{e}");
    }
    let started = Instant::now();
    let provenance = crate::record::Provenance::of_this_process(crate::record::UnixTime::now());
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(utc_timestamp()));
    let plant = args
        .plant
        .as_ref()
        .map(crate::plant::PlantFile::from_path)
        .transpose()?;
    let duration_s = if args.quick { 1.0 } else { args.duration };
    if !(duration_s.is_finite() && duration_s > 0.0 && duration_s <= 120.0) {
        return Err(format!("--duration {duration_s}: expected 0…120 s").into());
    }
    if !(args.apply_delay.is_finite()
        && (0.0..=crate::control::MAX_DELAY_SAMPLES).contains(&args.apply_delay))
    {
        return Err(format!(
            "--apply-delay {}: expected 0…{} samples",
            args.apply_delay,
            crate::control::MAX_DELAY_SAMPLES
        )
        .into());
    }
    let top = RunFolder::create(&out, args.overwrite)?;
    let live = args.live.start()?;
    let mut cells = PaperCell::paper_set(crate::paper::published::PAPER_AMPLITUDE_MM);
    if args.quick {
        cells.retain(|c| {
            let s = c.stem();
            s == "sine_5hz_itsmaibc" || s == "triangle_5hz_pid_eso"
        });
    }
    if let Some(only) = &args.only {
        cells.retain(|c| c.stem().contains(only.as_str()));
    }
    let with_surgery = !args.no_surgery;
    let total = cells.len() as u64 + u64::from(with_surgery);
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{elapsed:>4} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let delay = DelaySamples::new(args.apply_delay)
        .map_err(|e| format!("--apply-delay {}: {e}", args.apply_delay))?;
    if args.realtime && !delay.is_zero() {
        return Err("--apply-delay is a lockstep setting; it cannot go with --realtime".into());
    }
    let mode = if args.realtime {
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
    let pace = if args.realtime {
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
    let mut extra = full_stack::extra_runs(&options, &cells, start_mm, args.quick);
    if let Some(only) = &args.only {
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
     -> Result<JobOutcome, Box<dyn std::error::Error + Send + Sync>> {
        let mock = pum_device_mock::start(MockConfig {
            mode,
            rt_priority: args.realtime.then_some(crate::soak::MOCK_RT_PRIORITY),
            ..MockConfig::default()
        })?;
        let spec = RunSpec {
            adaptation,
            ..demo_spec(&mock, pace, compensate, motion, law, plant.clone())?
        };
        let outcome = run_to_folder(
            &spec,
            Output::new(dir).live(live.feed()),
            title,
            sim.map(|s| (s, 0.0)),
            paper,
        )?;
        let stats = mock.shutdown();
        if stats.lockstep_wait_timeouts > 0 && !args.realtime {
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
            rt_priority: args.realtime.then_some(crate::soak::MOCK_RT_PRIORITY),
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
            Output::new(&out.join("surgery_vta")).live(live.feed()),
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
            if args.realtime {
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
        if args.realtime {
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
        if args.realtime {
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
            mock_mode: if args.realtime {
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
    write_json(&top.report_json(), &report)?;
    std::fs::write(top.report_md(), md)?;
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
    if interrupt::interrupts() > 0 {
        eprintln!("pum-bridge: the demo was interrupted (Ctrl-C); the run folder holds what ran");
        return Ok(ExitCode::from(1));
    }
    if !failed.is_empty() || !surgery_ok {
        for f in &failed {
            eprintln!("pum-bridge: {f}");
        }
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn demo_spec(
    mock: &pum_device_mock::MockHandle,
    pace: Pace,
    compensate: Compensation,
    motion: MotionSpec,
    law: crate::control::LawKind,
    plant: Option<crate::plant::PlantFile>,
) -> Result<RunSpec, Box<dyn std::error::Error + Send + Sync>> {
    let can: CanSpec = mock.can_spec().parse()?;
    Ok(RunSpec {
        port: mock.serial_path().to_owned(),
        link: SerialLink::Usb,
        can,
        sensors: None,
        rate_hz: 1000.0,
        pace: pace.into(),
        compensate,
        force_rate: false,
        // Realtime pace against the realtime mock gets the live default; free pace none.
        realtime: None,
        law,
        gains: GainSet::Stable,
        plant,
        // The demo reproduces the paper's experiments, the ones that saturate or chatter
        // included (triangle 10 Hz is beyond the stage: the causal bound); the pre-flight's
        // prediction is reported (`overridden`), and the run verdict flags what it predicted.
        no_preflight: true,
        adaptation: Adaptation::DeadZone,
        motion,
        safety: SafetyConfig::default(),
        naive_baseline: Duration::from_millis(500),
        heartbeat_wait: Duration::from_secs(1),
        guard: Some(crate::runtime::output_guard::this_binary()?),
        record_best_effort: false,
    })
}

/// (e_rms, e_max) of one source, mm.
type Figures = Option<(f64, f64)>;

/// The full stack's, the simulation's and the paper's figures of a cell, and a note.
fn cell_figures(d: &Done) -> (Figures, Figures, Figures, String) {
    let stack = d
        .outcome
        .result
        .as_ref()
        .ok()
        .and_then(|r| r.metrics)
        .map(|m| (m.e_rms_mm, m.e_max_mm));
    let sim = d.outcome.simulated.map(|s| (s.e_rms_mm, s.e_max_mm));
    let paper =
        published(d.cell.wave, d.cell.law, d.cell.frequency_hz).map(|p| (p.e_rms_mm, p.e_max_mm));
    let note = match (&d.outcome.result, d.outcome.simulated) {
        (Ok(r), _) if !r.completed() => "ABORTED".to_owned(),
        (Err(_), _) => "FAILED".to_owned(),
        (_, Some(s)) if s.identical_trace == Some(true) => "identical".to_owned(),
        (_, Some(s)) => match (stack, Some((s.e_rms_mm, s.e_max_mm))) {
            (Some(a), Some(b)) => format!(
                "Δ {:.2}%/{:.2}%",
                relative(a.0, b.0) * 100.0,
                relative(a.1, b.1) * 100.0
            ),
            _ => String::new(),
        },
        _ => String::new(),
    };
    (stack, sim, paper, note)
}

/// `ok`, or the verdict's flags (report/verdict.rs); `-` when the run did not complete.
fn verdict_cell(d: &Done) -> String {
    match &d.outcome.result {
        Ok(r) if r.completed() => {
            let v = r.verdict();
            if v.well_behaved() {
                "ok".to_owned()
            } else {
                v.names().join(", ")
            }
        }
        _ => "-".to_owned(),
    }
}

fn mm(v: Option<(f64, f64)>) -> (String, String) {
    match v {
        Some((a, b)) => (format!("{a:.5}"), format!("{b:.5}")),
        None => ("-".into(), "-".into()),
    }
}

/// The terminal table: full stack, simulation, paper, per cell.
fn comparison_table(done: &[Done]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<26} {:>10} {:>10}  {:>10} {:>10}  {:>8} {:>8}  {:<12} verdict",
        "experiment (stable gains)",
        "stack rms",
        "stack max",
        "sim rms",
        "sim max",
        "paper rms",
        "paper max",
        "stack vs sim",
    );
    for d in done {
        let (stack, sim, paper, note) = cell_figures(d);
        let (a, b) = mm(stack);
        let (c, e) = mm(sim);
        let (p, q) = paper.map_or(("-".into(), "-".into()), |(x, y)| {
            (format!("{x:.4}"), format!("{y:.4}"))
        });
        let _ = writeln!(
            s,
            "{:<26} {a:>10} {b:>10}  {c:>10} {e:>10}  {p:>8} {q:>8}  {note:<12} {}",
            d.cell.stem(),
            verdict_cell(d)
        );
    }
    s
}

/// The same table in markdown.
fn markdown_table(done: &[Done]) -> String {
    let mut s = String::from(
        "| experiment | stack e_rms mm | stack e_max mm | sim e_rms mm | sim e_max mm | paper e_rms | paper e_max | stack vs sim | verdict | saturated | mean \\|Δu\\| V | jitter p99 µs | latency p50 µs |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for d in done {
        let (stack, sim, paper, note) = cell_figures(d);
        let (a, b) = mm(stack);
        let (c, e) = mm(sim);
        let (p, q) = paper.map_or(("-".into(), "-".into()), |(x, y)| {
            (format!("{x:.4}"), format!("{y:.4}"))
        });
        let result = d.outcome.result.as_ref().ok();
        // Saturation and chatter beside the errors: a law chattering at ±10 V can show small
        // errors (control.md on AIBC+ESO), so the table must not show the errors alone.
        let (sat, chatter) =
            result
                .and_then(|r| r.metrics)
                .map_or(("-".to_owned(), "-".to_owned()), |m| {
                    (
                        format!("{:.1} %", m.saturated_fraction * 100.0),
                        format!("{:.3}", m.chatter_v_per_sample),
                    )
                });
        // In free pace the period is not a real-time figure: no jitter to show.
        let (j, l) = result.map_or(("-".into(), "-".into()), |r| {
            (
                if r.timing.real_time {
                    r.timing
                        .period_jitter_us_p99
                        .map_or("-".into(), |v| v.to_string())
                } else {
                    "free pace".into()
                },
                r.timing
                    .latency_us_p50
                    .map_or("-".into(), |v| v.to_string()),
            )
        });
        let _ = writeln!(
            s,
            "| [{n}]({n}/report.md) | {a} | {b} | {c} | {e} | {p} | {q} | {note} | {v} | {sat} | {chatter} | {j} | {l} |",
            n = d.cell.stem(),
            v = verdict_cell(d)
        );
    }
    s.push_str(
        "\nThe paper's figures are from the real rig (dSPACE at 1 kHz); its ITSMAIBC triangle \
         figures lie below the causal bound of a ±2 mm triangle (see `pum-bridge paper`).\n\n",
    );
    s
}

/// `20261214-031500` (UTC), from the system clock, without a date library.
fn utc_timestamp() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}
