//! Adapter → host lines: replies to commands, transmit acknowledgements and received frames.
//!
//! CR alone is OK, BEL alone is an error. Transmit acknowledgements (`z`/`Z`) differ between
//! firmwares, and some send none; a host must not depend on them.

use super::frame_line::{MAX_FRAME_LINE, decode_frame, encode_frame};
use super::{SlcanError, Terminator};
use crate::Snippet;
use crate::bytes::{SliceWriter, parse_hex};
use crate::can::CanFrame;
use bitflags::bitflags;

bitflags! {
    /// The `Fxx` status flags (SJA1000 style).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
    pub struct StatusFlags: u8 {
        /// Bit 0: receive FIFO full.
        const RX_FIFO_FULL = 1 << 0;
        /// Bit 1: transmit FIFO full.
        const TX_FIFO_FULL = 1 << 1;
        /// Bit 2: error warning.
        const ERROR_WARNING = 1 << 2;
        /// Bit 3: data overrun.
        const DATA_OVERRUN = 1 << 3;
        /// Bit 5: error passive.
        const ERROR_PASSIVE = 1 << 5;
        /// Bit 6: arbitration lost.
        const ARBITRATION_LOST = 1 << 6;
        /// Bit 7: bus error.
        const BUS_ERROR = 1 << 7;
        const _ = !0;
    }
}

/// One adapter → host line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply {
    /// A bare CR: the command was accepted.
    Ok,
    /// A bare BEL: the command was refused.
    Error,
    /// `Vhhss`: hardware and software version (two hex digits each).
    Version { hardware: u8, software: u8 },
    /// `Nxxxx`: serial number, four alphanumeric characters.
    Serial([u8; 4]),
    /// `Fxx`: status flags.
    Status(StatusFlags),
    /// `z` (standard) or `Z` (extended): a frame was queued for transmission.
    TransmitAck { extended: bool },
    /// A received frame, with the timestamp if timestamps are on.
    Frame {
        frame: CanFrame,
        timestamp: Option<u16>,
    },
}

impl Reply {
    /// Parses an adapter line and its terminator, as the line splitter yields them.
    pub fn parse(line: &[u8], terminator: Terminator) -> Result<Reply, SlcanError> {
        let unexpected = || SlcanError::UnexpectedReply {
            text: Snippet::new(line),
        };
        if terminator == Terminator::Bel {
            return if line.is_empty() {
                Ok(Reply::Error)
            } else {
                Err(unexpected())
            };
        }
        let malformed = || SlcanError::Malformed {
            text: Snippet::new(line),
        };
        let Some((&first, rest)) = line.split_first() else {
            return Ok(Reply::Ok);
        };
        Ok(match (first, rest) {
            (b't' | b'T' | b'r' | b'R', _) => {
                let (frame, timestamp) = decode_frame(line)?;
                Reply::Frame { frame, timestamp }
            }
            (b'z', []) => Reply::TransmitAck { extended: false },
            (b'Z', []) => Reply::TransmitAck { extended: true },
            (b'V', [..]) if rest.len() == 4 => {
                let v = parse_hex(rest).ok_or_else(malformed)?;
                Reply::Version {
                    hardware: (v >> 8) as u8,
                    software: v as u8,
                }
            }
            (b'N', &[a, b, c, d]) => {
                let serial = [a, b, c, d];
                if !serial.iter().all(u8::is_ascii_alphanumeric) {
                    return Err(malformed());
                }
                Reply::Serial(serial)
            }
            (b'F', [..]) if rest.len() == 2 => Reply::Status(StatusFlags::from_bits_retain(
                parse_hex(rest).ok_or_else(malformed)? as u8,
            )),
            _ => return Err(unexpected()),
        })
    }

    /// Writes the line with its terminator into `buf` and returns it. No allocation.
    pub fn encode<'b>(&self, buf: &'b mut [u8; MAX_FRAME_LINE]) -> Result<&'b [u8], SlcanError> {
        if let Reply::Frame { frame, timestamp } = self {
            return encode_frame(frame, *timestamp, buf);
        }
        let mut w = SliceWriter::new(buf);
        // Every reply but a frame is at most 6 bytes; MAX_FRAME_LINE is 31.
        let _ = match *self {
            Reply::Frame { .. } => Ok(()),
            Reply::Ok => w.push(b'\r'),
            Reply::Error => w.push(0x07),
            Reply::Version { hardware, software } => w
                .push(b'V')
                .and_then(|()| w.hex(u64::from(hardware) << 8 | u64::from(software), 4))
                .and_then(|()| w.push(b'\r')),
            Reply::Serial(serial) => {
                if !serial.iter().all(u8::is_ascii_alphanumeric) {
                    return Err(SlcanError::Malformed {
                        text: Snippet::new(&serial),
                    });
                }
                w.push(b'N')
                    .and_then(|()| w.extend(&serial))
                    .and_then(|()| w.push(b'\r'))
            }
            Reply::Status(flags) => w
                .push(b'F')
                .and_then(|()| w.hex(u64::from(flags.bits()), 2))
                .and_then(|()| w.push(b'\r')),
            Reply::TransmitAck { extended } => w.extend(if extended { b"Z\r" } else { b"z\r" }),
        };
        Ok(w.into_written())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn roundtrip(reply: Reply, wire: &[u8]) {
        let mut buf = [0; MAX_FRAME_LINE];
        assert_eq!(reply.encode(&mut buf).unwrap(), wire);
        let (text, term) = match wire.split_last() {
            Some((0x07, text)) => (text, Terminator::Bel),
            Some((b'\r', text)) => (text, Terminator::Cr),
            _ => panic!(),
        };
        assert_eq!(Reply::parse(text, term), Ok(reply));
    }

    #[test]
    fn replies_both_ways() {
        roundtrip(Reply::Ok, b"\r");
        roundtrip(Reply::Error, b"\x07");
        roundtrip(
            Reply::Version {
                hardware: 0x10,
                software: 0x13,
            },
            b"V1013\r",
        );
        roundtrip(Reply::Serial(*b"A123"), b"NA123\r");
        roundtrip(Reply::Status(StatusFlags::BUS_ERROR), b"F80\r");
        roundtrip(Reply::TransmitAck { extended: false }, b"z\r");
        roundtrip(Reply::TransmitAck { extended: true }, b"Z\r");
        roundtrip(
            Reply::Frame {
                frame: CanFrame::standard(0x701, &[5]).unwrap(),
                timestamp: Some(0x0010),
            },
            b"t7011050010\r",
        );
    }

    #[test]
    fn refuses_junk() {
        assert!(Reply::parse(b"x", Terminator::Cr).is_err());
        assert!(Reply::parse(b"V12", Terminator::Cr).is_err());
        assert!(Reply::parse(b"N12-4", Terminator::Cr).is_err());
        assert!(Reply::parse(b"t", Terminator::Bel).is_err());
        assert!(
            Reply::Serial(*b"a b!")
                .encode(&mut [0; MAX_FRAME_LINE])
                .is_err()
        );
    }
}
