//! The virtual CAN bus between a transport (the slcan adapter or a SocketCAN interface) and the
//! two nodes: frames from the host go to the nodes, the nodes' frames go to the host, through
//! the frame faults (drop, delay).

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};
use pum_protocols::can::catalogue::{self, Message};
use pum_protocols::can::{CanFrame, Node};

use super::node_state::NodeState;
use super::{encoder_node, force_node};
use crate::controller::server::spawn_named;
use crate::error::MockError;
use crate::fault_schedule::Fate;
use crate::rig::{Shared, handle_sync};

/// Heartbeat period of both nodes.
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(100);

/// Where the nodes' frames go: the host side of a transport.
pub(crate) trait CanSink: Send + Sync {
    /// Sends `frames` to the host in one go; false if they could not go out (the adapter is
    /// closed or at another bit rate, the host does not read, the transport has vanished).
    fn send(&self, frames: &[CanFrame]) -> bool;
}

/// The bus.
pub(crate) struct Bus {
    shared: Arc<Shared>,
    nodes: Mutex<[NodeState; 2]>,
    sink: Arc<dyn CanSink>,
    delayed: Sender<(Instant, CanFrame)>,
}

impl Bus {
    /// A bus with both nodes booted; starts the thread that sends delayed frames.
    pub(crate) fn start(
        shared: Arc<Shared>,
        sink: Arc<dyn CanSink>,
    ) -> Result<(Arc<Bus>, JoinHandle<()>), MockError> {
        let (delayed, delayed_rx) = crossbeam_channel::unbounded();
        let bus = Arc::new(Bus {
            shared,
            nodes: Mutex::new([
                NodeState::booted(Node::Encoder),
                NodeState::booted(Node::ForceSensor),
            ]),
            sink,
            delayed,
        });
        let worker = bus.clone();
        let thread = spawn_named("can-delay", move || worker.delay_line(&delayed_rx))?;
        Ok((bus, thread))
    }

