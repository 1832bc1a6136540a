//! PDOs by a mapping: the mapping entries of CiA 301 (`0x1A00` sub n = `index << 16 | sub << 8 |
//! bits`), packing a PDO from the mapped objects' values (what a node does on SYNC), and
//! decoding a received PDO by a layout — COB-ID, byte offset, type, scale and offset to a
//! physical value, optional status and SYNC-counter bytes (what a host that knows the mapping
//! does). No allocation.
//!
//! Mappings here are byte-aligned (granularity 8, as the EDS files of the mock say): every
//! entry is 8, 16 or 32 bits and starts where the previous one ended. All values are
//! little-endian, as on every CANopen bus.

use core::fmt;

use embedded_can::{Frame, Id};

use super::catalogue::SyncCounter;
use super::object::ObjectAddress;

/// Most payload bits of a classic PDO.
pub const PDO_MAX_BITS: u32 = 64;

/// One mapping entry: `index << 16 | sub << 8 | bit length`. Prints as `0x6004:00/32`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct MappingEntry(pub u32);

impl MappingEntry {
    /// The entry for `object`, `bits` long.
    pub const fn new(object: ObjectAddress, bits: u8) -> MappingEntry {
        MappingEntry(((object.index as u32) << 16) | ((object.sub as u32) << 8) | bits as u32)
    }

    /// The mapped object.
    pub const fn object(self) -> ObjectAddress {
        ObjectAddress::new((self.0 >> 16) as u16, (self.0 >> 8) as u8)
    }

    /// Its length in bits.
    pub const fn bits(self) -> u8 {
        self.0 as u8
    }
}

impl fmt::Display for MappingEntry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.object(), self.bits())
    }
}

/// A PDO could not be packed or decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PdoError {
    /// A mapping entry that is not 8, 16 or 32 bits.
    #[error("mapping entry {entry}: {bits} bits; this mapping takes 8, 16 or 32")]
    UnalignedEntry {
        entry: MappingEntry,
        /// Its bits.
        bits: u8,
    },
    /// The entries add up to more than 64 bits.
    #[error("the mapping needs {bits} bits; a PDO carries at most 64")]
    TooLong {
        /// The bits needed.
        bits: u32,
    },
    /// A mapped object has no value to pack.
    #[error("mapping entry {entry}: the object is not there")]
    Missing { entry: MappingEntry },
    /// The frame is shorter than the layout needs.
    #[error("PDO 0x{cob_id:03X}: {len} data bytes, the layout needs {needed}")]
    Short {
        /// Its COB-ID.
        cob_id: u16,
        /// Its length.
        len: usize,
        /// The bytes the layout reads.
        needed: usize,
    },
    /// The frame's length is not the layout's.
    #[error("PDO 0x{cob_id:03X}: {len} data bytes, the layout says {expected}")]
    WrongLength {
        /// Its COB-ID.
        cob_id: u16,
        /// Its length.
        len: usize,
        /// What the layout says.
        expected: u8,
    },
    /// The echoed SYNC counter is outside 1..=240 (0 means none).
    #[error("PDO 0x{cob_id:03X}: SYNC counter echo {value} outside 1..=240")]
    BadSyncCounter {
        /// Its COB-ID.
        cob_id: u16,
        /// The byte.
        value: u8,
    },
    /// A remote frame on the PDO's COB-ID.
    #[error("PDO 0x{cob_id:03X}: a remote frame")]
    Remote {
        /// Its COB-ID.
        cob_id: u16,
    },
}

/// Packs the values of the mapped objects into a PDO payload: `value(object)` gives the
/// object's value as its little-endian bytes' integer (the low `bits` of it are sent).
/// Returns the 8-byte buffer and the length used.
pub fn pack(
    entries: &[MappingEntry],
    mut value: impl FnMut(ObjectAddress) -> Option<u64>,
) -> Result<([u8; 8], usize), PdoError> {
    let mut out = [0u8; 8];
    let mut bits = 0u32;
    for &entry in entries {
        let b = entry.bits();
        if !matches!(b, 8 | 16 | 32) {
            return Err(PdoError::UnalignedEntry { entry, bits: b });
        }
        if bits + u32::from(b) > PDO_MAX_BITS {
            return Err(PdoError::TooLong {
                bits: bits + u32::from(b),
            });
        }
        let v = value(entry.object()).ok_or(PdoError::Missing { entry })?;
        let start = (bits / 8) as usize;
        let len = usize::from(b / 8);
        out[start..start + len].copy_from_slice(&v.to_le_bytes()[..len]);
        bits += u32::from(b);
    }
    Ok((out, (bits / 8) as usize))
}

