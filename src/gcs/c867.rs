//! `C867`: the driver for setup, queries and shutdown (everything but the 1 kHz drive path,
//! which is [`RunLink`](super::RunLink)).
//!
//! Rules it follows (gcs-c867.md "Errors" and "Quirks"):
//! - Before every command the input is drained, so a stray byte (after `RBT`, after a timeout)
//!   cannot be taken for the answer to the next query.
//! - A command without an answer (`SVO`, `MOV`, `SMO`, ...) is followed by `ERR?`; a nonzero
//!   code becomes [`DriverError::Box`] naming the command, the code and its meaning.
//! - A failed query answers nothing at all, so a query that times out is followed by `ERR?`
//!   to learn why: a nonzero code becomes [`DriverError::Box`], a zero (or no answer either)
//!   [`DriverError::Timeout`] with whatever partial answer came.
//! - An answer that does not parse is [`DriverError::Garbled`]; after it and after a timeout
//!   the line is drained until it has been quiet for a while, and the next command works.
//! - The answer timeout is an idle timeout (no byte for [`DriverConfig::answer_timeout`]) with
//!   a total cap, so a long `HLP?` at 9600 baud completes while a silent box fails fast.

use std::io::{self, Read, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use crossbeam_channel::Sender;
use pum_protocols::Snippet;
use pum_protocols::gcs::answer::{self, AnswerValue};
use pum_protocols::gcs::drive;
use pum_protocols::gcs::{
    AnswerAssembler, AnswerError, Axis, Command, HelpEntry, Idn, MotionMask, ParamSetting,
    ParamValue, ParameterHelp, Readiness, SingleByte, Status, SyntaxVersion, error_code,
};
use pum_protocols::line_kind;

use super::DriverError;
use super::box_info::{BoxInfo, ErrorState, TravelLimits};
use super::serial_link::SerialLink;
use super::transcript::{Direction, SerialLogEntry, send_chunks};
use crate::serial_port::{ExclusivePort, is_closed};

/// Timeouts and hooks of the driver.
#[derive(Debug, Clone)]
pub struct DriverConfig {
    /// An answer fails when no byte of it came for this long. A C-867 answers a query within
    /// a few ms; 500 ms leaves room for a loaded USB host.
    pub answer_timeout: Duration,
    /// An answer fails when it has not completed after this long, however it trickles in
    /// (`HLP?`, a few kB, takes about 3 s at 9600 baud).
    pub answer_deadline: Duration,
    /// Resynchronising drains the line until it has been quiet for this long.
    pub resync_quiet: Duration,
    /// ... but for no longer than this (a box that streams garbage must not hang the host).
    pub resync_limit: Duration,
    /// The interval of the `#7` and `ONT?` polls of [`C867::wait_ready`] and
    /// [`C867::wait_on_target`].
    pub poll_interval: Duration,
    /// Where to send the serial transcript, if anywhere.
    pub transcript: Option<Sender<SerialLogEntry>>,
}

impl Default for DriverConfig {
    fn default() -> Self {
        DriverConfig {
            answer_timeout: Duration::from_millis(500),
            answer_deadline: Duration::from_secs(10),
            resync_quiet: Duration::from_millis(30),
            resync_limit: Duration::from_millis(500),
            poll_interval: Duration::from_millis(20),
            transcript: None,
        }
    }
}

/// Counters of the driver (setup phase).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct DriverStats {
    /// Commands without an answer sent (each followed by `ERR?`).
    pub commands: u64,
    /// Queries sent (including the `ERR?` checks).
    pub queries: u64,
    /// Answers that did not come in time.
    pub timeouts: u64,
    /// Answers that did not parse.
    pub garbled: u64,
    /// Bytes drained that answered nothing we asked (stale input, tails after an answer).
    pub stale_bytes: u64,
    /// Transcript entries the recorder channel could not take.
    pub log_entries_dropped: u64,
}

/// How long a silent line is given to answer the slcan version query (an adapter answers in
/// well under a millisecond; a USB one within a few).
const SNIFF_WAIT: Duration = Duration::from_millis(200);

