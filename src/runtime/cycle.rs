//! The control cycle over the real stack: [`MotionRun::run_cycle`] is one cycle, top to bottom —
//! deadline → SYNC → both samples → safety → reference → law → drive → link events → record.
//!
//! The cycle never allocates, logs or touches the file system (tests/runtime_no_alloc.rs counts
//! the allocations of the cycle thread around it). Everything it needs was built before the
//! motion: the law, the reference or the sequencer, the histograms, the buffers of the surgery's
//! events; channels are only `try_send`/`try_recv`/`recv_deadline`.
//!
//! Drive writes are matched to their cycle by the writer's [`LinkEvent::DriveWritten`], which
//! usually arrives during the next cycle, so each cycle record waits one cycle before it goes to
//! the recorder, with its written stamp filled in.

use std::time::{Duration, Instant};

use crossbeam_channel::{Sender, TrySendError};
use pum_protocols::can::SyncCounter;
use pum_protocols::gcs::drive::{smo_from_volts, volts_from_smo};

use super::chatter_watch::ChatterWatch;
use super::deadline::{DeadlineClock, Wake};
use super::interrupt;
use super::sample_guard::{SampleGuard, SampleView};
use super::stuck_encoder::StuckEncoderWatch;
use super::timing_figures::CycleTiming;
use super::track_end::TrackEnd;
use super::{Pace, StopReason, run_result::StopRecord};
use crate::can::{CycleSamples, Gathered, SamplePairing, SampleWait, SensorEvent, SensorInput};
use crate::control::ClosedLoop;
use crate::gcs::{DriveRefused, LinkEvent, RunLink};
use crate::identify::OpenLoopDrive;
use crate::metrics::{MetricSample, MetricsAccumulator};
use crate::record::{CycleRecord, RunEvent};
use crate::surgery::{Phase, RuntimeAbort, SensorView, SurgeryStep};

/// SYNC instants kept to match late `DriveWritten` events to their cycle (a write more than
/// this many cycles late is not matched: the queue holds 8).
const SYNC_RING: usize = 256;

/// Whether the loop goes on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Run the next cycle.
    Continue,
    /// The run is over (its last output was 0, or it completed).
    Stop,
}

/// The surgery's part of the cycle: the procedure's step (shared with the offline run), the
/// runtime fault to hand it, and where its phases start in the record's phase names.
#[derive(Debug)]
pub(crate) struct SurgeryCycle {
    pub step: SurgeryStep,
    /// The runtime fault to hand to the sequencer on the next cycle.
    pub pending_abort: Option<RuntimeAbort>,
    /// Phase index of on_abort.hold (the steps come first).
    pub hold_phase: u16,
}

/// What moves the stage.
#[derive(Debug)]
pub(crate) enum CycleMotion {
    /// A fixed reference (`track`), held by the [`ClosedLoop`] for the experiment's cycles,
    /// then its [`TrackEnd`] (the wave to rest, back to the start, a hold).
    Track {
        /// Cycles of the experiment (`--duration`): the metrics cover these.
        experiment_cycles: u64,
        /// The reference from the experiment's end on.
        end: TrackEnd,
    },
    /// The surgery sequencer.
    Surgery(Box<SurgeryCycle>),
    /// `identify`: the drive is the open-loop plan's (identify/plan.rs), with its window guard;
    /// no law runs. Every safety rule of the cycle applies as for the others.
    OpenLoop(Box<OpenLoopDrive>),
}

impl CycleMotion {
    /// Whether cycle k belongs to the experiment, which the metrics cover (not a track's end).
    #[inline]
    fn in_experiment(&self, k: u64) -> bool {
        match self {
            CycleMotion::Track {
                experiment_cycles, ..
            } => k < *experiment_cycles,
            CycleMotion::Surgery(_) => true,
            // Open loop: no reference is tracked, there is no tracking error to measure.
            CycleMotion::OpenLoop(_) => false,
        }
    }
}

/// Phase indices of `track` records.
pub(crate) const TRACK_PHASE: u16 = 0;
/// The phase of the records after a stop.
pub(crate) const TRACK_STOPPED_PHASE: u16 = 1;
/// The phase of the end's records (track_end.rs).
pub(crate) const TRACK_END_PHASE: u16 = 2;
/// The phase of the records after the last cycle of the plan: drive 0, still watched.
pub(crate) const TRACK_SETTLE_PHASE: u16 = 3;

/// Cycles watched after the zero drive of a completed run has been written and its delay has
/// passed: the position the report gives is read this many samples after the zero took effect.
pub const SETTLE_SAMPLES: u64 = 5;
/// The most cycles a settle may take (the zero's write stamp may never come from a dead line).
pub const MAX_SETTLE_CYCLES: u64 = 100;

