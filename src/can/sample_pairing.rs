//! Pairing the samples of a cycle by their SYNC counter, and counting late and missing ones.
//!
//! The cycle thread opens a cycle with the counter of the SYNC it just sent, offers every
//! sensor event, and closes the cycle when both samples are in or its sample deadline passed.
//! Per node:
//! - **on time**: the sample echoes the open cycle's counter and came before the close;
//! - **missing**: the cycle closed without it;
//! - **late**: a sample for a cycle that is already closed (so late ≤ missing, and
//!   missing − late were lost outright). Repeats for a cycle count as late too.
//!
//! The counter wraps at 240, so a sample more than 239 cycles late would be taken for a new
//! one; at 1 kHz that is a quarter second, far beyond any sample deadline.

use pum_protocols::can::{Node, SyncCounter};

use super::heartbeat::node_index;
use super::{EncoderReading, ForceReading, SensorEvent};

/// Counts of one node.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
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
#[derive(Debug, Clone, Default)]
pub struct SamplePairing {
    open: Option<CycleSamples>,
    counts: [NodeSampleCounts; 2],
}

impl SamplePairing {
    /// No cycle open, nothing counted.
    pub fn new() -> SamplePairing {
        SamplePairing::default()
    }

    /// Opens the cycle of the SYNC with `counter` (closing a still-open one first).
    pub fn begin(&mut self, counter: SyncCounter) -> Option<CycleSamples> {
        let previous = self.close();
        self.open = Some(CycleSamples {
            counter,
            encoder: None,
            force: None,
        });
        previous
    }

    /// Takes a sensor event; returns true if it was a sample of the open cycle. Events that
    /// are not samples are ignored (false).
    pub fn offer(&mut self, event: &SensorEvent) -> bool {
        match event {
            SensorEvent::Encoder(r) => {
                let r = *r;
                self.take(Node::Encoder, r.sync_counter, |open| {
                    let empty = open.encoder.is_none();
                    if empty {
                        open.encoder = Some(r);
                    }
                    empty
                })
            }
            SensorEvent::Force(r) => {
                let r = *r;
                self.take(Node::ForceSensor, r.sync_counter, |open| {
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
        put: impl FnOnce(&mut CycleSamples) -> bool,
    ) -> bool {
        let counts = &mut self.counts[node_index(node)];
        let taken = match &mut self.open {
            Some(open) if counter == Some(open.counter) => put(open),
            _ => false,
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
