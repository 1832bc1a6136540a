//! CANopen SDO frames (CiA 301 §7.2.4.3): expedited and segmented download and upload, in both
//! directions, and the abort transfer with its codes.
//!
//! Every SDO frame has 8 data bytes. Byte 0 is the command specifier, bytes 1–2 the index
//! (little-endian) and byte 3 the sub-index for the initiate and abort frames, bytes 4–7 their
//! data; a segment frame carries up to 7 bytes in bytes 1–7. The client (the bridge) sends on
//! `0x600 + node` ([`ClientRequest`]), the server (the node) answers on `0x580 + node`
//! ([`ServerResponse`]); the same command bits mean different things in the two directions,
//! so each has its own decoder.
//!
//! | command | client → server | server → client |
//! |---|---|---|
//! | `0x23`/`0x27`/`0x2B`/`0x2F` | download, expedited, 4/3/2/1 bytes | |
//! | `0x21` | download, segmented, size in bytes 4–7 | |
//! | `0x60` | | download acknowledged |
//! | `0x00`–`0x1F` | download segment: bit 4 toggle, bits 3–1 unused bytes, bit 0 last | |
//! | `0x20`/`0x30` | | download segment acknowledged (toggle) |
//! | `0x40` | upload request | |
//! | `0x43`/`0x47`/`0x4B`/`0x4F` | | upload, expedited, 4/3/2/1 bytes |
//! | `0x41` | | upload, segmented, size in bytes 4–7 |
//! | `0x60`/`0x70` | upload segment request (toggle) | |
//! | `0x00`–`0x1F` | | upload segment: toggle, unused bytes, last |
//! | `0x80` | abort | abort |
//!
//! Block transfers (`0xA0`–`0xDF`) are not supported: a server answers them with
//! [`AbortCode::COMMAND_SPECIFIER_INVALID`]. The abort codes and their meanings are CiA 301's,
//! as the Python `canopen` package (`sdo/exceptions.py`) spells them.

use arrayvec::ArrayVec;
use core::fmt;

use super::object::ObjectAddress;

/// Data bytes of every SDO frame.
pub const SDO_FRAME_LEN: usize = 8;
/// Most data bytes of an expedited transfer.
pub const EXPEDITED_MAX: usize = 4;
/// Most data bytes of one segment.
pub const SEGMENT_MAX: usize = 7;

/// The data of an expedited transfer, 1..=4 bytes.
pub type ExpeditedData = ArrayVec<u8, EXPEDITED_MAX>;
/// The data of one segment, 0..=7 bytes (a last segment may be empty only when the whole
/// transfer is).
pub type SegmentData = ArrayVec<u8, SEGMENT_MAX>;

/// An SDO abort code (CiA 301 Table 22).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct AbortCode(pub u32);

