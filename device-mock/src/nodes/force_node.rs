//! Node 2, the force sensor: TPDO1 `0x182` = force i32 (1 µN, compression positive), status
//! (bit 0 sensor fault, bit 1 overload beyond ±5 N), the SYNC counter it answers.

use pum_protocols::can::catalogue::{ForceSample, Message};
use pum_protocols::can::{CanFrame, SyncCounter};

use super::node_state::frame;
use crate::sensors::Readings;

/// The force sensor's TPDO for one SYNC.
pub(crate) fn tpdo(readings: &Readings, counter: Option<SyncCounter>) -> CanFrame {
    frame(&Message::ForceSample(ForceSample {
        micronewtons: readings.force_micronewtons,
        status: readings.force_status,
        sync_counter: counter,
    }))
}
