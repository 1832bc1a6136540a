//! `pum-bridge probe`: is everything there? Connects to the box and the sensor nodes, reports
//! what it finds, and measures the sensors for a second at 1 kHz SYNC. Nothing moves: only
//! queries go to the box, and the nodes are started (NMT) and stopped again.
//!
//! Exit status 0 only when the box and both sensors answer (and, with `--sensors`, the nodes'
//! configuration fits the profile); otherwise 1, with a message that says what is missing and
//! what to check.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use pum_protocols::can::{EncoderStatus, ForceStatus, NmtState, Node};
use serde::Serialize;

use super::CliResult;
use crate::can::bus_load::{self, BusLoad};
use crate::can::heartbeat::{NODES, node_index};
use crate::can::sensor_probe::{self, NodeSdoReport};
use crate::can::{
    BusStats, CanSpec, EncoderReading, ForceReading, Gathered, NodeSampleCounts, SampleWait,
    SensorEvent, SensorProfile, SensorRxStats, SensorSetup,
};
use crate::gcs::link_budget::DEFAULT_ERROR_POLL;
use crate::gcs::{BoxInfo, C867, DriverConfig, LinkBudget, SerialLink};

/// The rate the sensors are measured at, and the link budget is computed for.
const PROBE_RATE_HZ: f64 = 1000.0;
/// A sample that has not come this long after its SYNC misses the cycle.
const SAMPLE_DEADLINE: Duration = Duration::from_micros(900);
/// How long to wait for the first heartbeats (the nodes send one every 100 ms).
const HEARTBEAT_WAIT: Duration = Duration::from_millis(350);

/// Arguments of `probe`.
#[derive(Debug, clap::Args)]
pub struct ProbeArgs {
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
    /// The sensor profile (TOML): the nodes are read over SDO as found (identity, device type,
    /// error register, TPDO1), diagnosed against it, configured, then measured.
    #[arg(long, value_name = "FILE")]
    pub sensors: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// How long to measure the sensors at 1 kHz SYNC, s.
    #[arg(long, default_value_t = 1.0, value_name = "S", value_parser = positive_seconds)]
    pub measure_s: f64,
}

fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s.is_finite() && s > 0.0 && s <= 60.0 => Ok(s),
        _ => Err(format!(
            "{text:?} is not a duration in seconds between 0 and 60"
        )),
    }
}

/// One sensor node as found.
#[derive(Debug, Clone, Serialize)]
pub struct NodeReport {
    /// `encoder` or `force`.
    pub name: &'static str,
    /// The CANopen node id (1 encoder, 2 force).
    pub node_id: u8,
    /// Samples came from it.
    pub present: bool,
    /// The last heartbeat state (`Operational`, ...), if any heartbeat came.
    pub heartbeat_state: Option<String>,
    /// Heartbeats seen.
    pub heartbeats: u64,
    /// It was reported lost (no heartbeat for 300 ms) during the probe.
    pub lost: bool,
    /// The first sample: value, unit, SYNC counter, status flags.
    pub sample: Option<SampleReport>,
    /// On time, late and missing over the measurement.
    pub counts: NodeSampleCounts,
    /// On-time samples per second.
    pub rate_hz: f64,
    /// EMCY messages seen.
    pub emcys: u64,
}

/// One sample as reported.
#[derive(Debug, Clone, Serialize)]
pub struct SampleReport {
    /// The value.
    pub value: f64,
    /// `mm` or `N`.
    pub unit: &'static str,
    /// The SYNC counter it echoed.
    pub sync_counter: Option<u8>,
    /// The status flags set.
    pub status: Vec<&'static str>,
}

/// The slcan serial line's load.
#[derive(Debug, Clone, Serialize)]
pub struct SerialLineLoad {
    /// Adapter → host, bytes/s.
    pub received_bytes_per_s: f64,
    /// Host → adapter, bytes/s.
    pub sent_bytes_per_s: f64,
    /// The serial baud set (USB-CDC adapters ignore it).
    pub baud: Option<u32>,
    /// Adapter → host as a share of baud/10, percent (meaningful for UART adapters).
    pub received_percent_of_baud: Option<f64>,
}

