//! `pum-mock`: the emulated C-867 box, M-663 stage and CAN sensor nodes as a process of their
//! own, for `pum-bridge` (or PI's own Python library, or python-can) in another process.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicI32, Ordering};

use clap::Parser;
use pum_device_mock::fault::FAULT_HELP;
use pum_device_mock::{
    CanTransport, Fault, Link, MembraneParams, MockConfig, MockError, Mode, PlantProfile,
    RecorderTruth, Scenario, SensorProfile, TruthSample, cia_profiles,
};

const AFTER_HELP: &str = "\
CLOCK (--mode)
  lockstep (default): stage time advances exactly one period per SYNC while the host drives the
    stage open loop (servo off). SYNC n >= 1 of a stream first waits until the drive value
    answering SYNC n-1 has arrived (an SMO accepted since SYNC n-1 was sampled; only once an
    SMO has been accepted since the servo went off), at most 250 ms (then it goes on and
    counts lockstep_wait_timeouts). A drive value of cycle n takes effect at
    t_n + apply_delay * period. Two runs give identical traces.
    Stage time follows the wall clock instead before the first SYNC, after a pause (no SYNC for
    200 ms after the last one was answered, 250 ms if it was not), after NMT start until the next
    SYNC, and whenever the box's own servo is on (SVO 1 1, MOV, FRF/FNL/FPL): setup motions
    take their real time.
  realtime: stage time is the wall clock; a drive value takes effect when the last byte of its
    SMO command has crossed the emulated link.

LINK (--link)
  usb: no byte pacing (the 1 ms USB frame is not emulated).
  rs232:BAUD: 8N1, every byte takes 10 bit times in both directions; a command executes when
    its last byte has arrived, so a line that cannot carry the host's rate shows up as a
    growing delay (SMO 1 -32766 + LF = 13 bytes = 1.13 ms at 115200).

