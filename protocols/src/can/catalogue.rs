//! The bridge's CAN catalogue (1 Mbit/s, 11-bit ids, integers little-endian), as typed messages.
//!
//! | id | from | DLC | message |
//! |---|---|---|---|
//! | `0x000` | bridge | 2 | [`Nmt`]: `01 00` start all, `02 00` stop all |
//! | `0x080` | bridge | 1 (0 accepted) | [`Sync`] with counter 1..=240 |
//! | `0x181` | encoder node 1 | 8 | [`EncoderSample`]: position i32 (0.1 µm), status, SYNC echo |
//! | `0x182` | force node 2 | 8 | [`ForceSample`]: force i32 (µN), status, SYNC echo |
//! | `0x081`, `0x082` | nodes | 8 | [`Emcy`] |
//! | `0x701`, `0x702` | nodes | 1 | [`Heartbeat`] |
//!
//! The layout is data, not code: [`CATALOGUE`] lists every message with its signals (start
//! bit, length, sign, factor, unit), the codec reads and writes the signals through those
//! descriptors, and a test checks `protocols/pum.dbc` against them, so code and DBC cannot
//! drift. Every payload bit no signal covers is reserved and must be zero; a frame with one set
//! is refused ([`CatalogueError::ReservedNotZero`]): a node whose PDO mapping differs from the
//! catalogue must not be trusted in a surgical loop.
//!
//! A sample's SYNC echo of 0 means "no counter" (`None`): a SYNC without a counter (DLC 0)
//! is accepted on decode, and a node answering it echoes 0.

use super::CatalogueError;
use super::units::{counts_to_mm, micronewtons_to_n, mm_to_counts, n_to_micronewtons};
use bitflags::bitflags;
use embedded_can::{Frame, Id, StandardId};

/// One signal of a catalogue message: little-endian (Intel, DBC `@1`) bit field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalDescriptor {
    /// Signal name, as in the DBC.
    pub name: &'static str,
    /// First (least significant) bit in the little-endian payload.
    pub start_bit: u8,
    /// Width in bits (1..=64).
    pub length: u8,
    /// Two's complement signed.
    pub signed: bool,
    /// Physical value per count.
    pub factor: f64,
    /// Physical unit ("" for counters and flags).
    pub unit: &'static str,
}

impl SignalDescriptor {
    const fn plain(name: &'static str, start_bit: u8, length: u8) -> Self {
        Self {
            name,
            start_bit,
            length,
            signed: false,
            factor: 1.0,
            unit: "",
        }
    }

    /// The bits of the payload this signal covers.
    pub const fn mask(&self) -> u64 {
        self.low_mask() << self.start_bit
    }

    const fn low_mask(&self) -> u64 {
        if self.length >= 64 {
            u64::MAX
        } else {
            (1u64 << self.length) - 1
        }
    }

    /// The signal's raw unsigned value in `payload`.
    pub const fn get(&self, payload: u64) -> u64 {
        (payload >> self.start_bit) & self.low_mask()
    }

    /// The signal's raw value in `payload`, sign-extended if the signal is signed.
    pub const fn get_signed(&self, payload: u64) -> i64 {
        let raw = self.get(payload);
        if self.signed && self.length < 64 {
            let shift = 64 - self.length as u32;
            ((raw << shift) as i64) >> shift
        } else {
            raw as i64
        }
    }

    /// Writes `value` (truncated to the signal width) into `payload`.
    pub const fn put(&self, payload: &mut u64, value: u64) {
        *payload = (*payload & !self.mask()) | ((value & self.low_mask()) << self.start_bit);
    }
}

/// One message of the catalogue.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MessageDescriptor {
    /// Message name, as in the DBC.
    pub name: &'static str,
    /// 11-bit id.
    pub id: u16,
    /// Data length.
    pub dlc: u8,
    /// Sending node, as in the DBC (`Bridge`, `Encoder`, `ForceSensor`).
    pub transmitter: &'static str,
    /// The signals, in payload order.
    pub signals: &'static [SignalDescriptor],
}

