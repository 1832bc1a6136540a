//! The client side of one SDO transfer as a state machine over [`ClientRequest`] and
//! [`ServerResponse`]: which frame to send next, what the server's answer means, when the
//! transfer is done. No I/O and no clock: the caller sends the requests, feeds the answers and
//! owns the timeout (on a timeout it sends [`Upload::timeout_abort`] and gives up, as CiA 301
//! asks).
//!
//! - An upload begins with `0x40`; an expedited answer ends it, a segmented one (`0x41`) is
//!   followed by segment requests with an alternating toggle until the segment marked last.
//!   The indicated size must match what arrived.
//! - A download of 1..=4 bytes is expedited (unless segmented transfer is forced), longer ones
//!   are segmented: `0x21` with the size, then segments of up to 7 bytes, each acknowledged with
//!   the same toggle.
//!
//! A server abort ends the transfer with its code; an answer that does not fit (another object,
//! a wrong toggle, an unexpected command) ends it with an error whose
//! [`abort`](TransferError::abort) is the frame to send the server, so that it does not wait
//! for a transfer that is over.

use arrayvec::ArrayVec;

use super::object::ObjectAddress;
use super::sdo::{
    AbortCode, ClientRequest, EXPEDITED_MAX, ExpeditedData, SEGMENT_MAX, SegmentData,
    ServerResponse,
};

/// Longest value a transfer carries (device names, version strings, small domains).
pub const MAX_PAYLOAD: usize = 256;
/// The value of an upload, or the data of a download.
pub type Payload = ArrayVec<u8, MAX_PAYLOAD>;

/// What to do after an answer.
// The value is handed back once per transfer; boxing it would allocate for every read.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TransferStep {
    /// Send this frame and wait for the next answer.
    Send(ClientRequest),
    /// The transfer is complete (an upload's value; empty for a download).
    Done(Payload),
}

/// Why a transfer failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TransferError {
    /// The server aborted it.
    #[error("{object}: the node aborted the transfer: {code}")]
    Aborted {
        object: ObjectAddress,
        /// The server's abort code.
        code: AbortCode,
    },
    /// The answer names another object.
    #[error("{object}: the answer is for {got}")]
    WrongObject {
        /// The transfer's object.
        object: ObjectAddress,
        /// The object the answer names.
        got: ObjectAddress,
    },
    /// The answer is not one this step of the transfer expects.
    #[error("{object}: unexpected answer {got} while {waiting}")]
    Unexpected {
        object: ObjectAddress,
        /// What came, in words.
        got: &'static str,
        /// What the transfer was waiting for.
        waiting: &'static str,
    },
    /// A segment with the toggle bit of the previous one.
    #[error("{object}: toggle bit not alternated in segment {segment}")]
    Toggle {
        object: ObjectAddress,
        /// 0-based segment number.
        segment: u32,
    },
    /// More bytes than [`MAX_PAYLOAD`].
    #[error("{object}: {size} bytes exceed the {MAX_PAYLOAD} bytes a transfer may carry")]
    TooLong {
        object: ObjectAddress,
        /// The size indicated or reached.
        size: u32,
    },
    /// The bytes received differ from the size the server indicated.
    #[error("{object}: the node announced {indicated} bytes and sent {received}")]
    SizeMismatch {
        object: ObjectAddress,
        /// Announced in the initiate answer.
        indicated: u32,
        /// Received in the segments.
        received: u32,
    },
    /// A download with no data.
    #[error("{object}: nothing to write")]
    Empty { object: ObjectAddress },
}

impl TransferError {
    /// The abort frame to send the server, if the client ends the transfer (none when the
    /// server aborted it or it never began).
    pub fn abort(&self) -> Option<ClientRequest> {
        let (object, code) = match *self {
            TransferError::Aborted { .. } | TransferError::Empty { .. } => return None,
            TransferError::WrongObject { object, .. }
            | TransferError::Unexpected { object, .. } => {
                (object, AbortCode::COMMAND_SPECIFIER_INVALID)
            }
            TransferError::Toggle { object, .. } => (object, AbortCode::TOGGLE_NOT_ALTERNATED),
            TransferError::TooLong { object, .. } => (object, AbortCode::OUT_OF_MEMORY),
            TransferError::SizeMismatch { object, .. } => (object, AbortCode::LENGTH_MISMATCH),
        };
        Some(ClientRequest::Abort { object, code })
    }
}

