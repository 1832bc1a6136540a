//! Is everything there? Connects to the box and the sensor nodes, reports what it finds, and
//! measures the sensors for a second at 1 kHz SYNC (`pum-bridge probe` prints it). Nothing
//! moves: only queries go to the box, and the nodes are started (NMT) and stopped again.

mod probe_report;

use std::path::Path;
use std::time::{Duration, Instant};

use pum_protocols::can::{EncoderStatus, ForceStatus, NmtState, Node};

pub use probe_report::{CanReport, NodeReport, ProbeReport, SampleReport, SerialLineLoad, table};

use crate::can::bus_load;
use crate::can::heartbeat::{NODES, node_index};
use crate::can::sensor_probe::{self, NodeSdoReport};
use crate::can::{
    CanSpec, EncoderReading, ForceReading, Gathered, NodeSampleCounts, SampleWait, SensorEvent,
    SensorProfile, SensorSetup,
};
use crate::gcs::link_budget::DEFAULT_ERROR_POLL;
use crate::gcs::{BoxInfo, C867, DriverConfig, LinkBudget, SerialLink};

/// The rate the sensors are measured at, and the link budget is computed for.
const PROBE_RATE_HZ: f64 = 1000.0;
/// A sample that has not come this long after its SYNC misses the cycle.
const SAMPLE_DEADLINE: Duration = Duration::from_micros(900);
/// How long to wait for the first heartbeats (the nodes send one every 100 ms).
const HEARTBEAT_WAIT: Duration = Duration::from_millis(350);

/// What to probe.
#[derive(Debug, Clone, Copy)]
pub struct ProbeTarget<'a> {
    /// The box's serial port.
    pub port: &'a Path,
    /// Its link.
    pub link: SerialLink,
    /// The sensors' bus.
    pub can: &'a CanSpec,
    /// How the sensors are read (`None`: the catalogue).
    pub profile: Option<&'a SensorProfile>,
    /// How long the sensors are measured at 1 kHz SYNC, s.
    pub measure_s: f64,
}

/// Probes the box and the sensors (read by `profile`, or the catalogue).
pub fn probe(target: &ProbeTarget<'_>) -> ProbeReport {
    let (link, profile) = (target.link, target.profile);
    let mut problems = Vec::new();
    let (box_info, box_error) = match probe_box(target.port, link) {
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
                        target.port.display()
                    )
                }
                _ => String::new(),
            };
            problems.push(format!("the box does not answer: {e}{hint}"));
            (None, Some(e.to_string()))
        }
    };
    let (can, sensors, sdo, sensor_setup) = probe_sensors(target, profile, &mut problems);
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

fn probe_box(port: &Path, link: SerialLink) -> Result<BoxInfo, crate::gcs::DriverError> {
    let mut driver = C867::connect(port, link, DriverConfig::default())?;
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
    target: &ProbeTarget<'_>,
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
        spec: target.can.to_string(),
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
    let (input, sdo) = sensor_probe::connect(target.can, profile, problems);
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
    let cycles = (target.measure_s * PROBE_RATE_HZ).round() as u64;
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
