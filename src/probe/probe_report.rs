//! What `probe` found, as types (its `--json`), and the table it prints.

use serde::Serialize;

use crate::can::bus_load::BusLoad;
use crate::can::sensor_probe::{self, NodeSdoReport};
use crate::can::{BusStats, NodeSampleCounts, SensorRxStats, SensorSetup};
use crate::gcs::{BoxInfo, LinkBudget};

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
    pub spec: String,
    /// `socketcan` or `slcan`, once open.
    pub backend: Option<&'static str>,
    /// slcan: the adapter's replies to `C`, `S8`, `O`.
    pub adapter_replies: Vec<(String, String)>,
    /// Why it could not be opened or measured, if so.
    pub error: Option<String>,
    /// The measurement window, s.
    pub measured_s: f64,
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
