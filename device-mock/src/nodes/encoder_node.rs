//! Node 1, the linear encoder: TPDO1 `0x181` = position i32 (0.1 µm, stage coordinates),
//! status (bit 0 sensor fault, bit 1 not referenced — always 0: an absolute scale), the SYNC
//! counter it answers.

use pum_protocols::can::catalogue::{EncoderSample, Message};
use pum_protocols::can::{CanFrame, SyncCounter};

use super::node_state::frame;
use crate::sensors::Readings;

/// The encoder's TPDO for one SYNC.
pub(crate) fn tpdo(readings: &Readings, counter: Option<SyncCounter>) -> CanFrame {
    frame(&Message::EncoderSample(EncoderSample {
        counts: readings.encoder_counts,
        status: readings.encoder_status,
        sync_counter: counter,
    }))
}
