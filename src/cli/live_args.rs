//! `--live [ADDR]`, shared by every command that runs the motor (`track`, `surgery`, `demo`,
//! `soak`): the Foxglove live view of the run (record/live_server.rs).

use std::net::SocketAddr;

use clap::Args;

use crate::record::live_server::{DEFAULT_ADDR, LiveError};
use crate::record::{LiveFeed, LiveServer};

/// The live-view option.
#[derive(Debug, Args, Clone, Default)]
pub struct LiveArgs {
    /// Watch the run live in Foxglove: a Foxglove WebSocket server on ADDR (127.0.0.1:8765 when
    /// given without one; port 0 picks a free port) publishing /cycle, /events, /run, /can and
    /// /gcs at the full cycle rate. In Foxglove: Open connection → Foxglove WebSocket →
    /// ws://ADDR. Off by default.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = DEFAULT_ADDR)]
    pub live: Option<SocketAddr>,
}

/// A started live view (or none), kept for the command's whole run.
#[derive(Debug, Default)]
pub struct Live {
    feed: Option<LiveFeed>,
    /// Dropped last: stops the server, closing every connection.
    _server: Option<LiveServer>,
}

impl Live {
    /// The feed for [`crate::job::Output::live`].
    pub fn feed(&self) -> Option<&LiveFeed> {
        self.feed.as_ref()
    }
}

impl LiveArgs {
    /// Starts the server if `--live` was given, and says where to connect (stdout, first line).
    pub fn start(&self) -> Result<Live, LiveError> {
        let Some(addr) = self.live else {
            return Ok(Live::default());
        };
        let server = LiveServer::start(addr)?;
        println!(
            "live view: {} (Foxglove: Open connection → Foxglove WebSocket)",
            server.url()
        );
        Ok(Live {
            feed: Some(server.feed()),
            _server: Some(server),
        })
    }
}
