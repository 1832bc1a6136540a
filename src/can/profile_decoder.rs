//! Frames → sensor events by a [`SensorProfile`]: each node's PDO by its layout (value in mm
//! or N, status bits, SYNC echo), its heartbeat and EMCY by their COB-IDs, its SDO answers
//! set aside for the SDO client. What the rx thread does instead of the catalogue decoder when
//! `--sensors` is given. No allocation.

use std::time::Instant;

use pum_protocols::can::pdo::PdoLayout;
use pum_protocols::can::units::n_to_micronewtons_saturating;
use pum_protocols::can::{
    CanFrame, EncoderStatus, ForceStatus, NmtState, Node, NodeId, node_frames,
};

use super::sensor_profile::{SensorProfile, StatusBits};
use super::{EncoderReading, ForceReading};

/// What a frame is, by the profile.
#[derive(Debug, Clone, PartialEq)]
pub enum Decoded {
    /// An encoder sample.
    Encoder(EncoderReading),
    /// A force sample.
    Force(ForceReading),
    /// A heartbeat or boot-up.
    Heartbeat {
        node: Node,
        /// Its state.
        state: NmtState,
    },
    /// An EMCY.
    Emcy {
        node: Node,
        /// Error code.
        code: u16,
        /// Error register.
        register: u8,
        /// Manufacturer bytes.
        vendor: [u8; 5],
    },
    /// An SDO answer of a node.
    Sdo {
        /// Its node id.
        node: NodeId,
        /// The 8 data bytes (or fewer, for a malformed one).
        data: [u8; 8],
        /// How many.
        len: usize,
    },
    /// SYNC or NMT from someone else.
    ForeignMaster,
    /// A frame no node of the profile sends.
    Unknown,
    /// A frame of a node that does not decode (wrong length, bad echo, …).
    Failure,
}

#[derive(Debug, Clone, Copy)]
struct NodeCodec {
    role: Node,
    node_id: NodeId,
    pdo: PdoLayout,
    status: StatusBits,
    emcy: u16,
    sdo: bool,
}

/// The decoder of a profile.
#[derive(Debug, Clone)]
pub struct ProfileDecoder {
    nodes: [NodeCodec; 2],
}

fn bit(status: u8, bit: Option<u8>) -> bool {
    bit.is_some_and(|b| status & (1 << b) != 0)
}

impl ProfileDecoder {
    /// The decoder of `profile`.
    pub fn new(profile: &SensorProfile) -> ProfileDecoder {
        let codec = |n: &super::sensor_profile::SensorNode| NodeCodec {
            role: n.role,
            node_id: n.node_id,
            pdo: n.pdo,
            status: n.status,
            emcy: n.emcy_cob_id,
            sdo: n.device_profile.is_some(),
        };
        ProfileDecoder {
            nodes: [codec(&profile.encoder), codec(&profile.force)],
        }
    }

