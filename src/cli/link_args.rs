//! The options the live commands share, in three groups — where the box and the sensors are
//! ([`PortArgs`]), the law ([`LawArgs`]), the rate and the chain's timing ([`ChainArgs`]) — and
//! the run spec they make ([`run_spec`]).

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;

use crate::can::{CanSpec, SensorProfile};
use crate::control::{GainSet, LawKind};
use crate::gcs::SerialLink;
use crate::plant::PlantFile;
use crate::runtime::{MotionSpec, PaceRequest, RunSpec, SafetyConfig};
use crate::sim::Compensation;

/// Where the box and the sensors are: every command that talks to them (`track`, `surgery`,
/// `identify`, `probe`).
#[derive(Debug, Args, Clone)]
pub struct PortArgs {
    /// The C-867's serial port (/dev/ttyUSB0, /dev/ttyS0, a pty or a symlink to one).
    #[arg(long, value_name = "PATH")]
    pub port: PathBuf,
    /// The RS-232 baud set on the box: the same as `--link rs232:BAUD`.
    #[arg(long, conflicts_with = "link", value_name = "BAUD")]
    pub baud: Option<u32>,
    /// The link: `usb` for the C-867.160's USB port, or `rs232:BAUD` [default: from the port:
    /// usb for PI's USB device (1a72:*) and a pty (pum-mock emulates usb), else rs232:115200].
    #[arg(long, value_name = "usb|rs232:BAUD")]
    pub link: Option<SerialLink>,
    /// Where the sensor nodes are: `socketcan:IFACE` or `slcan:PATH[@BAUD]`.
    #[arg(long, value_name = "SPEC")]
    pub can: CanSpec,
    /// The sensor profile (TOML): node ids, PDO layouts, the SDO start-up, the pairing
    /// (scripts/sensors-cia.toml for CiA 406 + CiA 401 devices). Default: the bridge's
    /// catalogue.
    #[arg(long, value_name = "FILE")]
    pub sensors: Option<PathBuf>,
}

/// The law a closed-loop run drives with (`track`, `surgery`).
#[derive(Debug, Args, Clone)]
pub struct LawArgs {
    /// The control law: itsmaibc, pid_eso, aibc_eso or pidsmc_eso.
    #[arg(long, default_value = "itsmaibc", value_name = "LAW")]
    pub controller: LawKind,
    /// `paper` (Table 1 as printed), `stable` (the minimal stabilising fixes) or `auto` (the
    /// stable set's bandwidth scaled for the rate, the expected delay and the plant's force
    /// constant: control/auto_gains.rs).
    #[arg(long, default_value = "stable", value_name = "paper|stable|auto")]
    pub gains: GainSet,
    /// ITSMAIBC's switching gain Υ̂: `dead-zone` ((45) as printed: it only ever grows, and
    /// over minutes it winds up into chatter — README, "Long runs"), `leaky:RATE` (σ-modification,
    /// 1/s), `bounded:MAX` or `fixed:GAIN` (mm/s²).
    #[arg(long, default_value = "dead-zone", value_name = "KIND[:VALUE]")]
    pub adaptation: crate::control::Adaptation,
    /// Delay compensation: `auto` (the link's expected delay in realtime pace; 0 in free
    /// pace), `off`, or a number of samples.
    #[arg(long, default_value = "auto", value_name = "auto|off|SAMPLES")]
    pub compensate: Compensation,
    /// A plant file (`identify` writes one, or a mock profile): the laws' model instead of the
    /// paper's (47), x'' + 248.4 x' + 202 x = 4940 u.
    #[arg(long, value_name = "FILE")]
    pub plant: Option<PathBuf>,
    /// Run even if the pre-flight simulation of the run predicts divergence, saturation above
    /// 5 % or chatter (it is still made and reported in report.json).
    #[arg(long)]
    pub no_preflight: bool,
}

impl LawArgs {
    /// An open-loop run's (`identify`): no law drives, so no model, no compensation and no
    /// pre-flight of one; the law's fields only fill the run spec.
    pub fn open_loop() -> Self {
        LawArgs {
            controller: LawKind::Itsmaibc,
            gains: GainSet::Stable,
            adaptation: crate::control::Adaptation::DeadZone,
            compensate: Compensation::Off,
            plant: None,
            no_preflight: false,
        }
    }
}

