//! The command line: one file per subcommand, each with its clap arguments and a `run`.
//!
//! Exit status: 0 when the job did what was asked, 1 when it ran but the outcome is a failure
//! (an aborted run, a device that does not answer), 2 for bad input (arguments, files).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub mod demo;
pub mod guard;
pub mod identify;
pub mod link_args;
pub mod live_args;
pub mod membrane_args;
pub mod paper;
pub mod probe;
pub mod realtime_args;
pub mod soak;
pub mod surgery;
pub mod track;

/// Any error, with its message.
pub type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// Why a subcommand could not do its job; the message says what is wrong.
#[derive(Debug)]
pub enum CliError {
    /// Arguments, files or options that cannot be used: exit 2, nothing was started.
    BadInput(BoxError),
    /// The job could not go on (a device, the disk, a thread): exit 1.
    Failed(BoxError),
}

impl CliError {
    /// A failure, not bad input.
    pub fn failed(e: impl Into<BoxError>) -> CliError {
        CliError::Failed(e.into())
    }

    /// The exit status: 2 for bad input, 1 for a failure.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::BadInput(_) => 2,
            CliError::Failed(_) => 1,
        }
    }
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CliError::BadInput(e) | CliError::Failed(e) => e.fmt(f),
        }
    }
}

/// `?` on an error makes it bad input; a failure says so with [`CliError::failed`].
impl<E: Into<BoxError>> From<E> for CliError {
    fn from(e: E) -> CliError {
        CliError::BadInput(e.into())
    }
}

/// What a subcommand returns: its exit status, or why it could not do its job.
pub type CliResult = Result<ExitCode, CliError>;

/// A job's error as the CLI reports it: bad input when nothing could start for a reason the
/// user controls (the spec, the space, an existing folder), a failure otherwise.
pub fn job_error(e: crate::job::JobError) -> CliError {
    if e.is_bad_input() {
        CliError::BadInput(e.into())
    } else {
        CliError::Failed(e.into())
    }
}

/// pum-bridge: precision motion of a PI M-663 piezo ultrasonic motor on a C-867, CAN sensors,
/// ITSMAIBC at 1 kHz, force-triggered surgery; with a mock of the whole rig.
#[derive(Debug, Parser)]
#[command(
    name = "pum-bridge",
    version = concat!(env!("CARGO_PKG_VERSION"), " (git ", env!("PUM_GIT_REVISION"), ")"),
    about,
    long_about = None
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The main job, on the mock (no hardware, no setup): the paper's experiments on the full
    /// stack beside the in-process simulation, and the ventilation-tube procedure.
    Demo(demo::DemoArgs),
    /// Commissioning a stage: open-loop square waves and sweeps, the fit of the paper's model,
    /// plant.toml for `--plant` (and identify.json, Fig. 4, Fig. 5 in the run folder).
    Identify(identify::IdentifyArgs),
    /// The paper's experiments in simulation: Tables 2 and 3, convergence, triangle bound.
    Paper(paper::PaperArgs),
    /// Is everything there? Reports the box, the sensors (one second at 1 kHz SYNC) and the
    /// link budget; exit 0 only when the box and both sensors answer.
    Probe(probe::ProbeArgs),
    /// The long-run benchmark (not in CI): 10 minutes at 1 kHz realtime against the mock, with
    /// missed cycles, latency percentiles, late samples, recorder drops and memory growth
    /// (soak.json in the run folder).
    Soak(soak::SoakArgs),
    /// A surgical procedure: `--check` validates the file and prints its plan (no hardware);
    /// with `--port` and `--can` it runs live and writes the run folder.
    Surgery(surgery::SurgeryArgs),
    /// One tracking experiment on the real stack (box, sensors, the law at the cycle rate),
    /// written to a run folder.
    Track(track::TrackArgs),
    /// The output guard's own process (started by the bridge; not for people).
    #[command(hide = true)]
    Guard(guard::GuardArgs),
}

/// Runs one subcommand (one match arm per subcommand module).
fn run(command: Command) -> CliResult {
    match command {
        Command::Demo(args) => demo::run(args),
        Command::Identify(args) => identify::run(args),
        Command::Paper(args) => paper::run(args),
        Command::Probe(args) => probe::run(args),
        Command::Soak(args) => soak::run(args),
        Command::Surgery(args) => surgery::run(args),
        Command::Track(args) => track::run(args),
        Command::Guard(args) => guard::run(args),
    }
}

/// Parses the arguments, runs the subcommand, and turns an error into a message and its status
/// (2 bad input, 1 a failure).
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    // The demo runs 25 setups in a row: their info lines would bury the progress bar and the
    // tables (RUST_LOG=info brings them back).
    let default_level = match cli.command {
        Command::Demo(_) => "warn",
        _ => "info",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(default_level))
        .format_timestamp_millis()
        .init();
    crate::runtime::panic_record::install_hook();
    match run(cli.command) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("pum-bridge: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::JobError;
    use crate::record::RecordError;

    #[test]
    fn bad_input_exits_2_and_a_failure_exits_1() {
        // `?` on any error: bad input.
        let parse: Result<u32, _> = "x".parse::<u32>();
        let e: CliError = parse.unwrap_err().into();
        assert_eq!(e.exit_code(), 2);
        assert_eq!(CliError::failed("the mock did not start").exit_code(), 1);
        // A job: an existing folder is the user's to mend, a disk that refuses a write is not.
        let exists = JobError::Record(RecordError::FolderNotEmpty {
            path: "runs/x".into(),
        });
        assert_eq!(job_error(exists).exit_code(), 2);
        let disk = JobError::Record(RecordError::Write {
            path: "runs/x/trace.csv".into(),
            source: std::io::Error::other("No space left on device"),
        });
        let e = job_error(disk);
        assert_eq!(e.exit_code(), 1);
        assert!(e.to_string().contains("No space left on device"), "{e}");
    }
}