/// Which reference move [`C867::reference`] starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ReferenceKind {
    /// `FRF`: to the reference switch (mid travel on the M-663).
    ReferenceSwitch,
    /// `FNL`: to the negative limit switch.
    NegativeLimit,
    /// `FPL`: to the positive limit switch.
    PositiveLimit,
}

/// What went wrong while reading one answer (before it is turned into a [`DriverError`]).
enum ReadFailure {
    Timeout {
        waited_ms: u64,
        partial: Snippet,
    },
    Garbled {
        got: Snippet,
        reason: Box<AnswerError>,
    },
    Closed(String),
    Io(io::Error),
}

/// A connected C-867 with one axis driven.
#[derive(Debug)]
pub struct C867 {
    pub(super) port: ExclusivePort,
    pub(super) link: SerialLink,
    pub(super) config: DriverConfig,
    pub(super) axis: Axis,
    axes: Vec<Axis>,
    identity: Idn,
    syntax: SyntaxVersion,
    error_at_connect: ErrorState,
    pub(super) max_output: Option<i32>,
    asm: AnswerAssembler,
    out: Vec<u8>,
    pub(super) stats: DriverStats,
}

impl C867 {
    /// Opens `path` exclusively and connects: drains stale input, then `*IDN?` (the model must
    /// be a C-867), `CSV?` (GCS 2.x), `SAI?` (the first axis is the one driven), `ERR?`
    /// (read, and so cleared; kept for [`BoxInfo::error_at_connect`]).
    pub fn connect(
        path: &Path,
        link: SerialLink,
        config: DriverConfig,
    ) -> Result<C867, DriverError> {
        let port = ExclusivePort::open(path, link.tty_baud(), config.answer_timeout)?;
        let mut driver = C867 {
            port,
            link,
            config,
            axis: Axis::ONE,
            axes: Vec::new(),
            identity: Idn::default(),
            syntax: SyntaxVersion::GCS_2_0,
            error_at_connect: ErrorState::from_code(0),
            max_output: None,
            asm: AnswerAssembler::new(),
            out: Vec::with_capacity(64),
            stats: DriverStats::default(),
        };
        driver.resync();
        driver.clear_input()?;
        let identity = driver.identify()?;
        if !identity.model.starts_with("C-867") {
            return Err(DriverError::NotAC867 {
                port: path.display().to_string(),
                model: identity.model.clone(),
                identification: identity.to_string(),
            });
        }
        driver.identity = identity;
        let syntax = driver.syntax_version()?;
        if syntax.major != 2 {
            return Err(DriverError::UnsupportedSyntax {
                version: syntax.to_string(),
            });
        }
        driver.syntax = syntax;
        driver.axes = driver.query_axes()?;
        driver.axis = *driver.axes.first().ok_or(DriverError::NoAxis)?;
        driver.error_at_connect = driver.error()?;
        Ok(driver)
    }

    /// The axis driven (the first of `SAI?`).
    pub fn axis(&self) -> Axis {
        self.axis
    }

    /// All axes of `SAI?`.
    pub fn axes(&self) -> &[Axis] {
        &self.axes
    }

    /// The `*IDN?` answer of the connect.
    pub fn identity(&self) -> &Idn {
        &self.identity
    }

    /// The link the box is on.
    pub fn link(&self) -> SerialLink {
        self.link
    }

    /// A duplicate descriptor of the box's line (close-on-exec; it shares the port's lock).
    pub fn duplicate_port_fd(&self) -> io::Result<std::os::fd::OwnedFd> {
        self.port.duplicate_fd()
    }

    /// The counters so far.
    pub fn stats(&self) -> DriverStats {
        self.stats
    }

    /// The error register as `ERR?` read it at connect.
    pub fn error_at_connect(&self) -> &ErrorState {
        &self.error_at_connect
    }

    // ---------------------------------------------------------------- identity and state

