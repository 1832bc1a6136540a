//! The sensors' start-up over SDO, before any motion: for each node of the profile that has an
//! SDO server, NMT pre-operational (CiA 301: PDOs are remapped there), its device type `0x1000`
//! checked against the profile's CiA device profile, every start-up write made and read back,
//! every expected value read and compared. The first refusal (an abort, with its code's meaning),
//! timeout or mismatch stops the start-up with the node, the write and the reason; nothing has
//! moved. The caller then starts the nodes (NMT start all).
//!
//! What the start-up did (and cost) goes into the run's report as [`SensorSetup`].

use std::time::Instant;

use crossbeam_channel::Receiver;
use pum_protocols::can::node_frames::nmt_frame;
use pum_protocols::can::{CanFrame, NmtCommand, ObjectAddress};

use super::sdo_client::{SdoClient, SdoFigures};
use super::sensor_profile::{PairingMode, SensorNode, SensorProfile};
use super::{CanError, CanMaster, SdoAnswer};

/// The device type object.
const DEVICE_TYPE: ObjectAddress = ObjectAddress::new(0x1000, 0);

/// What one node's start-up did.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct NodeStartup {
    /// `encoder node 1`.
    pub node: String,
    /// Its `0x1000`, if it has an SDO server.
    pub device_type: Option<String>,
    /// Writes made (each read back).
    pub writes: usize,
    /// Expected values read.
    pub expected: usize,
    /// How long, ms.
    pub ms: f64,
}

/// How the sensors are read and what their start-up did: for the run's report.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct SensorSetup {
    /// The profile's name (the catalogue without `--sensors`).
    pub profile: String,
    /// Its file.
    pub file: Option<String>,
    /// How samples are paired with SYNCs.
    pub pairing: PairingMode,
    /// The pairing in words.
    pub pairing_description: &'static str,
    /// Per node.
    pub startup: Vec<NodeStartup>,
    /// The whole start-up, ms (0 without SDO).
    pub startup_ms: f64,
    /// The SDO transfers.
    pub sdo: SdoFigures,
}

impl SensorSetup {
    /// The catalogue, without `--sensors`: nothing configured.
    pub fn catalogue() -> SensorSetup {
        SensorSetup {
            profile: "the bridge's CAN catalogue (no --sensors)".into(),
            file: None,
            pairing: PairingMode::SyncCounter,
            pairing_description: PairingMode::SyncCounter.description(),
            startup: Vec::new(),
            startup_ms: 0.0,
            sdo: SdoFigures::default(),
        }
    }

    /// One line for report.md.
    pub fn summary(&self) -> String {
        let mut s = format!(
            "profile {}; samples paired {}",
            self.profile, self.pairing_description
        );
        if !self.startup.is_empty() {
            let writes: usize = self.startup.iter().map(|n| n.writes).sum();
            s.push_str(&format!(
                "; start-up over SDO {:.1} ms ({writes} writes read back, {} transfers, \
                 longest round trip {} µs)",
                self.startup_ms, self.sdo.transfers, self.sdo.max_round_trip_us
            ));
        }
        s
    }
}

/// Configures every node of `profile` that has an SDO server. The nodes are left
/// pre-operational.
pub fn configure(
    master: &mut CanMaster,
    answers: &Receiver<SdoAnswer>,
    profile: &SensorProfile,
) -> Result<SensorSetup, CanError> {
    let started = Instant::now();
    let mut nodes = Vec::new();
    let mut figures = SdoFigures::default();
    for node in profile.nodes() {
        if node.device_profile.is_none() {
            continue;
        }
        let t0 = Instant::now();
        let nmt: CanFrame = nmt_frame(NmtCommand::PreOperational, Some(node.node_id))?;
        master.send(&nmt)?;
        let mut client = SdoClient::new(master, answers);
        let result = configure_node(&mut client, node);
        add(&mut figures, &client.figures);
        let mut report = result?;
        report.ms = t0.elapsed().as_secs_f64() * 1e3;
        log::info!(
            "{}: device type {}, {} start-up writes read back, {} values as expected, {:.1} ms",
            report.node,
            report.device_type.as_deref().unwrap_or("-"),
            report.writes,
            report.expected,
            report.ms
        );
        nodes.push(report);
    }
    Ok(SensorSetup {
        profile: profile.name.clone(),
        file: profile.file.as_ref().map(|f| f.display().to_string()),
        pairing: profile.pairing,
        pairing_description: profile.pairing.description(),
        startup: nodes,
        startup_ms: if figures.transfers > 0 {
            started.elapsed().as_secs_f64() * 1e3
        } else {
            0.0
        },
        sdo: figures,
    })
}

fn add(total: &mut SdoFigures, f: &SdoFigures) {
    total.transfers += f.transfers;
    total.frames_sent += f.frames_sent;
    total.frames_received += f.frames_received;
    total.max_round_trip_us = total.max_round_trip_us.max(f.max_round_trip_us);
    total.total_round_trip_us += f.total_round_trip_us;
}

/// The device type, as text.
pub fn device_type_text(value: u32) -> String {
    format!(
        "0x{value:08X} (CiA {}, additional information 0x{:04X})",
        value & 0xffff,
        value >> 16
    )
}

fn configure_node(client: &mut SdoClient<'_>, node: &SensorNode) -> Result<NodeStartup, CanError> {
    let label = node.label();
    let id = node.node_id;
    let bytes = client.upload(id, DEVICE_TYPE)?;
    let device_type =
        u32::from_le_bytes(
            bytes
                .as_slice()
                .try_into()
                .map_err(|_| CanError::Mismatch {
                    node: label.clone(),
                    entry: "0x1000 (device type) as an UNSIGNED32".into(),
                    got: format!("{} bytes", bytes.len()),
                })?,
        );
    if let Some(profile) = node.device_profile
        && device_type & 0xffff != u32::from(profile)
    {
        return Err(CanError::Mismatch {
            node: label,
            entry: format!("a CiA {profile} device (0x1000 low 16 bits = {profile})"),
            got: device_type_text(device_type),
        });
    }
    for entry in &node.startup {
        let data = entry.value.bytes();
        client
            .download(id, entry.object, &data)
            .map_err(|e| CanError::StartupWrite {
                node: label.clone(),
                entry: entry.to_string(),
                source: Box::new(e),
            })?;
        let back = client
            .upload(id, entry.object)
            .map_err(|e| CanError::StartupWrite {
                node: label.clone(),
                entry: format!("{entry} (reading it back)"),
                source: Box::new(e),
            })?;
        if back.as_slice() != data.as_slice() {
            return Err(CanError::ReadBack {
                node: label,
                entry: entry.to_string(),
                got: entry.value.describe_bytes(&back),
            });
        }
    }
    for entry in &node.expect {
        let got = client.upload(id, entry.object)?;
        if got.as_slice() != entry.value.bytes().as_slice() {
            return Err(CanError::Mismatch {
                node: label,
                entry: entry.to_string(),
                got: entry.value.describe_bytes(&got),
            });
        }
    }
    Ok(NodeStartup {
        node: label,
        device_type: Some(device_type_text(device_type)),
        writes: node.startup.len(),
        expected: node.expect.len(),
        ms: 0.0,
    })
}