    /// What `frame`, received `at`, is.
    pub fn decode(&self, frame: &CanFrame, at: Instant) -> Decoded {
        use pum_protocols::embedded_can::Frame as _;
        if frame.is_extended() {
            return Decoded::Unknown;
        }
        let id = frame.raw_id() as u16;
        if id == 0x000 || id == 0x080 {
            return Decoded::ForeignMaster;
        }
        for n in &self.nodes {
            if id == n.pdo.cob_id {
                let Ok(Some(d)) = n.pdo.decode(frame) else {
                    return Decoded::Failure;
                };
                return match n.role {
                    Node::Encoder => {
                        let mut status = EncoderStatus::empty();
                        status.set(
                            EncoderStatus::SENSOR_FAULT,
                            bit(d.status, n.status.sensor_fault),
                        );
                        status.set(
                            EncoderStatus::NOT_REFERENCED,
                            bit(d.status, n.status.second),
                        );
                        Decoded::Encoder(EncoderReading {
                            sync_counter: d.sync_counter,
                            position_mm: d.value,
                            counts: d.raw.clamp(i64::from(i32::MIN), i64::from(i32::MAX)) as i32,
                            status,
                            received_at: at,
                        })
                    }
                    Node::ForceSensor => {
                        let mut status = ForceStatus::empty();
                        status.set(
                            ForceStatus::SENSOR_FAULT,
                            bit(d.status, n.status.sensor_fault),
                        );
                        status.set(ForceStatus::OVERLOAD, bit(d.status, n.status.second));
                        Decoded::Force(ForceReading {
                            sync_counter: d.sync_counter,
                            force_n: d.value,
                            micronewtons: n_to_micronewtons_saturating(d.value),
                            status,
                            received_at: at,
                        })
                    }
                };
            }
            if id == n.node_id.heartbeat() {
                return match node_frames::decode_heartbeat(id, frame.data()) {
                    Ok(state) => Decoded::Heartbeat {
                        node: n.role,
                        state,
                    },
                    Err(_) => Decoded::Failure,
                };
            }
            if id == n.emcy {
                return match node_frames::decode_emcy(id, frame.data()) {
                    Ok(e) => Decoded::Emcy {
                        node: n.role,
                        code: e.error_code,
                        register: e.error_register,
                        vendor: e.vendor,
                    },
                    Err(_) => Decoded::Failure,
                };
            }
            if n.sdo && id == n.node_id.sdo_response() {
                let mut data = [0u8; 8];
                let len = frame.data().len().min(8);
                data[..len].copy_from_slice(&frame.data()[..len]);
                return Decoded::Sdo {
                    node: n.node_id,
                    data,
                    len,
                };
            }
        }
        Decoded::Unknown
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pum_protocols::can::catalogue::{self, EncoderSample, ForceSample, Message};
    use pum_protocols::can::{ForceStatus, SyncCounter};

    /// The catalogue written as a profile decodes the catalogue's frames as the catalogue does.
    #[test]
    fn the_catalogue_profile_decodes_like_the_catalogue() {
        let d = ProfileDecoder::new(&SensorProfile::catalogue());
        let at = Instant::now();
        let e: CanFrame = catalogue::to_frame(&Message::EncoderSample(EncoderSample {
            counts: -123_456,
            status: EncoderStatus::NOT_REFERENCED,
            sync_counter: SyncCounter::new(17),
        }))
        .unwrap();
        let Decoded::Encoder(r) = d.decode(&e, at) else {
            panic!()
        };
        assert_eq!(
            (r.counts, r.position_mm, r.status, r.sync_counter),
            (
                -123_456,
                -12.3456,
                EncoderStatus::NOT_REFERENCED,
                SyncCounter::new(17)
            )
        );
        let f: CanFrame = catalogue::to_frame(&Message::ForceSample(ForceSample {
            micronewtons: 120_000,
            status: ForceStatus::SENSOR_FAULT | ForceStatus::OVERLOAD,
            sync_counter: SyncCounter::new(240),
        }))
        .unwrap();
        let Decoded::Force(r) = d.decode(&f, at) else {
            panic!()
        };
        assert_eq!(r.micronewtons, 120_000);
        assert_eq!(r.force_n, 0.12);
        assert_eq!(r.status, ForceStatus::SENSOR_FAULT | ForceStatus::OVERLOAD);
        let hb = CanFrame::standard(0x702, &[0x05]).unwrap();
        assert_eq!(
            d.decode(&hb, at),
            Decoded::Heartbeat {
                node: Node::ForceSensor,
                state: NmtState::Operational
            }
        );
        // The catalogue's nodes have no SDO server: an SDO answer on 0x581 is nobody's.
        let sdo = CanFrame::standard(0x581, &[0x60, 0, 0, 0, 0, 0, 0, 0]).unwrap();
        assert_eq!(d.decode(&sdo, at), Decoded::Unknown);
        assert_eq!(
            d.decode(&CanFrame::standard(0x080, &[1]).unwrap(), at),
            Decoded::ForeignMaster
        );
        assert_eq!(
            d.decode(&CanFrame::standard(0x181, &[0; 4]).unwrap(), at),
            Decoded::Failure
        );
    }
}