    /// `*IDN?`.
    pub fn identify(&mut self) -> Result<Idn, DriverError> {
        self.query(&Command::Idn, answer::idn)
    }

    /// `CSV?`.
    pub fn syntax_version(&mut self) -> Result<SyntaxVersion, DriverError> {
        self.query(&Command::Csv, answer::syntax_version)
    }

    /// `SAI?`.
    pub fn query_axes(&mut self) -> Result<Vec<Axis>, DriverError> {
        self.query(&Command::Sai { all: false }, answer::axes)
    }

    /// `ERR?`: reads and clears the error register.
    pub fn error(&mut self) -> Result<ErrorState, DriverError> {
        self.error_code().map(ErrorState::from_code)
    }

    /// `CST?`: the stage type of the axis.
    pub fn stage(&mut self) -> Result<String, DriverError> {
        let axis = self.axis;
        self.query(&Command::CstQuery(axis.only()), |a| {
            answer::axis_value::<String>(a, axis)
        })
    }

    /// `TMN?` and `TMX?`: the soft travel range.
    pub fn limits(&mut self) -> Result<TravelLimits, DriverError> {
        let axis = self.axis;
        let min_mm = self.axis_query::<f64>(Command::TmnQuery(axis.only()))?;
        let max_mm = self.axis_query::<f64>(Command::TmxQuery(axis.only()))?;
        Ok(TravelLimits { min_mm, max_mm })
    }

    /// `SPA? axis id`: one parameter of the axis.
    pub fn parameter<T: AnswerValue>(&mut self, id: u32) -> Result<T, DriverError> {
        let axis = self.axis;
        let mut items = pum_protocols::arrayvec::ArrayVec::new();
        items.push((axis, id));
        self.query(&Command::SpaQuery(items), |a| {
            answer::param_value::<T>(a, axis, id)
        })
    }

    /// `SPA axis id value` (volatile memory), then `ERR?`.
    pub fn set_parameter(&mut self, id: u32, value: ParamValue) -> Result<(), DriverError> {
        let mut items = pum_protocols::arrayvec::ArrayVec::new();
        items.push(ParamSetting {
            axis: self.axis,
            param: id,
            value,
        });
        self.command(&Command::Spa(items))?;
        if id == drive::MAX_MOTOR_OUTPUT_PARAM {
            // Forget the cached clamp; the box may have stored another value than sent.
            self.max_output = None;
        }
        Ok(())
    }

    /// Parameter 0x9, the maximum motor output (a clamp on |SMO|, not a scale); cached.
    pub fn max_motor_output(&mut self) -> Result<i32, DriverError> {
        if let Some(max) = self.max_output {
            return Ok(max);
        }
        let max = self.parameter::<i32>(drive::MAX_MOTOR_OUTPUT_PARAM)?;
        self.max_output = Some(max);
        Ok(max)
    }

    /// `SVO?`.
    pub fn servo_on(&mut self) -> Result<bool, DriverError> {
        self.axis_query::<bool>(Command::SvoQuery(self.axis.only()))
    }

    /// `SVO axis 0|1`, then `ERR?`.
    pub fn set_servo(&mut self, on: bool) -> Result<(), DriverError> {
        self.command(&Command::Svo(self.axis.with(on)))
    }

    /// `FRF?`: is the axis referenced.
    pub fn referenced(&mut self) -> Result<bool, DriverError> {
        self.axis_query::<bool>(Command::FrfQuery(self.axis.only()))
    }

    /// Starts a reference move (`FRF`, `FNL` or `FPL`), then `ERR?`. It runs on the box;
    /// [`wait_ready`](Self::wait_ready) waits for its end.
    pub fn reference(&mut self, kind: ReferenceKind) -> Result<(), DriverError> {
        let axes = self.axis.only();
        self.command(&match kind {
            ReferenceKind::ReferenceSwitch => Command::Frf(axes),
            ReferenceKind::NegativeLimit => Command::Fnl(axes),
            ReferenceKind::PositiveLimit => Command::Fpl(axes),
        })
    }

