//! The pseudo terminals the host talks to, and their symlinks.
//!
//! The mock owns the master side; the host opens the slave (`/dev/pts/N`, or the symlink made
//! for it) exactly as it would open `/dev/ttyUSB0`. The mock keeps a handle on the slave open
//! for as long as the pty lives: without one, reads on the master fail with EIO / hang-up
//! whenever no host has the slave open (between two host sessions, before the first).
//!
//! Closing ([`PtyCloser::close`], the `pty-close`/`can-close` faults, shutdown) drops that
//! handle, makes every thread drop its master handle, and removes the symlink, so the host sees
//! what it sees when a USB adapter is unplugged: EIO or hang-up on its open file, and the path
//! gone.

use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};

use crate::error::MockError;

/// How long a read on the master waits before the thread looks at its stop flags.
pub(crate) const POLL_INTERVAL: Duration = Duration::from_millis(10);

/// One pty: the master (for the mock's threads) and what closing it takes.
pub(crate) struct Pty {
    master: TTYPort,
    closer: std::sync::Arc<PtyCloser>,
}

/// Closes a pty once, from any thread.
pub(crate) struct PtyCloser {
    closed: AtomicBool,
    keepalive: Mutex<Option<TTYPort>>,
    slave_path: PathBuf,
    link: Option<PathBuf>,
}

impl Pty {
    /// Opens a pty pair and, if asked, a symlink to its slave at `link`. A stale symlink at
    /// `link` is replaced; anything else there is refused.
    pub(crate) fn open(what: &'static str, link: Option<&Path>) -> Result<Pty, MockError> {
        let (mut master, keepalive) =
            TTYPort::pair().map_err(|source| MockError::Pty { what, source })?;
        let slave_path = PathBuf::from(keepalive.name().ok_or_else(|| MockError::Pty {
            what,
            source: serialport::Error::new(
                serialport::ErrorKind::Unknown,
                "the pty slave has no name",
            ),
        })?);
        master
            .set_timeout(POLL_INTERVAL)
            .map_err(|source| MockError::Pty { what, source })?;
        if let Some(link) = link {
            make_symlink(link, &slave_path)?;
        }
        Ok(Pty {
            master,
            closer: std::sync::Arc::new(PtyCloser {
                closed: AtomicBool::new(false),
                keepalive: Mutex::new(Some(keepalive)),
                slave_path,
                link: link.map(Path::to_owned),
            }),
        })
    }

    /// Another handle on the master (each thread holds its own, and drops it when closed).
    pub(crate) fn master(&self, what: &'static str) -> Result<TTYPort, MockError> {
        let mut m = self
            .master
            .try_clone_native()
            .map_err(|source| MockError::Pty { what, source })?;
        m.set_timeout(POLL_INTERVAL)
            .map_err(|source| MockError::Pty { what, source })?;
        Ok(m)
    }

    /// The closer, shared with whoever may close the pty.
    pub(crate) fn closer(&self) -> std::sync::Arc<PtyCloser> {
        self.closer.clone()
    }

    /// What the host opens: the symlink if there is one, else `/dev/pts/N`.
    pub(crate) fn host_path(&self) -> PathBuf {
        self.closer
            .link
            .clone()
            .unwrap_or_else(|| self.closer.slave_path.clone())
    }

    /// The slave device, `/dev/pts/N`.
    pub(crate) fn slave_path(&self) -> &Path {
        &self.closer.slave_path
    }
}

impl PtyCloser {
    /// True once closed.
    pub(crate) fn is_closed(&self) -> bool {
        self.closed.load(Ordering::Acquire)
    }

    /// Closes the pty: the slave handle goes, the symlink goes, every thread drops its master
    /// handle at its next poll.
    pub(crate) fn close(&self) {
        if self.closed.swap(true, Ordering::AcqRel) {
            return;
        }
        drop(
            self.keepalive
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .take(),
        );
        self.remove_link();
    }

    /// Removes the symlink if it still points at this pty.
    fn remove_link(&self) {
        if let Some(link) = &self.link
            && std::fs::read_link(link).is_ok_and(|t| t == self.slave_path)
            && let Err(e) = std::fs::remove_file(link)
        {
            log::warn!("pum-mock: cannot remove {}: {e}", link.display());
        }
    }
}

fn make_symlink(link: &Path, target: &Path) -> Result<(), MockError> {
    match std::fs::symlink_metadata(link) {
        Ok(meta) if meta.file_type().is_symlink() => {
            std::fs::remove_file(link).map_err(|source| MockError::Symlink {
                path: link.to_owned(),
                target: target.to_owned(),
                source,
            })?;
        }
        Ok(_) => {
            return Err(MockError::LinkPathTaken {
                path: link.to_owned(),
            });
        }
        Err(_) => {}
    }
    std::os::unix::fs::symlink(target, link).map_err(|source| MockError::Symlink {
        path: link.to_owned(),
        target: target.to_owned(),
        source,
    })
}

/// Writes all of `bytes`, retrying while the host's side is full, for at most `patience`.
/// Returns how many bytes were written (fewer: the host did not read, or the pty closed).
pub(crate) fn write_patiently(
    port: &mut TTYPort,
    mut bytes: &[u8],
    patience: Duration,
    closer: &PtyCloser,
) -> usize {
    let deadline = Instant::now() + patience;
    let total = bytes.len();
    while !bytes.is_empty() && !closer.is_closed() {
        match port.write(bytes) {
            Ok(0) => break,
            Ok(n) => bytes = &bytes[n..],
            Err(e)
                if e.kind() == io::ErrorKind::TimedOut
                    || e.kind() == io::ErrorKind::Interrupted =>
            {
                if Instant::now() >= deadline {
                    break;
                }
            }
            Err(e) => {
                log::debug!("pum-mock: pty write: {e}");
                break;
            }
        }
    }
    total - bytes.len()
}