impl MessageDescriptor {
    /// Payload bits within the DLC that no signal covers: reserved, must be zero.
    pub const fn reserved_mask(&self) -> u64 {
        let mut used = 0u64;
        let mut i = 0;
        while i < self.signals.len() {
            used |= self.signals[i].mask();
            i += 1;
        }
        let in_dlc = if self.dlc >= 8 {
            u64::MAX
        } else {
            (1u64 << (8 * self.dlc as u32)) - 1
        };
        in_dlc & !used
    }

    /// The signal named `name`.
    pub fn signal(&self, name: &str) -> Option<&'static SignalDescriptor> {
        self.signals.iter().find(|s| s.name == name)
    }
}

/// Node id of the encoder (TPDO1 `0x181`, EMCY `0x081`, heartbeat `0x701`).
pub const ENCODER_NODE_ID: u8 = 1;
/// Node id of the force sensor (TPDO1 `0x182`, EMCY `0x082`, heartbeat `0x702`).
pub const FORCE_NODE_ID: u8 = 2;

const NMT_COMMAND: SignalDescriptor = SignalDescriptor::plain("Command", 0, 8);
const NMT_NODE: SignalDescriptor = SignalDescriptor::plain("Node", 8, 8);
const SYNC_COUNTER: SignalDescriptor = SignalDescriptor::plain("Counter", 0, 8);
const ENC_POSITION: SignalDescriptor = SignalDescriptor {
    name: "Position",
    start_bit: 0,
    length: 32,
    signed: true,
    factor: super::units::MM_PER_COUNT,
    unit: "mm",
};
const ENC_SENSOR_FAULT: SignalDescriptor = SignalDescriptor::plain("SensorFault", 32, 1);
const ENC_NOT_REFERENCED: SignalDescriptor = SignalDescriptor::plain("NotReferenced", 33, 1);
const FORCE_FORCE: SignalDescriptor = SignalDescriptor {
    name: "Force",
    start_bit: 0,
    length: 32,
    signed: true,
    factor: super::units::N_PER_COUNT,
    unit: "N",
};
const FORCE_SENSOR_FAULT: SignalDescriptor = SignalDescriptor::plain("SensorFault", 32, 1);
const FORCE_OVERLOAD: SignalDescriptor = SignalDescriptor::plain("Overload", 33, 1);
const SAMPLE_SYNC_COUNTER: SignalDescriptor = SignalDescriptor::plain("SyncCounter", 40, 8);
const EMCY_ERROR_CODE: SignalDescriptor = SignalDescriptor::plain("ErrorCode", 0, 16);
const EMCY_ERROR_REGISTER: SignalDescriptor = SignalDescriptor::plain("ErrorRegister", 16, 8);
const EMCY_VENDOR: SignalDescriptor = SignalDescriptor::plain("Vendor", 24, 40);
const HEARTBEAT_STATE: SignalDescriptor = SignalDescriptor::plain("State", 0, 8);

const EMCY_SIGNALS: &[SignalDescriptor] = &[EMCY_ERROR_CODE, EMCY_ERROR_REGISTER, EMCY_VENDOR];
const HEARTBEAT_SIGNALS: &[SignalDescriptor] = &[HEARTBEAT_STATE];