    /// `#7`: ready (0xB1) or busy (0xB0).
    pub fn ready(&mut self) -> Result<Readiness, DriverError> {
        self.query(&Command::Single(SingleByte::Ready), answer::ready)
    }

    /// Polls `#7` until the box is ready, then reads `ERR?` (a reference move that failed
    /// leaves its code there, e.g. 45).
    pub fn wait_ready(&mut self, timeout: Duration) -> Result<(), DriverError> {
        let started = Instant::now();
        loop {
            if self.ready()? == Readiness::Ready {
                break;
            }
            if started.elapsed() >= timeout {
                return Err(DriverError::NotReady {
                    waited_ms: millis(started.elapsed()),
                });
            }
            std::thread::sleep(self.config.poll_interval);
        }
        self.check_error("#7")
    }

    // ---------------------------------------------------------------- motion (box's servo)

    /// `MOV axis position_mm`, then `ERR?` (5 unreferenced or servo off, 7 out of limits).
    pub fn move_absolute(&mut self, position_mm: f64) -> Result<(), DriverError> {
        self.command(&Command::Mov(self.axis.with(position_mm)))
    }

    /// `MVR axis distance_mm`, then `ERR?`.
    pub fn move_relative(&mut self, distance_mm: f64) -> Result<(), DriverError> {
        self.command(&Command::Mvr(self.axis.with(distance_mm)))
    }

    /// `MOV?`: the commanded target, mm.
    pub fn target(&mut self) -> Result<f64, DriverError> {
        self.axis_query::<f64>(Command::MovQuery(self.axis.only()))
    }

    /// `POS?`: the current position, mm.
    pub fn position(&mut self) -> Result<f64, DriverError> {
        self.axis_query::<f64>(Command::PosQuery(self.axis.only()))
    }

    /// `ONT?`.
    pub fn on_target(&mut self) -> Result<bool, DriverError> {
        self.axis_query::<bool>(Command::OntQuery(self.axis.only()))
    }

    /// Polls `ONT?` until on target; returns `POS?` then.
    pub fn wait_on_target(&mut self, timeout: Duration) -> Result<f64, DriverError> {
        let started = Instant::now();
        loop {
            if self.on_target()? {
                return self.position();
            }
            if started.elapsed() >= timeout {
                let position_mm = self.position()?;
                return Err(DriverError::NotOnTarget {
                    axis: self.axis.to_string(),
                    waited_ms: millis(started.elapsed()),
                    position_mm,
                });
            }
            std::thread::sleep(self.config.poll_interval);
        }
    }

    /// `VEL?`, mm/s.
    pub fn velocity(&mut self) -> Result<f64, DriverError> {
        self.axis_query::<f64>(Command::VelQuery(self.axis.only()))
    }

    /// `VEL axis mm_s`, then `ERR?`.
    pub fn set_velocity(&mut self, velocity_mm_s: f64) -> Result<(), DriverError> {
        self.command(&Command::Vel(self.axis.with(velocity_mm_s)))
    }

    /// `ACC?`, mm/s².
    pub fn acceleration(&mut self) -> Result<f64, DriverError> {
        self.axis_query::<f64>(Command::AccQuery(self.axis.only()))
    }

    /// `ACC axis mm_s2`, then `ERR?`.
    pub fn set_acceleration(&mut self, acceleration_mm_s2: f64) -> Result<(), DriverError> {
        self.command(&Command::Acc(self.axis.with(acceleration_mm_s2)))
    }

    /// `DEC?`, mm/s².
    pub fn deceleration(&mut self) -> Result<f64, DriverError> {
        self.axis_query::<f64>(Command::DecQuery(self.axis.only()))
    }

    /// `DEC axis mm_s2`, then `ERR?`.
    pub fn set_deceleration(&mut self, deceleration_mm_s2: f64) -> Result<(), DriverError> {
        self.command(&Command::Dec(self.axis.with(deceleration_mm_s2)))
    }

    // ---------------------------------------------------------------- stopping

