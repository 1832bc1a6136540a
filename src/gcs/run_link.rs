//! The serial side of the run phase (DESIGN.md "Threads"): a writer thread and a reader thread
//! on the box's line, fed and read by the cycle thread through bounded channels.
//!
//! - The cycle thread hands drive values over with [`DriveHandle::drive`], which never waits.
//!   **Write-through** (the default, [`RunLinkConfig::write_through`]): when nothing is queued,
//!   the line is free (a `try_lock`) and the kernel says it takes bytes now (`poll` with a zero
//!   timeout), the calling thread encodes the `SMO` and writes it itself — a syscall of a few µs
//!   instead of waking the writer thread (19 µs at p50, 44 µs at p99 on the 2-core VM, measured
//!   in a 300 s soak). Otherwise the value goes to the **writer** thread's queue, a `try_send`: a
//!   full queue is refused and counted (it means the link cannot carry the rate). Either way the
//!   `SMO` is encoded into a fixed buffer and written at once — no answer is awaited, nothing is
//!   allocated — and the write's completion is stamped and reported ([`LinkEvent::DriveWritten`],
//!   with the queue depth behind it). The two writers share the line behind one mutex, which also
//!   keeps the order: a queued value older than one already written is dropped as superseded
//!   (`drives_superseded`), never written after it.
//! - `ERR?` is polled at a low rate ([`RunLinkConfig::error_poll_interval`], 100 ms by default:
//!   5 bytes per poll, 0.05 B per 1 kHz cycle; see [`LinkBudget`](super::LinkBudget)). A due
//!   poll is written right after a drive write, so it never delays the next one.
//! - The **reader** assembles the box's answers (in the run phase only the polls are answered),
//!   reports each code ([`LinkEvent::ErrorCode`]), a poll that got no answer
//!   ([`LinkEvent::PollUnanswered`]: the box went silent), anything that is not an answer
//!   ([`LinkEvent::Garbage`]), and the line closing ([`LinkEvent::Closed`]).
//! - An emergency stop (`#24`, the byte 0x18) goes through a separate queue the writer always
//!   serves first; after it the writer discards every further drive value (a `SMO` after `#24`
//!   would drive the motor again) until [`RunLink::finish`].
//!
//! Both threads can send the serial transcript to a recorder ([`SerialLogEntry`], `try_send`).

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, TrySendError, bounded, select_biased};
use pum_protocols::Snippet;
use pum_protocols::gcs::drive::smo_from_volts;
use pum_protocols::gcs::{
    AnswerAssembler, Axis, SMO_LINE_CAPACITY, SingleByte, answer, encode_smo,
};
use serialport::{SerialPort, TTYPort};

use super::error::RunLinkError;
use super::link_budget::DEFAULT_ERROR_POLL;
use super::transcript::{Direction, SerialLogEntry, send_chunks};
use super::{C867, DriverError};
use crate::serial_port::is_closed;

/// Sizes and timeouts of the run link.
#[derive(Debug, Clone)]
pub struct RunLinkConfig {
    /// Drive values that may wait for the writer. Small on purpose: a value that waits is a
    /// stale value; more than a few waiting means the link does not keep up.
    pub queue_capacity: usize,
    /// Events that may wait for the cycle thread (one per drive write, so several seconds'
    /// worth at 1 kHz).
    pub event_capacity: usize,
    /// How often `ERR?` is polled (`None`: only on [`DriveCommand::PollError`]).
    pub error_poll_interval: Option<Duration>,
    /// A poll not answered within this is reported as unanswered; a partial answer that
    /// stalls this long is dropped as garbage.
    pub poll_answer_timeout: Duration,
    /// A write that cannot complete within this fails (the line is stuck).
    pub write_timeout: Duration,
    /// How often the reader looks at its stop flag and its deadlines.
    pub read_tick: Duration,
    /// Where both threads send the transcript; `None` keeps the driver's.
    pub transcript: Option<Sender<SerialLogEntry>>,
    /// The caller of [`DriveHandle::drive`] writes the `SMO` itself when the line is free
    /// (module doc); `false` sends every value through the writer thread.
    pub write_through: bool,
}