/// The total length of a mapping, bits.
pub fn mapping_bits(entries: &[MappingEntry]) -> u32 {
    entries.iter().map(|e| u32::from(e.bits())).sum()
}

/// The integer type of a value in a PDO.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SignalType {
    /// UNSIGNED8.
    U8,
    /// INTEGER8.
    I8,
    /// UNSIGNED16.
    U16,
    /// INTEGER16.
    I16,
    /// UNSIGNED32.
    U32,
    /// INTEGER32.
    I32,
}

impl SignalType {
    /// Every type with its name in profiles.
    pub const ALL: [(SignalType, &'static str); 6] = [
        (SignalType::U8, "u8"),
        (SignalType::I8, "i8"),
        (SignalType::U16, "u16"),
        (SignalType::I16, "i16"),
        (SignalType::U32, "u32"),
        (SignalType::I32, "i32"),
    ];

    /// The type named `name` (`u8`, `i8`, `u16`, `i16`, `u32`, `i32`).
    pub fn from_name(name: &str) -> Option<SignalType> {
        Self::ALL.iter().find(|(_, n)| *n == name).map(|(t, _)| *t)
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(t, _)| *t == self)
            .map_or("?", |(_, n)| n)
    }

    /// Bytes on the wire.
    pub const fn bytes(self) -> usize {
        match self {
            SignalType::U8 | SignalType::I8 => 1,
            SignalType::U16 | SignalType::I16 => 2,
            SignalType::U32 | SignalType::I32 => 4,
        }
    }

    /// Bits, as in a mapping entry.
    pub const fn bits(self) -> u8 {
        (self.bytes() * 8) as u8
    }

    /// The value of `bytes` (exactly [`bytes`](Self::bytes) long), sign-extended if signed.
    pub fn read(self, bytes: &[u8]) -> i64 {
        let mut b = [0u8; 4];
        b[..bytes.len()].copy_from_slice(bytes);
        let u = u32::from_le_bytes(b);
        match self {
            SignalType::U8 | SignalType::U16 | SignalType::U32 => i64::from(u),
            SignalType::I8 => i64::from(u as u8 as i8),
            SignalType::I16 => i64::from(u as u16 as i16),
            SignalType::I32 => i64::from(u as i32),
        }
    }

    /// The range of raw values.
    pub const fn range(self) -> (i64, i64) {
        match self {
            SignalType::U8 => (0, u8::MAX as i64),
            SignalType::I8 => (i8::MIN as i64, i8::MAX as i64),
            SignalType::U16 => (0, u16::MAX as i64),
            SignalType::I16 => (i16::MIN as i64, i16::MAX as i64),
            SignalType::U32 => (0, u32::MAX as i64),
            SignalType::I32 => (i32::MIN as i64, i32::MAX as i64),
        }
    }
}

impl fmt::Display for SignalType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A value in a PDO: where it is, its type, and `physical = raw · scale + offset`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdoSignal {
    /// First byte.
    pub byte_offset: u8,
    /// Its type.
    pub kind: SignalType,
    /// Physical units per count.
    pub scale: f64,
    /// Physical value at raw 0.
    pub offset: f64,
}

impl PdoSignal {
    /// The byte after the value.
    pub fn end(&self) -> usize {
        usize::from(self.byte_offset) + self.kind.bytes()
    }