    /// `STP`: stop all axes. The box then holds error 10, which is expected and cleared.
    pub fn stop(&mut self) -> Result<(), DriverError> {
        self.command_allowing(&Command::Stp, &[0, error_code::STOP])
            .map(drop)
    }

    /// `HLT axis`: halt smoothly; error 10 is expected and cleared.
    pub fn halt(&mut self) -> Result<(), DriverError> {
        self.command_allowing(&Command::Hlt(self.axis.only()), &[0, error_code::STOP])
            .map(drop)
    }

    /// `#24` (the byte 0x18, no LF): stop everything at once; error 10 is expected and
    /// cleared. Written before anything is drained, so it leaves as early as possible.
    pub fn emergency_stop(&mut self) -> Result<(), DriverError> {
        self.stats.commands += 1;
        self.write_raw("#24", &[SingleByte::StopAll.byte()])?;
        let code = self.error_code_after("#24")?;
        if code == 0 || code == error_code::STOP {
            Ok(())
        } else {
            Err(box_error("#24".to_owned(), code))
        }
    }

    // ---------------------------------------------------------------- registers

    /// `#4`: the status register.
    pub fn status(&mut self) -> Result<Status, DriverError> {
        self.query(&Command::Single(SingleByte::StatusRegister), answer::status)
    }

    /// `#5`: the motion mask.
    pub fn motion_mask(&mut self) -> Result<MotionMask, DriverError> {
        self.query(
            &Command::Single(SingleByte::MotionStatus),
            answer::motion_mask,
        )
    }

    // ---------------------------------------------------------------- open-loop output

    /// `SMO?`: the open-loop output (±32766 ≈ ±10 V).
    pub fn open_loop_output(&mut self) -> Result<i32, DriverError> {
        self.axis_query::<i32>(Command::SmoQuery(self.axis.only()))
    }

    /// `SMO axis value`, then `ERR?` (servo on: 205 or 79; beyond parameter 0x9: the box's
    /// range error). The value is sent as given; [`set_open_loop_volts`](Self::set_open_loop_volts)
    /// clamps.
    pub fn set_open_loop_output(&mut self, smo: i32) -> Result<(), DriverError> {
        self.command(&Command::Smo(self.axis.with(smo)))
    }

    /// Sets the open-loop output for `volts` (±10 V full scale, clamped to parameter 0x9)
    /// and returns the SMO value sent.
    pub fn set_open_loop_volts(&mut self, volts: f64) -> Result<i32, DriverError> {
        let smo = drive::smo_from_volts(volts, self.max_motor_output()?);
        self.set_open_loop_output(smo)?;
        Ok(smo)
    }

    // ---------------------------------------------------------------- any command

    /// Sends any command without an answer, then `ERR?` (a nonzero code is an error). For the
    /// commands the typed calls do not cover (`RON`, `POS`, `CST`, other axes, ...).
    pub fn send_command(&mut self, command: &Command) -> Result<(), DriverError> {
        if command.expects_answer() {
            return self.query_answer(command).map(drop);
        }
        self.command(command)
    }

    /// Sends any query and returns its complete answer (without the final LF); on silence
    /// `ERR?` says why, as for the typed queries.
    pub fn query_answer(&mut self, command: &Command) -> Result<Vec<u8>, DriverError> {
        self.query(command, |a| Ok(a.to_vec()))
    }

    // ---------------------------------------------------------------- lists

    /// `HLP?`: the commands the box knows.
    pub fn help(&mut self) -> Result<Vec<HelpEntry>, DriverError> {
        self.query(&Command::Hlp, answer::help)
    }

    /// `HPA?`: the parameters the box knows.
    pub fn parameter_help(&mut self) -> Result<Vec<ParameterHelp>, DriverError> {
        self.query(&Command::Hpa, answer::parameter_help)
    }