impl Default for RunLinkConfig {
    fn default() -> Self {
        RunLinkConfig {
            queue_capacity: 8,
            event_capacity: 8192,
            error_poll_interval: Some(DEFAULT_ERROR_POLL),
            poll_answer_timeout: Duration::from_millis(500),
            write_timeout: Duration::from_millis(100),
            read_tick: Duration::from_millis(10),
            transcript: None,
            write_through: true,
        }
    }
}

/// What the cycle thread asks the writer to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveCommand {
    /// Write `SMO axis smo` for control cycle `cycle`.
    Drive {
        /// The cycle number (the runtime's, for pairing with [`LinkEvent::DriveWritten`]).
        cycle: u64,
        /// The SMO value (±32766 ≈ ±10 V), already clamped by the caller.
        smo: i32,
    },
    /// Write `ERR?` now (besides the periodic poll).
    PollError,
    /// Write `#24` at once, ahead of anything queued; discard every later drive value.
    EmergencyStop,
}

/// Which thread of the run link reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub enum LinkSide {
    /// The writer thread.
    Writer,
    /// The reader thread.
    Reader,
}

/// What the run link reports to the cycle thread.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkEvent {
    /// A drive write completed at `at`; `queue_depth` values were waiting behind it.
    DriveWritten {
        cycle: u64,
        smo: i32,
        at: Instant,
        queue_depth: usize,
    },
    /// `#24` was written at `at`.
    EmergencyStopWritten { at: Instant },
    /// An `ERR?` poll was answered with `code` (0 = fine; `#24` leaves 10).
    ErrorCode { code: i32, at: Instant },
    /// An `ERR?` poll written at `sent_at` got no answer within the poll timeout.
    PollUnanswered { sent_at: Instant, waited_ms: u64 },
    /// Bytes came that are not an answer (or a partial answer stalled).
    Garbage { got: Snippet, at: Instant },
    /// A write failed without the line closing (it timed out: the line is stuck).
    WriteFailed {
        command: &'static str,
        kind: io::ErrorKind,
        at: Instant,
    },
    /// The line is gone (pty closed, USB unplugged); the reporting thread has ended.
    Closed {
        side: LinkSide,
        detail: Snippet,
        at: Instant,
    },
}

/// Why a command was not queued.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DriveRefused {
    /// The queue held `capacity` values already: the link does not keep up with the rate.
    #[error("drive queue full ({capacity} waiting): the serial link does not keep up")]
    QueueFull { capacity: usize },
    /// The writer thread has ended (the line closed, or the link was finished).
    #[error("the serial writer has stopped")]
    WriterGone,
}

/// The run link's counters, as a snapshot.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct RunLinkStats {
    /// Drive values queued.
    pub drives_queued: u64,
    /// Drive values refused because the queue was full.
    pub drives_refused_queue_full: u64,
    /// Drive values written.
    pub drives_written: u64,
    /// Of those, written by the calling (cycle) thread itself (write-through).
    pub drives_written_through: u64,
    /// Queued values dropped because a newer cycle's value had been written already.
    pub drives_superseded: u64,
    /// Drive values discarded after an emergency stop.
    pub drives_discarded_after_stop: u64,
    /// The deepest queue the writer saw behind a value.
    pub max_queue_depth: u64,
    /// `ERR?` polls written.
    pub polls_written: u64,
    /// Poll answers that parsed as an error code.
    pub poll_answers: u64,
    /// Polls that got no answer in time.
    pub polls_unanswered: u64,
    /// Answers with a nonzero code.
    pub nonzero_error_codes: u64,
    /// Error-code answers that came with no poll outstanding.
    pub unsolicited_answers: u64,
    /// Garbage reports.
    pub garbage: u64,
    /// `#24` bytes written.
    pub emergency_stops_written: u64,
    /// Writes that failed.
    pub write_failures: u64,
    /// Bytes written host → box.
    pub bytes_written: u64,
    /// Bytes read box → host.
    pub bytes_read: u64,
    /// Events the cycle thread's channel could not take.
    pub events_dropped: u64,
    /// Transcript entries the recorder's channel could not take.
    pub log_entries_dropped: u64,
}