/// `0x000` NMT, from the bridge.
pub const NMT: MessageDescriptor = MessageDescriptor {
    name: "NMT",
    id: 0x000,
    dlc: 2,
    transmitter: "Bridge",
    signals: &[NMT_COMMAND, NMT_NODE],
};
/// `0x080` SYNC with counter, from the bridge.
pub const SYNC: MessageDescriptor = MessageDescriptor {
    name: "SYNC",
    id: 0x080,
    dlc: 1,
    transmitter: "Bridge",
    signals: &[SYNC_COUNTER],
};
/// `0x181` encoder TPDO1.
pub const ENCODER_TPDO: MessageDescriptor = MessageDescriptor {
    name: "Encoder_TPDO1",
    id: 0x180 + ENCODER_NODE_ID as u16,
    dlc: 8,
    transmitter: "Encoder",
    signals: &[
        ENC_POSITION,
        ENC_SENSOR_FAULT,
        ENC_NOT_REFERENCED,
        SAMPLE_SYNC_COUNTER,
    ],
};
/// `0x182` force sensor TPDO1.
pub const FORCE_TPDO: MessageDescriptor = MessageDescriptor {
    name: "Force_TPDO1",
    id: 0x180 + FORCE_NODE_ID as u16,
    dlc: 8,
    transmitter: "ForceSensor",
    signals: &[
        FORCE_FORCE,
        FORCE_SENSOR_FAULT,
        FORCE_OVERLOAD,
        SAMPLE_SYNC_COUNTER,
    ],
};
/// `0x081` encoder EMCY.
pub const ENCODER_EMCY: MessageDescriptor = MessageDescriptor {
    name: "Encoder_EMCY",
    id: 0x080 + ENCODER_NODE_ID as u16,
    dlc: 8,
    transmitter: "Encoder",
    signals: EMCY_SIGNALS,
};
/// `0x082` force sensor EMCY.
pub const FORCE_EMCY: MessageDescriptor = MessageDescriptor {
    name: "Force_EMCY",
    id: 0x080 + FORCE_NODE_ID as u16,
    dlc: 8,
    transmitter: "ForceSensor",
    signals: EMCY_SIGNALS,
};
/// `0x701` encoder heartbeat.
pub const ENCODER_HEARTBEAT: MessageDescriptor = MessageDescriptor {
    name: "Encoder_Heartbeat",
    id: 0x700 + ENCODER_NODE_ID as u16,
    dlc: 1,
    transmitter: "Encoder",
    signals: HEARTBEAT_SIGNALS,
};
/// `0x702` force sensor heartbeat.
pub const FORCE_HEARTBEAT: MessageDescriptor = MessageDescriptor {
    name: "Force_Heartbeat",
    id: 0x700 + FORCE_NODE_ID as u16,
    dlc: 1,
    transmitter: "ForceSensor",
    signals: HEARTBEAT_SIGNALS,
};

/// Every message of the catalogue.
pub const CATALOGUE: [&MessageDescriptor; 8] = [
    &NMT,
    &SYNC,
    &ENCODER_TPDO,
    &FORCE_TPDO,
    &ENCODER_EMCY,
    &FORCE_EMCY,
    &ENCODER_HEARTBEAT,
    &FORCE_HEARTBEAT,
];

/// The catalogue entry for an 11-bit id.
pub fn descriptor(id: u16) -> Option<&'static MessageDescriptor> {
    CATALOGUE.iter().copied().find(|m| m.id == id)
}

/// The two sensor nodes of the catalogue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Node {
    /// Node 1, the linear encoder.
    Encoder,
    /// Node 2, the force sensor.
    ForceSensor,
}

impl Node {
    /// The CANopen node id.
    pub const fn id(self) -> u8 {
        match self {
            Node::Encoder => ENCODER_NODE_ID,
            Node::ForceSensor => FORCE_NODE_ID,
        }
    }
}

/// NMT command byte (CANopen).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NmtCommand {
    /// 0x01: start (operational); the bridge sends `01 00` at connect.
    Start,
    /// 0x02: stop; the bridge sends `02 00` at shutdown.
    Stop,
    /// 0x80: enter pre-operational.
    PreOperational,
    /// 0x81: reset node.
    ResetNode,
    /// 0x82: reset communication.
    ResetCommunication,
}