    /// Everything `probe` reports: identity, axes, stage, limits, maximum motor output, servo
    /// and reference state, the error register.
    pub fn box_info(&mut self) -> Result<BoxInfo, DriverError> {
        let stage = self.stage()?;
        let travel = self.limits()?;
        self.max_output = None;
        let max_motor_output = self.max_motor_output()?;
        let servo_on = self.servo_on()?;
        let referenced = self.referenced()?;
        let error = self.error()?;
        Ok(BoxInfo {
            port: self.port.path().display().to_string(),
            link: self.link.to_string(),
            vendor: self.identity.vendor.clone(),
            model: self.identity.model.clone(),
            serial_number: self.identity.serial.clone(),
            firmware: self.identity.firmware.clone(),
            syntax_version: self.syntax.to_string(),
            axes: self.axes.iter().map(Axis::to_string).collect(),
            axis: self.axis.to_string(),
            stage,
            travel,
            max_motor_output,
            servo_on,
            referenced,
            error_at_connect: self.error_at_connect.clone(),
            error,
        })
    }

    // ---------------------------------------------------------------- the line

    /// Drains the line until it has been quiet for [`DriverConfig::resync_quiet`] (at most
    /// [`DriverConfig::resync_limit`]) and forgets any partial answer. Returns the bytes
    /// dropped.
    pub fn resync(&mut self) -> u64 {
        let started = Instant::now();
        let mut dropped = self.asm.reset() as u64;
        let mut buf = [0u8; 256];
        while started.elapsed() < self.config.resync_limit {
            self.port.set_timeout(self.config.resync_quiet);
            match self.port.tty().read(&mut buf) {
                Ok(n) if n > 0 => {
                    self.log(Instant::now(), Direction::FromBox, &buf[..n]);
                    dropped += n as u64;
                }
                // Quiet (timeout), closed or failing: nothing more to drain here; the next
                // read reports a closed line properly.
                _ => break,
            }
        }
        self.stats.stale_bytes += dropped;
        dropped
    }

    /// Ends whatever half command line the box holds (an earlier program, a wrong probe that
    /// wrote slcan lines into it) with a lone LF, then `ERR?` reads and clears the error that
    /// left, so that the connect's queries start on a clean line. A line that does not answer
    /// `ERR?` but answers an slcan version query is an slcan adapter, and is named as one.
    fn clear_input(&mut self) -> Result<(), DriverError> {
        self.write_raw("<LF>", line_kind::GCS_LINE_CLEAR)?;
        match self.error_code() {
            Ok(0) => Ok(()),
            Ok(code) => {
                let e = ErrorState::from_code(code);
                log::info!(
                    "the box's error register held {code} {} ({}) before the connect: cleared",
                    e.name,
                    e.meaning
                );
                Ok(())
            }
            Err(DriverError::Timeout {
                waited_ms, partial, ..
            }) => Err(self.slcan_instead().unwrap_or(DriverError::Timeout {
                command: "ERR? (the connect's first query)".into(),
                waited_ms,
                partial,
            })),
            Err(e) => Err(e),
        }
    }

    /// The error for a line that answers like an slcan adapter, if it does.
    fn slcan_instead(&mut self) -> Option<DriverError> {
        self.write_raw("slcan version query", line_kind::SLCAN_PROBE)
            .ok()?;
        let until = Instant::now() + SNIFF_WAIT;
        let mut got = Vec::new();
        let mut buf = [0u8; 64];
        while Instant::now() < until && got.len() < 256 {
            self.port.set_timeout(Duration::from_millis(20));
            match self.port.tty().read(&mut buf) {
                Ok(n) if n > 0 => {
                    self.log(Instant::now(), Direction::FromBox, &buf[..n]);
                    got.extend_from_slice(&buf[..n]);
                }
                Ok(_) => {}
                Err(e) if e.kind() == io::ErrorKind::TimedOut && !got.is_empty() => break,
                Err(e) if e.kind() == io::ErrorKind::TimedOut => {}
                Err(_) => break,
            }
        }
        line_kind::is_slcan_reply(&got).then(|| DriverError::SlcanAdapterNotBox {
            port: self.port.path().display().to_string(),
            reply: Snippet::new(&got),
        })
    }