/// The CAN side as found.
#[derive(Debug, Clone, Serialize)]
pub struct CanReport {
    /// The spec.
    pub spec: String,
    /// `socketcan` or `slcan`, once open.
    pub backend: Option<&'static str>,
    /// slcan: the adapter's replies to `C`, `S8`, `O`.
    pub adapter_replies: Vec<(String, String)>,
    /// Why it could not be opened or measured, if so.
    pub error: Option<String>,
    /// The measurement window, s.
    pub measured_s: f64,
    /// SYNCs sent.
    pub syncs_sent: u64,
    /// The bus load estimate (worst-case stuffing) of the frames seen and sent.
    pub bus_load: Option<BusLoad>,
    /// slcan only.
    pub serial_line: Option<SerialLineLoad>,
    /// The rx thread's counters.
    pub rx: Option<SensorRxStats>,
    /// The transport's counters.
    pub transport: Option<BusStats>,
}

/// Everything `probe` found.
#[derive(Debug, Clone, Serialize)]
pub struct ProbeReport {
    /// True when the box and both sensors answer.
    pub ok: bool,
    /// The box, if it answered.
    #[serde(rename = "box")]
    pub box_info: Option<BoxInfo>,
    /// Why not, if it did not.
    pub box_error: Option<String>,
    /// The CAN side.
    pub can: CanReport,
    /// The two nodes.
    pub sensors: Vec<NodeReport>,
    /// The serial link's budget at 1 kHz.
    pub link_budget: LinkBudget,
    /// The nodes read over SDO as found (`--sensors`), with their diagnosis.
    pub sdo: Vec<NodeSdoReport>,
    /// How the sensors were read and configured.
    pub sensor_setup: Option<SensorSetup>,
    /// What is missing, and what to check.
    pub problems: Vec<String>,
}

/// Runs `probe`.
pub fn run(args: ProbeArgs) -> CliResult {
    let link = super::track::link_of(args.link, args.baud, &args.port);
    let profile = match &args.sensors {
        Some(path) => Some(SensorProfile::from_path(path)?),
        None => None,
    };
    let report = probe(&args, link, profile.as_ref());
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", table(&report));
    }
    if report.ok {
        Ok(ExitCode::SUCCESS)
    } else {
        for problem in &report.problems {
            eprintln!("pum-bridge probe: {problem}");
        }
        Ok(ExitCode::from(1))
    }
}

/// Probes the box and the sensors (read by `profile`, or the catalogue).
pub fn probe(args: &ProbeArgs, link: SerialLink, profile: Option<&SensorProfile>) -> ProbeReport {
    let mut problems = Vec::new();
    let (box_info, box_error) = match probe_box(args, link) {
        Ok(info) => (Some(info), None),
        Err(e) => {
            let hint = match e {
                crate::gcs::DriverError::Timeout { .. }
                | crate::gcs::DriverError::Garbled { .. }
                | crate::gcs::DriverError::Closed { .. } => {
                    let link_hint = match link {
                        SerialLink::Usb => {
                            "the link (usb; a box on RS-232 needs --link rs232:BAUD)".to_owned()
                        }
                        SerialLink::Rs232 { .. } => {
                            format!("the baud ({link}; it must match the box) or --link usb")
                        }
                    };
                    format!(
                        ". Check --port {} (the cable, the box's power), {link_hint}",
                        args.port.display()
                    )
                }
                _ => String::new(),
            };
            problems.push(format!("the box does not answer: {e}{hint}"));
            (None, Some(e.to_string()))
        }
    };
    let (can, sensors, sdo, sensor_setup) = probe_sensors(args, profile, &mut problems);
    let link_budget = LinkBudget::compute(link, PROBE_RATE_HZ, Some(DEFAULT_ERROR_POLL));
    // A node whose configuration does not fit the profile would be read wrong: not ok.
    let ok = box_info.is_some()
        && sensors.iter().all(|s| s.present)
        && sdo.iter().all(|r| r.problems.is_empty());
    ProbeReport {
        ok,
        box_info,
        box_error,
        can,
        sensors,
        link_budget,
        sdo,
        sensor_setup,
        problems,
    }
}

fn probe_box(args: &ProbeArgs, link: SerialLink) -> Result<BoxInfo, crate::gcs::DriverError> {
    let mut driver = C867::connect(&args.port, link, DriverConfig::default())?;
    driver.box_info()
}

