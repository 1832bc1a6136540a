//! The box on its pty: bytes from the host → commands → answers, through the emulated link.
//!
//! Three threads per box:
//! - **gcs-rx** reads the pty master and stamps every chunk with the instant it was read;
//! - **gcs-box** splits the stream into commands ([`CommandSplitter`]: LF-terminated lines, the
//!   single-byte commands at once), computes when each command's last byte has crossed the
//!   link ([`crate::link`]), waits until then, executes it against the rig, and queues the
//!   answer;
//! - **gcs-tx** writes answers out at the link's rate.
//!
//! Also here: the serial faults (garbage in front of an answer, an answer cut mid-line, a
//! silent box), the inter-character timeout (a partial line left alone for 1 s is dropped,
//! error 307 — the C-867's timeout value is not documented where we looked; 1 s is far above
//! any host's gap between the bytes of one write), `RBT` (the box is deaf for 200 ms, its
//! buffers are emptied; a real C-867 takes a few seconds) and the baud rate of an RS-232 link
//! (`--link rs232:BAUD`): the box's rate is what `IFC RSBAUD` last set (the power-on value is
//! `BAUD`, or what `IFS` stored), the host's is the rate it set on its end of the pty (the pty
//! shares its termios with the mock's end, so the mock reads it there). Bytes that arrive while
//! the two differ are dropped — a UART at the wrong rate reads framing errors, not commands —
//! and counted in `serial_bytes_wrong_baud`; the line is paced at the box's rate. Over USB
//! there is no baud rate.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, RecvTimeoutError, Sender};
use pum_protocols::gcs::{Command, CommandError, CommandSplitter, Received, error_code};
use serialport::TTYPort;

use super::dispatch;
use super::identity;
use crate::config::Link;
use crate::error::MockError;
use crate::link::LinePacer;
use crate::rig::Shared;
use crate::transport::pty::{POLL_INTERVAL, Pty, PtyCloser, write_patiently};

/// A partial line older than this is dropped (error 307).
pub const INTERCHARACTER_TIMEOUT: Duration = Duration::from_secs(1);
/// How long the box is deaf after `RBT`.
pub const REBOOT_TIME: Duration = Duration::from_millis(200);
/// How long the box keeps trying to hand an answer to a host that does not read.
const WRITE_PATIENCE: Duration = Duration::from_millis(200);

/// An answer on its way out.
struct Outgoing {
    bytes: Vec<u8>,
    ready: Instant,
    /// Reboot generation it belongs to: answers of an earlier one are dropped.
    generation: u64,
    /// The line's byte time when it was composed (None: USB, which has none).
    byte_time: Option<Duration>,
}

/// Bytes read from the pty: when, what, and the host's baud rate then (None: unknown).
type Chunk = (Instant, Vec<u8>, Option<u32>);

/// Starts the box on `pty` (consumed: the threads hold the only master handles, so that
/// closing them really closes the pty).
pub(crate) fn spawn(
    shared: Arc<Shared>,
    pty: Pty,
    link: Link,
) -> Result<Vec<JoinHandle<()>>, MockError> {
    let closer = pty.closer();
    let rx_port = pty.master("GCS serial line")?;
    let tx_port = pty.master("GCS serial line")?;
    drop(pty);
    let (chunks_tx, chunks_rx) = crossbeam_channel::bounded::<Chunk>(1024);
    let (out_tx, out_rx) = crossbeam_channel::bounded::<Outgoing>(1024);
    let generation = Arc::new(AtomicU64::new(0));
    let mut threads = Vec::new();
    {
        let (shared, closer) = (shared.clone(), closer.clone());
        threads.push(spawn_named("gcs-rx", move || {
            read_loop(&shared, &closer, rx_port, &chunks_tx)
        })?);
    }
    {
        let (shared, closer, generation) = (shared.clone(), closer.clone(), generation.clone());
        threads.push(spawn_named("gcs-box", move || {
            Executor::new(shared, closer, link, generation, out_tx).run(&chunks_rx)
        })?);
    }
    threads.push(spawn_named("gcs-tx", move || {
        write_loop(&shared, &closer, tx_port, link, &generation, &out_rx)
    })?);
    Ok(threads)
}

pub(crate) fn spawn_named(
    name: &'static str,
    f: impl FnOnce() + Send + 'static,
) -> Result<JoinHandle<()>, MockError> {
    std::thread::Builder::new()
        .name(name.to_owned())
        .spawn(f)
        .map_err(|source| MockError::Thread { name, source })
}

fn stopping(shared: &Shared, closer: &PtyCloser) -> bool {
    shared.shutdown.load(Ordering::Relaxed) || closer.is_closed()
}

