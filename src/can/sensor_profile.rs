//! A sensor profile: what the two sensor nodes are and how to read them — per node its id, its
//! CANopen device profile, the layout of its PDO (COB-ID, byte offset, type, scale and offset to
//! mm or N, optional status and SYNC-echo bytes), its heartbeat and EMCY ids, the SDO writes
//! that configure it at start (each read back) and the values it must report — and how samples
//! are paired with SYNCs.
//!
//! `--sensors FILE` loads one ([`SensorProfile::from_path`], `sensor_profile_file.rs`).
//! Without it the bridge reads its own catalogue as before; [`SensorProfile::catalogue`] is the
//! same catalogue written as a profile (`scripts/sensors-catalogue.toml` is that file).

use std::fmt;
use std::path::{Path, PathBuf};

use pum_protocols::can::catalogue::{ENCODER_NODE_ID, FORCE_NODE_ID};
use pum_protocols::can::pdo::{PdoLayout, PdoSignal, SignalType};
use pum_protocols::can::units::{MM_PER_COUNT, N_PER_COUNT};
use pum_protocols::can::{Node, NodeId, ObjectAddress};

use super::heartbeat::DEFAULT_HEARTBEAT_TIMEOUT;

/// How samples are paired with the SYNC they answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PairingMode {
    /// By the SYNC counter each sample echoes (the catalogue): a late sample is recognised as
    /// late however late it is.
    SyncCounter,
    /// By time, for nodes that echo nothing (CiA devices): a sample belongs to the SYNC it
    /// follows, within the cycle's sample window; a sample received before the open cycle's
    /// SYNC went out, or a second one in a cycle, is late. A sample later than a whole period
    /// cannot be told from the next cycle's.
    SyncWindow,
}

impl PairingMode {
    /// `sync_counter` or `sync_window`, as in profiles and reports.
    pub fn name(self) -> &'static str {
        match self {
            PairingMode::SyncCounter => "sync_counter",
            PairingMode::SyncWindow => "sync_window",
        }
    }

    /// In words, for reports.
    pub fn description(self) -> &'static str {
        match self {
            PairingMode::SyncCounter => "by the SYNC counter each sample echoes",
            PairingMode::SyncWindow => {
                "by time: a sample belongs to the SYNC it follows within the sample window (the \
                 nodes echo no counter)"
            }
        }
    }
}

impl fmt::Display for PairingMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A value to write or expect over SDO, with its CANopen type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SdoValue {
    /// UNSIGNED8.
    U8(u8),
    /// UNSIGNED16.
    U16(u16),
    /// UNSIGNED32.
    U32(u32),
    /// INTEGER8.
    I8(i8),
    /// INTEGER16.
    I16(i16),
    /// INTEGER32.
    I32(i32),
    /// VISIBLE_STRING.
    Text(String),
}

impl SdoValue {
    /// The bytes on the wire (little-endian).
    pub fn bytes(&self) -> Vec<u8> {
        match self {
            SdoValue::U8(v) => v.to_le_bytes().to_vec(),
            SdoValue::U16(v) => v.to_le_bytes().to_vec(),
            SdoValue::U32(v) => v.to_le_bytes().to_vec(),
            SdoValue::I8(v) => v.to_le_bytes().to_vec(),
            SdoValue::I16(v) => v.to_le_bytes().to_vec(),
            SdoValue::I32(v) => v.to_le_bytes().to_vec(),
            SdoValue::Text(t) => t.as_bytes().to_vec(),
        }
    }

    /// The same type's value of `bytes`, as text for messages (`0x00000181`, `-5`, `"abc"`).
    pub fn describe_bytes(&self, bytes: &[u8]) -> String {
        let int = |n: usize, signed: bool| {
            if bytes.len() != n {
                return format!("{} bytes {:02X?}", bytes.len(), bytes);
            }
            let mut b = [0u8; 4];
            b[..n].copy_from_slice(bytes);
            let u = u32::from_le_bytes(b);
            if signed {
                let shift = 32 - 8 * n as u32;
                (((u << shift) as i32) >> shift).to_string()
            } else {
                format!("0x{u:0width$X}", width = 2 * n)
            }
        };
        match self {
            SdoValue::U8(_) => int(1, false),
            SdoValue::U16(_) => int(2, false),
            SdoValue::U32(_) => int(4, false),
            SdoValue::I8(_) => int(1, true),
            SdoValue::I16(_) => int(2, true),
            SdoValue::I32(_) => int(4, true),
            SdoValue::Text(_) => format!("{:?}", String::from_utf8_lossy(bytes)),
        }
    }
}

impl fmt::Display for SdoValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.describe_bytes(&self.bytes()))
    }
}

/// One SDO write at start (read back to verify), or one value the node must report.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SdoEntry {
    /// Where.
    pub object: ObjectAddress,
    /// What.
    pub value: SdoValue,
    /// Why, in words (for messages and reports).
    pub note: Option<String>,
}

impl fmt::Display for SdoEntry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} = {}", self.object, self.value)?;
        if let Some(n) = &self.note {
            write!(f, " ({n})")?;
        }
        Ok(())
    }
}

/// Bits of a PDO's status byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StatusBits {
    /// The sensor reports a fault.
    pub sensor_fault: Option<u8>,
    /// Encoder: the position is not referenced; force: the force is beyond the range.
    pub second: Option<u8>,
}