fn node_name(node: Node) -> &'static str {
    match node {
        Node::Encoder => "encoder",
        Node::ForceSensor => "force",
    }
}

fn empty_node(node: Node) -> NodeReport {
    NodeReport {
        name: node_name(node),
        node_id: node.id(),
        present: false,
        heartbeat_state: None,
        heartbeats: 0,
        lost: false,
        sample: None,
        counts: NodeSampleCounts::default(),
        rate_hz: 0.0,
        emcys: 0,
    }
}

fn encoder_sample(r: &EncoderReading) -> SampleReport {
    let mut status = Vec::new();
    if r.status.contains(EncoderStatus::SENSOR_FAULT) {
        status.push("sensor fault");
    }
    if r.status.contains(EncoderStatus::NOT_REFERENCED) {
        status.push("not referenced");
    }
    SampleReport {
        value: r.position_mm,
        unit: "mm",
        sync_counter: r.sync_counter.map(|c| c.get()),
        status,
    }
}

fn force_sample(r: &ForceReading) -> SampleReport {
    let mut status = Vec::new();
    if r.status.contains(ForceStatus::SENSOR_FAULT) {
        status.push("sensor fault");
    }
    if r.status.contains(ForceStatus::OVERLOAD) {
        status.push("overload");
    }
    SampleReport {
        value: r.force_n,
        unit: "N",
        sync_counter: r.sync_counter.map(|c| c.get()),
        status,
    }
}

fn state_name(state: NmtState) -> String {
    format!("{state:?}")
}