#[derive(Debug, Default)]
struct Counters {
    drives_queued: AtomicU64,
    drives_refused_queue_full: AtomicU64,
    drives_written: AtomicU64,
    drives_written_through: AtomicU64,
    drives_superseded: AtomicU64,
    drives_discarded_after_stop: AtomicU64,
    max_queue_depth: AtomicU64,
    polls_written: AtomicU64,
    poll_answers: AtomicU64,
    polls_unanswered: AtomicU64,
    nonzero_error_codes: AtomicU64,
    unsolicited_answers: AtomicU64,
    garbage: AtomicU64,
    emergency_stops_written: AtomicU64,
    write_failures: AtomicU64,
    bytes_written: AtomicU64,
    bytes_read: AtomicU64,
    events_dropped: AtomicU64,
    log_entries_dropped: AtomicU64,
}

impl Counters {
    fn snapshot(&self) -> RunLinkStats {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        RunLinkStats {
            drives_queued: g(&self.drives_queued),
            drives_refused_queue_full: g(&self.drives_refused_queue_full),
            drives_written: g(&self.drives_written),
            drives_written_through: g(&self.drives_written_through),
            drives_superseded: g(&self.drives_superseded),
            drives_discarded_after_stop: g(&self.drives_discarded_after_stop),
            max_queue_depth: g(&self.max_queue_depth),
            polls_written: g(&self.polls_written),
            poll_answers: g(&self.poll_answers),
            polls_unanswered: g(&self.polls_unanswered),
            nonzero_error_codes: g(&self.nonzero_error_codes),
            unsolicited_answers: g(&self.unsolicited_answers),
            garbage: g(&self.garbage),
            emergency_stops_written: g(&self.emergency_stops_written),
            write_failures: g(&self.write_failures),
            bytes_written: g(&self.bytes_written),
            bytes_read: g(&self.bytes_read),
            events_dropped: g(&self.events_dropped),
            log_entries_dropped: g(&self.log_entries_dropped),
        }
    }
}

fn add(counter: &AtomicU64, n: u64) {
    counter.fetch_add(n, Ordering::Relaxed);
}

/// What the writer serves before its normal queue.
#[derive(Debug, Clone, Copy)]
enum Urgent {
    EmergencyStop,
    /// Drive values are written again after an emergency stop (a controlled retract).
    Resume,
    Shutdown,
}

/// The cycle thread's side of the run link: cheap to clone, never blocks, never allocates.
#[derive(Debug, Clone)]
pub struct DriveHandle {
    commands: Sender<DriveCommand>,
    urgent: Sender<Urgent>,
    counters: Arc<Counters>,
    max_output: i32,
    capacity: usize,
    /// The line, for write-through (`None`: every value goes through the writer thread).
    line: Option<Arc<Mutex<Line>>>,
}

impl DriveHandle {
    /// Hands `SMO axis smo` for cycle `cycle` over: written by this thread when the line is
    /// free (write-through), else queued for the writer (`try_send`; a full queue is counted).
    pub fn drive(&self, cycle: u64, smo: i32) -> Result<(), DriveRefused> {
        match self.write_through(cycle, smo) {
            Some(result) => result,
            None => self.send(DriveCommand::Drive { cycle, smo }),
        }
    }

    /// The write-through: `None` when the value must go through the queue instead (something
    /// is queued — it must go out first —, the writer holds the line, or the kernel would not
    /// take the bytes at once).
    fn write_through(&self, cycle: u64, smo: i32) -> Option<Result<(), DriveRefused>> {
        let line = self.line.as_ref()?;
        if !self.commands.is_empty() || !self.urgent.is_empty() {
            return None;
        }
        let mut line = line.try_lock().ok()?;
        if line.closed {
            return Some(Err(DriveRefused::WriterGone));
        }
        if !line.takes_bytes_now() {
            return None;
        }
        add(&self.counters.drives_queued, 1);
        if line.write_drive(cycle, smo, 0) {
            add(&self.counters.drives_written_through, 1);
        }
        Some(Ok(()))
    }

    /// Queues the drive value for `volts` (±10 V full scale, clamped to parameter 0x9, NaN →
    /// 0) and returns the SMO value queued.
    pub fn drive_volts(&self, cycle: u64, volts: f64) -> Result<i32, DriveRefused> {
        let smo = smo_from_volts(volts, self.max_output);
        self.drive(cycle, smo).map(|()| smo)
    }

    /// Writes `#24` ahead of anything queued.
    pub fn emergency_stop(&self) -> Result<(), DriveRefused> {
        self.send(DriveCommand::EmergencyStop)
    }

