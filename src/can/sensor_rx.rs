//! The rx thread: frames → sensor events for the cycle thread.
//!
//! It waits for frames in short ticks ([`SensorRxConfig::tick`]) so that it checks heartbeat
//! deadlines and its stop flag even on a silent bus. Every frame goes to the raw-frame hook
//! (`try_send`), then through the catalogue decoder — or, with a sensor profile, through its
//! [`ProfileDecoder`], which also sets the nodes' SDO answers aside for the SDO client
//! ([`SensorRx::sdo_answers`]) — : samples become [`EncoderReading`] /
//! [`ForceReading`] in mm and N with their SYNC counter, status and arrival time; heartbeats
//! feed the [`HeartbeatMonitor`]; EMCYs are reported. Frames with ids outside the catalogue and
//! frames that do not decode are counted, never fatal. Events go over a bounded channel with
//! `try_send`; what the channel cannot take is counted. Steady state allocates nothing.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, bounded};
use pum_protocols::can::{CatalogueError, Message, catalogue};

use super::bus::FrameReceiver;
use super::can_log::{CanDirection, CanLogEntry};
use super::heartbeat::{Change, DEFAULT_HEARTBEAT_TIMEOUT, HeartbeatMonitor};
use super::profile_decoder::{Decoded, ProfileDecoder};
use super::{CanError, EncoderReading, ForceReading, SdoAnswer, SensorEvent};

/// SDO answers that may wait for the SDO client (one transfer is in flight at a time).
const SDO_ANSWER_CAPACITY: usize = 64;

/// Settings of the rx thread.
#[derive(Debug, Clone)]
pub struct SensorRxConfig {
    /// Events that may wait for the cycle thread (samples arrive at 2 kHz at 1 kHz SYNC).
    pub event_capacity: usize,
    /// A node without a heartbeat for this long is lost (300 ms: three 100 ms periods).
    pub heartbeat_timeout: Duration,
    /// The longest wait for a frame before deadlines and the stop flag are checked.
    pub tick: Duration,
    /// The raw-frame hook for the candump log.
    pub log: Option<Sender<CanLogEntry>>,
    /// Decode by a sensor profile instead of the catalogue.
    pub profile: Option<ProfileDecoder>,
}

impl Default for SensorRxConfig {
    fn default() -> Self {
        SensorRxConfig {
            event_capacity: 8192,
            heartbeat_timeout: DEFAULT_HEARTBEAT_TIMEOUT,
            tick: Duration::from_millis(5),
            log: None,
            profile: None,
        }
    }
}

/// Counters of the rx thread, as a snapshot.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct SensorRxStats {
    /// Frames received.
    pub frames: u64,
    /// Encoder samples decoded.
    pub encoder_samples: u64,
    /// Force samples decoded.
    pub force_samples: u64,
    pub heartbeats: u64,
    /// EMCY messages.
    pub emcys: u64,
    /// Frames with an id outside the catalogue.
    pub unknown_ids: u64,
    /// Catalogue frames that did not decode (wrong DLC, reserved bits, bad counter, ...).
    pub decode_failures: u64,
    /// SYNC or NMT frames from someone else on the bus (another master?).
    pub foreign_master_frames: u64,
    /// Node losses reported.
    pub nodes_lost: u64,
    /// Events the channel could not take.
    pub events_dropped: u64,
    /// Log entries the recorder's channel could not take.
    pub log_dropped: u64,
    /// SDO answers of the nodes (sensor profiles only).
    pub sdo_answers: u64,
}

#[derive(Debug, Default)]
struct Counters {
    frames: AtomicU64,
    encoder_samples: AtomicU64,
    force_samples: AtomicU64,
    heartbeats: AtomicU64,
    emcys: AtomicU64,
    unknown_ids: AtomicU64,
    decode_failures: AtomicU64,
    foreign_master_frames: AtomicU64,
    nodes_lost: AtomicU64,
    events_dropped: AtomicU64,
    log_dropped: AtomicU64,
    sdo_answers: AtomicU64,
}

impl Counters {
    fn snapshot(&self) -> SensorRxStats {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        SensorRxStats {
            frames: g(&self.frames),
            encoder_samples: g(&self.encoder_samples),
            force_samples: g(&self.force_samples),
            heartbeats: g(&self.heartbeats),
            emcys: g(&self.emcys),
            unknown_ids: g(&self.unknown_ids),
            decode_failures: g(&self.decode_failures),
            foreign_master_frames: g(&self.foreign_master_frames),
            nodes_lost: g(&self.nodes_lost),
            events_dropped: g(&self.events_dropped),
            log_dropped: g(&self.log_dropped),
            sdo_answers: g(&self.sdo_answers),
        }
    }
}