fn read_loop(shared: &Shared, closer: &PtyCloser, mut port: TTYPort, chunks: &Sender<Chunk>) {
    use serialport::SerialPort;
    use std::io::Read;
    let mut buf = [0u8; 4096];
    while !stopping(shared, closer) {
        match port.read(&mut buf) {
            Ok(0) => {}
            Ok(n) => {
                let at = Instant::now();
                // The pty's two ends share one termios: this is the rate the host set.
                let host_baud = port.baud_rate().ok();
                if chunks.send((at, buf[..n].to_vec(), host_baud)).is_err() {
                    break;
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => {
                log::debug!("pum-mock: GCS pty read: {e}");
                std::thread::sleep(POLL_INTERVAL);
            }
        }
    }
}

fn write_loop(
    shared: &Shared,
    closer: &PtyCloser,
    mut port: TTYPort,
    link: Link,
    generation: &AtomicU64,
    answers: &Receiver<Outgoing>,
) {
    let mut pacer = LinePacer::new(link);
    while !stopping(shared, closer) {
        let item = match answers.recv_timeout(POLL_INTERVAL) {
            Ok(item) => item,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        if let Some(byte_time) = item.byte_time {
            pacer.set_byte_time(byte_time);
        }
        let mut written = 0;
        match pacer.paced() {
            false => {
                written = write_patiently(&mut port, &item.bytes, WRITE_PATIENCE, closer);
            }
            true => {
                // Each byte leaves when the line has carried it (after the bytes before it, or
                // in its frame); write whatever is due, sleep to the next.
                let due: Vec<Instant> = (0..item.bytes.len())
                    .map(|_| pacer.pass(item.ready, 1))
                    .collect();
                while written < item.bytes.len() && !stopping(shared, closer) {
                    if generation.load(Ordering::Relaxed) != item.generation {
                        break;
                    }
                    let now = Instant::now();
                    let n_due = due.partition_point(|d| *d <= now);
                    if n_due > written {
                        let want = n_due - written;
                        let n = write_patiently(
                            &mut port,
                            &item.bytes[written..n_due],
                            WRITE_PATIENCE,
                            closer,
                        );
                        written += n;
                        if n < want {
                            break;
                        }
                    } else {
                        std::thread::sleep(due[written].saturating_duration_since(now));
                    }
                }
            }
        }
        shared.lock().stats.serial_bytes_out += written as u64;
    }
}

/// A command as parsed, or why it could not be.
type Parsed = Result<(Option<u8>, Command), CommandError>;

struct Executor {
    shared: Arc<Shared>,
    closer: Arc<PtyCloser>,
    splitter: CommandSplitter,
    link: Link,
    pacer: LinePacer,
    generation: Arc<AtomicU64>,
    answers: Sender<Outgoing>,
    /// When the last byte received has crossed the link.
    last_arrival: Option<Instant>,
    /// Rebooting until then: input is dropped.
    deaf_until: Option<Instant>,
}

impl Executor {
    fn new(
        shared: Arc<Shared>,
        closer: Arc<PtyCloser>,
        link: Link,
        generation: Arc<AtomicU64>,
        answers: Sender<Outgoing>,
    ) -> Self {
        Executor {
            shared,
            closer,
            splitter: CommandSplitter::new(),
            link,
            pacer: LinePacer::new(link),
            generation,
            answers,
            last_arrival: None,
            deaf_until: None,
        }
    }

    fn run(mut self, chunks: &Receiver<Chunk>) {
        while !stopping(&self.shared, &self.closer) {
            match chunks.recv_timeout(POLL_INTERVAL) {
                Ok((read_at, bytes, host_baud)) => {
                    if self.wrong_baud(host_baud) {
                        self.shared.lock().stats.serial_bytes_wrong_baud += bytes.len() as u64;
                        continue;
                    }
                    self.chunk(read_at, &bytes, host_baud)
                }
                Err(RecvTimeoutError::Timeout) => self.check_intercharacter(Instant::now()),
                Err(RecvTimeoutError::Disconnected) => break,
            }
        }
    }

    /// The box's rate on an RS-232 link (None over USB).
    fn box_baud(&self) -> Option<u32> {
        match self.link {
            Link::Usb | Link::UsbFramed => None,
            Link::Rs232 { .. } => Some(self.shared.lock().ctl.interface.rs_baud),
        }
    }

    /// True if bytes at the host's `host_baud` cannot be read by the box (RS-232 only; an
    /// unknown host rate is given the benefit of the doubt).
    fn wrong_baud(&self, host_baud: Option<u32>) -> bool {
        matches!((self.box_baud(), host_baud), (Some(b), Some(h)) if b != h)
    }

    /// Paces the line at the box's present rate.
    fn follow_box_baud(&mut self) {
        if let Some(byte_time) = self
            .box_baud()
            .and_then(|baud| crate::link::byte_time(Link::Rs232 { baud }))
        {
            self.pacer.set_byte_time(byte_time);
        }
    }

    /// A partial line left alone too long is dropped: error 307.
    fn check_intercharacter(&mut self, now: Instant) {
        if self.splitter.pending().is_empty() {
            return;
        }
        if let Some(last) = self.last_arrival
            && now.saturating_duration_since(last) > INTERCHARACTER_TIMEOUT
        {
            self.splitter.reset();
            self.shared.lock().raise(error_code::RECEIVING_TIMEOUT);
        }
    }

    fn chunk(&mut self, read_at: Instant, bytes: &[u8], host_baud: Option<u32>) {
        self.shared.lock().stats.serial_bytes_in += bytes.len() as u64;
        if self.deaf_until.is_some_and(|until| read_at < until) {
            self.shared.lock().stats.serial_bytes_ignored += bytes.len() as u64;
            return;
        }
        self.deaf_until = None;
        self.check_intercharacter(read_at);
        let mut input = bytes;
        loop {
            let before = input.len();
            let parsed: Option<Parsed> = self.splitter.feed(&mut input).map(|r| {
                r.and_then(|received| match received {
                    Received::Single(b) => Ok((None, Command::Single(b))),
                    Received::Line(line) => Command::parse_addressed(line),
                })
            });
            let arrival = self.pacer.pass(read_at, before - input.len());
            self.last_arrival = Some(arrival);
            let Some(parsed) = parsed else {
                break;
            };
            let backlog = arrival.saturating_duration_since(read_at).as_secs_f64();
            {
                let mut rig = self.shared.lock();
                rig.stats.serial_backlog_s = backlog;
                rig.stats.serial_max_backlog_s = rig.stats.serial_max_backlog_s.max(backlog);
            }
            // Wait for the last byte to cross the line (in short naps: a long backlog must not
            // hold up a shutdown or a closing pty).
            loop {
                let now = Instant::now();
                if arrival <= now || stopping(&self.shared, &self.closer) {
                    break;
                }
                std::thread::sleep((arrival - now).min(POLL_INTERVAL));
            }
            if stopping(&self.shared, &self.closer) {
                return;
            }
            let rebooted = self.execute(parsed, arrival);
            // IFC RSBAUD takes effect with the next byte, RBT with the stored default.
            self.follow_box_baud();
            if !rebooted && self.wrong_baud(host_baud) {
                // The rest of this write was sent at the old rate.
                self.shared.lock().stats.serial_bytes_wrong_baud += input.len() as u64;
                break;
            }
            if rebooted {
                // RBT: the rest of the input is lost with the box's buffers.
                self.shared.lock().stats.serial_bytes_ignored += input.len() as u64;
                self.splitter.reset();
                self.pacer.reset();
                self.generation.fetch_add(1, Ordering::Relaxed);
                self.deaf_until = Some(Instant::now() + REBOOT_TIME);
                break;
            }
        }
    }

    /// Executes one command; true for `RBT`.
    fn execute(&mut self, parsed: Parsed, arrival: Instant) -> bool {
        let now = Instant::now();
        let mut rig = self.shared.lock();
        rig.advance_to_now(now);
        let c = rig.fault_clocks(now);
        rig.note_faults(c);
        if rig.faults.box_silent(c) {
            rig.stats.commands_ignored += 1;
            return false;
        }
        let (address, command) = match parsed {
            // A bare LF: nothing to do (PI's boxes are believed to ignore empty lines).
            Err(CommandError::Empty) => return false,
            Err(e) => {
                rig.raise(e.gcs_error_code());
                return false;
            }
            Ok(p) => p,
        };
        if address.is_some_and(|a| a != identity::ADDRESS) {
            // Another box of a daisy chain is meant.
            rig.stats.commands_ignored += 1;
            return false;
        }
        let executed = dispatch::execute(&mut rig, address, command, now, arrival);
        if let Some(mut bytes) = executed.answer {
            if let Some(n) = rig.faults.take_serial_garbage(c) {
                let garbage: Vec<u8> = (0..n).map(|_| rig.garbage_rng.byte()).collect();
                bytes.splice(0..0, garbage);
            }
            if rig.faults.take_serial_cut(c) {
                // Stop halfway: never the final LF, at least one byte.
                let keep = (bytes.len() / 2).max(1).min(bytes.len() - 1);
                bytes.truncate(keep);
            }
            rig.stats.answers += 1;
            let byte_time = match self.link {
                Link::Usb | Link::UsbFramed => None,
                Link::Rs232 { .. } => crate::link::byte_time(Link::Rs232 {
                    baud: rig.ctl.interface.rs_baud,
                }),
            };
            let item = Outgoing {
                bytes,
                ready: now,
                generation: self.generation.load(Ordering::Relaxed),
                byte_time,
            };
            drop(rig);
            if self.answers.send(item).is_err() {
                return executed.reboot;
            }
        } else {
            drop(rig);
        }
        if executed.drive_arrived {
            self.shared.drive_arrived.notify_all();
        }
        executed.reboot
    }
}
