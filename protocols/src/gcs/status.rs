//! What the single-byte queries answer: the `#4` status register, the `#5` motion mask and the
//! `#7` ready byte.

use bitflags::bitflags;

bitflags! {
    /// The `#4` status register (`0x9000` = servo on + on target). Bit meanings are from a
    /// sibling GCS box; a C-867 is believed to use the same. Unknown bits are kept as they came.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
    pub struct Status: u32 {
        /// Bit 0: negative limit switch active.
        const NEGATIVE_LIMIT = 1 << 0;
        /// Bit 1: reference switch active.
        const REFERENCE_SWITCH = 1 << 1;
        /// Bit 2: positive limit switch active.
        const POSITIVE_LIMIT = 1 << 2;
        /// Bit 8: the error register is not zero.
        const ERROR = 1 << 8;
        /// Bit 12: the box's own servo is on.
        const SERVO_ON = 1 << 12;
        /// Bit 13: in motion (a box-commanded move).
        const MOVING = 1 << 13;
        /// Bit 14: a reference move is running.
        const REFERENCING = 1 << 14;
        /// Bit 15: on target.
        const ON_TARGET = 1 << 15;
        // Keep bits this crate does not name.
        const _ = !0;
    }
}

/// The `#5` motion mask: bit n-1 set while axis n moves (believed not to report SMO motion).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct MotionMask(pub u32);

impl MotionMask {
    /// True if the axis with 1-based index `index` is moving.
    pub fn is_moving(self, index: u8) -> bool {
        (1..=32).contains(&index) && self.0 & (1 << (index - 1)) != 0
    }

    /// True if any axis is moving.
    pub fn any(self) -> bool {
        self.0 != 0
    }
}

/// The `#7` answer: one byte (not ASCII, cp1252 `±`/`°`) followed by LF.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Readiness {
    /// 0xB1: ready for a command.
    Ready,
    /// 0xB0: busy, e.g. while referencing.
    Busy,
}

impl Readiness {
    /// The byte on the wire.
    pub const fn byte(self) -> u8 {
        match self {
            Readiness::Ready => 0xb1,
            Readiness::Busy => 0xb0,
        }
    }

    /// The readiness byte `b` is, if it is one.
    pub const fn from_byte(b: u8) -> Option<Readiness> {
        match b {
            0xb1 => Some(Readiness::Ready),
            0xb0 => Some(Readiness::Busy),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_bits() {
        let s = Status::from_bits_retain(0x9000);
        assert!(s.contains(Status::SERVO_ON | Status::ON_TARGET));
        assert!(!s.contains(Status::MOVING));
        assert_eq!(Status::from_bits_retain(0x10_0000).bits(), 0x10_0000);
    }

    #[test]
    fn motion_mask() {
        assert!(MotionMask(0b10).is_moving(2));
        assert!(!MotionMask(0b10).is_moving(1));
        assert!(!MotionMask(u32::MAX).is_moving(0));
        assert!(!MotionMask(u32::MAX).is_moving(33));
        assert!(!MotionMask(0).any());
    }
}