fn bump(counter: &AtomicU64) {
    counter.fetch_add(1, Ordering::Relaxed);
}

/// The running rx thread.
#[derive(Debug)]
pub struct SensorRx {
    events: Receiver<SensorEvent>,
    sdo: Receiver<SdoAnswer>,
    stop: Arc<AtomicBool>,
    counters: Arc<Counters>,
    thread: Option<JoinHandle<()>>,
}

impl SensorRx {
    /// Starts the rx thread on the receive half.
    pub fn spawn(
        receiver: Box<dyn FrameReceiver>,
        config: SensorRxConfig,
    ) -> Result<SensorRx, CanError> {
        let (tx, events) = bounded(config.event_capacity.max(1));
        let (sdo_tx, sdo) = bounded(SDO_ANSWER_CAPACITY);
        let stop = Arc::new(AtomicBool::new(false));
        let counters = Arc::new(Counters::default());
        let worker = Worker {
            receiver,
            events: tx,
            sdo: sdo_tx,
            stop: Arc::clone(&stop),
            counters: Arc::clone(&counters),
            config,
        };
        let thread = std::thread::Builder::new()
            .name("can-rx".into())
            .spawn(move || worker.run())
            .map_err(|e| CanError::Thread {
                what: format!("cannot start: {e}"),
            })?;
        Ok(SensorRx {
            events,
            sdo,
            stop,
            counters,
            thread: Some(thread),
        })
    }

    /// The rx thread's handle, for its scheduling (runtime/realtime.rs); None once stopped.
    pub fn pthread(&self) -> Option<std::os::unix::thread::RawPthread> {
        use std::os::unix::thread::JoinHandleExt;
        self.thread.as_ref().map(|t| t.as_pthread_t())
    }

    /// The events, for the cycle thread.
    pub fn events(&self) -> &Receiver<SensorEvent> {
        &self.events
    }

    /// The nodes' SDO answers, for the SDO client (sensor profiles only).
    pub fn sdo_answers(&self) -> &Receiver<SdoAnswer> {
        &self.sdo
    }

    /// The counters so far.
    pub fn stats(&self) -> SensorRxStats {
        self.counters.snapshot()
    }

    /// True while the thread runs (it ends on a transport error).
    pub fn is_running(&self) -> bool {
        self.thread.as_ref().is_some_and(|t| !t.is_finished())
    }

    /// Stops the thread and returns the final counters.
    pub fn stop(mut self) -> Result<SensorRxStats, CanError> {
        self.join()?;
        Ok(self.stats())
    }

    fn join(&mut self) -> Result<(), CanError> {
        self.stop.store(true, Ordering::SeqCst);
        match self.thread.take() {
            Some(thread) => thread.join().map_err(|_| CanError::Thread {
                what: "panicked".into(),
            }),
            None => Ok(()),
        }
    }
}

impl Drop for SensorRx {
    fn drop(&mut self) {
        let _ = self.join();
    }
}

struct Worker {
    receiver: Box<dyn FrameReceiver>,
    events: Sender<SensorEvent>,
    sdo: Sender<SdoAnswer>,
    stop: Arc<AtomicBool>,
    counters: Arc<Counters>,
    config: SensorRxConfig,
}

impl Worker {
    fn run(mut self) {
        let mut monitor = HeartbeatMonitor::new(self.config.heartbeat_timeout, Instant::now());
        while !self.stop.load(Ordering::Relaxed) {
            match self.receiver.receive(self.config.tick) {
                Ok(Some(received)) => {
                    bump(&self.counters.frames);
                    if let Some(log) = &self.config.log
                        && log
                            .try_send(CanLogEntry {
                                at: received.at,
                                frame: received.frame,
                                direction: CanDirection::Rx,
                            })
                            .is_err()
                    {
                        bump(&self.counters.log_dropped);
                    }
                    self.decode(&received.frame, received.at, &mut monitor);
                }
                Ok(None) => {}
                Err(e) => {
                    self.event(SensorEvent::BusError {
                        detail: e.to_string(),
                        at: Instant::now(),
                    });
                    return;
                }
            }
            let now = Instant::now();
            for change in monitor.check(now).into_iter().flatten() {
                if let Change::Lost { node, silent } = change {
                    bump(&self.counters.nodes_lost);
                    self.event(SensorEvent::NodeLost {
                        node,
                        silent_ms: u64::try_from(silent.as_millis()).unwrap_or(u64::MAX),
                        at: now,
                    });
                }
            }
        }
    }

