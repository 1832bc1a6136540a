//! Host → adapter lines: the Lawicel commands and frames to transmit.
//!
//! An adapter must tolerate what python-can 4.6 sends on open (`C`, `S8`, a bare CR, `O`, `O`)
//! and commands while open; that is the adapter's logic, this is only the syntax.

use super::SlcanError;
use super::frame_line::{MAX_FRAME_LINE, decode_frame, encode_frame};
use crate::Snippet;
use crate::bytes::{SliceWriter, parse_hex};
use crate::can::CanFrame;

/// The `S0`…`S8` bit rates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Bitrate {
    /// `S0` 10 kbit/s.
    K10,
    /// `S1` 20 kbit/s.
    K20,
    /// `S2` 50 kbit/s.
    K50,
    /// `S3` 100 kbit/s.
    K100,
    /// `S4` 125 kbit/s.
    K125,
    /// `S5` 250 kbit/s.
    K250,
    /// `S6` 500 kbit/s.
    K500,
    /// `S7` 800 kbit/s (some firmwares, e.g. CANUSB, document 750 kbit/s here).
    K800,
    /// `S8` 1 Mbit/s, what the catalogue runs at.
    M1,
}

impl Bitrate {
    /// All rates, `S0` first.
    pub const ALL: [Bitrate; 9] = [
        Bitrate::K10,
        Bitrate::K20,
        Bitrate::K50,
        Bitrate::K100,
        Bitrate::K125,
        Bitrate::K250,
        Bitrate::K500,
        Bitrate::K800,
        Bitrate::M1,
    ];

    /// The digit after `S` (0..=8).
    pub const fn code(self) -> u8 {
        self as u8
    }

    /// The rate for a digit 0..=8.
    pub fn from_code(code: u8) -> Option<Bitrate> {
        Self::ALL.get(usize::from(code)).copied()
    }

    /// Bits per second (800 000 for `S7`).
    pub const fn bits_per_second(self) -> u32 {
        match self {
            Bitrate::K10 => 10_000,
            Bitrate::K20 => 20_000,
            Bitrate::K50 => 50_000,
            Bitrate::K100 => 100_000,
            Bitrate::K125 => 125_000,
            Bitrate::K250 => 250_000,
            Bitrate::K500 => 500_000,
            Bitrate::K800 => 800_000,
            Bitrate::M1 => 1_000_000,
        }
    }

    /// The code for a rate in bit/s; 750 000 also maps to `S7`.
    pub fn from_bits_per_second(bps: u32) -> Option<Bitrate> {
        if bps == 750_000 {
            return Some(Bitrate::K800);
        }
        Self::ALL.into_iter().find(|b| b.bits_per_second() == bps)
    }
}

/// One host → adapter line (without its CR).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// A bare CR (python-can sends one to flush the adapter's input).
    Empty,
    /// `Sn`: set a standard bit rate (only while closed).
    Bitrate(Bitrate),
    /// `sxxyy`: set the SJA1000 bit timing registers BTR0/BTR1 (only while closed).
    Btr { btr0: u8, btr1: u8 },
    /// `O`: open the channel.
    Open,
    /// `L`: open listen-only.
    ListenOnly,
    /// `C`: close the channel.
    Close,
    /// `V`: ask the version (`Vhhss`).
    Version,
    /// `N`: ask the serial number (`Nxxxx`).
    Serial,
    /// `F`: ask the status flags (`Fxx`).
    Status,
    /// `Z0`/`Z1`: timestamps off/on (only while closed).
    Timestamps(bool),
    /// `Mxxxxxxxx`: acceptance code (only while closed).
    AcceptanceCode(u32),
    /// `mxxxxxxxx`: acceptance mask (only while closed).
    AcceptanceMask(u32),
    /// `t`/`T`/`r`/`R`: transmit a frame.
    Transmit(CanFrame),
}