    /// Lets drive values through again after an emergency stop, for a motion the caller has
    /// decided is safe (the surgery's on_abort retract after `#24`). Writes nothing itself.
    pub fn resume_after_stop(&self) -> Result<(), DriveRefused> {
        self.urgent
            .try_send(Urgent::Resume)
            .map_err(|e| refusal(&e, self.capacity))
    }

    /// Queues any command (an emergency stop goes ahead of the queue).
    pub fn send(&self, command: DriveCommand) -> Result<(), DriveRefused> {
        let result = match command {
            DriveCommand::EmergencyStop => self
                .urgent
                .try_send(Urgent::EmergencyStop)
                .map_err(|e| refusal(&e, self.capacity)),
            other => self
                .commands
                .try_send(other)
                .map_err(|e| refusal(&e, self.capacity)),
        };
        match (&result, command) {
            (Ok(()), DriveCommand::Drive { .. }) => add(&self.counters.drives_queued, 1),
            (Err(DriveRefused::QueueFull { .. }), DriveCommand::Drive { .. }) => {
                add(&self.counters.drives_refused_queue_full, 1)
            }
            _ => {}
        }
        result
    }

    /// The clamp on |SMO| (parameter 0x9 as read before the run).
    pub fn max_output(&self) -> i32 {
        self.max_output
    }

    /// Values waiting in the queue now.
    pub fn queue_depth(&self) -> usize {
        self.commands.len()
    }
}

fn refusal<T>(e: &TrySendError<T>, capacity: usize) -> DriveRefused {
    match e {
        TrySendError::Full(_) => DriveRefused::QueueFull { capacity },
        TrySendError::Disconnected(_) => DriveRefused::WriterGone,
    }
}

/// The run phase's serial link: the two threads, the cycle thread's handle and event channel,
/// and the idle driver to take back with [`finish`](RunLink::finish).
#[derive(Debug)]
pub struct RunLink {
    driver: Option<C867>,
    handle: DriveHandle,
    events: Receiver<LinkEvent>,
    stop: Arc<AtomicBool>,
    writer: Option<JoinHandle<()>>,
    reader: Option<JoinHandle<()>>,
}

impl C867 {
    /// Starts the run phase: spawns the writer and reader threads on duplicates of the line.
    /// Reads parameter 0x9 first (if not known) for [`DriveHandle::drive_volts`]'s clamp.
    /// The box should be in open-loop mode already (`SVO 1 0`, then `SMO 1 0`).
    pub fn into_run_link(mut self, config: RunLinkConfig) -> Result<RunLink, DriverError> {
        let max_output = self.max_motor_output()?;
        self.resync();
        let writer_tty = self
            .port
            .try_clone_tty()
            .map_err(|source| RunLinkError::Duplicate {
                thread: "writer",
                source,
            })?;
        let reader_tty = self
            .port
            .try_clone_tty()
            .map_err(|source| RunLinkError::Duplicate {
                thread: "reader",
                source,
            })?;
        let transcript = config
            .transcript
            .clone()
            .or_else(|| self.config.transcript.clone());
        let (commands_tx, commands_rx) = bounded(config.queue_capacity.max(1));
        let (urgent_tx, urgent_rx) = bounded(4);
        let (events_tx, events_rx) = bounded(config.event_capacity.max(1));
        // Poll instants from the writer to the reader; a few seconds of polls at most.
        let (polls_tx, polls_rx) = bounded(64);
        let counters = Arc::new(Counters::default());
        let stop = Arc::new(AtomicBool::new(false));

        let mut writer_tty = writer_tty;
        let _ = writer_tty.set_timeout(config.write_timeout);
        let line = Arc::new(Mutex::new(Line {
            tty: writer_tty,
            axis: self.axis,
            stopped: false,
            closed: false,
            last_drive_cycle: None,
            events: events_tx.clone(),
            polls: polls_tx,
            counters: Arc::clone(&counters),
            log: transcript.clone(),
        }));
        let writer = Writer {
            line: Arc::clone(&line),
            commands: commands_rx,
            urgent: urgent_rx,
            counters: Arc::clone(&counters),
            poll_interval: config.error_poll_interval,
        };
        let reader = Reader {
            tty: reader_tty,
            events: events_tx,
            polls: polls_rx,
            counters: Arc::clone(&counters),
            log: transcript,
            stop: Arc::clone(&stop),
            poll_answer_timeout: config.poll_answer_timeout,
            tick: config.read_tick,
        };
        let writer = std::thread::Builder::new()
            .name("gcs-writer".into())
            .spawn(move || writer.run())
            .map_err(|source| RunLinkError::Spawn {
                thread: "writer",
                source,
            })?;
        let reader = std::thread::Builder::new()
            .name("gcs-reader".into())
            .spawn(move || reader.run())
            .map_err(|source| RunLinkError::Spawn {
                thread: "reader",
                source,
            })?;
        Ok(RunLink {
            driver: Some(self),
            handle: DriveHandle {
                commands: commands_tx,
                urgent: urgent_tx,
                counters,
                max_output,
                capacity: config.queue_capacity.max(1),
                line: config.write_through.then_some(line),
            },
            events: events_rx,
            stop,
            writer: Some(writer),
            reader: Some(reader),
        })
    }
}