/// One sensor node.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorNode {
    /// Encoder or force sensor.
    pub role: Node,
    /// Its node id.
    pub node_id: NodeId,
    /// The CiA device profile its `0x1000` must name (401, 404, 406, …); `None`: the node has
    /// no SDO server (the catalogue's nodes), and nothing is read or written over SDO.
    pub device_profile: Option<u16>,
    /// Its heartbeat producer time, ms; the bridge takes the node for lost after three.
    pub heartbeat_ms: u16,
    /// Its EMCY COB-ID.
    pub emcy_cob_id: u16,
    /// How its PDO reads.
    pub pdo: PdoLayout,
    /// Its status byte's bits (the PDO's `status_byte`).
    pub status: StatusBits,
    /// The SDO writes at start, in order, each read back.
    pub startup: Vec<SdoEntry>,
    /// Values read at start (and by `probe`) that must match.
    pub expect: Vec<SdoEntry>,
}

impl SensorNode {
    /// `encoder node 1` / `force node 2`.
    pub fn label(&self) -> String {
        format!("{} node {}", role_name(self.role), self.node_id)
    }

    /// Its heartbeat COB-ID.
    pub fn heartbeat_cob_id(&self) -> u16 {
        self.node_id.heartbeat()
    }
}

/// The node ids of the two sensors, for the messages that name a node: a shelf device rarely
/// sits at the catalogue's ids 1 and 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct NodeIds {
    /// The linear encoder's node id.
    pub encoder: u8,
    /// The force sensor's node id.
    pub force: u8,
}

impl NodeIds {
    /// The catalogue's nodes (ids 1 and 2).
    pub const CATALOGUE: NodeIds = NodeIds {
        encoder: pum_protocols::can::catalogue::ENCODER_NODE_ID,
        force: pum_protocols::can::catalogue::FORCE_NODE_ID,
    };

    /// The ids `profile` gives the nodes (the catalogue's without a profile).
    pub fn of(profile: Option<&SensorProfile>) -> NodeIds {
        profile.map_or(NodeIds::CATALOGUE, |p| NodeIds {
            encoder: p.encoder.node_id.get(),
            force: p.force.node_id.get(),
        })
    }

    /// The id of `role`.
    pub fn id(self, role: Node) -> u8 {
        match role {
            Node::Encoder => self.encoder,
            Node::ForceSensor => self.force,
        }
    }

    /// `encoder node (id 1)`, `force node (id 2)`.
    pub fn name(self, role: Node) -> String {
        format!("{} node (id {})", role_name(role), self.id(role))
    }
}

/// `encoder` or `force`.
pub fn role_name(role: Node) -> &'static str {
    match role {
        Node::Encoder => "encoder",
        Node::ForceSensor => "force",
    }
}

/// Both nodes and the pairing.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorProfile {
    /// Its name.
    pub name: String,
    /// The file it was loaded from.
    pub file: Option<PathBuf>,
    /// How samples are paired with SYNCs.
    pub pairing: PairingMode,
    /// The linear encoder.
    pub encoder: SensorNode,
    /// The force sensor.
    pub force: SensorNode,
}

impl SensorProfile {
    /// Loads and validates a profile file (TOML).
    pub fn from_path(path: &Path) -> Result<SensorProfile, super::SensorProfileError> {
        super::sensor_profile_file::load_path(path)
    }

    /// The node of a role.
    pub fn node(&self, role: Node) -> &SensorNode {
        match role {
            Node::Encoder => &self.encoder,
            Node::ForceSensor => &self.force,
        }
    }

    /// Both nodes, encoder first.
    pub fn nodes(&self) -> [&SensorNode; 2] {
        [&self.encoder, &self.force]
    }

    /// The heartbeat consumer time: three of the slower node's producer periods (the
    /// catalogue's 100 ms give the default 300 ms).
    pub fn heartbeat_timeout(&self) -> std::time::Duration {
        let ms = self.encoder.heartbeat_ms.max(self.force.heartbeat_ms);
        std::time::Duration::from_millis(3 * u64::from(ms))
    }

    /// The bridge's own catalogue (`docs/reference/can-slcan.md`) as a profile: TPDO1 with a
    /// 32-bit value, a status byte at 4 and the SYNC counter at 5, heartbeats every 100 ms, no
    /// SDO.
    pub fn catalogue() -> SensorProfile {
        let node = |role, id: u8, scale: f64| {
            let node_id = NodeId::new(id).unwrap_or_else(|| unreachable!("node id {id}"));
            SensorNode {
                role,
                node_id,
                device_profile: None,
                heartbeat_ms: (DEFAULT_HEARTBEAT_TIMEOUT.as_millis() / 3) as u16,
                emcy_cob_id: node_id.emcy(),
                pdo: PdoLayout {
                    cob_id: node_id.tpdo1(),
                    dlc: Some(8),
                    value: PdoSignal {
                        byte_offset: 0,
                        kind: SignalType::I32,
                        scale,
                        offset: 0.0,
                    },
                    status_byte: Some(4),
                    sync_counter_byte: Some(5),
                },
                status: StatusBits {
                    sensor_fault: Some(0),
                    second: Some(1),
                },
                startup: Vec::new(),
                expect: Vec::new(),
            }
        };
        SensorProfile {
            name: "the bridge's CAN catalogue".into(),
            file: None,
            pairing: PairingMode::SyncCounter,
            encoder: node(Node::Encoder, ENCODER_NODE_ID, MM_PER_COUNT),
            force: node(Node::ForceSensor, FORCE_NODE_ID, N_PER_COUNT),
        }
    }
}