/// Reads the nodes over SDO (with a profile), starts them, waits for heartbeats, measures at
/// 1 kHz, stops the nodes.
fn probe_sensors(
    args: &ProbeArgs,
    profile: Option<&SensorProfile>,
    problems: &mut Vec<String>,
) -> (
    CanReport,
    Vec<NodeReport>,
    Vec<NodeSdoReport>,
    Option<SensorSetup>,
) {
    let mut nodes: Vec<NodeReport> = NODES.into_iter().map(empty_node).collect();
    let mut report = CanReport {
        spec: args.can.to_string(),
        backend: None,
        adapter_replies: Vec::new(),
        error: None,
        measured_s: 0.0,
        syncs_sent: 0,
        bus_load: None,
        serial_line: None,
        rx: None,
        transport: None,
    };
    let (input, sdo) = sensor_probe::connect(&args.can, profile, problems);
    let mut input = match input {
        Ok(input) => input,
        Err(e) => {
            report.error = Some(e.to_string());
            return (report, nodes, sdo, None);
        }
    };
    report.backend = Some(input.info.backend);
    report.adapter_replies = input.info.adapter_replies.clone();
    let mut pairing = input.pairing();
    let note = |event: &SensorEvent, nodes: &mut Vec<NodeReport>| match event {
        SensorEvent::Heartbeat { node, state, .. }
        | SensorEvent::NodeRecovered { node, state, .. } => {
            let n = &mut nodes[node_index(*node)];
            n.heartbeat_state = Some(state_name(*state));
            if matches!(event, SensorEvent::Heartbeat { .. }) {
                n.heartbeats += 1;
            }
        }
        SensorEvent::NodeLost { node, .. } => nodes[node_index(*node)].lost = true,
        SensorEvent::Emcy { node, .. } => nodes[node_index(*node)].emcys += 1,
        SensorEvent::Encoder(r) => {
            let n = &mut nodes[0];
            n.present = true;
            n.sample.get_or_insert_with(|| encoder_sample(r));
        }
        SensorEvent::Force(r) => {
            let n = &mut nodes[1];
            n.present = true;
            n.sample.get_or_insert_with(|| force_sample(r));
        }
        SensorEvent::BusError { .. } => {}
    };

    // Heartbeats first: the nodes send one every 100 ms once started.
    let heard_until = Instant::now() + HEARTBEAT_WAIT;
    while let Ok(event) = input.rx.events().recv_deadline(heard_until) {
        note(&event, &mut nodes);
    }

    let before = input.bus_stats();
    let rx_before = input.rx.stats();
    let period = Duration::from_secs_f64(1.0 / PROBE_RATE_HZ);
    let cycles = (args.measure_s * PROBE_RATE_HZ).round() as u64;
    let started = Instant::now();
    let mut bus_error = None;
    for k in 0..cycles {
        let due = started + period.mul_f64(k as f64);
        sleep_until(due);
        let sent = match input.sync(&mut pairing) {
            Ok(sent) => sent,
            Err(e) => {
                bus_error = Some(e.to_string());
                break;
            }
        };
        let mut wait = SampleWait::new((sent.at + SAMPLE_DEADLINE).min(due + period), None);
        while let Gathered::Event { event, .. } = wait.next(&input, &mut pairing) {
            if let SensorEvent::BusError { detail, .. } = &event {
                bus_error = Some(detail.clone());
            }
            note(&event, &mut nodes);
        }
        pairing.close();
        if bus_error.is_some() {
            break;
        }
    }
    let window_s = started.elapsed().as_secs_f64();
    // Stragglers of the last cycles count as late.
    let straggle_until = Instant::now() + Duration::from_millis(20);
    while let Ok(event) = input.rx.events().recv_deadline(straggle_until) {
        pairing.offer(&event);
        note(&event, &mut nodes);
    }
    let during = input.bus_stats();
    let rx_during = input.rx.stats();
    report.measured_s = window_s;
    report.syncs_sent = input.master.syncs_sent();
    let samples = (rx_during.encoder_samples - rx_before.encoder_samples)
        + (rx_during.force_samples - rx_before.force_samples);
    let small = (rx_during.heartbeats - rx_before.heartbeats) + report.syncs_sent;
    let emcys = rx_during.emcys - rx_before.emcys;
    report.bus_load = Some(bus_load::estimate(
        [(1, small), (8, samples + emcys)],
        window_s,
    ));
    if input.info.backend == "slcan" {
        let received =
            (during.serial_bytes_received - before.serial_bytes_received) as f64 / window_s;
        let baud = input.info.serial_baud;
        report.serial_line = Some(SerialLineLoad {
            received_bytes_per_s: received,
            sent_bytes_per_s: (during.serial_bytes_sent - before.serial_bytes_sent) as f64
                / window_s,
            baud,
            received_percent_of_baud: baud.map(|b| received / (f64::from(b) / 10.0) * 100.0),
        });
    }
    for node in NODES {
        let n = &mut nodes[node_index(node)];
        n.counts = pairing.counts(node);
        n.rate_hz = n.counts.on_time as f64 / window_s;
    }
    let sensor_setup = input.info.sensors.clone();
    match input.shutdown() {
        Ok((rx, transport)) => {
            report.rx = Some(rx);
            report.transport = Some(transport);
        }
        Err(e) if bus_error.is_none() => bus_error = Some(e.to_string()),
        Err(_) => {}
    }
    if let Some(e) = &bus_error {
        problems.push(format!("the CAN bus failed during the measurement: {e}"));
        report.error = Some(e.clone());
    }
    for n in &nodes {
        if !n.present {
            let what = if n.heartbeats > 0 {
                "sends heartbeats but no samples: is it in operational state (NMT start) and \
                 mapped to TPDO1 on SYNC?"
                    .to_owned()
            } else {
                format!(
                    "sends nothing: check its power, the bus termination (120 Ω at both ends), \
                     the bit rate (1 Mbit/s) and its node id ({})",
                    n.node_id
                )
            };
            problems.push(format!(
                "no samples from the {} sensor (node {}, TPDO 0x{:03X}); it {what}",
                n.name,
                n.node_id,
                0x180 + u16::from(n.node_id)
            ));
        }
    }
    (report, nodes, sdo, sensor_setup)
}

/// Sleeps until `due` (to within the scheduler's slack; a probe needs no better).
fn sleep_until(due: Instant) {
    let now = Instant::now();
    if due > now {
        std::thread::sleep(due - now);
    }
}