impl NmtCommand {
    /// All commands, with their byte and DBC value name.
    pub const ALL: [(NmtCommand, u8, &'static str); 5] = [
        (NmtCommand::Start, 0x01, "Start"),
        (NmtCommand::Stop, 0x02, "Stop"),
        (NmtCommand::PreOperational, 0x80, "PreOperational"),
        (NmtCommand::ResetNode, 0x81, "ResetNode"),
        (NmtCommand::ResetCommunication, 0x82, "ResetCommunication"),
    ];

    /// The byte on the bus.
    pub fn byte(self) -> u8 {
        Self::ALL
            .iter()
            .find(|(c, _, _)| *c == self)
            .map_or(0, |e| e.1)
    }

    /// The command for a byte.
    pub fn from_byte(value: u8) -> Result<Self, CatalogueError> {
        Self::ALL
            .iter()
            .find(|(_, b, _)| *b == value)
            .map(|e| e.0)
            .ok_or(CatalogueError::UnknownNmtCommand { value })
    }
}

/// NMT state in a heartbeat (CANopen).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NmtState {
    /// 0x00: boot-up message.
    BootUp,
    /// 0x04: stopped.
    Stopped,
    /// 0x05: operational (sending PDOs).
    Operational,
    /// 0x7F: pre-operational.
    PreOperational,
}

impl NmtState {
    /// All states, with their byte and DBC value name.
    pub const ALL: [(NmtState, u8, &'static str); 4] = [
        (NmtState::BootUp, 0x00, "BootUp"),
        (NmtState::Stopped, 0x04, "Stopped"),
        (NmtState::Operational, 0x05, "Operational"),
        (NmtState::PreOperational, 0x7f, "PreOperational"),
    ];

    /// The byte on the bus.
    pub fn byte(self) -> u8 {
        Self::ALL
            .iter()
            .find(|(s, _, _)| *s == self)
            .map_or(0, |e| e.1)
    }

    /// The state for a byte.
    pub fn from_byte(value: u8) -> Result<Self, CatalogueError> {
        Self::ALL
            .iter()
            .find(|(_, b, _)| *b == value)
            .map(|e| e.0)
            .ok_or(CatalogueError::UnknownNmtState { value })
    }
}

/// A SYNC counter: 1..=240, wrapping from 240 to 1 ([`next`](Self::next)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SyncCounter(u8);

impl SyncCounter {
    /// The first counter value after start.
    pub const FIRST: SyncCounter = SyncCounter(1);
    /// The largest counter value (CANopen's synchronous counter overflow value here).
    pub const MAX: u8 = 240;

    /// A counter, if `value` is in 1..=240.
    pub const fn new(value: u8) -> Option<Self> {
        if value >= 1 && value <= Self::MAX {
            Some(SyncCounter(value))
        } else {
            None
        }
    }

    /// The value, 1..=240.
    pub const fn get(self) -> u8 {
        self.0
    }

    /// The counter of the next SYNC: 240 wraps to 1.
    #[must_use]
    pub const fn next(self) -> Self {
        if self.0 >= Self::MAX {
            SyncCounter(1)
        } else {
            SyncCounter(self.0 + 1)
        }
    }
}

bitflags! {
    /// Status byte of the encoder TPDO.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
    pub struct EncoderStatus: u8 {
        /// Bit 0: the sensor reports a fault; the position is not valid.
        const SENSOR_FAULT = 1 << 0;
        /// Bit 1: the position is not referenced.
        const NOT_REFERENCED = 1 << 1;
    }
}

bitflags! {
    /// Status byte of the force TPDO.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
    pub struct ForceStatus: u8 {
        /// Bit 0: the sensor reports a fault; the force is not valid.
        const SENSOR_FAULT = 1 << 0;
        /// Bit 1: the force is beyond the sensor's range.
        const OVERLOAD = 1 << 1;
    }
}

/// `0x000` NMT command from the bridge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Nmt {
    /// What to do.
    pub command: NmtCommand,
    /// Target node, 0 = all nodes.
    pub node: u8,
}

/// `0x080` SYNC from the bridge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Sync {
    /// The counter (DLC 1), or `None` for a SYNC without counter (DLC 0).
    pub counter: Option<SyncCounter>,
}

/// `0x181` encoder sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct EncoderSample {
    /// Position in counts of 0.1 µm.
    pub counts: i32,
    /// Status flags.
    pub status: EncoderStatus,
    /// The SYNC counter this sample answers (`None`: the SYNC had none).
    pub sync_counter: Option<SyncCounter>,
}

impl EncoderSample {
    /// The position in mm.
    pub fn position_mm(&self) -> f64 {
        counts_to_mm(self.counts)
    }

