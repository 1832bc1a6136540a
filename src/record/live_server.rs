//! The live view: a Foxglove WebSocket server (Foxglove's own SDK, the `foxglove` crate) that
//! publishes the run's channels ([`super::channels`]) as the recorder writes them. Foxglove
//! (desktop or web, "Open connection" → `ws://127.0.0.1:8765`) sees `/cycle`, `/events`, `/run`,
//! `/can` and `/gcs` with their schemas and plots them with no setup.
//!
//! - One server for a whole command: `demo` and `soak` run many run folders through it, one
//!   after the other; every run publishes its `/run` at its start, and a client that subscribes
//!   to `/run` later gets the last one at once (the protocol has no latched topics).
//! - Only the recorder thread publishes ([`LiveFeed::publish`]), with the bytes it writes to
//!   run.mcap; the cycle thread never touches the server. A channel nobody subscribes to costs
//!   one atomic load per message.
//! - A slow or stalled client never blocks the recorder: the SDK queues each client's messages
//!   (a backlog of [`BACKLOG_MESSAGES`]) and drops the oldest when the queue is full; a client
//!   whose control queue overflows is disconnected.
//! - The server runs on a tokio runtime of its own with one worker thread (a loopback server
//!   needs no more, and the machine's cores are the cycle's). No TLS: it binds to the address
//!   given, `127.0.0.1:8765` by default.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{Context, PartialMetadata, RawChannel, Schema, WebSocketServer};

use super::channels::{MESSAGE_ENCODING, SCHEMA_ENCODING, Topic};

/// The address `--live` listens on when given without one.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";

/// Messages queued per client before the oldest are dropped: two seconds of `/cycle` at 1 kHz
/// with the CAN frames of the same time.
pub const BACKLOG_MESSAGES: usize = 8192;

/// How long the server stays up for connected clients after the command's last run.
const LINGER: Duration = Duration::from_millis(250);
/// How long it waits for the connections to close.
const CLOSE_WAIT: Duration = Duration::from_secs(1);

/// The live server could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// Its runtime could not be built.
    #[error("--live: cannot start the server's runtime: {0}")]
    Runtime(std::io::Error),
    /// A channel could not be declared.
    #[error("--live: cannot declare the channel {topic}: {reason}")]
    Channel {
        topic: &'static str,
        /// What the SDK said.
        reason: String,
    },
    /// The address could not be bound.
    #[error("--live {addr}: cannot listen there: {reason} (is another server on that port?)")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// What the SDK said.
        reason: String,
    },
}

/// The channels and what went through them, shared by the server's listener and the feeds.
struct Channels {
    channels: [Arc<RawChannel>; 5],
    /// The last `/run` message and its log time, for a client that subscribes after it went out.
    last_run: Mutex<Option<(u64, Vec<u8>)>>,
    /// Messages handed to the SDK per topic (to at least one subscriber).
    published: [AtomicU64; 5],
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// What the recorder publishes through: cheap to clone, one per run.
#[derive(Clone)]
pub struct LiveFeed {
    inner: Arc<Channels>,
}

impl std::fmt::Debug for LiveFeed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveFeed")
            .field("published", &self.published())
            .finish()
    }
}