    fn nodes(&self) -> [NodeState; 2] {
        *self.nodes.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The nodes power up: both send their boot-up message.
    pub(crate) fn power_up(&self) {
        let nodes = self.nodes();
        let now = Instant::now();
        for n in nodes {
            self.emit(n.node, vec![n.boot_up()], now);
        }
    }

    /// A frame from the host.
    pub(crate) fn on_host_frame(&self, frame: &CanFrame) {
        self.shared.lock().stats.can_frames_from_host += 1;
        // Frames that are not in the catalogue (or malformed) are not for these nodes.
        match catalogue::from_frame(frame) {
            Ok(Message::Nmt(nmt)) => {
                let now = Instant::now();
                let (reset, started) = {
                    let mut nodes = self.nodes.lock().unwrap_or_else(|p| p.into_inner());
                    let mut reset = Vec::new();
                    let mut started = false;
                    for n in nodes.iter_mut() {
                        let was_operational = n.operational();
                        if n.on_nmt(nmt.command, nmt.node) {
                            reset.push(*n);
                        }
                        started |= n.operational() && !was_operational;
                    }
                    (reset, started)
                };
                if started {
                    // The first SYNC after NMT start is SYNC 0 of a new lockstep stream.
                    self.shared.lock().end_stream(now);
                }
                for n in reset {
                    self.emit(n.node, vec![n.boot_up()], now);
                }
            }
            Ok(Message::Sync(sync)) => self.on_sync(sync.counter),
            Ok(_) | Err(_) => {}
        }
    }

    fn on_sync(&self, counter: Option<pum_protocols::can::SyncCounter>) {
        let sample = handle_sync(&self.shared, counter);
        let nodes = self.nodes();
        let now = Instant::now();
        let mut batch: Vec<CanFrame> = Vec::with_capacity(4);
        let mut fates = Vec::with_capacity(4);
        {
            let mut rig = self.shared.lock();
            for n in nodes {
                let mut frames = Vec::new();
                for (node, on) in &sample.fault_edges {
                    if *node == n.node && n.may_send_emcy() {
                        frames.push(n.emcy(*on));
                    }
                }
                if n.operational() {
                    frames.push(match n.node {
                        Node::Encoder => encoder_node::tpdo(&sample.readings, sample.counter),
                        Node::ForceSensor => force_node::tpdo(&sample.readings, sample.counter),
                    });
                }
                for f in frames {
                    fates.push((f, rig.frame_fate(n.node, now)));
                }
            }
        }
        for (f, fate) in fates {
            match fate {
                Fate::Send => batch.push(f),
                Fate::Drop => {}
                Fate::Delay(by) => {
                    let _ = self.delayed.send((now + by, f));
                }
            }
        }
        if !batch.is_empty() {
            self.send_now(&batch);
        }
    }

    /// Sends `frames` of `node` through its faults.
    fn emit(&self, node: Node, frames: Vec<CanFrame>, now: Instant) {
        let mut batch = Vec::new();
        for f in frames {
            let fate = self.shared.lock().frame_fate(node, now);
            match fate {
                Fate::Send => batch.push(f),
                Fate::Drop => {}
                Fate::Delay(by) => {
                    let _ = self.delayed.send((now + by, f));
                }
            }
        }
        if !batch.is_empty() {
            self.send_now(&batch);
        }
    }

    /// Hands frames to the transport and counts them.
    fn send_now(&self, frames: &[CanFrame]) {
        let sent = self.sink.send(frames);
        let mut rig = self.shared.lock();
        let s = &mut rig.stats;
        if !sent {
            s.can_frames_lost += frames.len() as u64;
            return;
        }
        s.can_frames_to_host += frames.len() as u64;
        for f in frames {
            match f.raw_id() {
                0x181 => s.encoder_tpdos += 1,
                0x182 => s.force_tpdos += 1,
                0x081 | 0x082 => s.emcys += 1,
                0x701 | 0x702 => s.heartbeats += 1,
                _ => {}
            }
        }
    }

    /// Every 100 ms: both heartbeats, and the EMCY of a sensor fault that started or ended
    /// while no SYNC came.
    pub(crate) fn heartbeat_tick(&self) {
        let nodes = self.nodes();
        let now = Instant::now();
        let edges = {
            let mut rig = self.shared.lock();
            let c = rig.fault_clocks(now);
            let rig = &mut *rig;
            rig.sensors.fault_edges(&rig.faults, c)
        };
        for n in nodes {
            let mut frames: Vec<CanFrame> = edges
                .iter()
                .filter(|(node, _)| *node == n.node && n.may_send_emcy())
                .map(|(_, on)| n.emcy(*on))
                .collect();
            frames.push(n.heartbeat());
            self.emit(n.node, frames, now);
        }
    }

    /// Runs the heartbeat clock until shutdown.
    pub(crate) fn heartbeat_loop(&self) {
        let mut next = Instant::now() + HEARTBEAT_PERIOD;
        while !self.shared.shutdown.load(Ordering::Relaxed) {
            let now = Instant::now();
            if now >= next {
                self.heartbeat_tick();
                next += HEARTBEAT_PERIOD;
                if next < now {
                    next = now + HEARTBEAT_PERIOD;
                }
                continue;
            }
            std::thread::sleep((next - now).min(Duration::from_millis(10)));
        }
    }

    /// Sends delayed frames when they are due.
    fn delay_line(&self, frames: &Receiver<(Instant, CanFrame)>) {
        let mut queue: BinaryHeap<Reverse<(Instant, u64)>> = BinaryHeap::new();
        let mut held: HashMap<u64, CanFrame> = HashMap::new();
        let mut seq = 0u64;
        while !self.shared.shutdown.load(Ordering::Relaxed) {
            let now = Instant::now();
            let mut due = Vec::new();
            while let Some(Reverse((at, id))) = queue.peek().copied() {
                if at > now {
                    break;
                }
                queue.pop();
                if let Some(f) = held.remove(&id) {
                    due.push(f);
                }
            }
            if !due.is_empty() {
                self.send_now(&due);
            }
            let wait = queue
                .peek()
                .map_or(Duration::from_millis(10), |Reverse((at, _))| {
                    at.saturating_duration_since(now)
                        .min(Duration::from_millis(10))
                });
            match frames.recv_timeout(wait) {
                Ok((at, f)) => {
                    seq += 1;
                    held.insert(seq, f);
                    queue.push(Reverse((at, seq)));
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
    }
}
