//! `--sensors FILE`: a sensor profile in TOML → [`SensorProfile`], refused with the file, the
//! line and the key when anything is wrong — an unknown key (toml's own message names it and
//! the keys allowed), a value of the wrong type, NaN or infinity, a number out of range, a
//! COB-ID used twice (the PDOs, EMCYs, heartbeats and SDO channels of both nodes, the bridge's
//! NMT `0x000` and SYNC `0x080`), an SDO entry without exactly one typed value, a pairing by
//! SYNC counter with a PDO that echoes none. Like a procedure file (`src/surgery/load.rs`),
//! a refused profile is bad input: exit 2.
//!
//! ```toml
//! [profile]
//! name = "CiA 406 encoder + CiA 401 analog input"
//! pairing = "sync_window"            # or "sync_counter" (every PDO has sync_counter_byte)
//!
//! [encoder]
//! node_id = 1
//! device_profile = 406               # the low 16 bits of 0x1000; absent: no SDO server
//! heartbeat_ms = 100                 # the node's producer time; lost after three
//! emcy_cob_id = 0x081                # default 0x080 + node_id
//!
//! [encoder.pdo]
//! cob_id = 0x181
//! dlc = 4                            # optional: the exact length
//! value = { byte_offset = 0, type = "i32", scale = 0.0001, offset = 0.0 }   # → mm
//! # status = { byte_offset = 4, sensor_fault_bit = 0, not_referenced_bit = 1 }
//! # sync_counter_byte = 5
//!
//! [[encoder.startup]]                # in order, each read back
//! object = "0x1800:02"
//! u8 = 1
//! note = "TPDO1 on every SYNC"
//!
//! [[encoder.expect]]                 # read at start and by probe; must match
//! object = "0x6005:01"
//! u32 = 100
//! ```
//! The force node is `[force]` with the same keys (`overload_bit` instead of
//! `not_referenced_bit`); its value is in N.

use std::path::{Path, PathBuf};

use pum_protocols::can::pdo::{PdoLayout, PdoSignal, SignalType};
use pum_protocols::can::{Node, NodeId, ObjectAddress};
use serde::Deserialize;
use toml::Spanned;

use super::sensor_profile::{
    PairingMode, SdoEntry, SdoValue, SensorNode, SensorProfile, StatusBits, role_name,
};

