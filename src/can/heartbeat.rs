//! Heartbeat consumer: a node silent for longer than the timeout is lost.
//!
//! The nodes produce a heartbeat every 100 ms (can-slcan.md); the consumer time is 300 ms,
//! three producer periods, so one late or lost heartbeat is not a loss and three are. A node
//! never heard from counts as silent since the monitor started. Only heartbeats count, as in
//! CANopen: a node that still sends PDOs but no heartbeat is not in the state it claims.

use std::time::{Duration, Instant};

use pum_protocols::can::{NmtState, Node};

/// The default heartbeat consumer time.
pub const DEFAULT_HEARTBEAT_TIMEOUT: Duration = Duration::from_millis(300);

/// The catalogue's two nodes, in index order.
pub const NODES: [Node; 2] = [Node::Encoder, Node::ForceSensor];

/// Index of a node in per-node arrays.
pub fn node_index(node: Node) -> usize {
    match node {
        Node::Encoder => 0,
        Node::ForceSensor => 1,
    }
}

#[derive(Debug, Clone, Copy)]
struct Watch {
    last: Option<Instant>,
    state: Option<NmtState>,
    lost: bool,
}

/// What a check or a heartbeat changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    /// The node has been silent for `silent`.
    Lost { node: Node, silent: Duration },
    /// The node is back.
    Recovered { node: Node, state: NmtState },
}

/// Tracks the last heartbeat of each node.
#[derive(Debug, Clone)]
pub struct HeartbeatMonitor {
    timeout: Duration,
    started: Instant,
    nodes: [Watch; 2],
}

impl HeartbeatMonitor {
    /// A monitor started at `now`.
    pub fn new(timeout: Duration, now: Instant) -> HeartbeatMonitor {
        let watch = Watch {
            last: None,
            state: None,
            lost: false,
        };
        HeartbeatMonitor {
            timeout,
            started: now,
            nodes: [watch; 2],
        }
    }

    /// Records a heartbeat; returns `Recovered` if the node was lost.
    pub fn heartbeat(&mut self, node: Node, state: NmtState, at: Instant) -> Option<Change> {
        let watch = &mut self.nodes[node_index(node)];
        watch.last = Some(at);
        watch.state = Some(state);
        if watch.lost {
            watch.lost = false;
            Some(Change::Recovered { node, state })
        } else {
            None
        }
    }

    /// The nodes that became lost by `now` (each is reported once per loss).
    pub fn check(&mut self, now: Instant) -> [Option<Change>; 2] {
        let mut out = [None, None];
        for (i, node) in NODES.into_iter().enumerate() {
            let watch = &mut self.nodes[i];
            let silent = now.saturating_duration_since(watch.last.unwrap_or(self.started));
            if !watch.lost && silent > self.timeout {
                watch.lost = true;
                out[i] = Some(Change::Lost { node, silent });
            }
        }
        out
    }

    /// The last state the node reported, if it ever did.
    pub fn state(&self, node: Node) -> Option<NmtState> {
        self.nodes[node_index(node)].state
    }

    /// True while the node is lost.
    pub fn is_lost(&self, node: Node) -> bool {
        self.nodes[node_index(node)].lost
    }

    /// When the node's last heartbeat came.
    pub fn last_heartbeat(&self, node: Node) -> Option<Instant> {
        self.nodes[node_index(node)].last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_node_is_lost_after_the_timeout_once_and_recovers() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let mut m = HeartbeatMonitor::new(ms(300), t0);
        m.heartbeat(Node::Encoder, NmtState::Operational, t0 + ms(100));
        m.heartbeat(Node::ForceSensor, NmtState::Operational, t0 + ms(100));
        assert_eq!(m.check(t0 + ms(400)), [None, None]);
        // Only the force node goes on.
        m.heartbeat(Node::ForceSensor, NmtState::Operational, t0 + ms(350));
        assert_eq!(
            m.check(t0 + ms(401)),
            [
                Some(Change::Lost {
                    node: Node::Encoder,
                    silent: ms(301)
                }),
                None
            ]
        );
        assert!(m.is_lost(Node::Encoder));
        assert_eq!(m.check(t0 + ms(500)), [None, None], "reported once");
        assert_eq!(
            m.heartbeat(Node::Encoder, NmtState::Stopped, t0 + ms(600)),
            Some(Change::Recovered {
                node: Node::Encoder,
                state: NmtState::Stopped
            })
        );
        assert_eq!(m.state(Node::Encoder), Some(NmtState::Stopped));
    }

    #[test]
    fn a_node_never_heard_from_is_lost_after_the_timeout_from_start() {
        let t0 = Instant::now();
        let mut m = HeartbeatMonitor::new(Duration::from_millis(300), t0);
        assert_eq!(m.check(t0 + Duration::from_millis(300)), [None, None]);
        let lost = m.check(t0 + Duration::from_millis(301));
        assert!(lost.iter().all(Option::is_some));
        assert_eq!(m.state(Node::ForceSensor), None);
    }
}
