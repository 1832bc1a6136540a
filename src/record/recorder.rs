//! The recorder thread: bounded channels in, the run folder's streams (and the live view) out.
//!
//! The cycle thread, the CAN rx thread, the CAN master, the GCS driver and both run-link threads
//! hold senders and only ever `try_send` (they count what a full channel refuses; the cycle's
//! count is the run's `recorder_dropped`, which must be 0). The thread writes each item as it
//! comes through buffered writers and flushes every [`RecorderConfig::flush_interval`], so the
//! files on disk are never more than that behind the run; [`Recorder::finish`] drains every
//! channel, flushes and syncs. Memory is fixed: the channels are bounded and the writers' buffers
//! are 64 kB, whatever the length of the run (run.mcap keeps one small index entry per chunk,
//! a few per second, for its summary).
//!
//! Each item is written to its text file and, encoded once as JSON ([`super::messages`]), to
//! run.mcap and to the live view ([`super::live_server`], when `--live` is on) — the one place
//! that feeds both; the cycle thread never does. `/events` lines are made here: the phase
//! changes from the records themselves, the faults and the sequencer's events from the cycle's
//! heap-free [`RunEvent`]s, the abort line from the job.
//!
//! A write error (disk full, an I/O error) does not block anyone: the recorder keeps draining its
//! channels so no producer ever blocks, stops writing, and raises [`RecorderHealth::failed`],
//! which the cycle reads every cycle — a run without its record stops the motor (unless
//! `--record-best-effort`), and the first error, naming the file, goes into the abort line. The
//! live view goes on publishing.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, bounded, select};

use super::channels::Topic;
use super::live_server::LiveFeed;
use super::messages::{
    CanFrameMessage, CycleMessage, EventLevel, EventMessage, GcsChunkMessage, LogTime, encode,
};
use super::run_event::RunEvent;
use super::run_mcap::{McapCounts, McapWriteError, RunMcap};
use super::time_base::RecordOrigins;
use super::time_base::TimeBase;
use super::trace_csv::{TracePrecision, write_header, write_row};
use super::{CycleRecord, RecordError, RunFolder};
use crate::can::{CanLogEntry, CandumpClock, write_candump};
use crate::gcs::{Direction, SerialLogEntry, TranscriptLines, write_serial_line};
use crate::surgery::{Procedure, SequencerEvent, Then};

/// Sizes and names of a recorder.
#[derive(Debug, Clone)]
pub struct RecorderConfig {
    /// Cycle records that may wait (16 s at 1 kHz: far more than a disk stall should take).
    pub cycle_capacity: usize,
    /// CAN frames that may wait (3 per cycle plus heartbeats).
    pub can_capacity: usize,
    /// Serial transcript chunks that may wait.
    pub serial_capacity: usize,
    /// Run events that may wait (a few per run; a surgery's triggers).
    pub event_capacity: usize,
    /// The interface name in candump lines (`slcan0`, `can0`).
    pub candump_iface: String,
    /// The names of the phase indices of [`CycleRecord::phase`].
    pub phase_names: Vec<String>,
    /// How often the files are flushed.
    pub flush_interval: Duration,
    /// The run's title (`/run`'s `title`).
    pub title: String,
    /// The surgery's procedure, to put its sequencer's events into words.
    pub procedure: Option<Box<Procedure>>,
    /// The live view to publish to, if any.
    pub live: Option<LiveFeed>,
    /// The sensors' node ids, to name a node in a fault's words.
    pub node_ids: crate::can::NodeIds,
    /// The decimals of trace.csv's (and `/cycle`'s) values: the sensors' counts.
    pub precision: TracePrecision,
}

impl RecorderConfig {
    /// Default sizes for a run on `candump_iface` with these phases.
    pub fn new(candump_iface: &str, phase_names: Vec<String>) -> Self {
        RecorderConfig {
            cycle_capacity: 16_384,
            can_capacity: 65_536,
            serial_capacity: 65_536,
            event_capacity: 4096,
            candump_iface: candump_iface.to_owned(),
            phase_names,
            flush_interval: Duration::from_millis(200),
            title: String::new(),
            procedure: None,
            live: None,
            node_ids: crate::can::NodeIds::CATALOGUE,
            precision: TracePrecision::default(),
        }
    }
}

