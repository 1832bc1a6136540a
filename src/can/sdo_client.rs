//! The SDO client: reads and writes a node's objects over whichever bus the sensor input runs
//! on (slcan or SocketCAN). Requests go out through the [`CanMaster`] (so the candump log has
//! them), answers come from the rx thread ([`SensorRx::sdo_answers`]); the transfer itself —
//! expedited or segmented, toggles, sizes, aborts — is `pum_protocols::can::sdo_transfer`.
//!
//! Each answer must come within the timeout (CiA 301 leaves it to the client; 100 ms by default,
//! the order of what CANopen stacks use: Python's `canopen` waits 0.3 s, CANopenNode's
//! examples 500 ms — a node on a healthy bus answers within a millisecond). On a timeout the
//! client sends the abort `0x05040000` (SDO protocol timed out) and gives up; a protocol error
//! on our side sends the abort its kind calls for. Not for the 1 kHz cycle: this allocates
//! (error texts) and blocks; it runs before the motion and in `probe`.

use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError};
use pum_protocols::can::sdo::{ClientRequest, ServerResponse};
use pum_protocols::can::sdo_transfer::{Download, Payload, TransferError, TransferStep, Upload};
use pum_protocols::can::{CanFrame, NodeId, ObjectAddress};

use super::{CanError, CanMaster, SdoAnswer};

/// How long the client waits for each answer by default.
pub const DEFAULT_SDO_TIMEOUT: Duration = Duration::from_millis(100);

/// Figures of the transfers done.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct SdoFigures {
    /// Transfers completed.
    pub transfers: u64,
    /// Request frames sent.
    pub frames_sent: u64,
    /// Answers received.
    pub frames_received: u64,
    /// The longest round trip of one request and its answer, µs.
    pub max_round_trip_us: u64,
    /// All round trips, µs (for the mean).
    pub total_round_trip_us: u64,
}

/// A client on the sensor input's bus.
pub struct SdoClient<'a> {
    master: &'a mut CanMaster,
    answers: &'a Receiver<SdoAnswer>,
    /// The wait for each answer.
    pub timeout: Duration,
    /// What it did.
    pub figures: SdoFigures,
}

trait Transfer {
    fn feed(&mut self, r: &ServerResponse) -> Result<TransferStep, TransferError>;
    fn object(&self) -> ObjectAddress;
    fn timeout_abort(&self) -> ClientRequest;
}

impl Transfer for Upload {
    fn feed(&mut self, r: &ServerResponse) -> Result<TransferStep, TransferError> {
        self.on_response(r)
    }
    fn object(&self) -> ObjectAddress {
        Upload::object(self)
    }
    fn timeout_abort(&self) -> ClientRequest {
        Upload::timeout_abort(self)
    }
}

impl Transfer for Download {
    fn feed(&mut self, r: &ServerResponse) -> Result<TransferStep, TransferError> {
        self.on_response(r)
    }
    fn object(&self) -> ObjectAddress {
        Download::object(self)
    }
    fn timeout_abort(&self) -> ClientRequest {
        Download::timeout_abort(self)
    }
}

impl<'a> SdoClient<'a> {
    /// A client sending through `master`, reading `answers`.
    pub fn new(master: &'a mut CanMaster, answers: &'a Receiver<SdoAnswer>) -> SdoClient<'a> {
        SdoClient {
            master,
            answers,
            timeout: DEFAULT_SDO_TIMEOUT,
            figures: SdoFigures::default(),
        }
    }

    /// Reads `object` of `node`.
    pub fn upload(&mut self, node: NodeId, object: ObjectAddress) -> Result<Payload, CanError> {
        let (t, first) = Upload::new(object);
        self.run(node, t, first)
    }

    /// Writes `data` to `object` of `node` (expedited up to 4 bytes, else segmented).
    pub fn download(
        &mut self,
        node: NodeId,
        object: ObjectAddress,
        data: &[u8],
    ) -> Result<(), CanError> {
        self.write(node, object, data, false)
    }

    /// Writes `data` to `object` of `node` as a segmented transfer, however short.
    pub fn download_segmented(
        &mut self,
        node: NodeId,
        object: ObjectAddress,
        data: &[u8],
    ) -> Result<(), CanError> {
        self.write(node, object, data, true)
    }

    fn write(
        &mut self,
        node: NodeId,
        object: ObjectAddress,
        data: &[u8],
        segmented: bool,
    ) -> Result<(), CanError> {
        let (t, first) = Download::new(object, data, segmented).map_err(|error| CanError::Sdo {
            node: node.get(),
            error,
        })?;
        self.run(node, t, first).map(drop)
    }

    fn send(&mut self, node: NodeId, request: &ClientRequest) -> Result<Instant, CanError> {
        let bytes = request.encode().map_err(|error| CanError::SdoFrame {
            node: node.get(),
            error,
        })?;
        let frame = CanFrame::standard(node.sdo_request(), &bytes).ok_or(CanError::Catalogue(
            pum_protocols::can::CatalogueError::FrameRejected {
                id: node.sdo_request(),
                len: bytes.len(),
            },
        ))?;
        let at = self.master.send(&frame)?;
        self.figures.frames_sent += 1;
        Ok(at)
    }

    fn run(
        &mut self,
        node: NodeId,
        mut t: impl Transfer,
        first: ClientRequest,
    ) -> Result<Payload, CanError> {
        // Answers of a transfer given up earlier are stale.
        while self.answers.try_recv().is_ok() {}
        let mut request = first;
        loop {
            let sent = self.send(node, &request)?;
            let until = sent + self.timeout;
            let answer = loop {
                match self.answers.recv_deadline(until) {
                    Ok(a) if a.node == node => break a,
                    Ok(_) => {}
                    Err(RecvTimeoutError::Timeout) => {
                        let _ = self.send(node, &t.timeout_abort());
                        return Err(CanError::SdoTimeout {
                            node: node.get(),
                            object: t.object(),
                            waited_ms: self.timeout.as_millis() as u64,
                        });
                    }
                    Err(RecvTimeoutError::Disconnected) => {
                        return Err(CanError::Closed {
                            transport: "CAN".into(),
                            detail: "the rx thread ended during an SDO transfer".into(),
                        });
                    }
                }
            };
            self.figures.frames_received += 1;
            let rtt = answer.at.saturating_duration_since(sent).as_micros() as u64;
            self.figures.max_round_trip_us = self.figures.max_round_trip_us.max(rtt);
            self.figures.total_round_trip_us += rtt;
            let response = ServerResponse::decode(&answer.data[..answer.len]).map_err(|error| {
                CanError::SdoFrame {
                    node: node.get(),
                    error,
                }
            })?;
            match t.feed(&response) {
                Ok(TransferStep::Send(next)) => request = next,
                Ok(TransferStep::Done(data)) => {
                    self.figures.transfers += 1;
                    return Ok(data);
                }
                Err(error) => {
                    if let Some(abort) = error.abort() {
                        let _ = self.send(node, &abort);
                    }
                    return Err(CanError::Sdo {
                        node: node.get(),
                        error,
                    });
                }
            }
        }
    }
}