fn name(r: &ServerResponse) -> &'static str {
    match r {
        ServerResponse::DownloadAck { .. } => "download acknowledge",
        ServerResponse::DownloadSegmentAck { .. } => "download segment acknowledge",
        ServerResponse::UploadExpedited { .. } => "expedited upload",
        ServerResponse::UploadInitiate { .. } => "segmented upload initiate",
        ServerResponse::UploadSegment { .. } => "upload segment",
        ServerResponse::Abort { .. } => "abort",
    }
}

/// The common checks: an abort ends the transfer, an initiate answer must name the object.
fn screen(object: ObjectAddress, r: &ServerResponse) -> Result<(), TransferError> {
    match r {
        ServerResponse::Abort { code, .. } => Err(TransferError::Aborted {
            object,
            code: *code,
        }),
        ServerResponse::DownloadAck { object: got }
        | ServerResponse::UploadExpedited { object: got, .. }
        | ServerResponse::UploadInitiate { object: got, .. }
            if *got != object =>
        {
            Err(TransferError::WrongObject { object, got: *got })
        }
        _ => Ok(()),
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum UploadState {
    Initiated,
    Segments {
        toggle: bool,
        indicated: Option<u32>,
        segment: u32,
    },
    Done,
}

/// One upload (read).
#[derive(Debug, Clone)]
pub struct Upload {
    object: ObjectAddress,
    state: UploadState,
    data: Payload,
}

impl Upload {
    /// A read of `object` and its first frame.
    pub fn new(object: ObjectAddress) -> (Upload, ClientRequest) {
        (
            Upload {
                object,
                state: UploadState::Initiated,
                data: Payload::new(),
            },
            ClientRequest::UploadInitiate { object },
        )
    }

    /// The object read.
    pub fn object(&self) -> ObjectAddress {
        self.object
    }

    /// The abort to send when the caller's timeout expires (CiA 301: "SDO protocol timed out").
    pub fn timeout_abort(&self) -> ClientRequest {
        ClientRequest::Abort {
            object: self.object,
            code: AbortCode::TIMED_OUT,
        }
    }

    /// The server's answer.
    pub fn on_response(&mut self, r: &ServerResponse) -> Result<TransferStep, TransferError> {
        let object = self.object;
        screen(object, r)?;
        let unexpected = |waiting| TransferError::Unexpected {
            object,
            got: name(r),
            waiting,
        };
        match (self.state, r) {
            (UploadState::Initiated, ServerResponse::UploadExpedited { data, .. }) => {
                self.state = UploadState::Done;
                Ok(TransferStep::Done(data.iter().copied().collect()))
            }
            (UploadState::Initiated, ServerResponse::UploadInitiate { size, .. }) => {
                if let Some(size) = *size
                    && size as usize > MAX_PAYLOAD
                {
                    return Err(TransferError::TooLong { object, size });
                }
                self.state = UploadState::Segments {
                    toggle: false,
                    indicated: *size,
                    segment: 0,
                };
                Ok(TransferStep::Send(ClientRequest::UploadSegment {
                    toggle: false,
                }))
            }
            (UploadState::Initiated, _) => Err(unexpected("waiting for the initiate answer")),
            (
                UploadState::Segments {
                    toggle,
                    indicated,
                    segment,
                },
                ServerResponse::UploadSegment {
                    toggle: got,
                    data,
                    last,
                },
            ) => {
                if *got != toggle {
                    return Err(TransferError::Toggle { object, segment });
                }
                if self.data.try_extend_from_slice(data).is_err() {
                    return Err(TransferError::TooLong {
                        object,
                        size: (self.data.len() + data.len()) as u32,
                    });
                }
                if !*last {
                    self.state = UploadState::Segments {
                        toggle: !toggle,
                        indicated,
                        segment: segment + 1,
                    };
                    return Ok(TransferStep::Send(ClientRequest::UploadSegment {
                        toggle: !toggle,
                    }));
                }
                let received = self.data.len() as u32;
                if let Some(indicated) = indicated
                    && indicated != received
                {
                    return Err(TransferError::SizeMismatch {
                        object,
                        indicated,
                        received,
                    });
                }
                self.state = UploadState::Done;
                Ok(TransferStep::Done(core::mem::take(&mut self.data)))
            }
            (UploadState::Segments { .. }, _) => Err(unexpected("waiting for an upload segment")),
            (UploadState::Done, _) => Err(unexpected("the transfer was complete")),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DownloadState {
    Expedited,
    Initiated,
    Segment { toggle: bool, segment: u32 },
    Done,
}

/// One download (write).
#[derive(Debug, Clone)]
pub struct Download {
    object: ObjectAddress,
    data: Payload,
    sent: usize,
    state: DownloadState,
}

impl Download {
    /// A write of `data` to `object` and its first frame: expedited for 1..=4 bytes unless
    /// `segmented` is asked, else a segmented transfer with the size indicated.
    pub fn new(
        object: ObjectAddress,
        data: &[u8],
        segmented: bool,
    ) -> Result<(Download, ClientRequest), TransferError> {
        if data.is_empty() {
            return Err(TransferError::Empty { object });
        }
        let payload: Payload = data.try_into().map_err(|_| TransferError::TooLong {
            object,
            size: data.len() as u32,
        })?;
        let expedited = !segmented && data.len() <= EXPEDITED_MAX;
        let first = if expedited {
            ClientRequest::DownloadExpedited {
                object,
                data: data.iter().copied().collect::<ExpeditedData>(),
            }
        } else {
            ClientRequest::DownloadInitiate {
                object,
                size: Some(data.len() as u32),
            }
        };
        Ok((
            Download {
                object,
                data: payload,
                sent: 0,
                state: if expedited {
                    DownloadState::Expedited
                } else {
                    DownloadState::Initiated
                },
            },
            first,
        ))
    }

    /// The object written.
    pub fn object(&self) -> ObjectAddress {
        self.object
    }

    /// The abort to send when the caller's timeout expires.
    pub fn timeout_abort(&self) -> ClientRequest {
        ClientRequest::Abort {
            object: self.object,
            code: AbortCode::TIMED_OUT,
        }
    }

    fn next_segment(&mut self, toggle: bool) -> ClientRequest {
        let end = (self.sent + SEGMENT_MAX).min(self.data.len());
        let data: SegmentData = self.data[self.sent..end].iter().copied().collect();
        self.sent = end;
        ClientRequest::DownloadSegment {
            toggle,
            data,
            last: end == self.data.len(),
        }
    }

    /// The server's answer.
    pub fn on_response(&mut self, r: &ServerResponse) -> Result<TransferStep, TransferError> {
        let object = self.object;
        screen(object, r)?;
        let unexpected = |waiting| TransferError::Unexpected {
            object,
            got: name(r),
            waiting,
        };
        match (self.state, r) {
            (DownloadState::Expedited, ServerResponse::DownloadAck { .. }) => {
                self.state = DownloadState::Done;
                Ok(TransferStep::Done(Payload::new()))
            }
            (DownloadState::Initiated, ServerResponse::DownloadAck { .. }) => {
                self.state = DownloadState::Segment {
                    toggle: false,
                    segment: 0,
                };
                Ok(TransferStep::Send(self.next_segment(false)))
            }
            (DownloadState::Expedited | DownloadState::Initiated, _) => {
                Err(unexpected("waiting for the download acknowledge"))
            }
            (
                DownloadState::Segment { toggle, segment },
                ServerResponse::DownloadSegmentAck { toggle: got },
            ) => {
                if *got != toggle {
                    return Err(TransferError::Toggle { object, segment });
                }
                if self.sent == self.data.len() {
                    self.state = DownloadState::Done;
                    return Ok(TransferStep::Done(Payload::new()));
                }
                self.state = DownloadState::Segment {
                    toggle: !toggle,
                    segment: segment + 1,
                };
                Ok(TransferStep::Send(self.next_segment(!toggle)))
            }
            (DownloadState::Segment { .. }, _) => {
                Err(unexpected("waiting for a segment acknowledge"))
            }
            (DownloadState::Done, _) => Err(unexpected("the transfer was complete")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NAME: ObjectAddress = ObjectAddress::new(0x1008, 0);

    fn seg(toggle: bool, data: &[u8], last: bool) -> ServerResponse {
        ServerResponse::UploadSegment {
            toggle,
            data: data.iter().copied().collect(),
            last,
        }
    }

    #[test]
    fn a_segmented_upload_alternates_the_toggle_and_checks_the_size() {
        let (mut up, first) = Upload::new(NAME);
        assert_eq!(first, ClientRequest::UploadInitiate { object: NAME });
        let step = up
            .on_response(&ServerResponse::UploadInitiate {
                object: NAME,
                size: Some(9),
            })
            .unwrap();
        assert_eq!(
            step,
            TransferStep::Send(ClientRequest::UploadSegment { toggle: false })
        );
        let step = up.on_response(&seg(false, b"pum-moc", false)).unwrap();
        assert_eq!(
            step,
            TransferStep::Send(ClientRequest::UploadSegment { toggle: true })
        );
        let step = up.on_response(&seg(true, b"k!", true)).unwrap();
        assert_eq!(
            step,
            TransferStep::Done(b"pum-mock!".as_slice().try_into().unwrap())
        );

        // A repeated toggle, a wrong size, a foreign object, an abort.
        let (mut up, _) = Upload::new(NAME);
        up.on_response(&ServerResponse::UploadInitiate {
            object: NAME,
            size: None,
        })
        .unwrap();
        up.on_response(&seg(false, b"1234567", false)).unwrap();
        let e = up.on_response(&seg(false, b"8", true)).unwrap_err();
        assert_eq!(
            e,
            TransferError::Toggle {
                object: NAME,
                segment: 1
            }
        );
        assert_eq!(
            e.abort(),
            Some(ClientRequest::Abort {
                object: NAME,
                code: AbortCode::TOGGLE_NOT_ALTERNATED
            })
        );
        let (mut up, _) = Upload::new(NAME);
        up.on_response(&ServerResponse::UploadInitiate {
            object: NAME,
            size: Some(3),
        })
        .unwrap();
        assert_eq!(
            up.on_response(&seg(false, b"12", true)),
            Err(TransferError::SizeMismatch {
                object: NAME,
                indicated: 3,
                received: 2
            })
        );
        let (mut up, _) = Upload::new(NAME);
        assert!(matches!(
            up.on_response(&ServerResponse::UploadExpedited {
                object: ObjectAddress::new(0x1009, 0),
                data: [1].as_slice().try_into().unwrap()
            }),
            Err(TransferError::WrongObject { .. })
        ));
        let (mut up, _) = Upload::new(NAME);
        let e = up
            .on_response(&ServerResponse::Abort {
                object: NAME,
                code: AbortCode::OBJECT_DOES_NOT_EXIST,
            })
            .unwrap_err();
        assert_eq!(e.abort(), None, "the server ended it already");
        assert!(e.to_string().contains("object does not exist"), "{e}");
        let (mut up, _) = Upload::new(NAME);
        assert_eq!(
            up.on_response(&ServerResponse::UploadInitiate {
                object: NAME,
                size: Some(1000),
            }),
            Err(TransferError::TooLong {
                object: NAME,
                size: 1000
            })
        );
    }

    #[test]
    fn downloads_are_expedited_up_to_four_bytes_then_segmented() {
        let hb = ObjectAddress::new(0x1017, 0);
        let (mut d, first) = Download::new(hb, &[100, 0], false).unwrap();
        assert_eq!(first.encode().unwrap()[0], 0x2b);
        assert_eq!(
            d.on_response(&ServerResponse::DownloadAck { object: hb }),
            Ok(TransferStep::Done(Payload::new()))
        );
        let text = b"lab bench 3, left"; // 17 bytes: 7 + 7 + 3
        let obj = ObjectAddress::new(0x2000, 0);
        let (mut d, first) = Download::new(obj, text, false).unwrap();
        assert_eq!(
            first,
            ClientRequest::DownloadInitiate {
                object: obj,
                size: Some(17)
            }
        );
        let mut toggles = Vec::new();
        let mut sent = Vec::new();
        let mut step = d
            .on_response(&ServerResponse::DownloadAck { object: obj })
            .unwrap();
        while let TransferStep::Send(ClientRequest::DownloadSegment { toggle, data, last }) = step {
            toggles.push(toggle);
            sent.extend_from_slice(&data);
            assert_eq!(last, sent.len() == text.len());
            step = d
                .on_response(&ServerResponse::DownloadSegmentAck { toggle })
                .unwrap();
        }
        assert_eq!(step, TransferStep::Done(Payload::new()));
        assert_eq!(toggles, [false, true, false]);
        assert_eq!(sent, text);
        // A forced segmented write of two bytes; a wrong acknowledge toggle.
        let (mut d, first) = Download::new(hb, &[100, 0], true).unwrap();
        assert!(matches!(
            first,
            ClientRequest::DownloadInitiate { size: Some(2), .. }
        ));
        d.on_response(&ServerResponse::DownloadAck { object: hb })
            .unwrap();
        assert_eq!(
            d.on_response(&ServerResponse::DownloadSegmentAck { toggle: true }),
            Err(TransferError::Toggle {
                object: hb,
                segment: 0
            })
        );
        assert_eq!(
            Download::new(hb, &[], false).unwrap_err(),
            TransferError::Empty { object: hb }
        );
        let (mut d, _) = Download::new(hb, &[1], false).unwrap();
        assert!(matches!(
            d.on_response(&ServerResponse::UploadSegment {
                toggle: false,
                data: SegmentData::new(),
                last: true
            }),
            Err(TransferError::Unexpected { .. })
        ));
    }
}