/// Whether the recorder still writes: the cycle reads [`failed`](Self::failed) every cycle.
#[derive(Debug, Default)]
pub struct RecorderHealth {
    failed: AtomicBool,
    first_error: std::sync::Mutex<Option<String>>,
}

impl RecorderHealth {
    /// A write failed; the files stop there.
    #[inline]
    pub fn failed(&self) -> bool {
        self.failed.load(Ordering::Relaxed)
    }

    /// The first write error: the file and the OS error.
    pub fn first_error(&self) -> Option<String> {
        self.first_error.lock().ok().and_then(|e| e.clone())
    }

    fn fail(&self, text: String) {
        if let Ok(mut e) = self.first_error.lock() {
            e.get_or_insert(text);
        }
        self.failed.store(true, Ordering::SeqCst);
    }
}

/// The senders of a recorder: clone them into the producers.
#[derive(Debug, Clone)]
pub struct RecorderLinks {
    /// Cycle records (the cycle thread).
    pub cycles: Sender<CycleRecord>,
    /// CAN frames (rx thread and master).
    pub can: Sender<CanLogEntry>,
    /// Serial transcript (driver and run link).
    pub serial: Sender<SerialLogEntry>,
    /// Run events (the cycle, the setup, the job).
    pub events: Sender<RunEvent>,
    /// The instant `serial.log`'s times count from.
    pub start: Instant,
    /// The run folder the recorder writes.
    pub dir: PathBuf,
    /// Whether it still writes.
    pub health: Arc<RecorderHealth>,
}

/// What the recorder wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct RecorderStats {
    /// Rows of `trace.csv` (one per cycle record).
    pub trace_rows: u64,
    /// Lines of `can.log`.
    pub can_lines: u64,
    /// Lines of `serial.log`.
    pub serial_lines: u64,
    /// CAN frames that could not be formatted (none expected).
    pub can_format_errors: u64,
    /// Lines of `/events`.
    pub event_lines: u64,
    /// Messages of run.mcap, per topic.
    pub mcap: McapCounts,
    /// The first write error, if any (the files stop there).
    pub write_error: Option<String>,
    /// The origins of the files' times on the Unix clock (report.json's `time_base`).
    pub origins: Option<RecordOrigins>,
}

/// The running recorder.
#[derive(Debug)]
pub struct Recorder {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<RecorderStats>>,
}

struct Streams {
    trace: BufWriter<File>,
    can: BufWriter<File>,
    serial: BufWriter<File>,
    /// `None` once finished (or if it failed).
    mcap: Option<RunMcap>,
    paths: [PathBuf; 4],
}

/// A transcript message that waited this long for its end is written as it stands (garbage, a
/// cut answer): the box answers within milliseconds.
const STALE_MESSAGE: Duration = Duration::from_millis(100);

/// Which of [`Streams`] (the index into its paths).
const TRACE: usize = 0;
const CAN: usize = 1;
const SERIAL: usize = 2;
const MCAP: usize = 3;