impl RunLink {
    /// The writer's and the reader's handles, for their scheduling (runtime/realtime.rs).
    pub fn pthreads(&self) -> [Option<std::os::unix::thread::RawPthread>; 2] {
        use std::os::unix::thread::JoinHandleExt;
        [
            self.writer.as_ref().map(|t| t.as_pthread_t()),
            self.reader.as_ref().map(|t| t.as_pthread_t()),
        ]
    }

    /// A handle for the cycle thread (clone it freely).
    pub fn handle(&self) -> &DriveHandle {
        &self.handle
    }

    /// The events of both threads.
    pub fn events(&self) -> &Receiver<LinkEvent> {
        &self.events
    }

    /// See [`DriveHandle::drive`].
    pub fn drive(&self, cycle: u64, smo: i32) -> Result<(), DriveRefused> {
        self.handle.drive(cycle, smo)
    }

    /// See [`DriveHandle::drive_volts`].
    pub fn drive_volts(&self, cycle: u64, volts: f64) -> Result<i32, DriveRefused> {
        self.handle.drive_volts(cycle, volts)
    }

    /// See [`DriveHandle::emergency_stop`].
    pub fn emergency_stop(&self) -> Result<(), DriveRefused> {
        self.handle.emergency_stop()
    }

    /// The counters so far.
    pub fn stats(&self) -> RunLinkStats {
        self.handle.counters.snapshot()
    }

    /// Stops both threads (the writer first serves nothing more: values still queued are
    /// dropped), drains the line and gives the driver back for the shutdown sequence (output
    /// 0, servo state, `ERR?`). Events still in the channel stay readable until the returned
    /// receiver is dropped.
    pub fn finish(mut self) -> Result<(C867, RunLinkStats, Receiver<LinkEvent>), DriverError> {
        self.stop_threads()?;
        let mut driver = self.driver.take().ok_or(RunLinkError::FinishedTwice)?;
        driver.resync();
        let events = self.events.clone();
        Ok((driver, self.stats(), events))
    }

    fn stop_threads(&mut self) -> Result<(), DriverError> {
        self.stop.store(true, Ordering::SeqCst);
        // The writer may be gone already (the line closed): then the send fails, which is fine.
        let _ = self
            .handle
            .urgent
            .send_timeout(Urgent::Shutdown, Duration::from_secs(1));
        let panicked = |thread: Option<JoinHandle<()>>| thread.is_some_and(|t| t.join().is_err());
        let threads = match (panicked(self.writer.take()), panicked(self.reader.take())) {
            (false, false) => return Ok(()),
            (true, false) => "writer",
            (false, true) => "reader",
            (true, true) => "writer and reader",
        };
        Err(RunLinkError::Panicked { threads }.into())
    }
}

impl Drop for RunLink {
    fn drop(&mut self) {
        if self.writer.is_some() || self.reader.is_some() {
            let _ = self.stop_threads();
        }
    }
}

/// The box's line as both writers use it (the writer thread, and the cycle thread's
/// write-through), with what every write must respect.
struct Line {
    tty: TTYPort,
    axis: Axis,
    /// After `#24`: drive values are discarded until a resume.
    stopped: bool,
    /// The line is gone: nothing more is written.
    closed: bool,
    /// The newest cycle whose value was written: an older one still queued is stale.
    last_drive_cycle: Option<u64>,
    events: Sender<LinkEvent>,
    polls: Sender<Instant>,
    counters: Arc<Counters>,
    log: Option<Sender<SerialLogEntry>>,
}

