//! What the two sensors read, from the plant's truth and the sensor faults.
//!
//! - **Encoder** (node 1): the slider's quantised position in stage coordinates, counts of
//!   0.1 µm. It is an absolute linear scale read by the CAN node, independent of the box's
//!   referencing, so its "not referenced" status bit stays 0.
//! - **Force sensor** (node 2): the membrane's contact force, µN, compression positive, plus
//!   optional Gaussian noise (`--force-noise-n`, seeded) and spikes. Its range is ±5 N (the
//!   forces of the procedure are around 0.1 N): beyond it the reading is clamped to the range
//!   and the overload bit is set.
//!
//! A stuck sensor repeats the value it had when the fault started. A sensor fault sets status
//! bit 0 (the value keeps coming, but must not be trusted) and its start and end are announced
//! by EMCY (see [`crate::nodes`]).

use pum_protocols::can::units::{mm_to_counts_saturating, n_to_micronewtons_saturating};
use pum_protocols::can::{EncoderStatus, ForceStatus, Node};

use crate::fault_schedule::{FaultClocks, FaultSchedule};
use crate::rng::Rng;

/// Range of the force sensor, N.
pub const FORCE_RANGE_N: f64 = 5.0;

/// One sample of both sensors, without its SYNC counter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Readings {
    /// Encoder counts (0.1 µm), stage coordinates.
    pub encoder_counts: i32,
    pub encoder_status: EncoderStatus,
    /// Force, µN.
    pub force_micronewtons: i32,
    pub force_status: ForceStatus,
}

/// A sensor fault started (true) or ended (false) on a node.
pub(crate) type FaultEdge = (Node, bool);

/// The sensors' state between samples.
#[derive(Clone, Debug)]
pub(crate) struct SensorModel {
    noise_sigma_n: f64,
    rng: Rng,
    stuck_encoder: Option<i32>,
    stuck_force: Option<i32>,
    /// Sensor fault announced (encoder, force).
    faulted: [bool; 2],
}

impl SensorModel {
    pub(crate) fn new(noise_sigma_n: f64, seed: u64) -> Self {
        SensorModel {
            noise_sigma_n,
            rng: Rng::new(seed),
            stuck_encoder: None,
            stuck_force: None,
            faulted: [false; 2],
        }
    }

    /// Reads both sensors at `encoder_mm` (quantised, stage coordinates) and `force_n` (true).
    pub(crate) fn read(
        &mut self,
        encoder_mm: f64,
        force_n: f64,
        faults: &mut FaultSchedule,
        c: FaultClocks,
    ) -> Readings {
        let mut force = force_n + faults.spike_n(c);
        if self.noise_sigma_n > 0.0 {
            force += self.noise_sigma_n * self.rng.normal();
        }
        let mut force_status = ForceStatus::empty();
        if force.abs() > FORCE_RANGE_N {
            force_status |= ForceStatus::OVERLOAD;
            force = force.clamp(-FORCE_RANGE_N, FORCE_RANGE_N);
        }
        let mut encoder_counts = mm_to_counts_saturating(encoder_mm);
        let mut force_micronewtons = n_to_micronewtons_saturating(force);
        encoder_counts = freeze(
            &mut self.stuck_encoder,
            faults.stuck(Node::Encoder, c),
            encoder_counts,
        );
        force_micronewtons = freeze(
            &mut self.stuck_force,
            faults.stuck(Node::ForceSensor, c),
            force_micronewtons,
        );
        let mut encoder_status = EncoderStatus::empty();
        if faults.sensor_fault(Node::Encoder, c) {
            encoder_status |= EncoderStatus::SENSOR_FAULT;
        }
        if faults.sensor_fault(Node::ForceSensor, c) {
            force_status |= ForceStatus::SENSOR_FAULT;
        }
        Readings {
            encoder_counts,
            encoder_status,
            force_micronewtons,
            force_status,
        }
    }

    /// Sensor faults that started or ended since the last call.
    pub(crate) fn fault_edges(&mut self, faults: &FaultSchedule, c: FaultClocks) -> Vec<FaultEdge> {
        let mut edges = Vec::new();
        for (i, node) in [Node::Encoder, Node::ForceSensor].into_iter().enumerate() {
            let now = faults.sensor_fault(node, c);
            if now != self.faulted[i] {
                self.faulted[i] = now;
                edges.push((node, now));
            }
        }
        edges
    }
}

/// The value to report: the frozen one while stuck (frozen at the first stuck sample).
fn freeze(slot: &mut Option<i32>, stuck: bool, value: i32) -> i32 {
    if stuck {
        *slot.get_or_insert(value)
    } else {
        *slot = None;
        value
    }
}