    /// The physical value of a raw one: `raw · scale + offset`. A scale that is the
    /// reciprocal of a whole number (0.0001 = 1/10000, 1e-6) divides by that number instead,
    /// so that decimal steps convert exactly as the catalogue's units do (`units.rs`: division
    /// by a power of ten, correct to the last bit; `raw · 0.0001` is not).
    pub fn physical(&self, raw: i64) -> f64 {
        let divisor = (1.0 / self.scale).round();
        let value = if divisor.abs() >= 2.0 && divisor.abs() < 1e15 && 1.0 / divisor == self.scale {
            raw as f64 / divisor
        } else {
            raw as f64 * self.scale
        };
        value + self.offset
    }
}

/// How a host reads one PDO.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdoLayout {
    /// Its COB-ID (11 bits).
    pub cob_id: u16,
    /// The exact data length, if the layout fixes it (a frame of another length is refused).
    pub dlc: Option<u8>,
    pub value: PdoSignal,
    /// A status byte, if the PDO has one.
    pub status_byte: Option<u8>,
    /// A byte echoing the SYNC counter (1..=240, 0 = none), if the PDO has one.
    pub sync_counter_byte: Option<u8>,
}

/// A decoded PDO.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecodedPdo {
    /// The raw value.
    pub raw: i64,
    /// `raw · scale + offset`.
    pub value: f64,
    /// The status byte (0 when the layout has none).
    pub status: u8,
    /// The SYNC counter echoed (None when the layout has none, or the echo is 0).
    pub sync_counter: Option<SyncCounter>,
}

impl PdoLayout {
    /// The bytes a frame must have at least.
    pub fn needed(&self) -> usize {
        let mut n = self.value.end();
        for b in [self.status_byte, self.sync_counter_byte]
            .into_iter()
            .flatten()
        {
            n = n.max(usize::from(b) + 1);
        }
        n
    }

    /// Decodes `frame` if it is this PDO (`Ok(None)` for another id or an extended one).
    pub fn decode<F: Frame>(&self, frame: &F) -> Result<Option<DecodedPdo>, PdoError> {
        match frame.id() {
            Id::Standard(id) if id.as_raw() == self.cob_id => {}
            _ => return Ok(None),
        }
        if frame.is_remote_frame() {
            return Err(PdoError::Remote {
                cob_id: self.cob_id,
            });
        }
        self.decode_data(frame.data()).map(Some)
    }