THE BOX (a virtual C-867.160 with an M-663.465; docs/virtual-c867.md has the command table)
  Every command of the C-867's GCS 2.0 list that HLP? shows is emulated: motion (SVO, MOV,
  MVR, GOH, STE, HLT, STP, #24, SMO, POS, DFH), referencing (FRF, FNL, FPL, RON), the queries
  (POS?, ONT?, LIM?, TRS?, TMN?, TMX?, SRG?, VER?, TVI?, SSN?, ...), parameters (SPA, HPA?),
  command levels (CCL 1 advanced unlocks the stage's level-1 parameters), the non-volatile
  memory (SEP, WPA, RPA with password 100; it outlives RBT, not the process), the interface
  (IFC RSBAUD acts at once, IFS at the next RBT; over rs232:BAUD the box reads only what the
  host sends at its rate, over usb there is no rate), digital I/O (4 inputs, all low; 4
  outputs) and the data recorder: 4 tables of 8192 points, one point every RTR servo cycles
  of 50 us, triggered by DRT (0 default = STE only, 1 target change, 2 next command, 6 target
  change once, 7 SMO once), read with DRR? as a GCS array; PIPython's datarectools read it
  unchanged. Not emulated (error 2, and not in HLP?): macros, the joystick's lookup tables
  (JON answers, no joystick is connected), the trigger outputs CTO/TRO. Commands of other PI
  product lines (SVA, OVF?, CTV?, WGO?, ...) are error 2 as on a real C-867. A failing
  command or query answers nothing and sets ERR?. Where PI's documents leave a behaviour open
  the general GCS 2.0 behaviour is emulated; the doc says which.
  --recorder-truth FILE.csv writes where the slider really was at each point of the last
  recording, to hold DRR? against.

SCENARIO (--scenario)
  free: nothing in front of the tool (force 0).
  membrane: a PE film at --membrane-at (stage mm, default 10.0, 1 mm ahead of the 9.0 mm
    start), --membrane-stiffness (default 0.3 N/mm), tearing at --membrane-tear (default
    0.12 N: 0.4 mm of penetration; after the tear the force falls within ~2 ms to 0.005 N).

SENSOR PROFILE (--sensor-profile)
  catalogue (default): the bridge's own catalogue (docs/reference/can-slcan.md): encoder
    node 1 TPDO 0x181 and force node 2 TPDO 0x182 with a status byte and the SYNC counter
    echoed, heartbeats every 100 ms, EMCY on sensor faults, no SDO.
  cia: off-the-shelf devices with object dictionaries and SDO servers (expedited and
    segmented): a CiA 406 absolute linear encoder (position 0x6004, i32, step 0.1 um) and a
    CiA 401 analog-input module (0x6401:01, i16, +-10 V; a force sensor of 0.5 V at 0 N and
    4.5 V at 1.5 N on input 1), node ids from --cia-node-ids (default 1,2). From the shelf:
    heartbeat off (0x1017 = 0), TPDO1 event-driven (transmission type 255, which this mock
    never sends), so nothing comes on SYNC until the host configures 0x1800/0x1A00/0x1017
    over SDO in pre-operational state. SYNC echo: none. Sensor faults: EMCY 0x7300 and bit 0
    of 0x1001. EDS files: device-mock/eds/ (--write-eds DIR writes them).

FAULTS (--fault KIND[:key=value,...], repeatable)
  Times: at=S = stage seconds after the first SYNC (lockstep: the same cycle every run);
  after=S = wall seconds after start. for=S lasts S seconds on the same clock (default: to the
  end); node=encoder|force|both (default both).
";

/// The emulated PI C-867 box, M-663 stage and CAN sensor nodes, on ptys (and CAN).
///
/// Prints one line when ready — `pum-mock: serial PATH [-> /dev/pts/N], can SPEC [-> /dev/pts/M],
/// mode MODE, link LINK` — where PATH is what to open as the box's serial port and SPEC is
/// exactly what to pass to `pum-bridge --can`. Runs until SIGINT or SIGTERM, then removes its
/// symlinks, prints its counters and writes --truth-trace.
/// `--membrane-tear`: a force (N), or `none` (the membrane never tears).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Tear(Option<f64>);

fn parse_tear(text: &str) -> Result<Tear, String> {
    if text.trim().eq_ignore_ascii_case("none") {
        return Ok(Tear(None));
    }
    match text.trim().parse::<f64>() {
        Ok(f) if f.is_finite() && f > 0.0 => Ok(Tear(Some(f))),
        _ => Err(format!("`{text}` is not a positive force in N (or `none`)")),
    }
}

#[derive(Debug, Parser)]
#[command(name = "pum-mock", version, after_help = after_help())]
struct Cli {
    /// Create a symlink at PATH to the box's pty (like /dev/ttyUSB0).
    #[arg(long, value_name = "PATH")]
    serial_link: Option<PathBuf>,
    /// CAN side: slcan (an emulated USB-CAN adapter on its own pty), slcan:PATH (the same,
    /// with a symlink at PATH), or socketcan:IFACE (the nodes on a kernel CAN interface).
    #[arg(long, value_name = "SPEC", default_value = "slcan")]
    can: CanTransport,
    /// lockstep (deterministic, one period per SYNC) or realtime (wall clock).
    #[arg(long, value_name = "MODE", default_value = "lockstep", value_parser = ["lockstep", "realtime"])]
    mode: String,
    /// Lockstep: a drive value of cycle n takes effect at t_n + SAMPLES * period.
    #[arg(long, value_name = "SAMPLES", default_value_t = 0.0)]
    apply_delay: f64,
    /// The cycle rate the mock's stage is stepped at (lockstep: one period per SYNC), Hz, as
    /// `pum-bridge --rate`.
    #[arg(long, value_name = "HZ", default_value_t = 1000.0)]
    rate: f64,
    /// The same as a period (ms): the old spelling of `--rate`.
    #[arg(long, value_name = "MS", hide = true, conflicts_with = "rate")]
    period_ms: Option<f64>,
    /// Serial link: usb (a pty, no pacing), usb:frame (USB full speed's 1 ms frames, 64 bytes
    /// each way per frame) or rs232:BAUD.
    #[arg(long, value_name = "usb|usb:frame|rs232:BAUD", default_value = "usb")]
    link: Link,
    /// free or membrane.
    #[arg(long, value_name = "SCENARIO", default_value = "free", value_parser = ["free", "membrane"])]
    scenario: String,
    /// Membrane contact, stage coordinates, mm [default: 10].
    #[arg(long, value_name = "MM")]
    membrane_at: Option<f64>,
    /// Membrane stiffness, N/mm [default: 0.3].
    #[arg(long, value_name = "N_PER_MM")]
    membrane_stiffness: Option<f64>,
    /// Membrane tear force, N; `none`: it never tears [default: 0.12].
    #[arg(long, value_name = "N|none", value_parser = parse_tear, conflicts_with = "membrane_no_tear")]
    membrane_tear: Option<Tear>,
    /// The membrane never tears: the old spelling of `--membrane-tear none`.
    #[arg(long, hide = true)]
    membrane_no_tear: bool,
    /// Plant profile: m663 (default), milder, stronger, heavy-tool, incline, or a TOML file.
    #[arg(long, value_name = "PROFILE", default_value = "m663")]
    profile: String,
    /// A fault (repeatable); see FAULTS below.
    #[arg(long = "fault", value_name = "KIND[:key=value,...]")]
    faults: Vec<Fault>,
    /// Start with the axis referenced (a real box is unreferenced after power-on).
    #[arg(long)]
    start_referenced: bool,
    /// Where the slider stands at power-on, stage coordinates, mm.
    #[arg(long, value_name = "MM", default_value_t = MockConfig::DEFAULT_START_POSITION_MM)]
    start_position: f64,
    /// Gaussian noise on the force reading, standard deviation in N.
    #[arg(long, value_name = "SIGMA", default_value_t = 0.0)]
    force_noise_n: f64,
    /// Seed of the force noise and of injected garbage.
    #[arg(long, value_name = "N", default_value_t = MockConfig::DEFAULT_SEED)]
    seed: u64,
    /// The slcan adapter acknowledges each transmitted frame with `z` CR.
    #[arg(long)]
    slcan_transmit_ack: bool,
    /// Write the ground truth (one row per SYNC) to FILE.csv when stopping.
    #[arg(long, value_name = "FILE.csv")]
    truth_trace: Option<PathBuf>,
    /// SCHED_FIFO priority (1–99) of every thread of the mock, so that the emulated hardware is
    /// not starved by the host (use it in realtime mode, below the bridge's 80: e.g. 70).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(i32).range(1..=99))]
    rt_priority: Option<i32>,
    /// The sensor nodes: catalogue (the bridge's own) or cia (CiA 406 + CiA 401 devices).
    #[arg(long, value_name = "PROFILE", default_value = "catalogue")]
    sensor_profile: SensorProfile,
    /// With --sensor-profile cia: the node ids of the encoder and the analog-input module.
    #[arg(long, value_name = "ENCODER,FORCE", default_value = "1,2", value_parser = node_ids)]
    cia_node_ids: [u8; 2],
    /// Write the EDS files of the CiA devices (encoder.eds, force.eds) into DIR and exit.
    #[arg(long, value_name = "DIR")]
    write_eds: Option<PathBuf>,
    /// Write the ground truth of the data recorder's last recording (one row per point: where
    /// the slider really was when the box took it) to FILE.csv when stopping.
    #[arg(long, value_name = "FILE.csv")]
    recorder_truth: Option<PathBuf>,
}

fn node_ids(text: &str) -> Result<[u8; 2], String> {
    let ids: Vec<Option<u8>> = text.split(',').map(|t| t.trim().parse().ok()).collect();
    match ids.as_slice() {
        [Some(e), Some(f)] => Ok([*e, *f]),
        _ => Err(format!(
            "`{text}` is not two node ids separated by a comma (e.g. 1,2)"
        )),
    }
}

fn after_help() -> String {
    let mut text = AFTER_HELP.to_owned();
    for (kind, keys, what) in FAULT_HELP {
        text.push_str(&format!("  {kind}: {keys}\n      {what}\n"));
    }
    text.push_str(
        "\nSIGNALS\n  SIGINT, SIGTERM: stop, remove the symlinks, print the counters, write --truth-trace.\n",
    );
    text
}

fn config(cli: &Cli) -> Result<MockConfig, String> {
    let profile = match cli.profile.as_str() {
        "m663" => PlantProfile::m663(),
        "milder" => PlantProfile::milder(),
        "stronger" => PlantProfile::stronger(),
        "heavy-tool" => PlantProfile::heavy_tool(),
        "incline" => PlantProfile::incline(),
        path => PlantProfile::from_path(path).map_err(|e| e.to_string())?,
    };
    let membrane_flags = cli.membrane_at.is_some()
        || cli.membrane_stiffness.is_some()
        || cli.membrane_tear.is_some()
        || cli.membrane_no_tear;
    let scenario = match cli.scenario.as_str() {
        "membrane" => {
            let Scenario::Membrane(mut m) = Scenario::default_membrane() else {
                unreachable!()
            };
            if let Some(at) = cli.membrane_at {
                m.contact_mm = at;
            }
            if let Some(k) = cli.membrane_stiffness {
                m.stiffness_n_per_mm = k;
            }
            if let Some(Tear(t)) = cli.membrane_tear {
                m.tear_force_n = t;
            }
            if cli.membrane_no_tear {
                m.tear_force_n = None;
            }
            let m: MembraneParams = m;
            Scenario::Membrane(m)
        }
        _ if membrane_flags => {
            return Err("--membrane-* flags need --scenario membrane".to_owned());
        }
        _ => Scenario::Free,
    };
    let mode = match cli.mode.as_str() {
        "realtime" => {
            if cli.apply_delay != 0.0 {
                return Err(
                    "--apply-delay is a lockstep setting; realtime has the link's own delay"
                        .to_owned(),
                );
            }
            Mode::Realtime
        }
        _ => Mode::Lockstep {
            apply_delay_samples: cli.apply_delay,
        },
    };
    if !(cli.rate.is_finite() && cli.rate > 0.0) {
        return Err(format!(
            "--rate {}: expected a positive rate in Hz",
            cli.rate
        ));
    }
    Ok(MockConfig {
        mode,
        period_s: match cli.period_ms {
            Some(ms) => ms * 1e-3,
            None => 1.0 / cli.rate,
        },
        link: cli.link,
        serial_link: cli.serial_link.clone(),
        can: cli.can.clone(),
        scenario,
        profile,
        faults: cli.faults.clone(),
        start_referenced: cli.start_referenced,
        start_position_mm: cli.start_position,
        force_noise_n: cli.force_noise_n,
        seed: cli.seed,
        slcan_transmit_ack: cli.slcan_transmit_ack,
        rt_priority: cli.rt_priority,
        sensor_profile: cli.sensor_profile,
        cia_node_ids: cli.cia_node_ids,
        // The ground truth is kept only for --truth-trace: kept always, it grew the mock by a
        // row per SYNC (55 B/cycle, 3.3 MB a minute at 1 kHz) for a file nobody asked for.
        truth_capacity: if cli.truth_trace.is_some() {
            MockConfig::DEFAULT_TRUTH_CAPACITY
        } else {
            0
        },
    })
}

/// The write end of the self-pipe the signal handler reports to.
static SIGNAL_PIPE: AtomicI32 = AtomicI32::new(-1);

extern "C" fn on_stop_signal(signal: libc::c_int) {
    let byte = signal as u8;
    // SAFETY: write(2) is async-signal-safe; the fd is the pipe's write end, set before the
    // handler was installed and never closed.
    unsafe {
        libc::write(
            SIGNAL_PIPE.load(Ordering::Relaxed),
            (&raw const byte).cast(),
            1,
        );
    }
}

/// Installs handlers for SIGINT and SIGTERM that report to a pipe; returns its read end.
///
/// Blocking the signals and `sigwait`ing is not enough here: serialport waits for its fds with
/// `ppoll(…, empty signal mask)`, which unblocks every signal in that thread for the wait, so a
/// blocked SIGTERM would be delivered there with its default action and kill the process
/// before it removed its symlinks. A handler runs wherever the signal lands.
fn install_stop_handlers() -> std::io::Result<libc::c_int> {
    let mut fds = [0 as libc::c_int; 2];
    // SAFETY: pipe2 writes two fds into the array; sigaction gets a zeroed, then filled struct
    // whose handler is an extern "C" fn of the right signature.
    unsafe {
        if libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        SIGNAL_PIPE.store(fds[1], Ordering::Relaxed);
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = on_stop_signal as *const () as libc::sighandler_t;
        action.sa_flags = libc::SA_RESTART;
        libc::sigemptyset(&mut action.sa_mask);
        for signal in [libc::SIGINT, libc::SIGTERM] {
            if libc::sigaction(signal, &action, std::ptr::null_mut()) != 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
    }
    Ok(fds[0])
}

/// Blocks until a stop signal has been reported; returns it.
fn wait_for_stop_signal(pipe: libc::c_int) -> i32 {
    let mut byte = 0u8;
    loop {
        // SAFETY: reads one byte into a local.
        let n = unsafe { libc::read(pipe, (&raw mut byte).cast(), 1) };
        if n == 1 {
            return i32::from(byte);
        }
        if n < 0 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
            continue;
        }
        // The pipe cannot close while we hold both ends; treat anything else as an interrupt.
        return libc::SIGINT;
    }
}

fn write_csv(path: &PathBuf, header: &str, rows: &[String]) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "{header}")?;
    for row in rows {
        writeln!(out, "{row}")?;
    }
    out.flush()
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("info"))
        .format_timestamp_millis()
        .init();
    let cli = Cli::parse();
    if let Some(dir) = &cli.write_eds {
        for (name, text) in cia_profiles::eds_files() {
            let path = dir.join(name);
            if let Err(e) = std::fs::write(&path, text) {
                eprintln!("pum-mock: cannot write {}: {e}", path.display());
                return ExitCode::from(1);
            }
            println!("pum-mock: wrote {}", path.display());
        }
        return ExitCode::SUCCESS;
    }
    let config = match config(&cli) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("pum-mock: {e}");
            return ExitCode::from(2);
        }
    };
    let signals = match install_stop_handlers() {
        Ok(pipe) => pipe,
        Err(e) => {
            eprintln!("pum-mock: cannot install the SIGINT/SIGTERM handlers: {e}");
            return ExitCode::from(1);
        }
    };
    let mock = match pum_device_mock::start(config) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("pum-mock: {e}");
            return ExitCode::from(match e {
                MockError::NoKernelCan { .. } | MockError::NoCanInterface { .. } => 1,
                _ => 2,
            });
        }
    };
    println!("{}", mock.ready_line());
    let _ = std::io::stdout().flush();
    let signal = wait_for_stop_signal(signals);
    let truth = cli.truth_trace.as_ref().map(|_| mock.truth());
    let recorder_truth = cli.recorder_truth.as_ref().map(|_| mock.recorder_truth());
    let stats = mock.shutdown();
    println!(
        "pum-mock: stopped by {}",
        if signal == libc::SIGTERM {
            "SIGTERM"
        } else {
            "SIGINT"
        }
    );
    println!("{stats}");
    let mut files = Vec::new();
    if let (Some(path), Some(truth)) = (&cli.truth_trace, truth) {
        let rows: Vec<String> = truth.iter().map(TruthSample::csv_row).collect();
        files.push(("truth trace", path, TruthSample::CSV_HEADER, rows));
    }
    if let (Some(path), Some(truth)) = (&cli.recorder_truth, recorder_truth) {
        let rows: Vec<String> = truth.iter().map(RecorderTruth::csv_row).collect();
        files.push(("recorder truth", path, RecorderTruth::CSV_HEADER, rows));
    }
    for (what, path, header, rows) in files {
        if let Err(e) = write_csv(path, header, &rows) {
            eprintln!("pum-mock: cannot write {}: {e}", path.display());
            return ExitCode::from(1);
        }
        println!("pum-mock: {what} {} ({} rows)", path.display(), rows.len());
    }
    ExitCode::SUCCESS
}