impl AbortCode {
    /// Toggle bit not alternated.
    pub const TOGGLE_NOT_ALTERNATED: AbortCode = AbortCode(0x0503_0000);
    /// SDO protocol timed out.
    pub const TIMED_OUT: AbortCode = AbortCode(0x0504_0000);
    /// Client/server command specifier not valid or unknown.
    pub const COMMAND_SPECIFIER_INVALID: AbortCode = AbortCode(0x0504_0001);
    /// Out of memory.
    pub const OUT_OF_MEMORY: AbortCode = AbortCode(0x0504_0005);
    /// Unsupported access to an object.
    pub const UNSUPPORTED_ACCESS: AbortCode = AbortCode(0x0601_0000);
    /// Attempt to read a write-only object.
    pub const READ_WRITE_ONLY: AbortCode = AbortCode(0x0601_0001);
    /// Attempt to write a read-only object.
    pub const WRITE_READ_ONLY: AbortCode = AbortCode(0x0601_0002);
    /// Object does not exist in the object dictionary.
    pub const OBJECT_DOES_NOT_EXIST: AbortCode = AbortCode(0x0602_0000);
    /// Object cannot be mapped to the PDO.
    pub const CANNOT_MAP: AbortCode = AbortCode(0x0604_0041);
    /// The number and length of the objects to be mapped would exceed the PDO length.
    pub const PDO_LENGTH_EXCEEDED: AbortCode = AbortCode(0x0604_0042);
    /// General parameter incompatibility.
    pub const PARAMETER_INCOMPATIBLE: AbortCode = AbortCode(0x0604_0043);
    /// Data type does not match, length of service parameter does not match.
    pub const LENGTH_MISMATCH: AbortCode = AbortCode(0x0607_0010);
    /// Data type does not match, length of service parameter too high.
    pub const LENGTH_TOO_HIGH: AbortCode = AbortCode(0x0607_0012);
    /// Data type does not match, length of service parameter too low.
    pub const LENGTH_TOO_LOW: AbortCode = AbortCode(0x0607_0013);
    /// Sub-index does not exist.
    pub const SUB_INDEX_DOES_NOT_EXIST: AbortCode = AbortCode(0x0609_0011);
    /// Invalid value for parameter (download only).
    pub const VALUE_RANGE_EXCEEDED: AbortCode = AbortCode(0x0609_0030);
    /// Value of parameter written too high (download only).
    pub const VALUE_TOO_HIGH: AbortCode = AbortCode(0x0609_0031);
    /// Value of parameter written too low (download only).
    pub const VALUE_TOO_LOW: AbortCode = AbortCode(0x0609_0032);
    /// General error.
    pub const GENERAL_ERROR: AbortCode = AbortCode(0x0800_0000);
    /// Data cannot be transferred or stored to the application.
    pub const CANNOT_STORE: AbortCode = AbortCode(0x0800_0020);
    /// … because of local control.
    pub const CANNOT_STORE_LOCAL_CONTROL: AbortCode = AbortCode(0x0800_0021);
    /// … because of the present device state.
    pub const CANNOT_STORE_DEVICE_STATE: AbortCode = AbortCode(0x0800_0022);

    /// Every code CiA 301 defines, with its meaning.
    pub const MEANINGS: [(u32, &'static str); 31] = [
        (0x0503_0000, "toggle bit not alternated"),
        (0x0504_0000, "SDO protocol timed out"),
        (
            0x0504_0001,
            "client/server command specifier not valid or unknown",
        ),
        (0x0504_0002, "invalid block size (block mode only)"),
        (0x0504_0003, "invalid sequence number (block mode only)"),
        (0x0504_0004, "CRC error (block mode only)"),
        (0x0504_0005, "out of memory"),
        (0x0601_0000, "unsupported access to an object"),
        (0x0601_0001, "attempt to read a write-only object"),
        (0x0601_0002, "attempt to write a read-only object"),
        (
            0x0602_0000,
            "object does not exist in the object dictionary",
        ),
        (0x0604_0041, "object cannot be mapped to the PDO"),
        (
            0x0604_0042,
            "the number and length of the objects to be mapped would exceed the PDO length",
        ),
        (0x0604_0043, "general parameter incompatibility"),
        (
            0x0604_0047,
            "general internal incompatibility in the device",
        ),
        (0x0606_0000, "access failed due to a hardware error"),
        (
            0x0607_0010,
            "data type does not match, length of service parameter does not match",
        ),
        (
            0x0607_0012,
            "data type does not match, length of service parameter too high",
        ),
        (
            0x0607_0013,
            "data type does not match, length of service parameter too low",
        ),
        (0x0609_0011, "sub-index does not exist"),
        (
            0x0609_0030,
            "invalid value for parameter (value range exceeded)",
        ),
        (0x0609_0031, "value of parameter written too high"),
        (0x0609_0032, "value of parameter written too low"),
        (0x0609_0036, "maximum value is less than minimum value"),
        (0x060A_0023, "resource not available: SDO connection"),
        (0x0800_0000, "general error"),
        (
            0x0800_0020,
            "data cannot be transferred or stored to the application",
        ),
        (
            0x0800_0021,
            "data cannot be transferred or stored to the application because of local control",
        ),
        (
            0x0800_0022,
            "data cannot be transferred or stored to the application because of the present device state",
        ),
        (
            0x0800_0023,
            "object dictionary dynamic generation fails or no object dictionary is present",
        ),
        (0x0800_0024, "no data available"),
    ];

    /// What the code means (CiA 301), or `None` for a code CiA 301 does not define
    /// (manufacturer-specific).
    pub fn meaning(self) -> Option<&'static str> {
        Self::MEANINGS
            .iter()
            .find(|(code, _)| *code == self.0)
            .map(|(_, m)| *m)
    }
}