/// The human table.
pub fn table(r: &ProbeReport) -> String {
    let mut out = String::new();
    let mut row = |label: &str, text: String| {
        out.push_str(&format!("{label:<10}{text}\n"));
    };
    match (&r.box_info, &r.box_error) {
        (Some(b), _) => {
            row(
                "box",
                format!(
                    "{} by {}, serial {}, firmware {}",
                    b.model, b.vendor, b.serial_number, b.firmware
                ),
            );
            row(
                "",
                format!(
                    "port {} ({}), GCS {}, axes {}, driving axis {}",
                    b.port,
                    b.link,
                    b.syntax_version,
                    b.axes.join(" "),
                    b.axis
                ),
            );
            row(
                "stage",
                format!(
                    "{}, travel {:.3} … {:.3} mm",
                    b.stage, b.travel.min_mm, b.travel.max_mm
                ),
            );
            row(
                "state",
                format!(
                    "servo {}, {}, max motor output {} (a clamp; 32766 = 10 V)",
                    if b.servo_on { "on" } else { "off" },
                    if b.referenced {
                        "referenced"
                    } else {
                        "not referenced"
                    },
                    b.max_motor_output
                ),
            );
            row(
                "errors",
                format!(
                    "at connect {} {}, now {} {}",
                    b.error_at_connect.code, b.error_at_connect.name, b.error.code, b.error.name
                ),
            );
        }
        (None, Some(e)) => row("box", format!("NOT FOUND: {e}")),
        (None, None) => row("box", "NOT FOUND".into()),
    }
    let replies = r
        .can
        .adapter_replies
        .iter()
        .map(|(c, reply)| format!("{c}={reply}"))
        .collect::<Vec<_>>()
        .join(" ");
    row(
        "can",
        match (&r.can.backend, &r.can.error) {
            (Some(backend), None) if replies.is_empty() => format!("{} ({backend})", r.can.spec),
            (Some(backend), None) => {
                format!("{} ({backend}; adapter replies {replies})", r.can.spec)
            }
            (_, Some(e)) => format!("{}: FAILED: {e}", r.can.spec),
            (None, None) => r.can.spec.clone(),
        },
    );
    for n in &r.sensors {
        let sample = match &n.sample {
            Some(s) => format!(
                "sample {:.4} {} (counter {}, status {})",
                s.value,
                s.unit,
                s.sync_counter.map_or("none".into(), |c| c.to_string()),
                if s.status.is_empty() {
                    "ok".to_owned()
                } else {
                    s.status.join(", ")
                }
            ),
            None => "no sample".into(),
        };
        row(
            n.name,
            format!(
                "node {}: heartbeat {}{}, {sample}; {} on time, {} late, {} missing, {:.1} Hz{}",
                n.node_id,
                n.heartbeat_state.as_deref().unwrap_or("none"),
                if n.lost { " (lost)" } else { "" },
                n.counts.on_time,
                n.counts.late,
                n.counts.missing,
                n.rate_hz,
                if n.emcys > 0 {
                    format!(", {} EMCY", n.emcys)
                } else {
                    String::new()
                }
            ),
        );
    }
    sensor_probe::table_rows(&r.sdo, r.sensor_setup.as_ref(), &mut row);
    if let Some(load) = &r.can.bus_load {
        let mut text = format!(
            "{:.1} kbit/s ({:.1} % of 1 Mbit/s), {:.0} frames/s over {:.2} s",
            load.bits_per_s / 1000.0,
            load.percent_of_1_mbit,
            load.frames_per_s,
            r.can.measured_s
        );
        if let Some(line) = &r.can.serial_line {
            text.push_str(&format!(
                "; slcan line {:.1} kB/s in, {:.1} kB/s out",
                line.received_bytes_per_s / 1000.0,
                line.sent_bytes_per_s / 1000.0
            ));
            if let (Some(p), Some(baud)) = (line.received_percent_of_baud, line.baud) {
                if p > 100.0 {
                    text.push_str(&format!(
                        " ({p:.0} % of {baud} baud: fine for a USB-CDC adapter, too much for a \
                         UART one, which needs ≥ 460800)"
                    ));
                } else {
                    text.push_str(&format!(" ({p:.0} % of {baud} baud)"));
                }
            }
        }
        row("bus load", text);
    }
    row("link", r.link_budget.summary());
    row(
        "result",
        if r.ok {
            "ok: the box and both sensors answer".into()
        } else {
            format!("FAILED: {} problem(s), listed on stderr", r.problems.len())
        },
    );
    out
}