    /// A sample from a position in mm (rounded to the nearest count).
    pub fn from_mm(
        position_mm: f64,
        status: EncoderStatus,
        sync_counter: Option<SyncCounter>,
    ) -> Result<Self, CatalogueError> {
        Ok(Self {
            counts: mm_to_counts(position_mm)?,
            status,
            sync_counter,
        })
    }
}

/// `0x182` force sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ForceSample {
    /// Force in µN, compression positive.
    pub micronewtons: i32,
    /// Status flags.
    pub status: ForceStatus,
    /// The SYNC counter this sample answers (`None`: the SYNC had none).
    pub sync_counter: Option<SyncCounter>,
}

impl ForceSample {
    /// The force in N, compression positive.
    pub fn force_n(&self) -> f64 {
        micronewtons_to_n(self.micronewtons)
    }

    /// A sample from a force in N (rounded to the nearest µN).
    pub fn from_n(
        force_n: f64,
        status: ForceStatus,
        sync_counter: Option<SyncCounter>,
    ) -> Result<Self, CatalogueError> {
        Ok(Self {
            micronewtons: n_to_micronewtons(force_n)?,
            status,
            sync_counter,
        })
    }
}

/// `0x700 + node` heartbeat.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Heartbeat {
    /// The sending node.
    pub node: Node,
    /// Its NMT state.
    pub state: NmtState,
}

/// `0x080 + node` emergency message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Emcy {
    /// The sending node.
    pub node: Node,
    /// CANopen emergency error code (0 = error reset).
    pub error_code: u16,
    /// CANopen error register (object 0x1001).
    pub error_register: u8,
    /// Manufacturer-specific bytes.
    pub vendor: [u8; 5],
}

/// Any message of the catalogue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Message {
    /// `0x000`.
    Nmt(Nmt),
    /// `0x080`.
    Sync(Sync),
    /// `0x181`.
    EncoderSample(EncoderSample),
    /// `0x182`.
    ForceSample(ForceSample),
    /// `0x701`, `0x702`.
    Heartbeat(Heartbeat),
    /// `0x081`, `0x082`.
    Emcy(Emcy),
}

impl Message {
    /// The catalogue entry this message is sent as.
    pub fn descriptor(&self) -> &'static MessageDescriptor {
        match self {
            Message::Nmt(_) => &NMT,
            Message::Sync(_) => &SYNC,
            Message::EncoderSample(_) => &ENCODER_TPDO,
            Message::ForceSample(_) => &FORCE_TPDO,
            Message::Heartbeat(h) => match h.node {
                Node::Encoder => &ENCODER_HEARTBEAT,
                Node::ForceSensor => &FORCE_HEARTBEAT,
            },
            Message::Emcy(e) => match e.node {
                Node::Encoder => &ENCODER_EMCY,
                Node::ForceSensor => &FORCE_EMCY,
            },
        }
    }

    /// Decodes a frame; see [`from_frame`].
    pub fn from_frame<F: Frame>(frame: &F) -> Result<Self, CatalogueError> {
        from_frame(frame)
    }

    /// Encodes into any frame type; see [`to_frame`].
    pub fn to_frame<F: Frame>(&self) -> Result<F, CatalogueError> {
        to_frame(self)
    }
}

fn sample_counter(id: u16, payload: u64) -> Result<Option<SyncCounter>, CatalogueError> {
    let value = SAMPLE_SYNC_COUNTER.get(payload) as u8;
    match value {
        0 => Ok(None),
        v => SyncCounter::new(v)
            .map(Some)
            .ok_or(CatalogueError::SyncCounterOutOfRange { id, value }),
    }
}