impl fmt::Display for AbortCode {
    /// `0x06040041 (object cannot be mapped to the PDO)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.meaning() {
            Some(m) => write!(f, "0x{:08X} ({m})", self.0),
            None => write!(
                f,
                "0x{:08X} (not a CiA 301 code: see the device's manual)",
                self.0
            ),
        }
    }
}

/// A frame from the client (`0x600 + node`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ClientRequest {
    /// Write 1..=4 bytes in one frame.
    DownloadExpedited {
        /// Where.
        object: ObjectAddress,
        /// What.
        data: ExpeditedData,
    },
    /// Begin a segmented write of `size` bytes (`None`: size not indicated).
    DownloadInitiate {
        /// Where.
        object: ObjectAddress,
        /// How many bytes will follow in segments.
        size: Option<u32>,
    },
    /// One segment of a segmented write.
    DownloadSegment {
        /// The toggle bit (0 in the first segment, alternating).
        toggle: bool,
        /// Up to 7 bytes.
        data: SegmentData,
        /// No more segments follow.
        last: bool,
    },
    /// Read an object.
    UploadInitiate {
        /// Which.
        object: ObjectAddress,
    },
    /// Ask for the next segment of a segmented read.
    UploadSegment {
        /// The toggle bit (0 for the first segment, alternating).
        toggle: bool,
    },
    /// Abort the transfer.
    Abort {
        /// The object of the transfer.
        object: ObjectAddress,
        /// Why.
        code: AbortCode,
    },
}

/// A frame from the server (`0x580 + node`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ServerResponse {
    /// The write (expedited) or its initiation (segmented) is accepted.
    DownloadAck { object: ObjectAddress },
    /// A download segment is accepted.
    DownloadSegmentAck {
        /// The toggle bit of the segment it acknowledges.
        toggle: bool,
    },
    /// The value, 1..=4 bytes, in one frame.
    UploadExpedited {
        object: ObjectAddress,
        /// Its value.
        data: ExpeditedData,
    },
    /// The value follows in segments; `size` bytes (`None`: not indicated).
    UploadInitiate {
        object: ObjectAddress,
        /// Its length in bytes.
        size: Option<u32>,
    },
    /// One segment of the value.
    UploadSegment {
        /// The toggle bit of the request it answers.
        toggle: bool,
        /// Up to 7 bytes.
        data: SegmentData,
        /// The last segment.
        last: bool,
    },
    /// The server aborts the transfer.
    Abort {
        /// The object of the transfer.
        object: ObjectAddress,
        /// Why.
        code: AbortCode,
    },
}

/// An SDO frame that cannot be decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SdoFrameError {
    /// Not 8 data bytes.
    #[error("an SDO frame has 8 data bytes, this one {len}")]
    WrongLength {
        /// Its length.
        len: usize,
    },
    /// A command specifier this side does not know (block transfers included).
    #[error("command specifier 0x{byte:02X} is not an expedited or segmented SDO {direction}")]
    UnknownCommand {
        /// Byte 0.
        byte: u8,
        /// `request` or `response`.
        direction: &'static str,
    },
    /// An expedited transfer with no data (the types prevent more than 4 bytes).
    #[error("an expedited transfer carries 1 to 4 bytes, not {len}")]
    BadExpeditedLength {
        /// What was given.
        len: usize,
    },
}