/// How a run's records end: the phases of a stop and of the settle, and how long the settle is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct RunEnd {
    /// The phase of the records after a stop (a fault, Ctrl-C).
    pub stopped_phase: u16,
    /// The phase of the settle's records (after a completed plan).
    pub settle_phase: u16,
    /// Cycles of the settle: the link's delay in whole samples, one for the write, and
    /// [`SETTLE_SAMPLES`] more.
    pub settle_cycles: u64,
}

impl RunEnd {
    /// The settle's length for a link delay of `delay_samples`.
    pub fn settle_cycles_for(delay_samples: f64) -> u64 {
        delay_samples.max(0.0).ceil() as u64 + 1 + SETTLE_SAMPLES
    }
}

/// What the cycle computed for the output and the record.
#[derive(Debug, Clone, Copy)]
struct Output {
    reference_mm: f64,
    error_mm: f64,
    smo: i32,
    u_volts: f64,
    phase: u16,
    /// The law computed `u_volts` (not a stop's zero, a settle, an open-loop plan).
    law: bool,
}

/// The motion phase of a run: owns the I/O, the law and every figure.
pub struct MotionRun {
    pub(crate) input: SensorInput,
    pub(crate) link: RunLink,
    pub(crate) records: Sender<CycleRecord>,
    pub(crate) pace: Pace,
    pub(crate) clock: DeadlineClock,
    pub(crate) sample_wait: Duration,
    pub(crate) partner_wait: Duration,
    pub(crate) closed_loop: ClosedLoop,
    pub(crate) motion: CycleMotion,
    pub(crate) pairing: SamplePairing,
    pub(crate) guard: SampleGuard,
    stuck_encoder: StuckEncoderWatch,
    /// The law's drive, watched for chatter (chatter_watch.rs).
    chatter: ChatterWatch,
    pub(crate) metrics: MetricsAccumulator,
    pub(crate) timing: CycleTiming,
    pub(crate) max_cycles: u64,
    pub(crate) end: RunEnd,
    /// The first cycle of the settle, once the plan is done: from then on the drive is 0 and
    /// the sensors are still read and checked.
    pub(crate) settling_since: Option<u64>,
    /// The last position the encoder gave with a valid status (mm), and its cycle.
    pub(crate) last_position: Option<(u64, f64)>,
    /// Cycles that ran on a held sample.
    pub(crate) held_cycles: u64,
    sync_ring: [(u64, Option<Instant>); SYNC_RING],
    /// When both samples of cycle k came, for the bridge-added latency of its write.
    samples_ring: [(u64, Option<Instant>); SYNC_RING],
    pending: Option<CycleRecord>,
    /// The written stamp of the current cycle, if its write was reported during its own drain.
    written_now: Option<(u64, u64)>,
    pub(crate) next_k: u64,
    pub(crate) stop: Option<StopRecord>,
    /// A fault that allows no retract (or a second Ctrl-C): the run ends after a zero output.
    hard_stop: bool,
    pub(crate) emergency_stop_due: bool,
    pub(crate) emergency_stops_sent: u32,
    error_10_expected: u32,
    pub(crate) emergency_stop_written: bool,
    pub(crate) last_written_cycle: Option<u64>,
    pub(crate) recorder_dropped: u64,
    pub(crate) drives_refused: u64,
    interrupts_seen: u32,
    /// A Ctrl-C was seen in cycle 0, before its SYNC: nothing has moved.
    pub(crate) interrupted_before_motion: bool,
    pub(crate) bus_error_detail: Option<String>,
    pub(crate) started: Option<Instant>,
    pub(crate) ended: Option<Instant>,
    /// The output guard, stood down by the shutdown once the motor is at 0.
    pub(crate) output_guard: Option<super::output_guard::OutputGuard>,
    /// A fault injected at a cycle ([`INJECT_ENV`]; a test seam, read once at construction).
    injected: Option<(Injected, u64)>,
    /// The recorder's health: a run whose record cannot be written stops (unless
    /// `record_best_effort`).
    pub(crate) record_health: Option<std::sync::Arc<crate::record::RecorderHealth>>,
    /// `--record-best-effort`: go on without the record.
    pub(crate) record_best_effort: bool,
    /// The recorder's events: the motion's start, faults, the sequencer's events (`try_send`
    /// only; a full channel is counted in `events_dropped`).
    pub(crate) run_events: Option<Sender<RunEvent>>,
    /// Events the recorder's channel refused.
    pub(crate) events_dropped: u64,
    /// The kind of the last fault sent as an event (a fault repeated every cycle goes once).
    fault_reported: Option<&'static str>,
}