impl Recorder {
    /// Creates the four files in `folder` (and trace.md, the trace's column table) and starts
    /// the thread.
    pub fn start(
        folder: &RunFolder,
        config: RecorderConfig,
    ) -> Result<(Recorder, RecorderLinks), RecordError> {
        let open = |path: PathBuf| {
            File::create(&path)
                .map(|f| BufWriter::with_capacity(64 * 1024, f))
                .map_err(|source| RecordError::Write { path, source })
        };
        let paths = [
            folder.trace(),
            folder.can_log(),
            folder.serial_log(),
            folder.run_mcap(),
        ];
        let mut streams = Streams {
            trace: open(paths[TRACE].clone())?,
            can: open(paths[CAN].clone())?,
            serial: open(paths[SERIAL].clone())?,
            mcap: Some(RunMcap::create(&paths[MCAP])?),
            paths,
        };
        write_header(&mut streams.trace).map_err(|source| RecordError::Write {
            path: streams.paths[TRACE].clone(),
            source,
        })?;
        std::fs::write(folder.trace_md(), super::trace_csv::trace_md()).map_err(|source| {
            RecordError::Write {
                path: folder.trace_md(),
                source,
            }
        })?;
        let (cycles_tx, cycles_rx) = bounded(config.cycle_capacity.max(1));
        let (can_tx, can_rx) = bounded(config.can_capacity.max(1));
        let (serial_tx, serial_rx) = bounded(config.serial_capacity.max(1));
        let (events_tx, events_rx) = bounded(config.event_capacity.max(1));
        let stop = Arc::new(AtomicBool::new(false));
        let time = TimeBase::now();
        let start = Instant::now();
        let health = Arc::new(RecorderHealth::default());
        let worker = Worker {
            health: Arc::clone(&health),
            streams,
            cycles: cycles_rx,
            can: can_rx,
            serial: serial_rx,
            events: events_rx,
            stop: Arc::clone(&stop),
            clock: time.candump_clock(),
            time,
            start,
            motion_start: None,
            last_phase: None,
            buf: Vec::with_capacity(1024),
            text: String::with_capacity(256),
            line: String::with_capacity(256),
            lines: TranscriptLines::default(),
            config,
            stats: RecorderStats::default(),
            failed: false,
            mcap_flushed: Instant::now(),
        };
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || worker.run())
            .map_err(|e| RecordError::Thread {
                what: format!("cannot start: {e}"),
            })?;
        Ok((
            Recorder {
                stop,
                thread: Some(thread),
            },
            RecorderLinks {
                cycles: cycles_tx,
                can: can_tx,
                serial: serial_tx,
                events: events_tx,
                start,
                dir: folder.dir().to_owned(),
                health,
            },
        ))
    }

    /// Drains every channel, flushes and syncs the files, stops the thread.
    pub fn finish(mut self) -> Result<RecorderStats, RecordError> {
        self.stop.store(true, Ordering::SeqCst);
        match self.thread.take() {
            Some(t) => t.join().map_err(|_| RecordError::Thread {
                what: "panicked".into(),
            }),
            None => Ok(RecorderStats::default()),
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

struct Worker {
    streams: Streams,
    cycles: Receiver<CycleRecord>,
    can: Receiver<CanLogEntry>,
    serial: Receiver<SerialLogEntry>,
    events: Receiver<RunEvent>,
    stop: Arc<AtomicBool>,
    clock: CandumpClock,
    /// The run's instants as Unix time (run.mcap's and the live view's log times).
    time: TimeBase,
    start: Instant,
    /// Deadline 0 of the cycles, once the motion began.
    motion_start: Option<Instant>,
    /// The phase of the last record (a change is an `/events` line).
    last_phase: Option<u16>,
    /// The JSON of the item being written.
    buf: Vec<u8>,
    /// A transcript message's escaped text.
    text: String,
    /// A serial.log line, reused (a line per command and per answer, no allocation each).
    line: String,
    /// The transcript's chunks joined into whole commands and answers.
    lines: TranscriptLines,
    config: RecorderConfig,
    stats: RecorderStats,
    failed: bool,
    health: Arc<RecorderHealth>,
    /// When run.mcap last ended a chunk.
    mcap_flushed: Instant,
}

/// How often run.mcap ends a chunk and writes it out (trace.csv, can.log and serial.log are
/// flushed every `RecorderConfig::flush_interval`, 200 ms): a chunk is the unit of the file's index, and the index
/// stays in memory until the summary is written. A bridge that is killed loses at most this
/// much of run.mcap (it stays readable up to its last chunk); the other files keep theirs.
pub const MCAP_FLUSH_EVERY: Duration = Duration::from_secs(5);

impl Worker {
    fn run(mut self) -> RecorderStats {
        let mut last_flush = Instant::now();
        let tick = self.config.flush_interval.min(Duration::from_millis(50));
        loop {
            let stopping = self.stop.load(Ordering::SeqCst);
            select! {
                recv(self.cycles) -> r => if let Ok(r) = r { self.cycle(&r) },
                recv(self.can) -> e => if let Ok(e) = e { self.can_frame(&e) },
                recv(self.serial) -> e => if let Ok(e) = e { self.serial_chunk(&e) },
                recv(self.events) -> e => if let Ok(e) = e { self.event(e) },
                default(tick) => {},
            }
            if last_flush.elapsed() >= self.config.flush_interval {
                self.serial_stale(false);
                self.flush();
                last_flush = Instant::now();
            }
            if stopping {
                break;
            }
        }
        self.drain();
        self.serial_stale(true);
        self.stats.origins = Some(self.time.origins(self.start, self.motion_start));
        self.flush();
        let synced = [
            self.streams.trace.get_ref().sync_all(),
            self.streams.can.get_ref().sync_all(),
            self.streams.serial.get_ref().sync_all(),
        ];
        for (i, result) in synced.into_iter().enumerate() {
            if let Err(e) = result {
                self.fail(i, &e);
            }
        }
        // After a failed write the file stops where it stopped (its chunks so far readable).
        if let Some(mcap) = self.streams.mcap.take()
            && !self.failed
        {
            match mcap.finish() {
                Ok(counts) => self.stats.mcap = counts,
                Err(e) => self.fail_mcap(&e),
            }
        }
        self.stats
    }

    fn drain(&mut self) {
        loop {
            let mut any = false;
            while let Ok(r) = self.cycles.try_recv() {
                self.cycle(&r);
                any = true;
            }
            while let Ok(e) = self.can.try_recv() {
                self.can_frame(&e);
                any = true;
            }
            while let Ok(e) = self.serial.try_recv() {
                self.serial_chunk(&e);
                any = true;
            }
            while let Ok(e) = self.events.try_recv() {
                self.event(e);
                any = true;
            }
            if !any {
                return;
            }
        }
    }

    fn cycle(&mut self, r: &CycleRecord) {
        // The cycle's events were sent before its record (which waits a cycle for its write
        // stamp): take them first, so /events and /cycle keep the cycle's order.
        while let Ok(e) = self.events.try_recv() {
            self.event(e);
        }
        let r = &self.config.precision.apply(r);
        let phase_names = std::mem::take(&mut self.config.phase_names);
        let phase = phase_names
            .get(usize::from(r.phase))
            .map_or("?", String::as_str);
        let sync_unix_us = self
            .motion_start
            .map(|start| self.time.unix_ns_after(start, r.sync_sent_us) / 1000);
        if !self.failed {
            match write_row(
                &mut self.streams.trace,
                r,
                phase,
                sync_unix_us,
                &self.config.precision,
            ) {
                Ok(()) => self.stats.trace_rows += 1,
                Err(e) => self.fail(TRACE, &e),
            }
        }
        let log_time = match self.motion_start {
            Some(start) => self.time.unix_ns_after(start, r.sync_sent_us),
            None => self.time.unix_ns(Instant::now()),
        };
        if self.last_phase != Some(r.phase) {
            let text = match self.last_phase {
                None => format!(
                    "{:.3} s (cycle {}): the motion begins in phase `{phase}`",
                    r.t_s, r.cycle
                ),
                Some(_) => format!("{:.3} s (cycle {}): phase `{phase}`", r.t_s, r.cycle),
            };
            self.last_phase = Some(r.phase);
            self.event_line(log_time, EventLevel::Info, "phase", &text);
        }
        if self.wants(Topic::Cycle) {
            self.encode_and_publish(
                Topic::Cycle,
                log_time,
                &CycleMessage::new(r, phase, sync_unix_us),
            );
        }
        self.config.phase_names = phase_names;
    }

    fn can_frame(&mut self, e: &CanLogEntry) {
        if !self.failed {
            let mut buf = [0u8; pum_protocols::candump::MAX_LINE];
            match write_candump(e, &self.config.candump_iface, &self.clock, &mut buf) {
                Ok(line) => match writeln!(self.streams.can, "{line}") {
                    Ok(()) => self.stats.can_lines += 1,
                    Err(err) => self.fail(CAN, &err),
                },
                Err(_) => self.stats.can_format_errors += 1,
            }
        }
        if self.wants(Topic::Can) {
            let iface = std::mem::take(&mut self.config.candump_iface);
            let log_time = self.time.unix_ns(e.at);
            self.encode_and_publish(Topic::Can, log_time, &CanFrameMessage::new(e, &iface));
            self.config.candump_iface = iface;
        }
    }

    fn serial_chunk(&mut self, e: &SerialLogEntry) {
        let mut lines = std::mem::take(&mut self.lines);
        lines.push(e, |at, direction, bytes| {
            self.serial_line(at, direction, bytes)
        });
        self.lines = lines;
    }

    /// Writes out a message still waiting for its end after [`STALE_MESSAGE`] (or all, at the
    /// end).
    fn serial_stale(&mut self, all: bool) {
        let mut lines = std::mem::take(&mut self.lines);
        let emit = |at, direction, bytes: &[u8]| self.serial_line(at, direction, bytes);
        if all {
            lines.flush_all(emit);
        } else {
            lines.flush_stale(Instant::now(), STALE_MESSAGE, emit);
        }
        self.lines = lines;
    }

    /// One whole command or answer: a serial.log line and a `/gcs` message.
    fn serial_line(&mut self, at: Instant, direction: Direction, bytes: &[u8]) {
        if !self.failed {
            write_serial_line(&mut self.line, at, direction, bytes, self.start);
            match writeln!(self.streams.serial, "{}", self.line) {
                Ok(()) => self.stats.serial_lines += 1,
                Err(err) => self.fail(SERIAL, &err),
            }
        }
        if self.wants(Topic::Gcs) {
            let mut text = std::mem::take(&mut self.text);
            let log_time = self.time.unix_ns(at);
            self.encode_and_publish(
                Topic::Gcs,
                log_time,
                &GcsChunkMessage::new(direction, bytes, &mut text),
            );
            self.text = text;
        }
    }

    /// A run event: `/run`, an `/events` line, or the cycles' time base.
    fn event(&mut self, e: RunEvent) {
        match e {
            RunEvent::MotionStarted { at } => self.motion_start = Some(at),
            RunEvent::Settings { at, settings } => {
                let log_time = self.time.unix_ns(at);
                let title = std::mem::take(&mut self.config.title);
                self.encode_and_publish(
                    Topic::Run,
                    log_time,
                    &RunMessage {
                        title: &title,
                        settings: &settings,
                    },
                );
                self.config.title = title;
            }
            RunEvent::Fault {
                at,
                cycle,
                t_s,
                reason,
            } => {
                let text = format!(
                    "{t_s:.3} s (cycle {cycle}): fault: {}",
                    reason.describe(self.config.node_ids)
                );
                self.event_line(self.time.unix_ns(at), EventLevel::Error, "fault", &text);
            }
            RunEvent::Sequencer { at, cycle, event } => {
                // Phase changes come from the records (for every kind of run).
                if matches!(event, SequencerEvent::PhaseStarted { .. }) {
                    return;
                }
                let (level, name) = match event {
                    SequencerEvent::Triggered {
                        then: Then::Abort, ..
                    } => (EventLevel::Warning, "trigger"),
                    SequencerEvent::Triggered { .. } => (EventLevel::Info, "trigger"),
                    SequencerEvent::Aborted { .. } => (EventLevel::Error, "abort"),
                    SequencerEvent::RetractStarted { .. }
                    | SequencerEvent::RetractFinished { .. } => (EventLevel::Warning, "retract"),
                    SequencerEvent::Completed { .. } | SequencerEvent::PhaseStarted { .. } => {
                        (EventLevel::Info, "procedure")
                    }
                };
                let words = match &self.config.procedure {
                    Some(p) => p.describe_event(&event),
                    None => format!("{event:?}"),
                };
                let text = format!("{words} (cycle {cycle})");
                self.event_line(self.time.unix_ns(at), level, name, &text);
            }
            RunEvent::Line {
                at,
                level,
                name,
                text,
            } => self.event_line(self.time.unix_ns(at), level, name, &text),
        }
    }

    fn event_line(&mut self, log_time: u64, level: EventLevel, name: &str, text: &str) {
        self.stats.event_lines += 1;
        self.encode_and_publish(
            Topic::Events,
            log_time,
            &EventMessage {
                timestamp: LogTime::from_unix_ns(log_time),
                level,
                message: text,
                name,
                file: "",
                line: 0,
            },
        );
    }

    /// Whether anything takes a message of `topic` now: run.mcap (until a write failed), or a
    /// live subscriber.
    fn wants(&self, topic: Topic) -> bool {
        (!self.failed && self.streams.mcap.is_some())
            || self
                .config
                .live
                .as_ref()
                .is_some_and(|l| l.has_subscribers(topic))
    }

    /// Encodes `message` once and writes it to run.mcap and the live view.
    fn encode_and_publish(&mut self, topic: Topic, log_time: u64, message: &impl serde::Serialize) {
        if encode(&mut self.buf, message).is_err() {
            // Our messages are plain structs: serde_json cannot fail on them.
            return;
        }
        if !self.failed
            && let Some(mcap) = self.streams.mcap.as_mut()
            && let Err(e) = mcap.write(topic, log_time, &self.buf)
        {
            self.fail_mcap(&e);
        }
        if let Some(live) = &self.config.live {
            live.publish(topic, log_time, &self.buf);
        }
    }

    fn flush(&mut self) {
        if self.failed {
            return;
        }
        for i in [TRACE, CAN, SERIAL] {
            let result = match i {
                TRACE => self.streams.trace.flush(),
                CAN => self.streams.can.flush(),
                _ => self.streams.serial.flush(),
            };
            if let Err(e) = result {
                self.fail(i, &e);
            }
        }
        if self.mcap_flushed.elapsed() >= MCAP_FLUSH_EVERY
            && let Some(mcap) = self.streams.mcap.as_mut()
        {
            self.mcap_flushed = Instant::now();
            if let Err(e) = mcap.flush() {
                self.fail_mcap(&e);
            }
        }
    }

    fn fail(&mut self, stream: usize, e: &std::io::Error) {
        let text = format!("{}: {e}", self.streams.paths[stream].display());
        self.failed_with(text);
    }

    fn fail_mcap(&mut self, e: &McapWriteError) {
        // The OS error itself where mcap carries one: a full disk must read "No space left on
        // device" in the abort line, not mcap's "I/O error from writing, or reading a
        // compression stream" (as `RecordError::from` does for the other paths).
        let text = match e {
            McapWriteError::Write {
                path,
                source: mcap::McapError::Io(io),
            } => format!("cannot write {}: {io}", path.display()),
            other => other.to_string(),
        };
        self.failed_with(text);
    }

    fn failed_with(&mut self, text: String) {
        if self.stats.write_error.is_none() {
            self.stats.write_error = Some(text.clone());
        }
        self.health.fail(text);
        self.failed = true;
    }
}

/// `/run`: the settings and the run's title.
#[derive(serde::Serialize)]
struct RunMessage<'a> {
    title: &'a str,
    #[serde(flatten)]
    settings: &'a serde_json::Value,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::CanDirection;
    use crate::gcs::Direction;
    use pum_protocols::can::CanFrame;

    #[test]
    fn everything_sent_before_finish_is_in_the_files() {
        let tmp = tempfile::tempdir().unwrap();
        let folder = RunFolder::create(tmp.path(), false).unwrap();
        let (recorder, links) =
            Recorder::start(&folder, RecorderConfig::new("slcan0", vec!["track".into()])).unwrap();
        for k in 0..5000u64 {
            links
                .cycles
                .send(CycleRecord {
                    cycle: k,
                    t_s: k as f64 * 1e-3,
                    ..CycleRecord::default()
                })
                .unwrap();
        }
        let frame = CanFrame::standard(0x080, &[1]).unwrap();
        links
            .can
            .send(CanLogEntry {
                at: Instant::now(),
                frame,
                direction: CanDirection::Tx,
            })
            .unwrap();
        links
            .serial
            .send(SerialLogEntry::new(
                Instant::now(),
                Direction::ToBox,
                b"SVO 1 0\n",
            ))
            .unwrap();
        let stats = recorder.finish().unwrap();
        assert_eq!(
            (stats.trace_rows, stats.can_lines, stats.serial_lines),
            (5000, 1, 1)
        );
        let trace = super::super::read_trace(&folder.trace()).unwrap();
        assert_eq!(trace.len(), 5000);
        assert_eq!(trace.cycle[4999], 4999);
        let can = std::fs::read_to_string(folder.can_log()).unwrap();
        assert!(can.trim_end().ends_with("slcan0 080#01"), "{can}");
        let serial = std::fs::read_to_string(folder.serial_log()).unwrap();
        assert!(serial.contains("-> SVO 1 0<0x0A>"), "{serial}");
    }
}