/// Decodes a frame of the catalogue, from any [`embedded_can::Frame`] (this crate's
/// [`CanFrame`](super::CanFrame), `socketcan::CanFrame`, …). No allocation.
///
/// Refused: extended ids, remote frames, ids outside the catalogue, a data length other than
/// the message's (SYNC also takes 0), reserved bits set, unknown NMT command or state bytes,
/// SYNC counters outside 1..=240 (an echo of 0 in a sample means "none").
pub fn from_frame<F: Frame>(frame: &F) -> Result<Message, CatalogueError> {
    let id = match frame.id() {
        Id::Standard(id) => id.as_raw(),
        Id::Extended(id) => return Err(CatalogueError::ExtendedId { id: id.as_raw() }),
    };
    if frame.is_remote_frame() {
        return Err(CatalogueError::RemoteFrame { id });
    }
    let desc = descriptor(id).ok_or(CatalogueError::UnknownId { id })?;
    let data = frame.data();
    if data.len() != usize::from(desc.dlc) && !(id == SYNC.id && data.is_empty()) {
        return Err(CatalogueError::WrongDlc {
            id,
            expected: desc.dlc,
            got: data.len(),
        });
    }
    let mut bytes = [0u8; 8];
    bytes[..data.len()].copy_from_slice(data);
    let p = u64::from_le_bytes(bytes);
    let reserved = p & desc.reserved_mask();
    if reserved != 0 {
        return Err(CatalogueError::ReservedNotZero { id, bits: reserved });
    }
    let node = |node_id: u8| {
        if node_id == ENCODER_NODE_ID {
            Node::Encoder
        } else {
            Node::ForceSensor
        }
    };
    Ok(match id {
        _ if id == NMT.id => {
            let node = NMT_NODE.get(p) as u8;
            if node > 127 {
                return Err(CatalogueError::InvalidNode { node });
            }
            Message::Nmt(Nmt {
                command: NmtCommand::from_byte(NMT_COMMAND.get(p) as u8)?,
                node,
            })
        }
        _ if id == SYNC.id => Message::Sync(Sync {
            counter: if data.is_empty() {
                None
            } else {
                let value = SYNC_COUNTER.get(p) as u8;
                Some(
                    SyncCounter::new(value)
                        .ok_or(CatalogueError::SyncCounterOutOfRange { id, value })?,
                )
            },
        }),
        _ if id == ENCODER_TPDO.id => {
            let mut status = EncoderStatus::empty();
            status.set(EncoderStatus::SENSOR_FAULT, ENC_SENSOR_FAULT.get(p) != 0);
            status.set(
                EncoderStatus::NOT_REFERENCED,
                ENC_NOT_REFERENCED.get(p) != 0,
            );
            Message::EncoderSample(EncoderSample {
                counts: ENC_POSITION.get_signed(p) as i32,
                status,
                sync_counter: sample_counter(id, p)?,
            })
        }
        _ if id == FORCE_TPDO.id => {
            let mut status = ForceStatus::empty();
            status.set(ForceStatus::SENSOR_FAULT, FORCE_SENSOR_FAULT.get(p) != 0);
            status.set(ForceStatus::OVERLOAD, FORCE_OVERLOAD.get(p) != 0);
            Message::ForceSample(ForceSample {
                micronewtons: FORCE_FORCE.get_signed(p) as i32,
                status,
                sync_counter: sample_counter(id, p)?,
            })
        }
        _ if id == ENCODER_EMCY.id || id == FORCE_EMCY.id => {
            let vendor = EMCY_VENDOR.get(p).to_le_bytes();
            Message::Emcy(Emcy {
                node: node((id - 0x080) as u8),
                error_code: EMCY_ERROR_CODE.get(p) as u16,
                error_register: EMCY_ERROR_REGISTER.get(p) as u8,
                vendor: [vendor[0], vendor[1], vendor[2], vendor[3], vendor[4]],
            })
        }
        _ if id == ENCODER_HEARTBEAT.id || id == FORCE_HEARTBEAT.id => {
            Message::Heartbeat(Heartbeat {
                node: node((id - 0x700) as u8),
                state: NmtState::from_byte(HEARTBEAT_STATE.get(p) as u8)?,
            })
        }
        _ => return Err(CatalogueError::UnknownId { id }),
    })
}