/// A test seam, and nothing else: `PUM_BRIDGE_INJECT=panic:N` panics in the cycle thread at
/// cycle N (the session catches it and stops the motor the normal way); `abort:N` aborts the
/// process there (nothing in it can stop the motor: the output guard must); `stall:N` stalls the
/// cycle thread for [`INJECTED_STALL`] before cycle N's deadline (the deadlines slip).
pub const INJECT_ENV: &str = "PUM_BRIDGE_INJECT";

/// What [`INJECT_ENV`] injects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Injected {
    Panic,
    Abort,
    /// The cycle's thread sleeps [`INJECTED_STALL`] before it waits for its deadline: a host
    /// that stalled the thread.
    Stall,
}

/// How long `stall:N` stalls cycle N.
pub const INJECTED_STALL: Duration = Duration::from_millis(30);

fn injected_from_env() -> Option<(Injected, u64)> {
    let text = std::env::var(INJECT_ENV).ok()?;
    let (what, cycle) = text.split_once(':')?;
    let cycle = cycle.parse().ok()?;
    match what {
        "panic" => Some((Injected::Panic, cycle)),
        "abort" => Some((Injected::Abort, cycle)),
        "stall" => Some((Injected::Stall, cycle)),
        _ => None,
    }
}

impl MotionRun {
    /// Everything the cycle needs, built before the motion (this allocates; the cycle does not).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        input: SensorInput,
        link: RunLink,
        records: Sender<CycleRecord>,
        pace: Pace,
        period: Duration,
        sample_wait: Duration,
        partner_wait: Duration,
        closed_loop: ClosedLoop,
        motion: CycleMotion,
        guard: SampleGuard,
        metrics: MetricsAccumulator,
        max_cycles: u64,
        end: RunEnd,
    ) -> MotionRun {
        let pairing = input.pairing();
        MotionRun {
            input,
            link,
            records,
            pace,
            // Deadlines start when the motion starts (`start`); spin the last 200 µs: the
            // kernel's wake-up latency on a loaded 2-core machine is tens of µs.
            clock: DeadlineClock::start_now(period, Duration::from_micros(200)),
            sample_wait,
            partner_wait,
            closed_loop,
            motion,
            pairing,
            guard,
            stuck_encoder: StuckEncoderWatch::new(),
            chatter: ChatterWatch::new(1.0 / period.as_secs_f64()),
            metrics,
            timing: CycleTiming::new(period),
            max_cycles,
            end,
            settling_since: None,
            last_position: None,
            held_cycles: 0,
            sync_ring: [(0, None); SYNC_RING],
            samples_ring: [(0, None); SYNC_RING],
            pending: None,
            written_now: None,
            next_k: 0,
            stop: None,
            hard_stop: false,
            emergency_stop_due: false,
            emergency_stops_sent: 0,
            error_10_expected: 0,
            emergency_stop_written: false,
            last_written_cycle: None,
            recorder_dropped: 0,
            drives_refused: 0,
            // Zero, not the count now: a Ctrl-C anywhere in the setup counts (the setup refuses
            // to go on after one; this catches the last microseconds before the first SYNC).
            interrupts_seen: 0,
            interrupted_before_motion: false,
            bus_error_detail: None,
            started: None,
            ended: None,
            output_guard: None,
            injected: injected_from_env(),
            record_health: None,
            record_best_effort: false,
            run_events: None,
            events_dropped: 0,
            fault_reported: None,
        }
    }

    /// The threads the cycle waits on, for their scheduling (runtime/realtime.rs).
    pub fn chain_threads(&self) -> Vec<super::realtime::ChainThread> {
        use super::realtime::{ChainThread, ThreadRole};
        let [writer, reader] = self.link.pthreads();
        [
            ("can-rx", ThreadRole::CanReceive, self.input.rx.pthread()),
            ("gcs-writer", ThreadRole::SerialWriter, writer),
            ("gcs-reader", ThreadRole::SerialReader, reader),
        ]
        .into_iter()
        .filter_map(|(name, role, p)| {
            p.map(|pthread| ChainThread {
                name,
                role,
                pthread,
            })
        })
        .collect()
    }

    /// Starts the deadline clock: cycle 0 is due now. The recorder learns the instant (the
    /// records' µs stamps count from it).
    pub fn start(&mut self) {
        self.clock = DeadlineClock::start_now(self.clock.period(), Duration::from_micros(200));
        self.started = Some(self.clock.start());
        self.send_event(RunEvent::MotionStarted {
            at: self.clock.start(),
        });
    }

    /// Hands a heap-free event to the recorder, or counts it.
    #[inline]
    fn send_event(&mut self, event: RunEvent) {
        if let Some(tx) = &self.run_events
            && tx.try_send(event).is_err()
        {
            self.events_dropped += 1;
        }
    }

    /// Runs cycles until the run ends.
    pub fn run_to_end(&mut self) {
        if self.started.is_none() {
            self.start();
        }
        while self.run_next_cycle() == Flow::Continue {}
        self.ended = Some(Instant::now());
    }

    /// Runs the next cycle.
    #[inline]
    pub fn run_next_cycle(&mut self) -> Flow {
        let k = self.next_k;
        self.next_k += 1;
        self.run_cycle(k)
    }

    /// One control cycle, k, top to bottom.
    #[inline]
    pub fn run_cycle(&mut self, k: u64) -> Flow {
        if let Some((what, at)) = self.injected
            && at == k
        {
            match what {
                Injected::Panic => panic!("injected at cycle {k} ({INJECT_ENV})"),
                Injected::Abort => std::process::abort(),
                Injected::Stall => std::thread::sleep(INJECTED_STALL),
            }
        }
        // 1. The deadline: absolute, t_k = start + k·Ts (realtime); at once in free pace,
        //    where the lockstep mock's plant stands still until this cycle's SYNC.
        //    A wake-up more than a period late slips the grid instead of catching up
        //    (deadline.rs): `deadline` is this cycle's, on the grid after the wait.
        let wake = match self.pace {
            Pace::Realtime => self.clock.wait_for(k),
            Pace::Free => Wake::unpaced(Instant::now()),
        };
        let deadline = self.clock.deadline(k);
        self.timing.woke(&wake);
        let interrupts = interrupt::interrupts();
        if interrupts > self.interrupts_seen {
            if k == 0 {
                // Before the first SYNC: no drive but 0 was ever written.
                self.interrupted_before_motion = true;
                self.hard_stop = true;
            }
            if self.interrupts_seen > 0 || self.stop.is_some() {
                // A second Ctrl-C does not wait for an on_abort retract.
                self.hard_stop = true;
            }
            self.interrupts_seen = interrupts;
            self.fault(k, StopReason::Interrupted);
        }

        // 2. SYNC with the next counter; the nodes answer it with their TPDOs.
        let (counter, sync_at) = match self.input.sync(&mut self.pairing) {
            Ok(sent) => (sent.counter, sent.at),
            Err(e) => {
                // The transport's own words (which adapter, what failed) for the abort line;
                // formatting allocates, once, on the way out.
                if self.bus_error_detail.is_none() {
                    self.bus_error_detail = Some(e.to_string());
                }
                self.fault(k, StopReason::SyncFailed);
                let now = Instant::now();
                let counter = self.input.master.next_counter();
                self.pairing.begin_at(counter, now);
                (counter, now)
            }
        };
        self.sync_ring[(k as usize) % SYNC_RING] = (k, Some(sync_at));

        // 3. Both samples of this cycle (paired by SYNC counter, or by time for nodes that echo
        //    none), until the sample deadline.
        let mut wait = SampleWait::new(sync_at + self.sample_wait, Some(self.partner_wait));
        loop {
            match wait.next(&self.input, &mut self.pairing) {
                Gathered::Event { taken: true, .. } => {}
                Gathered::Event { event, .. } => self.sensor_event(k, event),
                Gathered::Complete | Gathered::TimedOut => break,
                Gathered::Disconnected => {
                    self.fault(k, StopReason::CanBusError);
                    break;
                }
            }
        }
        let samples_in = Instant::now();
        let samples = self.pairing.close().unwrap_or(CycleSamples {
            counter,
            encoder: None,
            force: None,
        });
        let both_in = samples.encoder.is_some() && samples.force.is_some();
        self.samples_ring[(k as usize) % SYNC_RING] = (k, both_in.then_some(samples_in));
        if both_in {
            self.timing.samples(sync_at, samples_in);
        } else {
            self.held_cycles += 1;
        }

        // 4. Safety: a missing sample is held once, another miss stops; a fault flag stops; the
        //    position must stay inside the run's window.
        // The nodes latch at the SYNC: how far behind its deadline it went out, in cycles (the
        // sample is moved back to t_k by the slope, sample_guard.rs).
        let late_cycles = match self.pace {
            Pace::Realtime => {
                sync_at.saturating_duration_since(deadline).as_secs_f64()
                    / self.clock.period().as_secs_f64()
            }
            Pace::Free => 0.0,
        };
        let (view, rule) = self.guard.take(&samples, late_cycles);
        if let Some(reason) = rule {
            self.fault(k, reason);
        }
        if view.encoder_valid {
            self.last_position = Some((k, view.position_mm));
        }
        // A stuck encoder passes every rule above: only its counts standing still under a
        // hard drive show it (stuck_encoder.rs).
        let counts = samples
            .encoder
            .filter(|_| view.encoder_valid)
            .map(|r| r.counts);
        let interval = match self.pace {
            // The lockstep mock's stage advances one period per SYNC, whatever the wall clock.
            Pace::Free => self.clock.period(),
            // On the wall clock the stage moves between the SYNCs: after a stall the catch-up
            // cycles are microseconds apart (stuck_encoder.rs).
            Pace::Realtime => match k
                .checked_sub(1)
                .map(|p| self.sync_ring[(p as usize) % SYNC_RING])
            {
                Some((p, Some(previous))) if p + 1 == k => {
                    sync_at.saturating_duration_since(previous)
                }
                _ => self.clock.period(),
            },
        };
        if let Some(reason) = self.stuck_encoder.observe(counts, interval) {
            self.fault(k, reason);
        }
        // Link events in since the last cycle (an `ERR?` code, garbage, a closed line): a
        // serial fault must zero this cycle's drive, not the next one's (stop_reason.rs).
        while let Ok(event) = self.link.events().try_recv() {
            self.link_event(k, event);
        }
        // The record: a write that failed (disk full) stops the run, this cycle.
        if !self.record_best_effort && self.record_health.as_ref().is_some_and(|h| h.failed()) {
            self.fault(k, StopReason::RecordWriteFailed);
        }

        // A law that chatters stops (the average of the drives up to the last cycle's).
        if let Some(reason) = self.chatter.check() {
            self.fault(k, reason);
        }

        // 5. Reference and law (or 0 V when stopping).
        let out = self.reference_and_law(k, &view);
        self.stuck_encoder.drove(out.u_volts);
        self.chatter.drove(out.law.then_some(out.u_volts));

        // 6. The output, at once: `SMO 1 v` is written by this thread when the line is free
        //    (write-through, gcs/run_link.rs), else by the writer thread; no answer awaited.
        let mut writer_gone = false;
        // Stamped before the hand-over: once handed over, the writer thread may write (and
        // stamp its write) before this thread runs again — a stamp taken after `drive`
        // returned came after the write in up to half the rows of a loaded machine.
        let handing_over = Instant::now();
        let queued_at = match self.link.handle().drive(k, out.smo) {
            Ok(()) => Some(handing_over),
            Err(DriveRefused::QueueFull { .. }) => {
                self.drives_refused += 1;
                None
            }
            Err(DriveRefused::WriterGone) => {
                writer_gone = true;
                None
            }
        };
        if let Some(at) = queued_at {
            self.timing.queued(sync_at, at);
        }
        if out.smo == 0
            && let Some(stop) = self.stop.as_mut()
        {
            stop.zero_cycle.get_or_insert(k);
        }
        if self.emergency_stop_due && self.zero_is_out(k) {
            // `#24` only once the zero has left: the writer serves `#24` ahead of queued
            // values and discards every drive after it.
            self.emergency_stop_due = false;
            if self.link.handle().emergency_stop().is_ok() {
                self.emergency_stops_sent += 1;
                self.error_10_expected += 1;
            }
        }

        // 7. Link events: written stamps, ERR? codes, a silent or closed line.
        while let Ok(event) = self.link.events().try_recv() {
            self.link_event(k, event);
        }
        if writer_gone {
            // The writer's own report (the line closed) says more; this is the fallback.
            self.fault(k, StopReason::WriterGone);
        }

        // 8. Record: the previous cycle's record goes (its written stamp is in by now); this
        //    one waits for its own.
        let since = |at: Instant| micros_since(self.clock.start(), at);
        let record = CycleRecord {
            cycle: k,
            t_s: self.closed_loop.reference_instants(k).0,
            sync_counter: counter.get(),
            reference_mm: out.reference_mm,
            position_mm: view.position_mm,
            force_n: view.force_n,
            error_mm: out.error_mm,
            u_volts: out.u_volts,
            smo: out.smo,
            phase: out.phase,
            encoder: view.encoder,
            force: view.force,
            sync_sent_us: since(sync_at),
            samples_in_us: both_in.then(|| since(samples_in)),
            drive_queued_us: queued_at.map(since),
            drive_written_us: self
                .written_now
                .take()
                .and_then(|(cycle, us)| (cycle == k).then_some(us)),
        };
        if self.motion.in_experiment(k) && self.settling_since.is_none() {
            self.metrics.push(MetricSample {
                t_s: record.t_s,
                error_mm: record.error_mm,
                u_volts: record.u_volts,
            });
        }
        if let Some(previous) = self.pending.replace(record) {
            match self.records.try_send(previous) {
                Ok(()) => {}
                Err(TrySendError::Full(_)) => self.recorder_dropped += 1,
                // The recorder thread is gone (it panicked): no record, no run.
                Err(TrySendError::Disconnected(_)) => {
                    self.recorder_dropped += 1;
                    if !self.record_best_effort {
                        self.fault(k, StopReason::RecordWriteFailed);
                    }
                }
            }
        }
        self.flow(k, out.smo)
    }

    /// The reference of cycle k and the law's drive value, or 0 V when the run stops or settles.
    #[inline]
    fn reference_and_law(&mut self, k: u64, view: &SampleView) -> Output {
        if self.settling_since.is_some() && self.stop.is_none() {
            // The plan is done: 0 V, written by this cycle and watched by it.
            let reference_mm = self.settle_reference_mm(k);
            return Output {
                reference_mm,
                error_mm: view.position_mm - reference_mm,
                smo: 0,
                u_volts: 0.0,
                phase: self.end.settle_phase,
                law: false,
            };
        }
        let stopping = self.stop.is_some();
        match &mut self.motion {
            CycleMotion::Track {
                experiment_cycles,
                end,
            } => {
                if stopping {
                    // The end's reference is the wave itself up to the wave's next rest.
                    let t_s = self.closed_loop.reference_instants(k).0;
                    let reference_mm = end.sample(t_s).position_mm;
                    return Output {
                        reference_mm,
                        error_mm: view.position_mm - reference_mm,
                        smo: 0,
                        u_volts: 0.0,
                        phase: TRACK_STOPPED_PHASE,
                        law: false,
                    };
                }
                let (out, phase) = if k < *experiment_cycles {
                    (self.closed_loop.step(k, view.position_mm), TRACK_PHASE)
                } else {
                    let (t_s, t_law_s) = self.closed_loop.reference_instants(k);
                    let reference = end.sample(t_s);
                    let law_reference = end.sample(t_law_s);
                    let out =
                        self.closed_loop
                            .step_with(k, view.position_mm, reference, law_reference);
                    (out, TRACK_END_PHASE)
                };
                Output {
                    reference_mm: out.reference.position_mm,
                    error_mm: out.error_mm,
                    smo: out.smo,
                    u_volts: out.u_applied_volts,
                    phase,
                    law: true,
                }
            }
            CycleMotion::OpenLoop(drive) => {
                // The drive is the plan's; the "reference" is the start, the plan's centre.
                let reference_mm = self.closed_loop.origin_mm();
                let error_mm = view.position_mm - reference_mm;
                if stopping {
                    return Output {
                        reference_mm,
                        error_mm,
                        smo: 0,
                        u_volts: 0.0,
                        phase: self.end.stopped_phase,
                        law: false,
                    };
                }
                let d = drive.drive(view.position_mm);
                let smo = smo_from_volts(d.volts, self.closed_loop.drive_bound_smo());
                Output {
                    reference_mm,
                    error_mm,
                    smo,
                    u_volts: volts_from_smo(smo),
                    phase: d.phase.index(),
                    law: false,
                }
            }
            CycleMotion::Surgery(s) => {
                let t_s = s.step.time_of(k);
                let sensors = SensorView {
                    position_mm: view.position_mm,
                    force_n: view.force_n,
                    encoder_ok: view.encoder_valid,
                    force_ok: view.force_valid,
                };
                // The procedure's step, the one the offline run takes (surgery/step.rs).
                let logged = s.step.events.len();
                let decision = s.step.step(k, sensors, s.pending_abort.take());
                // Its new events to the recorder too (`/events`), heap-free.
                if let Some(tx) = &self.run_events {
                    for &event in &s.step.events[logged..] {
                        let sent = tx.try_send(RunEvent::Sequencer {
                            at: Instant::now(),
                            cycle: k,
                            event,
                        });
                        if sent.is_err() {
                            self.events_dropped += 1;
                        }
                    }
                }
                if decision.aborted && self.stop.is_none() {
                    self.stop = Some(StopRecord {
                        reason: StopReason::ProcedureAborted,
                        cycle: k,
                        t_s,
                        zero_cycle: None,
                    });
                }
                if decision.stop_all {
                    self.emergency_stop_due = true;
                }
                if decision.retract_began {
                    // The law's integrators wound up against whatever caused the abort; the
                    // writer lets drive values through again after `#24`.
                    self.closed_loop.reset();
                    let _ = self.link.handle().resume_after_stop();
                }
                let phase = match decision.phase {
                    _ if self.hard_stop => self.end.stopped_phase,
                    Some(Phase::Step(i)) => i as u16,
                    Some(Phase::AbortHold) => s.hold_phase,
                    Some(Phase::AbortRetract) => s.hold_phase + 1,
                    None => s.hold_phase + 2,
                };
                // A fault that allows no retract keeps the drive at 0, whatever the step says.
                if decision.law_drives && !self.hard_stop {
                    let (t_error_s, t_law_s) = self.closed_loop.reference_instants(k);
                    let out = self.closed_loop.step_with(
                        k,
                        view.position_mm,
                        s.step.reference_at(t_error_s),
                        s.step.reference_at(t_law_s),
                    );
                    Output {
                        reference_mm: out.reference.position_mm,
                        error_mm: out.error_mm,
                        smo: out.smo,
                        u_volts: out.u_applied_volts,
                        phase,
                        law: true,
                    }
                } else {
                    let reference_mm = s.step.reference_at(t_s).position_mm;
                    Output {
                        reference_mm,
                        error_mm: view.position_mm - reference_mm,
                        smo: 0,
                        u_volts: 0.0,
                        phase,
                        law: false,
                    }
                }
            }
        }
    }

    /// Where the reference stands while the run settles (the end of the plan).
    fn settle_reference_mm(&self, k: u64) -> f64 {
        match &self.motion {
            CycleMotion::Track { end, .. } => {
                end.sample(self.closed_loop.reference_instants(k).0)
                    .position_mm
            }
            CycleMotion::Surgery(s) => s.step.reference_at(s.step.time_of(k)).position_mm,
            CycleMotion::OpenLoop(_) => self.closed_loop.origin_mm(),
        }
    }

    /// Whether the run goes on after cycle k, whose output was `smo`. A plan that is done (the
    /// last cycle of a `track`, a finished procedure) is followed by the settle: 0 V from the
    /// next cycle on, until that zero has been written, its delay has passed and
    /// [`SETTLE_SAMPLES`] more samples have been read — so the motor is never left driven with
    /// nothing watching, and the end position is read after the zero took effect.
    #[inline]
    fn flow(&mut self, k: u64, smo: i32) -> Flow {
        if let Some(from) = self.settling_since {
            let ran = k + 1 - from;
            let zero_written = self.last_written_cycle.is_some_and(|w| w >= from);
            let done = (ran >= self.end.settle_cycles && zero_written)
                || ran >= MAX_SETTLE_CYCLES
                || self.stop.is_some();
            return if done { Flow::Stop } else { Flow::Continue };
        }
        let last = k + 1 >= self.max_cycles;
        let over = match &self.motion {
            CycleMotion::Track { .. } => self.stop.is_some() && smo == 0,
            CycleMotion::Surgery(s) => (self.hard_stop && smo == 0) || s.step.is_over(),
            CycleMotion::OpenLoop(drive) => {
                (self.stop.is_some() && smo == 0) || drive.is_finished()
            }
        };
        if !(over || last) {
            return Flow::Continue;
        }
        if self.stop.is_none() && self.end.settle_cycles > 0 {
            self.settling_since = Some(k + 1);
            return Flow::Continue;
        }
        Flow::Stop
    }

    /// True when the zero drive of the stop has been written (or cannot be, or an abort's
    /// output_zero came at least a cycle ago).
    fn zero_is_out(&self, k: u64) -> bool {
        match self.stop.and_then(|s| s.zero_cycle) {
            Some(zero) => self.last_written_cycle.is_some_and(|w| w >= zero) || k > zero,
            None => false,
        }
    }

    /// Records a fault; the first one is the run's stop reason.
    #[inline]
    fn fault(&mut self, k: u64, reason: StopReason) {
        if !reason.allows_retract() {
            self.hard_stop = true;
        }
        let t_s = self.closed_loop.reference_instants(k).0;
        match self.stop {
            None => {
                self.stop = Some(StopRecord {
                    reason,
                    cycle: k,
                    t_s,
                    zero_cycle: None,
                });
                if let CycleMotion::Surgery(s) = &mut self.motion {
                    s.pending_abort = reason.runtime_abort();
                }
            }
            Some(first) if first.reason.kind() != reason.kind() => {
                // A new kind of fault during the on_abort retract stops the retract.
                if let CycleMotion::Surgery(s) = &mut self.motion
                    && s.pending_abort.is_none()
                {
                    s.pending_abort = reason.runtime_abort();
                }
            }
            Some(_) => return,
        }
        if self.fault_reported != Some(reason.kind()) {
            self.fault_reported = Some(reason.kind());
            self.send_event(RunEvent::Fault {
                at: Instant::now(),
                cycle: k,
                t_s,
                reason,
            });
        }
    }

    /// A sensor event that is not a sample of this cycle.
    #[inline]
    fn sensor_event(&mut self, k: u64, event: SensorEvent) {
        match event {
            SensorEvent::NodeLost {
                node, silent_ms, ..
            } => self.fault(k, StopReason::NodeLost { node, silent_ms }),
            SensorEvent::Emcy { node, code, .. } if code != 0 => {
                self.fault(k, StopReason::Emcy { node, code })
            }
            SensorEvent::BusError { detail, .. } => {
                if self.bus_error_detail.is_none() {
                    self.bus_error_detail = Some(detail);
                }
                self.fault(k, StopReason::CanBusError);
            }
            // Late samples (counted by the pairing), heartbeats, recoveries, EMCY 0 (a fault
            // cleared): nothing to do.
            _ => {}
        }
    }

    /// A run-link event.
    #[inline]
    fn link_event(&mut self, k: u64, event: LinkEvent) {
        match event {
            LinkEvent::DriveWritten {
                cycle,
                at,
                queue_depth,
                ..
            } => {
                let (ring_cycle, sync_at) = self.sync_ring[(cycle as usize) % SYNC_RING];
                if ring_cycle == cycle
                    && let Some(sync_at) = sync_at
                {
                    self.timing.written(sync_at, at, queue_depth);
                }
                if let (samples_cycle, Some(samples_in)) =
                    self.samples_ring[(cycle as usize) % SYNC_RING]
                    && samples_cycle == cycle
                {
                    self.timing.bridge_added(samples_in, at);
                }
                self.last_written_cycle = Some(cycle);
                let written_us = micros_since(self.clock.start(), at);
                match self.pending.as_mut() {
                    Some(p) if p.cycle == cycle => p.drive_written_us = Some(written_us),
                    _ if cycle == k => self.written_now = Some((cycle, written_us)),
                    _ => {}
                }
            }
            LinkEvent::EmergencyStopWritten { .. } => self.emergency_stop_written = true,
            LinkEvent::ErrorCode { code: 0, .. } => {}
            LinkEvent::ErrorCode { code, .. }
                if code == pum_protocols::gcs::error_code::STOP && self.error_10_expected > 0 =>
            {
                // Our own `#24` leaves error 10 ("stopped by command").
                self.error_10_expected -= 1;
            }
            LinkEvent::ErrorCode { code, .. } => self.fault(k, StopReason::BoxError { code }),
            LinkEvent::PollUnanswered { waited_ms, .. } => {
                self.fault(k, StopReason::BoxSilent { waited_ms })
            }
            LinkEvent::Garbage { got, .. } => self.fault(k, StopReason::SerialGarbage { got }),
            LinkEvent::WriteFailed { command, .. } => {
                self.fault(k, StopReason::SerialWriteFailed { command })
            }
            LinkEvent::Closed { detail, .. } => self.fault(k, StopReason::SerialClosed { detail }),
        }
    }

    /// After a panic out of a cycle: nothing is known of the state it left, so the run stops
    /// with no retract — a zero drive queued at once, then the shutdown's `#24` and `SMO 1 0`.
    pub(crate) fn stop_after_panic(&mut self) {
        let k = self.next_k.saturating_sub(1);
        self.hard_stop = true;
        let t_s = self.closed_loop.reference_instants(k).0;
        let stop = self.stop.get_or_insert(StopRecord {
            reason: StopReason::Panicked,
            cycle: k,
            t_s,
            zero_cycle: None,
        });
        stop.reason = StopReason::Panicked;
        let _ = self.link.handle().drive(k, 0);
        self.ended = Some(Instant::now());
    }

    /// After the loop: waits (briefly) for the last write stamps and sends the last record.
    pub(crate) fn flush_records(&mut self) {
        let until = Instant::now() + Duration::from_millis(50);
        let last = self.pending.map(|p| p.cycle);
        while let Some(cycle) = last {
            if self.last_written_cycle.is_some_and(|w| w >= cycle) {
                break;
            }
            match self.link.events().recv_deadline(until) {
                Ok(event) => self.link_event(cycle, event),
                Err(_) => break,
            }
        }
        if let Some(previous) = self.pending.take()
            && self.records.try_send(previous).is_err()
        {
            self.recorder_dropped += 1;
        }
    }

    /// The SYNC counter the next cycle will send.
    pub fn next_counter(&self) -> SyncCounter {
        self.input.master.next_counter()
    }

    /// Cycles run so far.
    pub fn cycles(&self) -> u64 {
        self.next_k
    }

    /// The stop so far.
    pub fn stop(&self) -> Option<StopRecord> {
        self.stop
    }
}

fn micros_since(start: Instant, at: Instant) -> u64 {
    u64::try_from(at.saturating_duration_since(start).as_micros()).unwrap_or(u64::MAX)
}