fn address(b: &[u8; 8]) -> ObjectAddress {
    ObjectAddress::new(u16::from_le_bytes([b[1], b[2]]), b[3])
}

fn put_address(b: &mut [u8; 8], object: ObjectAddress) {
    b[1..3].copy_from_slice(&object.index.to_le_bytes());
    b[3] = object.sub;
}

fn frame8(data: &[u8]) -> Result<[u8; 8], SdoFrameError> {
    <[u8; 8]>::try_from(data).map_err(|_| SdoFrameError::WrongLength { len: data.len() })
}

fn u32_at(b: &[u8; 8]) -> u32 {
    u32::from_le_bytes([b[4], b[5], b[6], b[7]])
}

/// The command byte of an expedited or size-indicated initiate: `base | n << 2 | e << 1 | s`.
fn expedited_command(base: u8, len: usize) -> Result<u8, SdoFrameError> {
    if !(1..=EXPEDITED_MAX).contains(&len) {
        return Err(SdoFrameError::BadExpeditedLength { len });
    }
    Ok(base | (((EXPEDITED_MAX - len) as u8) << 2) | 0b11)
}

/// The data of an expedited initiate (`e` = 1): `s` = 1 gives the unused bytes in `n`.
fn expedited_data(byte: u8, b: &[u8; 8]) -> ExpeditedData {
    let len = if byte & 0b01 != 0 {
        EXPEDITED_MAX - usize::from((byte >> 2) & 0b11)
    } else {
        EXPEDITED_MAX
    };
    b[4..4 + len].iter().copied().collect()
}

/// Segment command byte: `base | t << 4 | n << 1 | c`.
fn segment_command(base: u8, toggle: bool, len: usize, last: bool) -> u8 {
    base | (u8::from(toggle) << 4) | (((SEGMENT_MAX - len) as u8) << 1) | u8::from(last)
}

fn segment_data(byte: u8, b: &[u8; 8]) -> SegmentData {
    let len = SEGMENT_MAX - usize::from((byte >> 1) & 0b111);
    b[1..1 + len].iter().copied().collect()
}

impl ClientRequest {
    /// The 8 data bytes.
    pub fn encode(&self) -> Result<[u8; 8], SdoFrameError> {
        let mut b = [0u8; 8];
        match self {
            ClientRequest::DownloadExpedited { object, data } => {
                b[0] = expedited_command(0x20, data.len())?;
                put_address(&mut b, *object);
                b[4..4 + data.len()].copy_from_slice(data);
            }
            ClientRequest::DownloadInitiate { object, size } => {
                b[0] = 0x20 | u8::from(size.is_some());
                put_address(&mut b, *object);
                b[4..8].copy_from_slice(&size.unwrap_or(0).to_le_bytes());
            }
            ClientRequest::DownloadSegment { toggle, data, last } => {
                b[0] = segment_command(0x00, *toggle, data.len(), *last);
                b[1..1 + data.len()].copy_from_slice(data);
            }
            ClientRequest::UploadInitiate { object } => {
                b[0] = 0x40;
                put_address(&mut b, *object);
            }
            ClientRequest::UploadSegment { toggle } => b[0] = 0x60 | (u8::from(*toggle) << 4),
            ClientRequest::Abort { object, code } => {
                b[0] = 0x80;
                put_address(&mut b, *object);
                b[4..8].copy_from_slice(&code.0.to_le_bytes());
            }
        }
        Ok(b)
    }