/// The rate and the chain's timing (`track`, `surgery`, `identify`).
#[derive(Debug, Args, Clone)]
pub struct ChainArgs {
    /// Cycle rate, Hz (`identify`: the rate the stage will run at; the delay is measured in
    /// its samples).
    #[arg(long, default_value_t = 1000.0, value_name = "HZ")]
    pub rate: f64,
    /// `auto` (match the box: free against a lockstep pum-mock, realtime otherwise), `realtime`
    /// (wall-clock deadlines: a real box) or `free` (a lockstep mock only).
    #[arg(long, default_value = "auto", value_name = "auto|realtime|free")]
    pub pace: PaceRequest,
    /// Run even if the link budget says the link cannot carry the rate.
    #[arg(long)]
    pub force_rate: bool,
    #[command(flatten)]
    pub realtime: super::realtime_args::RealtimeArgs,
    /// How long to measure the naive thread::sleep loop before a realtime run, s.
    #[arg(long, default_value_t = 2.0, value_name = "S")]
    pub naive_baseline_s: f64,
    /// Missing samples in a row held per node before the run stops [default: 5 in realtime
    /// pace, 1 in free pace; why: README, "Missed samples"].
    #[arg(long, value_name = "N")]
    pub max_consecutive_misses: Option<u32>,
}

/// The link from `--link` / `--baud`, else detected from `port` (and said on stderr).
pub fn link_of(link: Option<SerialLink>, baud: Option<u32>, port: &std::path::Path) -> SerialLink {
    match (link, baud) {
        (Some(link), _) => link,
        (None, Some(baud)) => SerialLink::Rs232 { baud },
        (None, None) => {
            let detected = crate::gcs::link_detect::detect(port);
            eprintln!("link: {detected}");
            detected.link
        }
    }
}

impl PortArgs {
    /// The link from `--link` / `--baud`, else detected from the port (gcs/link_detect.rs;
    /// one line on stderr says what was found).
    pub fn serial_link(&self) -> SerialLink {
        link_of(self.link, self.baud, &self.port)
    }

    /// The sensor profile of `--sensors`, read and validated.
    pub fn sensor_profile(&self) -> Result<Option<SensorProfile>, String> {
        self.sensors
            .as_ref()
            .map(|path| SensorProfile::from_path(path))
            .transpose()
            .map_err(|e| e.to_string())
    }
}

/// The run spec of a live run of `motion` (reads and validates the plant and sensor files).
pub fn run_spec(
    port: &PortArgs,
    law: &LawArgs,
    chain: &ChainArgs,
    motion: MotionSpec,
) -> Result<RunSpec, String> {
    let plant = law
        .plant
        .as_ref()
        .map(PlantFile::from_path)
        .transpose()
        .map_err(|e| e.to_string())?;
    if !(chain.naive_baseline_s.is_finite() && (0.0..=60.0).contains(&chain.naive_baseline_s)) {
        return Err(format!(
            "--naive-baseline-s {}: expected 0…60 s",
            chain.naive_baseline_s
        ));
    }
    let sensors = port.sensor_profile()?.map(std::sync::Arc::new);
    Ok(RunSpec {
        port: port.port.clone(),
        link: port.serial_link(),
        can: port.can.clone(),
        sensors,
        rate_hz: chain.rate,
        pace: chain.pace,
        compensate: law.compensate,
        force_rate: chain.force_rate,
        realtime: chain.realtime.request(),
        law: law.controller,
        gains: law.gains,
        plant,
        no_preflight: law.no_preflight,
        adaptation: law.adaptation,
        motion,
        safety: SafetyConfig {
            max_consecutive_misses: chain.max_consecutive_misses,
            ..SafetyConfig::default()
        },
        naive_baseline: Duration::from_secs_f64(chain.naive_baseline_s),
        heartbeat_wait: Duration::from_secs(1),
        guard: Some(
            crate::runtime::output_guard::this_binary().map_err(|e| {
                format!("cannot find this binary to start the output guard from: {e}")
            })?,
        ),
        record_best_effort: false,
    })
}