    fn decode(
        &mut self,
        frame: &pum_protocols::can::CanFrame,
        at: Instant,
        monitor: &mut HeartbeatMonitor,
    ) {
        if let Some(profile) = &self.config.profile {
            let decoded = profile.decode(frame, at);
            self.profiled(decoded, at, monitor);
            return;
        }
        let message = match catalogue::from_frame(frame) {
            Ok(message) => message,
            Err(CatalogueError::UnknownId { .. }) => {
                bump(&self.counters.unknown_ids);
                return;
            }
            Err(_) => {
                bump(&self.counters.decode_failures);
                return;
            }
        };
        let event = match message {
            Message::EncoderSample(s) => {
                bump(&self.counters.encoder_samples);
                SensorEvent::Encoder(EncoderReading {
                    sync_counter: s.sync_counter,
                    position_mm: s.position_mm(),
                    counts: s.counts,
                    status: s.status,
                    received_at: at,
                })
            }
            Message::ForceSample(s) => {
                bump(&self.counters.force_samples);
                SensorEvent::Force(ForceReading {
                    sync_counter: s.sync_counter,
                    force_n: s.force_n(),
                    micronewtons: s.micronewtons,
                    status: s.status,
                    received_at: at,
                })
            }
            Message::Heartbeat(h) => {
                bump(&self.counters.heartbeats);
                if let Some(Change::Recovered { node, state }) =
                    monitor.heartbeat(h.node, h.state, at)
                {
                    self.event(SensorEvent::NodeRecovered { node, state, at });
                }
                SensorEvent::Heartbeat {
                    node: h.node,
                    state: h.state,
                    at,
                }
            }
            Message::Emcy(e) => {
                bump(&self.counters.emcys);
                SensorEvent::Emcy {
                    node: e.node,
                    code: e.error_code,
                    register: e.error_register,
                    vendor: e.vendor,
                    at,
                }
            }
            Message::Sync(_) | Message::Nmt(_) => {
                bump(&self.counters.foreign_master_frames);
                return;
            }
        };
        self.event(event);
    }

    /// A frame decoded by the profile.
    fn profiled(&mut self, decoded: Decoded, at: Instant, monitor: &mut HeartbeatMonitor) {
        let event = match decoded {
            Decoded::Encoder(r) => {
                bump(&self.counters.encoder_samples);
                SensorEvent::Encoder(r)
            }
            Decoded::Force(r) => {
                bump(&self.counters.force_samples);
                SensorEvent::Force(r)
            }
            Decoded::Heartbeat { node, state } => {
                bump(&self.counters.heartbeats);
                if let Some(Change::Recovered { node, state }) = monitor.heartbeat(node, state, at)
                {
                    self.event(SensorEvent::NodeRecovered { node, state, at });
                }
                SensorEvent::Heartbeat { node, state, at }
            }
            Decoded::Emcy {
                node,
                code,
                register,
                vendor,
            } => {
                bump(&self.counters.emcys);
                SensorEvent::Emcy {
                    node,
                    code,
                    register,
                    vendor,
                    at,
                }
            }
            Decoded::Sdo { node, data, len } => {
                bump(&self.counters.sdo_answers);
                // An answer nobody waits for (a transfer given up) is dropped with the channel
                // full; the client drains stale answers before each transfer.
                let _ = self.sdo.try_send(SdoAnswer {
                    node,
                    data,
                    len,
                    at,
                });
                return;
            }
            Decoded::ForeignMaster => {
                bump(&self.counters.foreign_master_frames);
                return;
            }
            Decoded::Unknown => {
                bump(&self.counters.unknown_ids);
                return;
            }
            Decoded::Failure => {
                bump(&self.counters.decode_failures);
                return;
            }
        };
        self.event(event);
    }

    fn event(&self, event: SensorEvent) {
        if self.events.try_send(event).is_err() {
            bump(&self.counters.events_dropped);
        }
    }
}