    /// Reads what already waits in the input queue, without waiting, and drops it.
    fn drain_pending(&mut self) {
        self.asm.reset();
        let mut buf = [0u8; 256];
        while let Ok(n) = self.port.pending_input() {
            if n == 0 {
                break;
            }
            self.port.set_timeout(Duration::from_millis(1));
            match self.port.tty().read(&mut buf) {
                Ok(got) if got > 0 => {
                    self.log(Instant::now(), Direction::FromBox, &buf[..got]);
                    self.stats.stale_bytes += got as u64;
                }
                _ => break,
            }
        }
    }

    fn log(&mut self, at: Instant, direction: Direction, bytes: &[u8]) {
        if let Some(log) = &self.config.transcript {
            self.stats.log_entries_dropped += send_chunks(log, at, direction, bytes);
        }
    }

    /// Writes bytes as one command; returns when the write completed.
    fn write_raw(&mut self, text: &str, bytes: &[u8]) -> Result<Instant, DriverError> {
        self.port.set_timeout(self.config.answer_timeout);
        let result = self.port.tty().write_all(bytes);
        let at = Instant::now();
        match result {
            Ok(()) => {
                self.log(at, Direction::ToBox, bytes);
                Ok(at)
            }
            Err(e) if is_closed(&e) => Err(DriverError::Closed {
                command: text.to_owned(),
                detail: e.to_string(),
            }),
            Err(e) => Err(DriverError::Io {
                command: text.to_owned(),
                source: e,
            }),
        }
    }

    /// Drains, encodes and writes `command`; returns its text for error messages.
    fn send(&mut self, command: &Command) -> Result<String, DriverError> {
        self.out.clear();
        command.encode(&mut self.out)?;
        let text = match command {
            Command::Single(b) => b.name().to_owned(),
            _ => String::from_utf8_lossy(self.out.strip_suffix(b"\n").unwrap_or(&self.out))
                .into_owned(),
        };
        self.drain_pending();
        let bytes = std::mem::take(&mut self.out);
        let written = self.write_raw(&text, &bytes);
        self.out = bytes;
        written.map(|_| text)
    }

    fn axis_query<T: AnswerValue>(&mut self, command: Command) -> Result<T, DriverError> {
        let axis = self.axis;
        self.query(&command, |a| answer::axis_value::<T>(a, axis))
    }

    /// Sends a query and parses its answer; on silence asks `ERR?` why.
    fn query<T>(
        &mut self,
        command: &Command,
        parse: impl FnOnce(&[u8]) -> Result<T, AnswerError>,
    ) -> Result<T, DriverError> {
        self.stats.queries += 1;
        let text = self.send(command)?;
        match self.read_answer(parse) {
            Ok(value) => Ok(value),
            Err(failure) => Err(self.fail(text, failure, true)),
        }
    }

    /// Turns a read failure into the error, resynchronising the line first.
    fn fail(&mut self, command: String, failure: ReadFailure, explain: bool) -> DriverError {
        match failure {
            ReadFailure::Timeout { waited_ms, partial } => {
                self.stats.timeouts += 1;
                self.resync();
                if explain {
                    // The box answers nothing to a failed query: ERR? tells whether it failed.
                    match self.error_code_after(&command) {
                        Ok(code) if code != 0 => return box_error(command, code),
                        Err(e @ DriverError::Closed { .. }) => return e,
                        _ => {}
                    }
                }
                DriverError::Timeout {
                    command,
                    waited_ms,
                    partial,
                }
            }
            ReadFailure::Garbled { got, reason } => {
                self.stats.garbled += 1;
                self.resync();
                DriverError::Garbled {
                    command,
                    got,
                    reason,
                }
            }
            ReadFailure::Closed(detail) => DriverError::Closed { command, detail },
            ReadFailure::Io(source) => DriverError::Io { command, source },
        }
    }

    /// `ERR?` without the explain-on-silence step (it is the explanation).
    fn error_code(&mut self) -> Result<i32, DriverError> {
        self.stats.queries += 1;
        let text = self.send(&Command::Err)?;
        match self.read_answer(answer::error_code) {
            Ok(code) => Ok(code),
            Err(failure) => Err(self.fail(text, failure, false)),
        }
    }