    /// Decodes the data of a frame on `0x600 + node`.
    pub fn decode(data: &[u8]) -> Result<ClientRequest, SdoFrameError> {
        let b = frame8(data)?;
        let byte = b[0];
        Ok(match byte >> 5 {
            // ccs 0: download segment.
            0 => ClientRequest::DownloadSegment {
                toggle: byte & 0x10 != 0,
                data: segment_data(byte, &b),
                last: byte & 0x01 != 0,
            },
            // ccs 1: initiate download.
            1 if byte & 0x02 != 0 => ClientRequest::DownloadExpedited {
                object: address(&b),
                data: expedited_data(byte, &b),
            },
            1 => ClientRequest::DownloadInitiate {
                object: address(&b),
                size: (byte & 0x01 != 0).then(|| u32_at(&b)),
            },
            // ccs 2: initiate upload.
            2 => ClientRequest::UploadInitiate {
                object: address(&b),
            },
            // ccs 3: upload segment.
            3 => ClientRequest::UploadSegment {
                toggle: byte & 0x10 != 0,
            },
            4 => ClientRequest::Abort {
                object: address(&b),
                code: AbortCode(u32_at(&b)),
            },
            _ => {
                return Err(SdoFrameError::UnknownCommand {
                    byte,
                    direction: "request",
                });
            }
        })
    }

    /// The object an initiate or abort names (segments name none).
    pub fn object(&self) -> Option<ObjectAddress> {
        match self {
            ClientRequest::DownloadExpedited { object, .. }
            | ClientRequest::DownloadInitiate { object, .. }
            | ClientRequest::UploadInitiate { object }
            | ClientRequest::Abort { object, .. } => Some(*object),
            ClientRequest::DownloadSegment { .. } | ClientRequest::UploadSegment { .. } => None,
        }
    }
}

impl ServerResponse {
    /// The 8 data bytes.
    pub fn encode(&self) -> Result<[u8; 8], SdoFrameError> {
        let mut b = [0u8; 8];
        match self {
            ServerResponse::DownloadAck { object } => {
                b[0] = 0x60;
                put_address(&mut b, *object);
            }
            ServerResponse::DownloadSegmentAck { toggle } => b[0] = 0x20 | (u8::from(*toggle) << 4),
            ServerResponse::UploadExpedited { object, data } => {
                b[0] = expedited_command(0x40, data.len())?;
                put_address(&mut b, *object);
                b[4..4 + data.len()].copy_from_slice(data);
            }
            ServerResponse::UploadInitiate { object, size } => {
                b[0] = 0x40 | u8::from(size.is_some());
                put_address(&mut b, *object);
                b[4..8].copy_from_slice(&size.unwrap_or(0).to_le_bytes());
            }
            ServerResponse::UploadSegment { toggle, data, last } => {
                b[0] = segment_command(0x00, *toggle, data.len(), *last);
                b[1..1 + data.len()].copy_from_slice(data);
            }
            ServerResponse::Abort { object, code } => {
                b[0] = 0x80;
                put_address(&mut b, *object);
                b[4..8].copy_from_slice(&code.0.to_le_bytes());
            }
        }
        Ok(b)
    }