impl Command {
    /// Parses a host line (without its CR; one trailing CR is tolerated).
    pub fn parse(line: &[u8]) -> Result<Command, SlcanError> {
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        let unknown = || SlcanError::UnknownCommand {
            text: Snippet::new(line),
        };
        let hex = |digits: &[u8], n: usize| {
            if digits.len() == n {
                parse_hex(digits).ok_or(SlcanError::InvalidHex {
                    text: Snippet::new(line),
                })
            } else {
                Err(unknown())
            }
        };
        let Some((&first, rest)) = line.split_first() else {
            return Ok(Command::Empty);
        };
        Ok(match (first, rest) {
            (b't' | b'T' | b'r' | b'R', _) => Command::Transmit(decode_frame::<CanFrame>(line)?.0),
            (b'S', [d]) => d
                .checked_sub(b'0')
                .and_then(Bitrate::from_code)
                .map(Command::Bitrate)
                .ok_or(SlcanError::UnknownBitrate {
                    text: Snippet::new(line),
                })?,
            (b's', _) => {
                let v = hex(rest, 4)?;
                Command::Btr {
                    btr0: (v >> 8) as u8,
                    btr1: v as u8,
                }
            }
            (b'O', []) => Command::Open,
            (b'L', []) => Command::ListenOnly,
            (b'C', []) => Command::Close,
            (b'V', []) => Command::Version,
            (b'N', []) => Command::Serial,
            (b'F', []) => Command::Status,
            (b'Z', [b'0']) => Command::Timestamps(false),
            (b'Z', [b'1']) => Command::Timestamps(true),
            (b'M', _) => Command::AcceptanceCode(hex(rest, 8)? as u32),
            (b'm', _) => Command::AcceptanceMask(hex(rest, 8)? as u32),
            _ => return Err(unknown()),
        })
    }

    /// Writes the line with its CR into `buf` and returns it. No allocation.
    pub fn encode<'b>(&self, buf: &'b mut [u8; MAX_FRAME_LINE]) -> Result<&'b [u8], SlcanError> {
        if let Command::Transmit(frame) = self {
            return encode_frame(frame, None, buf);
        }
        let mut w = SliceWriter::new(buf);
        // Every command below is at most 10 bytes; MAX_FRAME_LINE is 31.
        let _ = match *self {
            Command::Empty | Command::Transmit(_) => Ok(()),
            Command::Bitrate(b) => w.extend(&[b'S', b'0' + b.code()]),
            Command::Btr { btr0, btr1 } => w
                .push(b's')
                .and_then(|()| w.hex(u64::from(btr0) << 8 | u64::from(btr1), 4)),
            Command::Open => w.push(b'O'),
            Command::ListenOnly => w.push(b'L'),
            Command::Close => w.push(b'C'),
            Command::Version => w.push(b'V'),
            Command::Serial => w.push(b'N'),
            Command::Status => w.push(b'F'),
            Command::Timestamps(on) => w.extend(if on { b"Z1" } else { b"Z0" }),
            Command::AcceptanceCode(v) => w.push(b'M').and_then(|()| w.hex(u64::from(v), 8)),
            Command::AcceptanceMask(v) => w.push(b'm').and_then(|()| w.hex(u64::from(v), 8)),
        };
        let _ = w.push(b'\r');
        Ok(w.into_written())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_both_ways() {
        for (cmd, line) in [
            (Command::Empty, &b"\r"[..]),
            (Command::Bitrate(Bitrate::M1), b"S8\r"),
            (Command::Bitrate(Bitrate::K10), b"S0\r"),
            (
                Command::Btr {
                    btr0: 0x03,
                    btr1: 0x1c,
                },
                b"s031C\r",
            ),
            (Command::Open, b"O\r"),
            (Command::ListenOnly, b"L\r"),
            (Command::Close, b"C\r"),
            (Command::Version, b"V\r"),
            (Command::Serial, b"N\r"),
            (Command::Status, b"F\r"),
            (Command::Timestamps(true), b"Z1\r"),
            (Command::Timestamps(false), b"Z0\r"),
            (Command::AcceptanceCode(0x0000_0000), b"M00000000\r"),
            (Command::AcceptanceMask(0xffff_ffff), b"mFFFFFFFF\r"),
            (
                Command::Transmit(CanFrame::standard(0x80, &[7]).unwrap()),
                b"t080107\r",
            ),
        ] {
            assert_eq!(cmd.encode(&mut [0; MAX_FRAME_LINE]).unwrap(), line);
            assert_eq!(Command::parse(line), Ok(cmd));
        }
        assert_eq!(
            Command::parse(b"s031c"),
            Ok(Command::Btr {
                btr0: 3,
                btr1: 0x1c
            })
        );
    }

    #[test]
    fn bitrates() {
        assert_eq!(Bitrate::from_bits_per_second(750_000), Some(Bitrate::K800));
        assert_eq!(Bitrate::from_bits_per_second(1_000_000), Some(Bitrate::M1));
        assert_eq!(Bitrate::from_bits_per_second(1), None);
        assert!(matches!(
            Command::parse(b"S9"),
            Err(SlcanError::UnknownBitrate { .. })
        ));
        for bad in [&b"X"[..], b"O1", b"Z2", b"M123", b"S", b"S10"] {
            assert!(Command::parse(bad).is_err(), "{bad:?}");
        }
    }
}
