//! Pairing the samples of a cycle with its SYNC, and counting late and missing ones.
//!
//! The cycle thread opens a cycle with the counter and the send instant of the SYNC it just
//! sent, offers every sensor event, and closes the cycle when both samples are in or its sample
//! deadline passed. A sample is the open cycle's
//! - by **SYNC counter** ([`PairingMode::SyncCounter`], the catalogue): when it echoes the
//!   open cycle's counter;
//! - by **SYNC window** ([`PairingMode::SyncWindow`], nodes that echo nothing, such as CiA
//!   encoders and analog inputs): when it was received after the open cycle's SYNC went out
//!   (and so before the close: the cycle's sample window). A sample received before that SYNC
//!   answers an earlier one: it is late. What such a pairing cannot see: a sample delayed past
//!   the next SYNC is taken for the next cycle's (and the next cycle's own then counts late).
//!
//! Per node:
//! - **on time**: the sample is the open cycle's (as above) and came before the close;
//! - **missing**: the cycle closed without it;
//! - **late**: a sample for a cycle that is already closed (so late ≤ missing, and
//!   missing − late were lost outright). Repeats for a cycle count as late too.
//!
//! The counter wraps at 240, so a sample more than 239 cycles late would be taken for a new
//! one; at 1 kHz that is a quarter second, far beyond any sample deadline.

use std::time::Instant;

use pum_protocols::can::{Node, SyncCounter};

use super::heartbeat::node_index;
use super::sensor_profile::PairingMode;
use super::{EncoderReading, ForceReading, SensorEvent};

/// Counts of one node.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct NodeSampleCounts {
    /// Samples that came in their cycle.
    pub on_time: u64,
    /// Cycles that closed without the node's sample.
    pub missing: u64,
    /// Samples that came after their cycle closed (or repeated).
    pub late: u64,
}

/// The samples of one closed cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleSamples {
    /// The cycle's SYNC counter.
    pub counter: SyncCounter,
    /// The encoder sample, if it came in time.
    pub encoder: Option<EncoderReading>,
    /// The force sample, if it came in time.
    pub force: Option<ForceReading>,
}

/// Pairs samples with cycles. No allocation.
#[derive(Debug, Clone)]
pub struct SamplePairing {
    mode: PairingMode,
    open: Option<CycleSamples>,
    /// When the open cycle's SYNC went out.
    sync_at: Option<Instant>,
    counts: [NodeSampleCounts; 2],
}

impl Default for SamplePairing {
    fn default() -> Self {
        SamplePairing::with_mode(PairingMode::SyncCounter)
    }
}

impl SamplePairing {
    /// By SYNC counter, no cycle open, nothing counted.
    pub fn new() -> SamplePairing {
        SamplePairing::default()
    }

    /// Pairing by `mode`, no cycle open, nothing counted.
    pub fn with_mode(mode: PairingMode) -> SamplePairing {
        SamplePairing {
            mode,
            open: None,
            sync_at: None,
            counts: [NodeSampleCounts::default(); 2],
        }
    }

    /// How this pairing pairs.
    pub fn mode(&self) -> PairingMode {
        self.mode
    }

    /// Opens the cycle of the SYNC with `counter`, sent now (closing a still-open one first).
    /// A pairing by time needs [`begin_at`](Self::begin_at) with the instant the send began.
    pub fn begin(&mut self, counter: SyncCounter) -> Option<CycleSamples> {
        self.begin_at(counter, Instant::now())
    }

    /// Opens the cycle of the SYNC with `counter` whose send began at `sync_at`
    /// ([`SyncSent::started`](super::SyncSent::started): no answer to it can have been received
    /// earlier), closing a still-open one first.
    pub fn begin_at(&mut self, counter: SyncCounter, sync_at: Instant) -> Option<CycleSamples> {
        let previous = self.close();
        self.open = Some(CycleSamples {
            counter,
            encoder: None,
            force: None,
        });
        self.sync_at = Some(sync_at);
        previous
    }

    /// Takes a sensor event; returns true if it was a sample of the open cycle. Events that
    /// are not samples are ignored (false).
    pub fn offer(&mut self, event: &SensorEvent) -> bool {
        match event {
            SensorEvent::Encoder(r) => {
                let r = *r;
                self.take(Node::Encoder, r.sync_counter, r.received_at, |open| {
                    let empty = open.encoder.is_none();
                    if empty {
                        open.encoder = Some(r);
                    }
                    empty
                })
            }
            SensorEvent::Force(r) => {
                let r = *r;
                self.take(Node::ForceSensor, r.sync_counter, r.received_at, |open| {
                    let empty = open.force.is_none();
                    if empty {
                        open.force = Some(r);
                    }
                    empty
                })
            }
            _ => false,
        }
    }

    fn take(
        &mut self,
        node: Node,
        counter: Option<SyncCounter>,
        received_at: Instant,
        put: impl FnOnce(&mut CycleSamples) -> bool,
    ) -> bool {
        let counts = &mut self.counts[node_index(node)];
        let mode = self.mode;
        let sync_at = self.sync_at;
        let taken = match &mut self.open {
            Some(open) => {
                let belongs = match mode {
                    PairingMode::SyncCounter => counter == Some(open.counter),
                    PairingMode::SyncWindow => sync_at.is_some_and(|s| received_at >= s),
                };
                belongs && put(open)
            }
            None => false,
        };
        if taken {
            counts.on_time += 1;
        } else {
            counts.late += 1;
        }
        taken
    }