impl LiveFeed {
    /// Publishes one message of `topic`, logged at `log_time_ns` (ns since the Unix epoch), to
    /// every client subscribed to it. Never blocks: a full client queue drops its oldest message.
    pub fn publish(&self, topic: Topic, log_time_ns: u64, data: &[u8]) {
        let i = topic.index();
        if topic == Topic::Run {
            *lock(&self.inner.last_run) = Some((log_time_ns, data.to_vec()));
        }
        let channel = &self.inner.channels[i];
        if channel.has_sinks() {
            channel.log_with_meta(data, PartialMetadata::with_log_time(log_time_ns));
            self.inner.published[i].fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Whether anyone is subscribed to `topic`.
    pub fn has_subscribers(&self, topic: Topic) -> bool {
        self.inner.channels[topic.index()].has_sinks()
    }

    /// Messages handed to subscribers so far, per topic ([`Topic::ALL`] order).
    pub fn published(&self) -> [u64; 5] {
        std::array::from_fn(|i| self.inner.published[i].load(Ordering::Relaxed))
    }
}

/// Sends the last `/run` to a client that subscribes to it.
struct RunReplay {
    inner: Arc<Channels>,
}

impl ServerListener for RunReplay {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let run = &self.inner.channels[Topic::Run.index()];
        if channel.id() != run.id() {
            return;
        }
        if let Some((log_time, data)) = lock(&self.inner.last_run).as_ref() {
            run.log_with_meta_to_sink(
                data,
                PartialMetadata::with_log_time(*log_time),
                client.sink_id(),
            );
        }
    }
}

/// A running live server.
pub struct LiveServer {
    handle: Option<foxglove::WebSocketServerHandle>,
    /// The channels' context: the SDK holds it weakly, and its channels stop with it.
    _context: Arc<Context>,
    feed: LiveFeed,
    addr: SocketAddr,
    runtime: Option<tokio::runtime::Runtime>,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Starts the server on `addr` (port 0: any free port; [`addr`](Self::addr) says which).
    pub fn start(addr: SocketAddr) -> Result<LiveServer, LiveError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("live-server")
            .enable_all()
            .build()
            .map_err(LiveError::Runtime)?;
        let context = Context::new();
        let mut channels = Vec::with_capacity(Topic::ALL.len());
        for topic in Topic::ALL {
            let channel = context
                .channel_builder(topic.name())
                .message_encoding(MESSAGE_ENCODING)
                .schema(Schema::new(
                    topic.schema_name(),
                    SCHEMA_ENCODING,
                    topic.schema().as_bytes(),
                ))
                .build_raw()
                .map_err(|e| LiveError::Channel {
                    topic: topic.name(),
                    reason: e.to_string(),
                })?;
            channels.push(channel);
        }
        let channels: [Arc<RawChannel>; 5] = channels
            .try_into()
            .unwrap_or_else(|_| unreachable!("one channel per topic"));
        let inner = Arc::new(Channels {
            channels,
            last_run: Mutex::new(None),
            published: Default::default(),
        });
        let handle = WebSocketServer::new()
            .name(concat!("pum-bridge ", env!("CARGO_PKG_VERSION")))
            .bind(addr.ip().to_string(), addr.port())
            .context(&context)
            .message_backlog_size(BACKLOG_MESSAGES)
            .listener(Arc::new(RunReplay {
                inner: Arc::clone(&inner),
            }))
            .tokio_runtime(runtime.handle())
            .start_blocking()
            .map_err(|e| LiveError::Bind {
                addr,
                reason: e.to_string(),
            })?;
        let bound = SocketAddr::new(addr.ip(), handle.port());
        Ok(LiveServer {
            handle: Some(handle),
            _context: context,
            feed: LiveFeed { inner },
            addr: bound,
            runtime: Some(runtime),
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The `ws://` URL to open in Foxglove.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// The feed a run's recorder publishes through.
    pub fn feed(&self) -> LiveFeed {
        self.feed.clone()
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }
}

impl Drop for LiveServer {
    /// Gives connected clients [`LINGER`] to take the last messages, then closes every
    /// connection (a stalled client's at most [`CLOSE_WAIT`] later) and stops the thread.
    fn drop(&mut self) {
        if self.clients() > 0 {
            std::thread::sleep(LINGER);
        }
        if let (Some(handle), Some(runtime)) = (self.handle.take(), self.runtime.as_ref()) {
            let shutdown = handle.stop();
            // A client that reads nothing never takes its Close: its task is aborted when the
            // wait gives up (dropping the shutdown handle aborts what is left).
            let _ =
                runtime.block_on(async { tokio::time::timeout(CLOSE_WAIT, shutdown.wait()).await });
        }
        if let Some(runtime) = self.runtime.take() {
            runtime.shutdown_timeout(CLOSE_WAIT);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_busy_port_is_refused_with_the_address() {
        let first = LiveServer::start("127.0.0.1:0".parse().unwrap()).unwrap();
        assert_ne!(first.addr().port(), 0);
        assert!(first.url().starts_with("ws://127.0.0.1:"));
        let err = LiveServer::start(first.addr()).unwrap_err();
        assert!(matches!(err, LiveError::Bind { .. }), "{err}");
        assert!(err.to_string().contains(&first.addr().to_string()), "{err}");
        // Nobody subscribed: nothing is handed to the SDK.
        let feed = first.feed();
        feed.publish(Topic::Cycle, 1, b"{}");
        assert!(!feed.has_subscribers(Topic::Cycle));
        assert_eq!(feed.published(), [0; 5]);
        assert_eq!(first.clients(), 0);
    }
}
