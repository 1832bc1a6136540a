//! A plain classic CAN frame value, what the slcan codec and the candump parser produce.

use embedded_can::{ExtendedId, Frame, Id, StandardId};

/// A classic CAN frame (0..=8 data bytes, or a remote frame with a DLC), `Copy`, no heap.
///
/// Invariants kept by every constructor: `dlc <= 8`; data bytes beyond `dlc` and all data of a
/// remote frame are zero, so the derived equality compares what is on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFrame {
    id: Id,
    dlc: u8,
    data: [u8; 8],
    remote: bool,
}

impl CanFrame {
    /// A data frame with an 11-bit id; `None` if `id > 0x7FF` or more than 8 bytes.
    pub fn standard(id: u16, data: &[u8]) -> Option<Self> {
        Self::new(StandardId::new(id)?, data)
    }

    /// A data frame with a 29-bit id; `None` if `id > 0x1FFFFFFF` or more than 8 bytes.
    pub fn extended(id: u32, data: &[u8]) -> Option<Self> {
        Self::new(ExtendedId::new(id)?, data)
    }

    /// The id as a raw number (11 or 29 bits).
    pub fn raw_id(&self) -> u32 {
        raw_id(self.id)
    }

    /// The 8 data bytes, zero beyond the DLC.
    pub fn data_array(&self) -> &[u8; 8] {
        &self.data
    }
}

impl Frame for CanFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        if data.len() > 8 {
            return None;
        }
        let mut bytes = [0; 8];
        bytes[..data.len()].copy_from_slice(data);
        Some(Self {
            id: id.into(),
            dlc: data.len() as u8,
            data: bytes,
            remote: false,
        })
    }

    fn new_remote(id: impl Into<Id>, dlc: usize) -> Option<Self> {
        if dlc > 8 {
            return None;
        }
        Some(Self {
            id: id.into(),
            dlc: dlc as u8,
            data: [0; 8],
            remote: true,
        })
    }

    fn is_extended(&self) -> bool {
        matches!(self.id, Id::Extended(_))
    }

    fn is_remote_frame(&self) -> bool {
        self.remote
    }

    fn id(&self) -> Id {
        self.id
    }

    fn dlc(&self) -> usize {
        usize::from(self.dlc)
    }

    fn data(&self) -> &[u8] {
        if self.remote {
            &[]
        } else {
            &self.data[..usize::from(self.dlc)]
        }
    }
}

/// The raw number of an id (11 or 29 bits).
pub fn raw_id(id: Id) -> u32 {
    match id {
        Id::Standard(id) => u32::from(id.as_raw()),
        Id::Extended(id) => id.as_raw(),
    }
}

/// An id from its raw number; `None` if it does not fit the chosen width.
pub fn id_from_raw(raw: u32, extended: bool) -> Option<Id> {
    if extended {
        ExtendedId::new(raw).map(Id::Extended)
    } else {
        u16::try_from(raw)
            .ok()
            .and_then(StandardId::new)
            .map(Id::Standard)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames() {
        let f = CanFrame::standard(0x181, &[1, 2, 3]).unwrap();
        assert_eq!(f.dlc(), 3);
        assert_eq!(f.data(), &[1, 2, 3]);
        assert_eq!(f.raw_id(), 0x181);
        assert!(!f.is_extended());
        assert!(CanFrame::standard(0x800, &[]).is_none());
        assert!(CanFrame::standard(0x1, &[0; 9]).is_none());
        let r = CanFrame::new_remote(ExtendedId::MAX, 5).unwrap();
        assert!(r.is_remote_frame() && r.is_extended());
        assert_eq!((r.dlc(), r.data()), (5, &[][..]));
        assert!(CanFrame::new_remote(ExtendedId::MAX, 9).is_none());
        assert_eq!(id_from_raw(0x7ff, false).map(raw_id), Some(0x7ff));
        assert_eq!(id_from_raw(0x800, false), None);
        assert_eq!(id_from_raw(0x2000_0000, true), None);
    }
}