    /// True when the open cycle has both samples.
    pub fn is_complete(&self) -> bool {
        self.open
            .is_some_and(|o| o.encoder.is_some() && o.force.is_some())
    }

    /// The open cycle, if any.
    pub fn open(&self) -> Option<&CycleSamples> {
        self.open.as_ref()
    }

    /// Closes the open cycle and returns it; a node without its sample counts as missing.
    pub fn close(&mut self) -> Option<CycleSamples> {
        self.sync_at = None;
        let closed = self.open.take()?;
        if closed.encoder.is_none() {
            self.counts[0].missing += 1;
        }
        if closed.force.is_none() {
            self.counts[1].missing += 1;
        }
        Some(closed)
    }

    /// The counts of `node`.
    pub fn counts(&self, node: Node) -> NodeSampleCounts {
        self.counts[node_index(node)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pum_protocols::can::{EncoderStatus, ForceStatus};
    use std::time::Instant;

    fn enc_at(at: Instant) -> SensorEvent {
        SensorEvent::Encoder(EncoderReading {
            sync_counter: None,
            position_mm: 9.0,
            counts: 90_000,
            status: EncoderStatus::empty(),
            received_at: at,
        })
    }

    fn force_at(at: Instant) -> SensorEvent {
        SensorEvent::Force(ForceReading {
            sync_counter: None,
            force_n: 0.0,
            micronewtons: 0,
            status: ForceStatus::empty(),
            received_at: at,
        })
    }

    #[test]
    fn without_an_echo_a_sample_belongs_to_the_sync_it_follows() {
        use std::time::Duration;
        let c = |v| SyncCounter::new(v).unwrap();
        let ms = Duration::from_millis;
        let t0 = Instant::now();
        let mut p = SamplePairing::with_mode(PairingMode::SyncWindow);
        assert_eq!(p.mode(), PairingMode::SyncWindow);
        // Cycle 1 at t0: both answer after it.
        p.begin_at(c(1), t0);
        assert!(p.offer(&enc_at(t0 + ms(0))));
        assert!(
            !p.offer(&enc_at(t0 + ms(1))),
            "a second sample in a cycle is late"
        );
        assert!(p.offer(&force_at(t0 + ms(1))));
        assert!(p.is_complete());
        // Cycle 2 at t0 + 10 ms: the force sample misses its window and arrives while cycle 3
        // is open, received before cycle 3's SYNC went out: late, not cycle 3's.
        p.begin_at(c(2), t0 + ms(10));
        assert!(p.offer(&enc_at(t0 + ms(10))));
        let closed = p.begin_at(c(3), t0 + ms(20)).unwrap();
        assert!(closed.force.is_none());
        assert!(!p.offer(&force_at(t0 + ms(19))));
        assert!(p.offer(&force_at(t0 + ms(20))));
        assert!(p.offer(&enc_at(t0 + ms(21))));
        p.close();
        assert_eq!(
            p.counts(Node::ForceSensor),
            NodeSampleCounts {
                on_time: 2,
                missing: 1,
                late: 1
            }
        );
        assert_eq!(
            p.counts(Node::Encoder),
            NodeSampleCounts {
                on_time: 3,
                missing: 0,
                late: 1
            }
        );
        // The echo is ignored in this mode; with no cycle open, everything is late.
        assert!(!p.offer(&enc(4)));
    }

    fn enc(counter: u8) -> SensorEvent {
        SensorEvent::Encoder(EncoderReading {
            sync_counter: SyncCounter::new(counter),
            position_mm: 9.0,
            counts: 90_000,
            status: EncoderStatus::empty(),
            received_at: Instant::now(),
        })
    }

    fn force(counter: u8) -> SensorEvent {
        SensorEvent::Force(ForceReading {
            sync_counter: SyncCounter::new(counter),
            force_n: 0.0,
            micronewtons: 0,
            status: ForceStatus::empty(),
            received_at: Instant::now(),
        })
    }

    #[test]
    fn samples_pair_by_counter_and_late_ones_are_counted() {
        let c = |v| SyncCounter::new(v).unwrap();
        let mut p = SamplePairing::new();
        p.begin(c(1));
        assert!(p.offer(&enc(1)));
        assert!(!p.is_complete());
        assert!(p.offer(&force(1)));
        assert!(p.is_complete());
        let done = p.close().unwrap();
        assert_eq!(done.counter, c(1));
        assert!(done.encoder.is_some() && done.force.is_some());
        // Cycle 2: the force sample misses the cycle and comes during cycle 3.
        p.begin(c(2));
        assert!(p.offer(&enc(2)));
        assert!(!p.offer(&enc(2)), "a repeat is late");
        let closed = p.begin(c(3)).unwrap();
        assert!(closed.force.is_none());
        assert!(!p.offer(&force(2)));
        assert!(p.offer(&force(3)));
        p.close();
        assert_eq!(
            p.counts(Node::ForceSensor),
            NodeSampleCounts {
                on_time: 2,
                missing: 1,
                late: 1
            }
        );
        assert_eq!(
            p.counts(Node::Encoder),
            NodeSampleCounts {
                on_time: 2,
                missing: 1,
                late: 1
            }
        );
        // Without an open cycle everything is late; other events are ignored.
        assert!(!p.offer(&enc(4)));
        assert_eq!(p.counts(Node::Encoder).late, 2);
    }
}