impl std::fmt::Debug for Line {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Line")
            .field("stopped", &self.stopped)
            .field("closed", &self.closed)
            .field("last_drive_cycle", &self.last_drive_cycle)
            .finish_non_exhaustive()
    }
}

/// Locks the line; a panic in the other writer leaves it usable (its state is plain flags).
fn lock(line: &Mutex<Line>) -> MutexGuard<'_, Line> {
    line.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The writer ends on Shutdown, on a closed line, or when every sender is gone.
enum Flow {
    Continue,
    End,
}

impl Line {
    /// The kernel takes bytes at once (`poll` for POLLOUT with a zero timeout): the tty layer
    /// sets it while less than 256 bytes wait, so a 13-byte `SMO` does not block.
    fn takes_bytes_now(&self) -> bool {
        let mut fd = libc::pollfd {
            fd: self.tty.as_raw_fd(),
            events: libc::POLLOUT,
            revents: 0,
        };
        // SAFETY: one valid pollfd, count 1, no timeout.
        let n = unsafe { libc::poll(&mut fd, 1, 0) };
        n == 1 && fd.revents & libc::POLLOUT != 0
    }

    fn write(&mut self, bytes: &[u8], command: &'static str) -> Result<Instant, Flow> {
        if self.closed {
            return Err(Flow::End);
        }
        match self.tty.write_all(bytes) {
            Ok(()) => {
                let at = Instant::now();
                add(&self.counters.bytes_written, bytes.len() as u64);
                if let Some(log) = &self.log {
                    add(
                        &self.counters.log_entries_dropped,
                        send_chunks(log, at, Direction::ToBox, bytes),
                    );
                }
                Ok(at)
            }
            Err(e) => {
                let at = Instant::now();
                add(&self.counters.write_failures, 1);
                if is_closed(&e) {
                    self.closed = true;
                    self.event(LinkEvent::Closed {
                        side: LinkSide::Writer,
                        detail: Snippet::from(e.to_string().as_str()),
                        at,
                    });
                    Err(Flow::End)
                } else {
                    self.event(LinkEvent::WriteFailed {
                        command,
                        kind: e.kind(),
                        at,
                    });
                    Err(Flow::Continue)
                }
            }
        }
    }

    /// Writes cycle `cycle`'s value unless the run is stopped or a newer value went out
    /// already; true when it was written.
    fn write_drive(&mut self, cycle: u64, smo: i32, queue_depth: usize) -> bool {
        if self.stopped {
            add(&self.counters.drives_discarded_after_stop, 1);
            return false;
        }
        if self.last_drive_cycle.is_some_and(|newest| newest > cycle) {
            add(&self.counters.drives_superseded, 1);
            return false;
        }
        let mut buf = [0u8; SMO_LINE_CAPACITY];
        let line = encode_smo(self.axis, smo, &mut buf);
        match self.write(line, "SMO") {
            Ok(at) => {
                self.last_drive_cycle = Some(cycle);
                add(&self.counters.drives_written, 1);
                self.event(LinkEvent::DriveWritten {
                    cycle,
                    smo,
                    at,
                    queue_depth,
                });
                true
            }
            Err(_) => false,
        }
    }

    fn write_poll(&mut self) -> Flow {
        match self.write(b"ERR?\n", "ERR?") {
            Ok(at) => {
                add(&self.counters.polls_written, 1);
                // If the reader is far behind, it reports the answers as unsolicited instead.
                let _ = self.polls.try_send(at);
                Flow::Continue
            }
            Err(flow) => flow,
        }
    }

    fn write_emergency_stop(&mut self) -> Flow {
        self.stopped = true;
        match self.write(&[SingleByte::StopAll.byte()], "#24") {
            Ok(at) => {
                add(&self.counters.emergency_stops_written, 1);
                self.event(LinkEvent::EmergencyStopWritten { at });
                Flow::Continue
            }
            Err(flow) => flow,
        }
    }

    fn event(&self, event: LinkEvent) {
        if self.events.try_send(event).is_err() {
            add(&self.counters.events_dropped, 1);
        }
    }
}

struct Writer {
    line: Arc<Mutex<Line>>,
    commands: Receiver<DriveCommand>,
    urgent: Receiver<Urgent>,
    counters: Arc<Counters>,
    poll_interval: Option<Duration>,
}