/// Encodes a message into any [`embedded_can::Frame`] type. No allocation.
///
/// Fails only for an NMT node id above 127, or if the frame type refuses the frame.
pub fn to_frame<F: Frame>(message: &Message) -> Result<F, CatalogueError> {
    let desc = message.descriptor();
    let mut p = 0u64;
    let mut dlc = usize::from(desc.dlc);
    match message {
        Message::Nmt(m) => {
            if m.node > 127 {
                return Err(CatalogueError::InvalidNode { node: m.node });
            }
            NMT_COMMAND.put(&mut p, u64::from(m.command.byte()));
            NMT_NODE.put(&mut p, u64::from(m.node));
        }
        Message::Sync(m) => match m.counter {
            Some(c) => SYNC_COUNTER.put(&mut p, u64::from(c.get())),
            None => dlc = 0,
        },
        Message::EncoderSample(m) => {
            ENC_POSITION.put(&mut p, u64::from(m.counts as u32));
            ENC_SENSOR_FAULT.put(
                &mut p,
                m.status.contains(EncoderStatus::SENSOR_FAULT).into(),
            );
            ENC_NOT_REFERENCED.put(
                &mut p,
                m.status.contains(EncoderStatus::NOT_REFERENCED).into(),
            );
            SAMPLE_SYNC_COUNTER.put(
                &mut p,
                u64::from(m.sync_counter.map_or(0, SyncCounter::get)),
            );
        }
        Message::ForceSample(m) => {
            FORCE_FORCE.put(&mut p, u64::from(m.micronewtons as u32));
            FORCE_SENSOR_FAULT.put(&mut p, m.status.contains(ForceStatus::SENSOR_FAULT).into());
            FORCE_OVERLOAD.put(&mut p, m.status.contains(ForceStatus::OVERLOAD).into());
            SAMPLE_SYNC_COUNTER.put(
                &mut p,
                u64::from(m.sync_counter.map_or(0, SyncCounter::get)),
            );
        }
        Message::Heartbeat(m) => HEARTBEAT_STATE.put(&mut p, u64::from(m.state.byte())),
        Message::Emcy(m) => {
            EMCY_ERROR_CODE.put(&mut p, u64::from(m.error_code));
            EMCY_ERROR_REGISTER.put(&mut p, u64::from(m.error_register));
            let mut vendor = [0u8; 8];
            vendor[..5].copy_from_slice(&m.vendor);
            EMCY_VENDOR.put(&mut p, u64::from_le_bytes(vendor));
        }
    }
    let bytes = p.to_le_bytes();
    let id = StandardId::new(desc.id).ok_or(CatalogueError::UnknownId { id: desc.id })?;
    F::new(id, &bytes[..dlc]).ok_or(CatalogueError::FrameRejected {
        id: desc.id,
        len: dlc,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::CanFrame;

    fn frame(id: u16, data: &[u8]) -> CanFrame {
        CanFrame::standard(id, data).unwrap()
    }

    #[test]
    fn decodes_the_reference_example() {
        // can-slcan.md: `181#C8000000000A0000` (200 counts = 0.02 mm, status 0, counter 10).
        let m = from_frame(&frame(0x181, &[0xc8, 0, 0, 0, 0, 0x0a, 0, 0])).unwrap();
        let Message::EncoderSample(s) = m else {
            panic!("{m:?}")
        };
        assert_eq!(s.counts, 200);
        assert_eq!(s.position_mm(), 0.02);
        assert_eq!(s.status, EncoderStatus::empty());
        assert_eq!(s.sync_counter, SyncCounter::new(10));
    }

    #[test]
    fn negative_values_status_and_nodes() {
        let f = frame(0x182, &[0x30, 0xf8, 0xff, 0xff, 0x03, 0xf0, 0, 0]);
        let Message::ForceSample(s) = from_frame(&f).unwrap() else {
            panic!()
        };
        assert_eq!(s.micronewtons, -2000);
        assert_eq!(s.status, ForceStatus::SENSOR_FAULT | ForceStatus::OVERLOAD);
        assert_eq!(s.sync_counter, SyncCounter::new(240));
        assert_eq!(
            from_frame(&frame(0x702, &[0x05])),
            Ok(Message::Heartbeat(Heartbeat {
                node: Node::ForceSensor,
                state: NmtState::Operational
            }))
        );
        assert_eq!(
            from_frame(&frame(0x000, &[0x01, 0x00])),
            Ok(Message::Nmt(Nmt {
                command: NmtCommand::Start,
                node: 0
            }))
        );
    }

    #[test]
    fn sync_counter_wraps_and_dlc0_is_accepted() {
        assert_eq!(SyncCounter::new(240).unwrap().next(), SyncCounter::FIRST);
        assert_eq!(SyncCounter::FIRST.next().get(), 2);
        assert_eq!(SyncCounter::new(0), None);
        assert_eq!(
            from_frame(&frame(0x080, &[])),
            Ok(Message::Sync(Sync { counter: None }))
        );
        let f: CanFrame = to_frame(&Message::Sync(Sync { counter: None })).unwrap();
        assert_eq!(f.dlc(), 0);
        assert_eq!(
            from_frame(&frame(0x080, &[241])),
            Err(CatalogueError::SyncCounterOutOfRange {
                id: 0x80,
                value: 241
            })
        );
    }

    #[test]
    fn refusals_are_named() {
        use embedded_can::ExtendedId;
        let ext = CanFrame::new(ExtendedId::new(0x181).unwrap(), &[0; 8]).unwrap();
        assert_eq!(
            from_frame(&ext),
            Err(CatalogueError::ExtendedId { id: 0x181 })
        );
        let rtr = CanFrame::new_remote(StandardId::new(0x181).unwrap(), 8).unwrap();
        assert_eq!(
            from_frame(&rtr),
            Err(CatalogueError::RemoteFrame { id: 0x181 })
        );
        assert_eq!(
            from_frame(&frame(0x183, &[0; 8])),
            Err(CatalogueError::UnknownId { id: 0x183 })
        );
        assert_eq!(
            from_frame(&frame(0x181, &[0; 7])),
            Err(CatalogueError::WrongDlc {
                id: 0x181,
                expected: 8,
                got: 7
            })
        );
        assert_eq!(
            from_frame(&frame(0x181, &[0, 0, 0, 0, 0x04, 1, 0, 0])),
            Err(CatalogueError::ReservedNotZero {
                id: 0x181,
                bits: 0x04_0000_0000
            })
        );
        assert_eq!(
            from_frame(&frame(0x181, &[0, 0, 0, 0, 0, 1, 0, 0x80])),
            Err(CatalogueError::ReservedNotZero {
                id: 0x181,
                bits: 0x8000_0000_0000_0000
            })
        );
        assert_eq!(
            from_frame(&frame(0x000, &[0x03, 0])),
            Err(CatalogueError::UnknownNmtCommand { value: 3 })
        );
        assert_eq!(
            from_frame(&frame(0x701, &[0x06])),
            Err(CatalogueError::UnknownNmtState { value: 6 })
        );
        assert_eq!(
            to_frame::<CanFrame>(&Message::Nmt(Nmt {
                command: NmtCommand::Stop,
                node: 200
            })),
            Err(CatalogueError::InvalidNode { node: 200 })
        );
    }

    #[test]
    fn reserved_masks() {
        assert_eq!(ENCODER_TPDO.reserved_mask(), 0xffff_00fc_0000_0000);
        assert_eq!(NMT.reserved_mask(), 0);
        assert_eq!(SYNC.reserved_mask(), 0);
        assert_eq!(ENCODER_EMCY.reserved_mask(), 0);
        assert_eq!(ENCODER_HEARTBEAT.reserved_mask(), 0);
    }

    #[test]
    fn emcy_round_trip() {
        let m = Message::Emcy(Emcy {
            node: Node::Encoder,
            error_code: 0x5000,
            error_register: 0x01,
            vendor: [1, 2, 3, 4, 5],
        });
        let f: CanFrame = to_frame(&m).unwrap();
        assert_eq!(f.raw_id(), 0x081);
        assert_eq!(f.data(), &[0x00, 0x50, 0x01, 1, 2, 3, 4, 5]);
        assert_eq!(from_frame(&f), Ok(m));
    }
}