    /// Decodes the data of a frame on `0x580 + node`.
    pub fn decode(data: &[u8]) -> Result<ServerResponse, SdoFrameError> {
        let b = frame8(data)?;
        let byte = b[0];
        Ok(match byte >> 5 {
            // scs 0: upload segment.
            0 => ServerResponse::UploadSegment {
                toggle: byte & 0x10 != 0,
                data: segment_data(byte, &b),
                last: byte & 0x01 != 0,
            },
            // scs 1: download segment response.
            1 => ServerResponse::DownloadSegmentAck {
                toggle: byte & 0x10 != 0,
            },
            // scs 2: initiate upload response.
            2 if byte & 0x02 != 0 => ServerResponse::UploadExpedited {
                object: address(&b),
                data: expedited_data(byte, &b),
            },
            2 => ServerResponse::UploadInitiate {
                object: address(&b),
                size: (byte & 0x01 != 0).then(|| u32_at(&b)),
            },
            // scs 3: initiate download response.
            3 => ServerResponse::DownloadAck {
                object: address(&b),
            },
            4 => ServerResponse::Abort {
                object: address(&b),
                code: AbortCode(u32_at(&b)),
            },
            _ => {
                return Err(SdoFrameError::UnknownCommand {
                    byte,
                    direction: "response",
                });
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(index: u16, sub: u8) -> ObjectAddress {
        ObjectAddress::new(index, sub)
    }

    fn bytes(d: &[u8]) -> ExpeditedData {
        d.iter().copied().collect()
    }

    /// Golden frames as docs/reference/canopen.md and CiA 301 give them.
    #[test]
    fn expedited_commands_are_the_documented_bytes() {
        for (len, cmd) in [(4, 0x23), (3, 0x27), (2, 0x2b), (1, 0x2f)] {
            let r = ClientRequest::DownloadExpedited {
                object: obj(0x1017, 0),
                data: bytes(&[0x64, 0, 0, 0][..len]),
            };
            let b = r.encode().unwrap();
            assert_eq!(b[0], cmd);
            assert_eq!(&b[1..4], &[0x17, 0x10, 0x00]);
            assert_eq!(ClientRequest::decode(&b), Ok(r));
        }
        for (len, cmd) in [(4, 0x43), (3, 0x47), (2, 0x4b), (1, 0x4f)] {
            let r = ServerResponse::UploadExpedited {
                object: obj(0x1018, 1),
                data: bytes(&[1, 2, 3, 4][..len]),
            };
            let b = r.encode().unwrap();
            assert_eq!(b[0], cmd);
            assert_eq!(ServerResponse::decode(&b), Ok(r));
        }
        let read = ClientRequest::UploadInitiate {
            object: obj(0x1018, 1),
        };
        assert_eq!(read.encode().unwrap(), [0x40, 0x18, 0x10, 0x01, 0, 0, 0, 0]);
        let ack = ServerResponse::DownloadAck {
            object: obj(0x1017, 0),
        };
        assert_eq!(ack.encode().unwrap(), [0x60, 0x17, 0x10, 0, 0, 0, 0, 0]);
    }

    #[test]
    fn segmented_frames_round_trip() {
        let init = ServerResponse::UploadInitiate {
            object: obj(0x1008, 0),
            size: Some(30),
        };
        assert_eq!(init.encode().unwrap(), [0x41, 0x08, 0x10, 0, 30, 0, 0, 0]);
        // Request toggles 0x60 / 0x70.
        assert_eq!(
            ClientRequest::UploadSegment { toggle: false }
                .encode()
                .unwrap()[0],
            0x60
        );
        assert_eq!(
            ClientRequest::UploadSegment { toggle: true }
                .encode()
                .unwrap()[0],
            0x70
        );
        // A full segment: n = 0; the last with 2 bytes: n = 5, c = 1, toggle 1 → 0x1B.
        let full = ServerResponse::UploadSegment {
            toggle: false,
            data: b"pum-moc".iter().copied().collect(),
            last: false,
        };
        assert_eq!(full.encode().unwrap()[0], 0x00);
        let last = ServerResponse::UploadSegment {
            toggle: true,
            data: b"k!".iter().copied().collect(),
            last: true,
        };
        let b = last.encode().unwrap();
        assert_eq!(b[0], 0x1b);
        assert_eq!(&b[1..3], b"k!");
        for r in [init, full, last] {
            assert_eq!(ServerResponse::decode(&r.encode().unwrap()), Ok(r));
        }
        let down = [
            ClientRequest::DownloadInitiate {
                object: obj(0x2000, 0),
                size: Some(9),
            },
            ClientRequest::DownloadSegment {
                toggle: false,
                data: b"1234567".iter().copied().collect(),
                last: false,
            },
            ClientRequest::DownloadSegment {
                toggle: true,
                data: b"89".iter().copied().collect(),
                last: true,
            },
        ];
        assert_eq!(down[0].encode().unwrap()[0], 0x21);
        assert_eq!(down[2].encode().unwrap()[0], 0x1b);
        for r in down {
            assert_eq!(ClientRequest::decode(&r.encode().unwrap()), Ok(r));
        }
        for t in [false, true] {
            let a = ServerResponse::DownloadSegmentAck { toggle: t };
            assert_eq!(a.encode().unwrap()[0], if t { 0x30 } else { 0x20 });
            assert_eq!(ServerResponse::decode(&a.encode().unwrap()), Ok(a));
        }
    }

    #[test]
    fn aborts_carry_their_code_and_meaning() {
        let a = ServerResponse::Abort {
            object: obj(0x1a00, 1),
            code: AbortCode::CANNOT_MAP,
        };
        let b = a.encode().unwrap();
        assert_eq!(b, [0x80, 0x00, 0x1a, 0x01, 0x41, 0x00, 0x04, 0x06]);
        assert_eq!(ServerResponse::decode(&b), Ok(a));
        assert_eq!(
            AbortCode::CANNOT_MAP.to_string(),
            "0x06040041 (object cannot be mapped to the PDO)"
        );
        assert_eq!(
            AbortCode(0x0800_0022).meaning(),
            Some(
                "data cannot be transferred or stored to the application because of the present device state"
            )
        );
        assert!(
            AbortCode(0x1234_5678)
                .to_string()
                .contains("not a CiA 301 code")
        );
        // Every constant has a meaning.
        for c in [
            AbortCode::TOGGLE_NOT_ALTERNATED,
            AbortCode::TIMED_OUT,
            AbortCode::COMMAND_SPECIFIER_INVALID,
            AbortCode::OUT_OF_MEMORY,
            AbortCode::UNSUPPORTED_ACCESS,
            AbortCode::READ_WRITE_ONLY,
            AbortCode::WRITE_READ_ONLY,
            AbortCode::OBJECT_DOES_NOT_EXIST,
            AbortCode::PDO_LENGTH_EXCEEDED,
            AbortCode::PARAMETER_INCOMPATIBLE,
            AbortCode::LENGTH_MISMATCH,
            AbortCode::LENGTH_TOO_HIGH,
            AbortCode::LENGTH_TOO_LOW,
            AbortCode::SUB_INDEX_DOES_NOT_EXIST,
            AbortCode::VALUE_RANGE_EXCEEDED,
            AbortCode::VALUE_TOO_HIGH,
            AbortCode::VALUE_TOO_LOW,
            AbortCode::GENERAL_ERROR,
            AbortCode::CANNOT_STORE,
            AbortCode::CANNOT_STORE_LOCAL_CONTROL,
            AbortCode::CANNOT_STORE_DEVICE_STATE,
        ] {
            assert!(c.meaning().is_some(), "{c:?}");
        }
    }

    #[test]
    fn refusals() {
        assert_eq!(
            ClientRequest::decode(&[0x40, 0, 0]),
            Err(SdoFrameError::WrongLength { len: 3 })
        );
        // Block upload / download requests are not supported.
        for byte in [0xa0, 0xc0, 0xe0] {
            assert!(matches!(
                ClientRequest::decode(&[byte, 0, 0, 0, 0, 0, 0, 0]),
                Err(SdoFrameError::UnknownCommand { .. })
            ));
        }
        assert!(matches!(
            ServerResponse::decode(&[0xc0, 0, 0, 0, 0, 0, 0, 0]),
            Err(SdoFrameError::UnknownCommand { .. })
        ));
        assert_eq!(
            ClientRequest::DownloadExpedited {
                object: obj(1, 0),
                data: ExpeditedData::new()
            }
            .encode(),
            Err(SdoFrameError::BadExpeditedLength { len: 0 })
        );
    }
}