impl Writer {
    fn run(self) {
        let mut last_poll = Instant::now();
        // With no periodic poll, wake up now and then anyway (to notice nothing; cheap).
        let idle = Duration::from_millis(100);
        loop {
            let wait = match self.poll_interval {
                Some(every) => every.saturating_sub(last_poll.elapsed()),
                None => idle,
            };
            let flow = select_biased! {
                recv(self.urgent) -> message => match message {
                    Ok(Urgent::EmergencyStop) => lock(&self.line).write_emergency_stop(),
                    Ok(Urgent::Resume) => {
                        lock(&self.line).stopped = false;
                        Flow::Continue
                    }
                    Ok(Urgent::Shutdown) | Err(_) => Flow::End,
                },
                recv(self.commands) -> message => match message {
                    Ok(DriveCommand::Drive { cycle, smo }) => {
                        let depth = self.commands.len();
                        self.counters
                            .max_queue_depth
                            .fetch_max(depth as u64, Ordering::Relaxed);
                        let mut line = lock(&self.line);
                        line.write_drive(cycle, smo, depth);
                        if line.closed { Flow::End } else { Flow::Continue }
                    }
                    Ok(DriveCommand::PollError) => {
                        last_poll = Instant::now();
                        lock(&self.line).write_poll()
                    }
                    Ok(DriveCommand::EmergencyStop) => lock(&self.line).write_emergency_stop(),
                    Err(_) => Flow::End,
                },
                default(wait) => Flow::Continue,
            };
            if let Flow::End = flow {
                return;
            }
            if let Some(every) = self.poll_interval
                && last_poll.elapsed() >= every
            {
                last_poll = Instant::now();
                if let Flow::End = lock(&self.line).write_poll() {
                    return;
                }
            }
        }
    }
}

struct Reader {
    tty: TTYPort,
    events: Sender<LinkEvent>,
    polls: Receiver<Instant>,
    counters: Arc<Counters>,
    log: Option<Sender<SerialLogEntry>>,
    stop: Arc<AtomicBool>,
    poll_answer_timeout: Duration,
    tick: Duration,
}

impl Reader {
    fn run(mut self) {
        let _ = self.tty.set_timeout(self.tick);
        // Run-phase answers are a few bytes; 1 kB holds anything sane and allocates once.
        let mut asm = AnswerAssembler::with_capacity(1024);
        let mut outstanding: VecDeque<Instant> = VecDeque::with_capacity(64);
        let mut partial_since: Option<Instant> = None;
        let mut buf = [0u8; 256];
        while !self.stop.load(Ordering::Relaxed) {
            self.take_polls(&mut outstanding);
            match self.tty.read(&mut buf) {
                Ok(0) => {
                    self.closed("end of file");
                    return;
                }
                Ok(n) => {
                    let at = Instant::now();
                    add(&self.counters.bytes_read, n as u64);
                    if let Some(log) = &self.log {
                        add(
                            &self.counters.log_entries_dropped,
                            send_chunks(log, at, Direction::FromBox, &buf[..n]),
                        );
                    }
                    let mut input = &buf[..n];
                    while let Some(result) = asm.feed(&mut input) {
                        self.take_polls(&mut outstanding);
                        let sent = outstanding.pop_front();
                        let code = match result {
                            Ok(a) => answer::error_code(a).map_err(|_| Snippet::new(a)),
                            Err(_) => Err(Snippet::new(&buf[..n])),
                        };
                        match code {
                            Ok(code) => {
                                add(&self.counters.poll_answers, 1);
                                if sent.is_none() {
                                    add(&self.counters.unsolicited_answers, 1);
                                }
                                if code != 0 {
                                    add(&self.counters.nonzero_error_codes, 1);
                                }
                                self.event(LinkEvent::ErrorCode { code, at });
                            }
                            Err(got) => {
                                add(&self.counters.garbage, 1);
                                self.event(LinkEvent::Garbage { got, at });
                            }
                        }
                    }
                    partial_since = if asm.is_idle() {
                        None
                    } else {
                        partial_since.or(Some(at))
                    };
                }
                Err(e)
                    if e.kind() == io::ErrorKind::TimedOut
                        || e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => {
                    self.closed(&e.to_string());
                    return;
                }
            }
            let now = Instant::now();
            if let Some(since) = partial_since
                && now.saturating_duration_since(since) > self.poll_answer_timeout
            {
                // A cut line: its rest is not coming. Drop it so the next answer parses.
                add(&self.counters.garbage, 1);
                self.event(LinkEvent::Garbage {
                    got: Snippet::new(asm.pending()),
                    at: now,
                });
                asm.reset();
                partial_since = None;
            }
            while let Some(&sent_at) = outstanding.front() {
                let waited = now.saturating_duration_since(sent_at);
                if waited <= self.poll_answer_timeout {
                    break;
                }
                outstanding.pop_front();
                add(&self.counters.polls_unanswered, 1);
                self.event(LinkEvent::PollUnanswered {
                    sent_at,
                    waited_ms: u64::try_from(waited.as_millis()).unwrap_or(u64::MAX),
                });
            }
        }
    }