/// Why a profile file was refused.
#[derive(Debug, thiserror::Error)]
pub enum SensorProfileError {
    /// The file cannot be read.
    #[error("{}: cannot read the sensor profile: {source}", file.display())]
    Io {
        file: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key, a missing key or a value of the wrong type (toml's own
    /// message, which names the key).
    #[error("{}: line {line}: {message}", file.display())]
    Toml {
        file: PathBuf,
        /// 1-based line.
        line: usize,
        /// What toml says.
        message: String,
    },
    /// A key whose value is refused.
    #[error("{}: line {line}: key `{key}` {problem}", file.display())]
    Invalid {
        file: PathBuf,
        /// 1-based line of the key.
        line: usize,
        /// The key, dotted from the top (`force.pdo.cob_id`).
        key: String,
        /// What is wrong.
        problem: ProfileProblem,
    },
}

impl SensorProfileError {
    /// The line the error names (None for I/O errors).
    pub fn line(&self) -> Option<usize> {
        match self {
            SensorProfileError::Io { .. } => None,
            SensorProfileError::Toml { line, .. } | SensorProfileError::Invalid { line, .. } => {
                Some(*line)
            }
        }
    }
}

/// What is wrong with one key's value. Each message reads after "key `name` ".
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProfileProblem {
    /// NaN or infinite.
    #[error("must be a finite number, got {value}")]
    NotFinite { value: f64 },
    /// A scale of 0 makes every reading the offset.
    #[error("must not be 0")]
    Zero,
    /// A number outside its range.
    #[error("= {value} must be {requirement}")]
    OutOfRange {
        value: i64,
        /// The range, in words.
        requirement: &'static str,
    },
    /// A word that is not one of the allowed.
    #[error("= \"{value}\" is not one of {expected}")]
    UnknownValue {
        value: String,
        /// The allowed words.
        expected: &'static str,
    },
    /// A COB-ID another key already uses.
    #[error("= 0x{cob_id:03X} is already used by {other}")]
    DuplicateCobId {
        cob_id: u16,
        /// Who uses it first: `` `encoder.node_id` (line 7) `` (its heartbeat, ...) or the
        /// bridge's NMT or SYNC.
        other: String,
    },
    /// Not `INDEX:SUB`.
    #[error("= \"{text}\" is not an object address: expected INDEX:SUB in hex, e.g. \"0x1A00:01\"")]
    BadObject { text: String },
    /// None or more than one of the typed value keys.
    #[error("needs exactly one value key: u8, u16, u32, i8, i16, i32 or text (found {found})")]
    OneValue {
        /// How many were given.
        found: usize,
    },
    /// A key of the other node's role.
    #[error("belongs to the {role} node's status")]
    NotForRole {
        /// The role it belongs to.
        role: &'static str,
    },
    /// Pairing by SYNC counter with a PDO that has no echo byte.
    #[error(
        "= \"sync_counter\" needs `sync_counter_byte` in both PDOs; {node}.pdo has none (use \"sync_window\" for nodes that echo no counter)"
    )]
    PairingNeedsEcho {
        /// The node without an echo.
        node: &'static str,
    },
    /// A write of the heartbeat producer time that is not `heartbeat_ms`.
    #[error("writes 0x1017 = {written} ms, but `heartbeat_ms` says {heartbeat_ms} ms")]
    HeartbeatMismatch {
        /// The value written.
        written: i64,
        /// The profile's heartbeat.
        heartbeat_ms: u16,
    },
    /// SDO entries for a node without `device_profile` (no SDO server).
    #[error("needs `device_profile`: a node without one has no SDO server")]
    SdoWithoutDeviceProfile,
    /// The layout reads beyond the PDO's length.
    #[error("reads {needed} bytes, beyond `dlc` = {dlc}")]
    BeyondDlc {
        /// The bytes the layout reads.
        needed: usize,
        /// The PDO's length.
        dlc: u8,
    },
    /// Two parts of a PDO in the same byte.
    #[error("= {byte} overlaps {other}")]
    Overlap {
        byte: u8,
        /// What else is there.
        other: &'static str,
    },
    /// A status bit without a status byte.
    #[error("needs `byte_offset` in the same table")]
    BitWithoutByte,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    profile: RawHeader,
    encoder: RawNode,
    force: RawNode,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHeader {
    name: String,
    pairing: Spanned<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNode {
    node_id: Spanned<i64>,
    device_profile: Option<Spanned<i64>>,
    heartbeat_ms: Spanned<i64>,
    emcy_cob_id: Option<Spanned<i64>>,
    pdo: RawPdo,
    #[serde(default)]
    startup: Vec<RawEntry>,
    #[serde(default)]
    expect: Vec<RawEntry>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPdo {
    cob_id: Spanned<i64>,
    dlc: Option<Spanned<i64>>,
    value: RawSignal,
    status: Option<RawStatus>,
    sync_counter_byte: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSignal {
    byte_offset: Spanned<i64>,
    #[serde(rename = "type")]
    kind: Spanned<String>,
    scale: Spanned<f64>,
    offset: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStatus {
    byte_offset: Option<Spanned<i64>>,
    sensor_fault_bit: Option<Spanned<i64>>,
    not_referenced_bit: Option<Spanned<i64>>,
    overload_bit: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEntry {
    object: Spanned<String>,
    u8: Option<Spanned<i64>>,
    u16: Option<Spanned<i64>>,
    u32: Option<Spanned<i64>>,
    i8: Option<Spanned<i64>>,
    i16: Option<Spanned<i64>>,
    i32: Option<Spanned<i64>>,
    text: Option<Spanned<String>>,
    note: Option<String>,
}

/// Reads and validates `path`.
pub(crate) fn load_path(path: &Path) -> Result<SensorProfile, SensorProfileError> {
    let text = std::fs::read_to_string(path).map_err(|source| SensorProfileError::Io {
        file: path.to_owned(),
        source,
    })?;
    load(&text, path)
}

/// Parses `text` (named `file` in messages) and validates it.
pub fn load(text: &str, file: &Path) -> Result<SensorProfile, SensorProfileError> {
    let ctx = Ctx { text, file };
    let raw: RawFile = toml::from_str(text).map_err(|e| SensorProfileError::Toml {
        file: file.to_owned(),
        line: e.span().map_or(1, |s| ctx.line(s.start)),
        message: e.message().trim().to_owned(),
    })?;
    let pairing = match raw.profile.pairing.get_ref().as_str() {
        "sync_counter" => PairingMode::SyncCounter,
        "sync_window" => PairingMode::SyncWindow,
        other => {
            return Err(ctx.invalid(
                &raw.profile.pairing,
                "profile.pairing",
                ProfileProblem::UnknownValue {
                    value: other.to_owned(),
                    expected: "\"sync_counter\" or \"sync_window\"",
                },
            ));
        }
    };
    let encoder = ctx.node(Node::Encoder, &raw.encoder)?;
    let force = ctx.node(Node::ForceSensor, &raw.force)?;
    if pairing == PairingMode::SyncCounter {
        for n in [&encoder, &force] {
            if n.pdo.sync_counter_byte.is_none() {
                return Err(ctx.invalid(
                    &raw.profile.pairing,
                    "profile.pairing",
                    ProfileProblem::PairingNeedsEcho {
                        node: role_name(n.role),
                    },
                ));
            }
        }
    }
    ctx.cob_ids(&[(&encoder, &raw.encoder), (&force, &raw.force)])?;
    Ok(SensorProfile {
        name: raw.profile.name,
        file: Some(file.to_owned()),
        pairing,
        encoder,
        force,
    })
}

#[derive(Clone, Copy)]
struct Ctx<'a> {
    text: &'a str,
    file: &'a Path,
}

impl Ctx<'_> {
    fn line(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    fn invalid<T>(
        &self,
        at: &Spanned<T>,
        key: &str,
        problem: ProfileProblem,
    ) -> SensorProfileError {
        SensorProfileError::Invalid {
            file: self.file.to_owned(),
            line: self.line(at.span().start),
            key: key.to_owned(),
            problem,
        }
    }

    fn int(
        &self,
        v: &Spanned<i64>,
        key: &str,
        range: std::ops::RangeInclusive<i64>,
        requirement: &'static str,
    ) -> Result<i64, SensorProfileError> {
        let value = *v.get_ref();
        if range.contains(&value) {
            Ok(value)
        } else {
            Err(self.invalid(v, key, ProfileProblem::OutOfRange { value, requirement }))
        }
    }

    fn finite(&self, v: &Spanned<f64>, key: &str) -> Result<f64, SensorProfileError> {
        let value = *v.get_ref();
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.invalid(v, key, ProfileProblem::NotFinite { value }))
        }
    }

    fn node(&self, role: Node, raw: &RawNode) -> Result<SensorNode, SensorProfileError> {
        let r = role_name(role);
        let key = |k: &str| format!("{r}.{k}");
        let id = self.int(&raw.node_id, &key("node_id"), 1..=127, "a node id, 1…127")? as u8;
        let node_id = NodeId::new(id).unwrap_or_else(|| unreachable!("checked node id {id}"));
        let device_profile = raw
            .device_profile
            .as_ref()
            .map(|p| {
                self.int(
                    p,
                    &key("device_profile"),
                    1..=0xffff,
                    "a CiA device profile number, 1…65535 (401, 404, 406, …)",
                )
            })
            .transpose()?
            .map(|p| p as u16);
        let heartbeat_ms = self.int(
            &raw.heartbeat_ms,
            &key("heartbeat_ms"),
            1..=10_000,
            "a heartbeat producer time of 1…10000 ms",
        )? as u16;
        let emcy_cob_id = match &raw.emcy_cob_id {
            Some(c) => self.int(c, &key("emcy_cob_id"), 0x001..=0x7ff, "an 11-bit COB-ID")? as u16,
            None => node_id.emcy(),
        };
        let (pdo, status) = self.pdo(role, &raw.pdo)?;
        let startup = self.entries(role, &raw.startup, "startup")?;
        let expect = self.entries(role, &raw.expect, "expect")?;
        if device_profile.is_none()
            && let Some(e) = raw.startup.first().or(raw.expect.first())
        {
            let which = if raw.startup.is_empty() {
                "expect"
            } else {
                "startup"
            };
            return Err(self.invalid(
                &e.object,
                &key(&format!("{which}.object")),
                ProfileProblem::SdoWithoutDeviceProfile,
            ));
        }
        for (e, raw_e) in startup.iter().zip(&raw.startup) {
            if e.object == ObjectAddress::new(0x1017, 0) {
                let written = match e.value {
                    SdoValue::U16(v) => i64::from(v),
                    _ => -1,
                };
                if written != i64::from(heartbeat_ms) {
                    return Err(self.invalid(
                        &raw_e.object,
                        &key("startup.object"),
                        ProfileProblem::HeartbeatMismatch {
                            written,
                            heartbeat_ms,
                        },
                    ));
                }
            }
        }
        Ok(SensorNode {
            role,
            node_id,
            device_profile,
            heartbeat_ms,
            emcy_cob_id,
            pdo,
            status,
            startup,
            expect,
        })
    }

    fn pdo(&self, role: Node, raw: &RawPdo) -> Result<(PdoLayout, StatusBits), SensorProfileError> {
        let r = role_name(role);
        let key = |k: &str| format!("{r}.pdo.{k}");
        let cob_id = self.int(
            &raw.cob_id,
            &key("cob_id"),
            0x001..=0x7ff,
            "an 11-bit COB-ID",
        )?;
        let dlc = raw
            .dlc
            .as_ref()
            .map(|d| self.int(d, &key("dlc"), 1..=8, "a data length of 1…8"))
            .transpose()?
            .map(|d| d as u8);
        let v = &raw.value;
        let byte_offset = self.int(
            &v.byte_offset,
            &key("value.byte_offset"),
            0..=7,
            "a byte of the PDO, 0…7",
        )? as u8;
        let kind = SignalType::from_name(v.kind.get_ref()).ok_or_else(|| {
            self.invalid(
                &v.kind,
                &key("value.type"),
                ProfileProblem::UnknownValue {
                    value: v.kind.get_ref().clone(),
                    expected: "\"u8\", \"i8\", \"u16\", \"i16\", \"u32\" or \"i32\"",
                },
            )
        })?;
        let scale = self.finite(&v.scale, &key("value.scale"))?;
        if scale == 0.0 {
            return Err(self.invalid(&v.scale, &key("value.scale"), ProfileProblem::Zero));
        }
        let offset = v
            .offset
            .as_ref()
            .map(|o| self.finite(o, &key("value.offset")))
            .transpose()?
            .unwrap_or(0.0);
        let value = PdoSignal {
            byte_offset,
            kind,
            scale,
            offset,
        };
        if value.end() > 8 {
            return Err(self.invalid(
                &v.byte_offset,
                &key("value.byte_offset"),
                ProfileProblem::OutOfRange {
                    value: i64::from(byte_offset),
                    requirement: "such that the value ends within the 8 bytes of a PDO",
                },
            ));
        }
        let in_value = |b: u8| (byte_offset..value.end() as u8).contains(&b);
        let sync_counter_byte = raw
            .sync_counter_byte
            .as_ref()
            .map(|b| {
                let byte = self.int(
                    b,
                    &key("sync_counter_byte"),
                    0..=7,
                    "a byte of the PDO, 0…7",
                )? as u8;
                if in_value(byte) {
                    return Err(self.invalid(
                        b,
                        &key("sync_counter_byte"),
                        ProfileProblem::Overlap {
                            byte,
                            other: "the value",
                        },
                    ));
                }
                Ok(byte)
            })
            .transpose()?;
        let mut status = StatusBits::default();
        let mut status_byte = None;
        if let Some(s) = &raw.status {
            let bit = |b: &Option<Spanned<i64>>, k: &str| {
                b.as_ref()
                    .map(|b| self.int(b, &key(&format!("status.{k}")), 0..=7, "a bit, 0…7"))
                    .transpose()
                    .map(|b| b.map(|b| b as u8))
            };
            let (second_key, wrong_key, wrong_role) = match role {
                Node::Encoder => ("not_referenced_bit", "overload_bit", "force"),
                Node::ForceSensor => ("overload_bit", "not_referenced_bit", "encoder"),
            };
            let (second, wrong) = match role {
                Node::Encoder => (&s.not_referenced_bit, &s.overload_bit),
                Node::ForceSensor => (&s.overload_bit, &s.not_referenced_bit),
            };
            if let Some(w) = wrong {
                return Err(self.invalid(
                    w,
                    &key(&format!("status.{wrong_key}")),
                    ProfileProblem::NotForRole { role: wrong_role },
                ));
            }
            status = StatusBits {
                sensor_fault: bit(&s.sensor_fault_bit, "sensor_fault_bit")?,
                second: bit(second, second_key)?,
            };
            match &s.byte_offset {
                Some(b) => {
                    let byte = self.int(
                        b,
                        &key("status.byte_offset"),
                        0..=7,
                        "a byte of the PDO, 0…7",
                    )? as u8;
                    let clash = if in_value(byte) {
                        Some("the value")
                    } else if sync_counter_byte == Some(byte) {
                        Some("sync_counter_byte")
                    } else {
                        None
                    };
                    if let Some(other) = clash {
                        return Err(self.invalid(
                            b,
                            &key("status.byte_offset"),
                            ProfileProblem::Overlap { byte, other },
                        ));
                    }
                    status_byte = Some(byte);
                }
                None => {
                    if let Some(b) = s.sensor_fault_bit.as_ref().or(second.as_ref()) {
                        return Err(self.invalid(
                            b,
                            &key("status.sensor_fault_bit"),
                            ProfileProblem::BitWithoutByte,
                        ));
                    }
                }
            }
        }
        let layout = PdoLayout {
            cob_id: cob_id as u16,
            dlc,
            value,
            status_byte,
            sync_counter_byte,
        };
        if let (Some(d), Some(raw_dlc)) = (dlc, &raw.dlc)
            && layout.needed() > usize::from(d)
        {
            return Err(self.invalid(
                raw_dlc,
                &key("dlc"),
                ProfileProblem::BeyondDlc {
                    needed: layout.needed(),
                    dlc: d,
                },
            ));
        }
        Ok((layout, status))
    }

    fn entries(
        &self,
        role: Node,
        raw: &[RawEntry],
        table: &str,
    ) -> Result<Vec<SdoEntry>, SensorProfileError> {
        let r = role_name(role);
        let mut out = Vec::with_capacity(raw.len());
        for e in raw {
            let key = |k: &str| format!("{r}.{table}.{k}");
            let object: ObjectAddress = e.object.get_ref().parse().map_err(|_| {
                self.invalid(
                    &e.object,
                    &key("object"),
                    ProfileProblem::BadObject {
                        text: e.object.get_ref().clone(),
                    },
                )
            })?;
            let ints = [
                ("u8", &e.u8, 0..=i64::from(u8::MAX), "an UNSIGNED8, 0…255"),
                (
                    "u16",
                    &e.u16,
                    0..=i64::from(u16::MAX),
                    "an UNSIGNED16, 0…65535",
                ),
                (
                    "u32",
                    &e.u32,
                    0..=i64::from(u32::MAX),
                    "an UNSIGNED32, 0…0xFFFFFFFF",
                ),
                (
                    "i8",
                    &e.i8,
                    i64::from(i8::MIN)..=i64::from(i8::MAX),
                    "an INTEGER8",
                ),
                (
                    "i16",
                    &e.i16,
                    i64::from(i16::MIN)..=i64::from(i16::MAX),
                    "an INTEGER16",
                ),
                (
                    "i32",
                    &e.i32,
                    i64::from(i32::MIN)..=i64::from(i32::MAX),
                    "an INTEGER32",
                ),
            ];
            let found = ints.iter().filter(|(_, v, _, _)| v.is_some()).count()
                + usize::from(e.text.is_some());
            if found != 1 {
                return Err(self.invalid(
                    &e.object,
                    &key("object"),
                    ProfileProblem::OneValue { found },
                ));
            }
            let value = match &e.text {
                Some(t) => SdoValue::Text(t.get_ref().clone()),
                None => {
                    let (name, v, range, requirement) = ints
                        .into_iter()
                        .find(|(_, v, _, _)| v.is_some())
                        .unwrap_or_else(|| unreachable!("one value key is there"));
                    let Some(v) = v else { unreachable!() };
                    let n = self.int(v, &key(name), range, requirement)?;
                    match name {
                        "u8" => SdoValue::U8(n as u8),
                        "u16" => SdoValue::U16(n as u16),
                        "u32" => SdoValue::U32(n as u32),
                        "i8" => SdoValue::I8(n as i8),
                        "i16" => SdoValue::I16(n as i16),
                        _ => SdoValue::I32(n as i32),
                    }
                }
            };
            out.push(SdoEntry {
                object,
                value,
                note: e.note.clone(),
            });
        }
        Ok(out)
    }

    /// Every COB-ID on the bus once.
    fn cob_ids(&self, nodes: &[(&SensorNode, &RawNode)]) -> Result<(), SensorProfileError> {
        // (COB-ID, who, in words)
        let mut used: Vec<(u16, String)> = vec![
            (0x000, "the bridge's NMT".into()),
            (0x080, "the bridge's SYNC".into()),
        ];
        for (n, raw) in nodes {
            let r = role_name(n.role);
            let id_at = raw.node_id.span().start;
            let mut mine: Vec<(u16, String, usize)> = vec![
                (n.heartbeat_cob_id(), format!("{r}.node_id"), id_at),
                (
                    n.pdo.cob_id,
                    format!("{r}.pdo.cob_id"),
                    raw.pdo.cob_id.span().start,
                ),
                (
                    n.emcy_cob_id,
                    if raw.emcy_cob_id.is_some() {
                        format!("{r}.emcy_cob_id")
                    } else {
                        format!("{r}.node_id")
                    },
                    raw.emcy_cob_id.as_ref().map_or(id_at, |c| c.span().start),
                ),
            ];
            if n.device_profile.is_some() {
                mine.push((n.node_id.sdo_request(), format!("{r}.node_id"), id_at));
                mine.push((n.node_id.sdo_response(), format!("{r}.node_id"), id_at));
            }
            for (cob_id, key, at) in mine {
                if let Some((_, other)) = used.iter().find(|(c, _)| *c == cob_id) {
                    return Err(SensorProfileError::Invalid {
                        file: self.file.to_owned(),
                        line: self.line(at),
                        key,
                        problem: ProfileProblem::DuplicateCobId {
                            cob_id,
                            other: other.clone(),
                        },
                    });
                }
                let who = format!("`{key}` (line {})", self.line(at));
                used.push((cob_id, who));
            }
        }
        Ok(())
    }
}
