//! `pum-bridge paper`: the paper's experiments (Tables 2 and 3, the convergence test, the causal
//! triangle bound, Figs. 5, 7, 12, 16 and 17) in simulation, in-process on the m663 plant at 1 kHz.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;

use super::CliResult;
use crate::control::{DelaySamples, GainSet, NominalPlant};
use crate::paper::{self, PaperError, PaperOptions, figures, json, plots, table};
use crate::plant::PlantFile;
use crate::sim::{Compensation, PlantModel};

/// Arguments of `pum-bridge paper`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct PaperArgs {
    /// Gain set: `stable` (AIBC + ESO k1 = 700; PIDSMC + ESO D_c = 0, I_c = 40), as `track`
    /// defaults to, or `paper` (Table 1 as printed: two of its laws diverge).
    #[arg(long, default_value = "stable", value_name = "paper|stable", value_parser = parse_gains)]
    gains: GainSet,
    /// Samples between sampling y_k and the plant applying u_k (0 ≤ d ≤ 8, fractions allowed),
    /// as `pum-mock --apply-delay`.
    #[arg(long = "apply-delay", alias = "delay", default_value = "0", value_name = "SAMPLES", value_parser = parse_delay)]
    delay: DelaySamples,
    /// What the laws are told about the delay: `auto` (exactly the simulated delay), `off`, or a
    /// number of samples.
    #[arg(long, default_value = "auto", value_name = "auto|off|SAMPLES", value_parser = parse_compensation)]
    compensate: Compensation,
    /// Amplitude of every wave, peak deviation from 0 (mm).
    #[arg(
        long = "amp",
        alias = "amplitude",
        default_value_t = 2.0,
        value_name = "MM"
    )]
    amplitude: f64,
    /// Length of each run (s).
    #[arg(long, default_value_t = paper::DEFAULT_DURATION_S, value_name = "S")]
    duration: f64,
    /// Apply the law's u exactly instead of quantised to one SMO count (0.31 mV).
    #[arg(long)]
    no_quantize: bool,
    /// A plant file (`identify` writes one, or a mock profile): the laws are built on its model
    /// instead of (47), and the 24 runs simulate its plant instead of the mock's m663.
    #[arg(long, value_name = "FILE")]
    plant: Option<PathBuf>,
    /// Print one JSON object on stdout instead of the tables.
    #[arg(long)]
    json: bool,
    /// Also write the per-run plots and the summary figures (SVG and PNG), paper.json and
    /// paper.txt into this directory (it must not exist or be empty).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Replace an earlier `paper --out` folder (a folder that holds no run is never deleted).
    #[arg(long, requires = "out")]
    overwrite: bool,
}

fn parse_gains(text: &str) -> Result<GainSet, String> {
    text.parse().map_err(|e| format!("{e}"))
}

fn parse_delay(text: &str) -> Result<DelaySamples, String> {
    let samples: f64 = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a number of samples"))?;
    DelaySamples::new(samples).map_err(|e| e.to_string())
}

fn parse_compensation(text: &str) -> Result<Compensation, String> {
    text.parse().map_err(|e| format!("{e}"))
}

/// Runs the experiments and prints (or writes) the report.
pub fn run(args: PaperArgs) -> CliResult {
    let plant = args.plant.as_ref().map(PlantFile::from_path).transpose()?;
    let (sim_plant, law_plant) = match &plant {
        Some(file) => (PlantModel::Profile(file.simulation_profile()), file.nominal),
        None => (PlantModel::m663(), NominalPlant::PAPER),
    };
    let options = PaperOptions {
        plant: sim_plant,
        law_plant,
        delay: args.delay,
        compensation: args.compensate,
        amplitude_mm: args.amplitude,
        duration_s: args.duration,
        quantize_drive: !args.no_quantize,
        ..PaperOptions::new(args.gains)
    };
    options.validate()?;
    // After every argument is checked, before anything runs: a folder is made only for a run
    // that will happen, and never over another's files.
    if let Some(dir) = &args.out {
        crate::record::RunFolder::create(dir, args.overwrite)?;
    }
    let started = Instant::now();
    let provenance = crate::record::Provenance::of_this_process(crate::record::UnixTime::now());
    log::info!(
        "24 runs of {} s on {}, {} gains, delay {} samples, compensation {}, on {} threads",
        options.duration_s,
        options.plant.name(),
        options.gains,
        options.delay.samples(),
        options.compensation,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let report = paper::run_paper(&options).map_err(super::CliError::failed)?;
    let text = table::render(&report);
    let mut doc = json::to_json(&report);
    doc.provenance = Some(provenance);
    if let Some(dir) = &args.out {
        let mut files = figures::write_figures(&report, dir).map_err(super::CliError::failed)?;
        files.extend(plots::write_plots(&report, dir).map_err(super::CliError::failed)?);
        doc.figures = Some(files.iter().map(|f| f.display().to_string()).collect());
        let document = serde_json::to_string_pretty(&doc)?;
        for (name, contents) in [("paper.json", &document), ("paper.txt", &text)] {
            let path = dir.join(name);
            std::fs::write(&path, contents)
                .map_err(|source| super::CliError::failed(PaperError::Write { path, source }))?;
        }
        log::info!(
            "wrote {} figure and plot files, paper.json and paper.txt to {}",
            files.len(),
            dir.display()
        );
    }
    let document = serde_json::to_string_pretty(&doc)?;
    if args.json {
        println!("{document}");
    } else {
        print!("{text}");
    }
    log::info!(
        "paper: done in {:.2} s (simulations {:.2} s)",
        started.elapsed().as_secs_f64(),
        report.wall_time_s
    );
    Ok(ExitCode::SUCCESS)
}