    fn take_polls(&self, outstanding: &mut VecDeque<Instant>) {
        while let Ok(at) = self.polls.try_recv() {
            if outstanding.len() == outstanding.capacity() {
                // Never grow: the oldest is long overdue and will be reported anyway.
                outstanding.pop_front();
                add(&self.counters.polls_unanswered, 1);
            }
            outstanding.push_back(at);
        }
    }

    fn closed(&self, detail: &str) {
        self.event(LinkEvent::Closed {
            side: LinkSide::Reader,
            detail: Snippet::from(detail),
            at: Instant::now(),
        });
    }

    fn event(&self, event: LinkEvent) {
        if self.events.try_send(event).is_err() {
            add(&self.counters.events_dropped, 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_on_a_pty() -> (Line, TTYPort, Receiver<LinkEvent>) {
        let (host, peer) = TTYPort::pair().expect("pty");
        let (events, events_rx) = bounded(64);
        let (polls, _) = bounded(4);
        let line = Line {
            tty: host,
            axis: Axis::ONE,
            stopped: false,
            closed: false,
            last_drive_cycle: None,
            events,
            polls,
            counters: Arc::new(Counters::default()),
            log: None,
        };
        (line, peer, events_rx)
    }

    fn read_all(peer: &mut TTYPort) -> String {
        let _ = peer.set_timeout(Duration::from_millis(50));
        let mut got = Vec::new();
        let mut buf = [0u8; 256];
        while let Ok(n) = peer.read(&mut buf) {
            if n == 0 {
                break;
            }
            got.extend_from_slice(&buf[..n]);
        }
        String::from_utf8_lossy(&got).into_owned()
    }

    #[test]
    fn a_value_older_than_the_last_written_is_dropped_not_written_after_it() {
        let (mut line, mut peer, events) = line_on_a_pty();
        assert!(line.takes_bytes_now(), "an empty pty takes bytes");
        assert!(line.write_drive(5, 100, 0));
        // The writer thread's stale value of cycle 4 after the cycle thread wrote cycle 5.
        assert!(!line.write_drive(4, 200, 1));
        // The same cycle again (a zero after a stop) and a newer one go out.
        assert!(line.write_drive(5, 0, 0));
        assert!(line.write_drive(6, 300, 0));
        assert_eq!(read_all(&mut peer), "SMO 1 100\nSMO 1 0\nSMO 1 300\n");
        let c = line.counters.snapshot();
        assert_eq!((c.drives_written, c.drives_superseded), (3, 1));
        let cycles: Vec<u64> = events
            .try_iter()
            .filter_map(|e| match e {
                LinkEvent::DriveWritten { cycle, .. } => Some(cycle),
                _ => None,
            })
            .collect();
        assert_eq!(cycles, [5, 5, 6]);
    }

    #[test]
    fn after_an_emergency_stop_no_writer_drives_until_a_resume() {
        let (mut line, mut peer, _events) = line_on_a_pty();
        assert!(matches!(line.write_emergency_stop(), Flow::Continue));
        assert!(!line.write_drive(1, 500, 0));
        line.stopped = false;
        assert!(line.write_drive(2, -500, 0));
        assert_eq!(read_all(&mut peer), "\u{18}SMO 1 -500\n");
        let c = line.counters.snapshot();
        assert_eq!(
            (c.drives_discarded_after_stop, c.emergency_stops_written),
            (1, 1)
        );
    }
}