    /// Decodes the data of a frame on this PDO's COB-ID.
    pub fn decode_data(&self, data: &[u8]) -> Result<DecodedPdo, PdoError> {
        let cob_id = self.cob_id;
        if let Some(expected) = self.dlc
            && data.len() != usize::from(expected)
        {
            return Err(PdoError::WrongLength {
                cob_id,
                len: data.len(),
                expected,
            });
        }
        let needed = self.needed();
        if data.len() < needed {
            return Err(PdoError::Short {
                cob_id,
                len: data.len(),
                needed,
            });
        }
        let start = usize::from(self.value.byte_offset);
        let raw = self.value.kind.read(&data[start..self.value.end()]);
        let status = self.status_byte.map_or(0, |b| data[usize::from(b)]);
        let sync_counter = match self.sync_counter_byte.map(|b| data[usize::from(b)]) {
            None | Some(0) => None,
            Some(value) => {
                Some(SyncCounter::new(value).ok_or(PdoError::BadSyncCounter { cob_id, value })?)
            }
        };
        Ok(DecodedPdo {
            raw,
            value: self.value.physical(raw),
            status,
            sync_counter,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::CanFrame;

    #[test]
    fn mapping_entries_pack_a_pdo_as_a_node_does() {
        let position = MappingEntry::new(ObjectAddress::new(0x6004, 0), 32);
        assert_eq!(position.0, 0x6004_0020);
        assert_eq!(position.to_string(), "0x6004:00/32");
        let analog = MappingEntry(0x6401_0110);
        assert_eq!(analog.object(), ObjectAddress::new(0x6401, 1));
        let (bytes, len) = pack(&[position, analog], |o| match o.index {
            0x6004 => Some((-2_i32) as u32 as u64),
            0x6401 => Some(0x1234),
            _ => None,
        })
        .unwrap();
        assert_eq!(len, 6);
        assert_eq!(&bytes[..6], &[0xfe, 0xff, 0xff, 0xff, 0x34, 0x12]);
        assert_eq!(mapping_bits(&[position, analog]), 48);
        assert_eq!(
            pack(&[MappingEntry(0x6004_0018)], |_| Some(0)),
            Err(PdoError::UnalignedEntry {
                entry: MappingEntry(0x6004_0018),
                bits: 24
            })
        );
        assert_eq!(
            pack(&[position, position, analog], |_| Some(0)),
            Err(PdoError::TooLong { bits: 80 })
        );
        assert_eq!(
            pack(&[analog], |_| None),
            Err(PdoError::Missing { entry: analog })
        );
    }

    #[test]
    fn a_layout_decodes_a_cia_pdo_and_the_catalogue_tpdo() {
        // A CiA 401 analog input, i16 at byte 0: 0.5 V … 4.5 V ↦ 0 … 1.5 N on a ±10 V input.
        let force = PdoLayout {
            cob_id: 0x182,
            dlc: Some(2),
            value: PdoSignal {
                byte_offset: 0,
                kind: SignalType::I16,
                scale: 3.75 / 32767.0,
                offset: -0.1875,
            },
            status_byte: None,
            sync_counter_byte: None,
        };
        let f = CanFrame::standard(0x182, &1638i16.to_le_bytes()).unwrap();
        let d = force.decode(&f).unwrap().unwrap();
        assert_eq!(d.raw, 1638);
        assert!(d.value.abs() < 2e-4, "{}", d.value);
        assert_eq!((d.status, d.sync_counter), (0, None));
        let neg = CanFrame::standard(0x182, &(-1i16).to_le_bytes()).unwrap();
        assert_eq!(force.decode(&neg).unwrap().unwrap().raw, -1);
        assert_eq!(
            force.decode(&CanFrame::standard(0x181, &[0; 2]).unwrap()),
            Ok(None)
        );
        assert_eq!(
            force.decode(&CanFrame::standard(0x182, &[0; 3]).unwrap()),
            Err(PdoError::WrongLength {
                cob_id: 0x182,
                len: 3,
                expected: 2
            })
        );
        // The catalogue's encoder TPDO (can-slcan.md): i32 at 0, status at 4, counter at 5.
        let encoder = PdoLayout {
            cob_id: 0x181,
            dlc: Some(8),
            value: PdoSignal {
                byte_offset: 0,
                kind: SignalType::I32,
                scale: 1e-4,
                offset: 0.0,
            },
            status_byte: Some(4),
            sync_counter_byte: Some(5),
        };
        let f = CanFrame::standard(0x181, &[0xc8, 0, 0, 0, 1, 0x0a, 0, 0]).unwrap();
        let d = encoder.decode(&f).unwrap().unwrap();
        assert_eq!(
            (d.raw, d.status, d.sync_counter),
            (200, 1, SyncCounter::new(10))
        );
        assert_eq!(d.value, 200.0 * 1e-4);
        let bad = CanFrame::standard(0x181, &[0, 0, 0, 0, 0, 241, 0, 0]).unwrap();
        assert_eq!(
            encoder.decode(&bad),
            Err(PdoError::BadSyncCounter {
                cob_id: 0x181,
                value: 241
            })
        );
        let loose = PdoLayout {
            dlc: None,
            ..encoder
        };
        assert_eq!(
            loose.decode(&CanFrame::standard(0x181, &[0; 5]).unwrap()),
            Err(PdoError::Short {
                cob_id: 0x181,
                len: 5,
                needed: 6
            })
        );
    }

    #[test]
    fn signal_types_read_and_name() {
        assert_eq!(SignalType::I8.read(&[0xff]), -1);
        assert_eq!(SignalType::U8.read(&[0xff]), 255);
        assert_eq!(SignalType::U32.read(&[0xff; 4]), 4_294_967_295);
        assert_eq!(SignalType::I32.read(&[0, 0, 0, 0x80]), i64::from(i32::MIN));
        for (t, n) in SignalType::ALL {
            assert_eq!(SignalType::from_name(n), Some(t));
            assert_eq!(t.bits() as usize, t.bytes() * 8);
        }
        assert_eq!(SignalType::from_name("f32"), None);
    }
}