    /// `ERR?` after `command`, with errors that say so.
    fn error_code_after(&mut self, command: &str) -> Result<i32, DriverError> {
        self.error_code().map_err(|e| match e {
            DriverError::Timeout {
                waited_ms, partial, ..
            } => DriverError::Timeout {
                command: format!("ERR? (after {command})"),
                waited_ms,
                partial,
            },
            DriverError::Garbled { got, reason, .. } => DriverError::Garbled {
                command: format!("ERR? (after {command})"),
                got,
                reason,
            },
            other => other,
        })
    }

    fn check_error(&mut self, command: &str) -> Result<(), DriverError> {
        match self.error_code_after(command)? {
            0 => Ok(()),
            code => Err(box_error(command.to_owned(), code)),
        }
    }

    /// A command without an answer, then `ERR?`; any code but 0 is an error.
    fn command(&mut self, command: &Command) -> Result<(), DriverError> {
        self.command_allowing(command, &[0]).map(drop)
    }

    /// A command without an answer, then `ERR?`; codes in `accepted` are fine.
    fn command_allowing(
        &mut self,
        command: &Command,
        accepted: &[i32],
    ) -> Result<i32, DriverError> {
        self.stats.commands += 1;
        let text = self.send(command)?;
        let code = self.error_code_after(&text)?;
        if accepted.contains(&code) {
            Ok(code)
        } else {
            Err(box_error(text, code))
        }
    }

    /// Reads one complete answer (idle timeout, total cap) and parses it.
    fn read_answer<T>(
        &mut self,
        parse: impl FnOnce(&[u8]) -> Result<T, AnswerError>,
    ) -> Result<T, ReadFailure> {
        let started = Instant::now();
        let mut last_byte = started;
        let mut buf = [0u8; 512];
        self.asm.reset();
        loop {
            let now = Instant::now();
            let idle_left = self
                .config
                .answer_timeout
                .saturating_sub(now.saturating_duration_since(last_byte));
            let total_left = self
                .config
                .answer_deadline
                .saturating_sub(now.saturating_duration_since(started));
            let wait = idle_left.min(total_left);
            if wait.is_zero() {
                return Err(ReadFailure::Timeout {
                    waited_ms: millis(started.elapsed()),
                    partial: Snippet::new(self.asm.pending()),
                });
            }
            self.port.set_timeout(wait);
            match self.port.tty().read(&mut buf) {
                Ok(0) => return Err(ReadFailure::Closed("end of file".to_owned())),
                Ok(n) => {
                    let at = Instant::now();
                    last_byte = at;
                    self.log(at, Direction::FromBox, &buf[..n]);
                    let mut input = &buf[..n];
                    match self.asm.feed(&mut input) {
                        None => {}
                        Some(Ok(answer)) => {
                            // Bytes after a complete answer answer nothing we asked.
                            self.stats.stale_bytes += input.len() as u64;
                            return parse(answer).map_err(|reason| ReadFailure::Garbled {
                                got: Snippet::new(answer),
                                reason: Box::new(reason),
                            });
                        }
                        Some(Err(reason)) => {
                            return Err(ReadFailure::Garbled {
                                got: Snippet::new(&buf[..n]),
                                reason: Box::new(reason),
                            });
                        }
                    }
                }
                Err(e)
                    if e.kind() == io::ErrorKind::TimedOut
                        || e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) if is_closed(&e) => return Err(ReadFailure::Closed(e.to_string())),
                Err(e) => return Err(ReadFailure::Io(e)),
            }
        }
    }
}

fn box_error(command: String, code: i32) -> DriverError {
    let state = ErrorState::from_code(code);
    DriverError::Box {
        command,
        code,
        name: state.name,
        meaning: state.meaning,
    }
}

fn millis(d: Duration) -> u64 {
    u64::try_from(d.as_millis()).unwrap_or(u64::MAX)
}
