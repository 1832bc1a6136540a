//! The rig: the stage (plant and drive timeline), the box, the stage clock, the faults and the
//! sensors under one lock — everything the serial side and the CAN side share.
//!
//! Every plant advance goes through [`DrivenStage`], so the mock and the offline simulation
//! integrate the same drive values at the same instants bit for bit. With the box's servo off
//! the stage is advanced in one call per step (one period per SYNC in a lockstep stream); with
//! it on, or while the data recorder records, cycle by cycle at the servo rate (50 µs, one RK4
//! substep of the m663 plant): the recorder takes its points at servo cycles. With the servo
//! off the cycles start at the trigger; splitting the plant's integration there is bit for bit
//! the same as not splitting it when the drive changes fall on that 50 µs grid (a lockstep
//! stream with an apply delay that is a multiple of 50 µs), and differs in the last bits of the
//! state otherwise (the RK4 substeps are placed differently).

use std::sync::atomic::AtomicBool;
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::Instant;

use pum_protocols::can::{Node, SyncCounter};
use pum_protocols::gcs::drive::{SMO_FULL_SCALE, smo_from_volts, volts_from_smo};
use pum_protocols::gcs::{Status, error_code};

use crate::clock::{LOCKSTEP_WAIT_TIMEOUT, StageClock};
use crate::config::{MockConfig, Mode};
use crate::controller::data_recorder::{CycleValues, POINTS};
use crate::controller::identity;
use crate::controller::nonvolatile::NonVolatile;
use crate::controller::parameters;
use crate::controller::servo::{SERVO_PERIOD_S, Switches};
use crate::controller::state::BoxState;
use crate::error::MockError;
use crate::fault::Fault;
use crate::fault_schedule::{Fate, FaultClocks, FaultSchedule};
use crate::plant::Plant;
use crate::rng::Rng;
use crate::sensors::{FaultEdge, Readings, SensorModel};
use crate::stage::DrivenStage;
use crate::stats::MockStats;
use crate::travel::Travel;
use crate::truth::{RecorderTruth, TruthSample};

/// What the threads share.
pub(crate) struct Shared {
    pub rig: Mutex<Rig>,
    /// Signalled whenever the box accepts a drive value (the lockstep wait).
    pub drive_arrived: Condvar,
    /// Set once by `shutdown`: every thread ends.
    pub shutdown: AtomicBool,
}

impl Shared {
    /// The rig, even if a thread panicked holding it (the counters are still worth reading).
    pub(crate) fn lock(&self) -> MutexGuard<'_, Rig> {
        self.rig
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

/// One SYNC, sampled: what the nodes send.
#[derive(Clone, Debug)]
pub(crate) struct SyncSample {
    /// The SYNC's counter, echoed.
    pub counter: Option<SyncCounter>,
    /// Both sensors.
    pub readings: Readings,
    /// Sensor faults that started or ended.
    pub fault_edges: Vec<FaultEdge>,
}

/// What the background tick found due.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct TickActions {
    /// `pty-close` fired.
    pub close_gcs: bool,
    /// `can-close` fired.
    pub close_can: bool,
}

/// The box's servo cycles: cycle n at `origin_s + n · 50 µs` (no accumulated rounding).
#[derive(Clone, Copy, Debug)]
struct CycleClock {
    origin_s: f64,
    next: u64,
}

impl CycleClock {
    fn starting_at(t_s: f64) -> Self {
        CycleClock {
            origin_s: t_s,
            next: 0,
        }
    }

    fn next_time_s(&self) -> f64 {
        self.origin_s + self.next as f64 * SERVO_PERIOD_S
    }
}

/// Stage, box, clock, faults, sensors, counters and truth.
pub(crate) struct Rig {
    pub stage: DrivenStage,
    pub ctl: BoxState,
    /// What survives `RBT`.
    pub nonvolatile: NonVolatile,
    pub clock: StageClock,
    pub travel: Travel,
    pub faults: FaultSchedule,
    pub sensors: SensorModel,
    pub stats: MockStats,
    truth: Vec<TruthSample>,
    truth_capacity: usize,
    /// The slider at each point of the data recorder's current recording.
    recorder_truth: Vec<RecorderTruth>,
    /// Randomness of injected garbage.
    pub garbage_rng: Rng,
    start_position_mm: f64,
    /// Encoder counts of the start position (stage counts = plant counts + this).
    start_counts: i64,
    /// One encoder count, mm.
    resolution_mm: f64,
    /// Stage time of the latest drive change scheduled (drive changes must be in order).
    last_drive_at_s: f64,
    /// The servo cycles, while the servo is on or the recorder records.
    cycles: Option<CycleClock>,
    /// A SYNC is being handled (it may be waiting for a drive value): the background tick
    /// must not end its stream.
    syncing: bool,
    /// Stage time of the first SYNC (the zero of `at=` faults).
    first_sync_s: Option<f64>,
    /// The firmware field of `*IDN?`: says that this box is the mock, and how it runs.
    pub firmware: String,
}

impl Rig {
    /// The rig of `cfg` at power-on.
    pub(crate) fn new(cfg: &MockConfig, start: Instant) -> Result<Rig, MockError> {
        let mut plant = Plant::new(cfg.profile.clone());
        let mut membrane = cfg.scenario.plant_membrane(cfg.start_position_mm);
        for f in &cfg.faults {
            if let Fault::MembraneTear { force_n } = *f {
                match &mut membrane {
                    Some(m) => m.tear_force_n = Some(force_n),
                    None => return Err(MockError::TearWithoutMembrane),
                }
            }
        }
        if let Some(m) = membrane {
            m.validate().map_err(MockError::Membrane)?;
        }
        plant.set_membrane(membrane);
        let resolution_mm = cfg.profile.encoder.resolution_um * 1e-3;
        let start_counts = (cfg.start_position_mm / resolution_mm).round() as i64;
        let rs_baud = match cfg.link {
            crate::config::Link::Rs232 { baud } => baud,
            crate::config::Link::Usb | crate::config::Link::UsbFramed => {
                crate::controller::interface::DEFAULT_BAUD
            }
        };
        let nonvolatile = NonVolatile::factory(identity::AXIS, rs_baud);
        let ctl = BoxState::power_on(
            start_counts,
            resolution_mm,
            cfg.start_referenced,
            &nonvolatile,
        );
        Ok(Rig {
            stage: DrivenStage::new(plant),
            ctl,
            nonvolatile,
            clock: StageClock::new(cfg.mode, cfg.period_s, start),
            travel: Travel::M663_465,
            faults: FaultSchedule::new(&cfg.faults),
            sensors: SensorModel::new(cfg.force_noise_n, cfg.seed),
            stats: MockStats::default(),
            truth: Vec::new(),
            truth_capacity: cfg.truth_capacity,
            recorder_truth: Vec::with_capacity(POINTS),
            garbage_rng: Rng::new(cfg.seed ^ 0x6a09_e667_f3bc_c908),
            firmware: identity::firmware(cfg.mode),
            start_position_mm: cfg.start_position_mm,
            start_counts,
            resolution_mm,
            last_drive_at_s: 0.0,
            cycles: None,
            syncing: false,
            first_sync_s: None,
        })
    }

    /// The slider's true position, stage coordinates, mm.
    pub(crate) fn stage_mm(&self) -> f64 {
        self.stage.plant().state().x_mm + self.start_position_mm
    }

    /// Encoder counts in stage coordinates.
    pub(crate) fn stage_counts(&self) -> i64 {
        i64::from(self.stage.plant().encoder_counts()) + self.start_counts
    }

    /// The encoder reading, stage coordinates, mm.
    pub(crate) fn encoder_mm(&self) -> f64 {
        self.stage_counts() as f64 * self.resolution_mm
    }

    /// One encoder count, mm.
    pub(crate) fn resolution_mm(&self) -> f64 {
        self.resolution_mm
    }

    /// `POS?`: the box's position counter, mm.
    pub(crate) fn box_position_mm(&self) -> f64 {
        (self.stage_counts() + self.ctl.offset_counts) as f64 * self.resolution_mm
    }

    /// The switches with the slider where it is.
    pub(crate) fn switches(&self) -> Switches {
        self.travel.switches(self.stage_mm())
    }

    /// Both fault clocks at `now`.
    pub(crate) fn fault_clocks(&self, now: Instant) -> FaultClocks {
        FaultClocks::from_seconds(
            self.first_sync_s.map(|f| self.stage.time_s() - f),
            self.clock.wall_s(now),
        )
    }

    /// Records faults that have just started.
    pub(crate) fn note_faults(&mut self, c: FaultClocks) {
        let fired = self.faults.poll(c);
        for f in &fired {
            log::info!("pum-mock: fault {f}");
        }
        self.stats.faults_fired.extend(fired);
    }

    /// Sets the error register.
    pub(crate) fn raise(&mut self, code: i32) {
        self.ctl.error = code;
        self.stats.errors_raised += 1;
        *self.stats.errors_by_code.entry(code).or_default() += 1;
    }

    /// Lets `volts` take effect at stage time `at_s` (or at the latest drive change already
    /// scheduled, if that is later: changes must stay in order).
    pub(crate) fn drive_at(&mut self, at_s: f64, volts: f64) {
        let at_s = at_s.max(self.last_drive_at_s);
        match self.stage.schedule(at_s, volts) {
            Ok(()) => self.last_drive_at_s = at_s,
            Err(e) => {
                // Only with more than 64 values in flight, which the config refuses; keep the
                // output honest rather than silently wrong.
                log::error!("pum-mock: drive value {volts} V at {at_s} s refused: {e}");
                self.raise(error_code::UNKNOWN_ERROR);
            }
        }
    }

    /// The drive takes `volts` now.
    pub(crate) fn drive_now(&mut self, volts: f64) {
        let t = self.stage.time_s();
        self.drive_at(t, volts);
    }

    /// Brings the plant to `now` if the clock follows the wall (realtime, lockstep outside a
    /// stream); a lockstep stream holds it.
    pub(crate) fn advance_to_now(&mut self, now: Instant) {
        if let Some(t) = self.clock.follow_target(now) {
            self.advance_stage_to(t);
        }
    }

    /// Integrates the plant to stage time `t_s`: in one step with the servo off and the
    /// recorder idle (so that a lockstep period is one `advance_to`, as in the offline
    /// simulation), cycle by cycle otherwise.
    pub(crate) fn advance_stage_to(&mut self, t_s: f64) {
        loop {
            if !self.ctl.servo_on && !self.ctl.recorder.is_recording() {
                self.cycles = None;
                self.stage.advance_to(t_s);
                self.travel_check();
                return;
            }
            let t = self.stage.time_s();
            let clock = *self.cycles.get_or_insert(CycleClock::starting_at(t));
            let next = clock.next_time_s();
            if next <= t {
                self.servo_cycle(t);
                if let Some(c) = &mut self.cycles {
                    c.next += 1;
                }
                continue;
            }
            if t >= t_s {
                return;
            }
            self.stage.advance_to(t_s.min(next));
            self.travel_check();
        }
    }

    /// One servo cycle at stage time `t`: the box's own loop (servo on) and the recorder. What
    /// the recorder may want is gathered only while it records.
    fn servo_cycle(&mut self, t: f64) {
        let servo = self.ctl.servo_on.then(|| self.servo_tick(t));
        if !self.ctl.recorder.is_recording() {
            return;
        }
        let p = &self.ctl.params;
        let values = match servo {
            Some(values) => CycleValues {
                kp: p.number(parameters::P_TERM),
                ki: p.number(parameters::I_TERM),
                kd: p.number(parameters::D_TERM),
                status: self.status_register().bits(),
                ..values
            },
            None => self.open_loop_values(),
        };
        if let Some(index) = self.ctl.recorder.cycle(&values) {
            self.stats.recorder_points += 1;
            if index == 0 {
                self.recorder_truth.clear();
            }
            let encoder_mm = self.encoder_mm();
            self.recorder_truth.push(RecorderTruth {
                point: index as u32 + 1,
                t_s: t,
                x_mm: self.stage_mm(),
                encoder_mm,
                box_offset_mm: self.box_position_mm() - encoder_mm,
            });
        }
    }

    /// What the box knows at a cycle with its servo off.
    fn open_loop_values(&self) -> CycleValues {
        CycleValues {
            commanded_mm: self.ctl.target_mm,
            actual_mm: self.box_position_mm(),
            commanded_velocity_mm_s: 0.0,
            commanded_acceleration_mm_s2: 0.0,
            motor_output: f64::from(smo_from_volts(self.stage.applied_volts(), SMO_FULL_SCALE)),
            ..self.parameter_values()
        }
    }

    /// The parts of [`CycleValues`] the parameters and registers give.
    fn parameter_values(&self) -> CycleValues {
        let p = &self.ctl.params;
        CycleValues {
            kp: p.number(parameters::P_TERM),
            ki: p.number(parameters::I_TERM),
            kd: p.number(parameters::D_TERM),
            status: self.status_register().bits(),
            ..CycleValues::default()
        }
    }

    /// A data recorder trigger fired (the command that fired it has just run): the recording
    /// starts at this instant (servo off) or at the next servo cycle (servo on).
    pub(crate) fn recorder_triggered(&mut self) {
        self.stats.recorder_triggers += 1;
        self.recorder_truth.clear();
        if !self.ctl.servo_on {
            self.cycles = None;
        }
    }

    /// The truth of the data recorder's current recording, one entry per point taken.
    pub(crate) fn recorder_truth(&self) -> &[RecorderTruth] {
        &self.recorder_truth
    }

    /// One tick of the box's servo at stage time `t`; returns what its loop knows then (the
    /// caller adds the parameters and the status register if it needs them).
    fn servo_tick(&mut self, t: f64) -> CycleValues {
        let measured = self.box_position_mm();
        let switches = self.switches();
        let target = self.ctl.target_mm;
        let out = self
            .ctl
            .motion
            .tick(t, measured, target, switches, &self.ctl.params);
        if out.referenced {
            // The edge is found: from here on the box counts in stage coordinates. The axis
            // counts as referenced (FRF? 1, #7 ready) once the move has come to rest.
            let delta = -(self.ctl.offset_counts as f64) * self.resolution_mm;
            self.ctl.offset_counts = 0;
            self.ctl.home_offset_mm = 0.0;
            self.ctl.motion.shift(delta);
            self.ctl.target_mm += delta;
        }
        if out.referencing_done {
            self.ctl.referenced = true;
            self.ctl.target_mm = self.box_position_mm();
        }
        let mut values = CycleValues {
            commanded_mm: out.reference.position_mm,
            actual_mm: measured,
            commanded_velocity_mm_s: out.reference.velocity_mm_s,
            commanded_acceleration_mm_s2: out.reference.acceleration_mm_s2,
            ..CycleValues::default()
        };
        if out.motion_error {
            log::warn!("pum-mock: position error beyond parameter 0x8: servo off (error 1024)");
            self.servo_off();
            self.raise(error_code::MOTION_ERROR);
            return values;
        }
        let mut volts = out.volts;
        if !self.ctl.motion.is_referencing() && self.travel.drives_into(switches, volts) {
            // On a limit switch the box stops the motion and cuts the output into it.
            if self.ctl.motion.is_moving() {
                let here = self.box_position_mm();
                self.ctl.motion.hold(here);
                self.ctl.target_mm = here;
            }
            self.stats.limit_switch_cuts += 1;
            volts = 0.0;
        }
        values.motor_output = f64::from(smo_from_volts(volts, SMO_FULL_SCALE));
        self.drive_at(t, volts);
        values
    }

    /// The `#4` register (and `SRG? 1 1`).
    pub(crate) fn status_register(&self) -> Status {
        let sw = self.switches();
        let mut s = Status::empty();
        s.set(Status::NEGATIVE_LIMIT, sw.negative_limit);
        s.set(Status::REFERENCE_SWITCH, sw.reference);
        s.set(Status::POSITIVE_LIMIT, sw.positive_limit);
        s.set(Status::ERROR, self.ctl.error != 0);
        s.set(Status::SERVO_ON, self.ctl.servo_on);
        s.set(Status::MOVING, self.ctl.motion.is_moving());
        s.set(Status::REFERENCING, self.ctl.motion.is_referencing());
        s.set(Status::ON_TARGET, self.on_target());
        s
    }

    /// `ONT?`: servo on, the trajectory over, within the settling window for the settling time.
    pub(crate) fn on_target(&self) -> bool {
        self.ctl.servo_on
            && !self.ctl.motion.is_moving()
            && self.ctl.motion.on_target(
                self.stage.time_s(),
                self.ctl.params.number(parameters::SETTLING_TIME),
            )
    }

    /// Servo off: the box's loop stops, the output goes to 0.
    pub(crate) fn servo_off(&mut self) {
        let here = self.box_position_mm();
        self.ctl.servo_on = false;
        self.ctl.motion.hold(here);
        self.ctl.open_loop_drive = false;
        self.ctl.open_loop_smo = 0;
        self.drive_now(0.0);
    }

    /// Servo on: hold where the slider is.
    pub(crate) fn servo_on(&mut self, now: Instant) {
        if self.ctl.servo_on {
            return;
        }
        self.end_stream(now);
        let here = self.box_position_mm();
        self.ctl.servo_on = true;
        self.ctl.open_loop_drive = false;
        self.ctl.open_loop_smo = 0;
        self.ctl.motion.hold(here);
        self.ctl.target_mm = here;
        self.cycles = None;
    }

    /// `RBT`: the box restarts as after power-on (servo off, unreferenced, its position
    /// counter 0 where the slider is); the slider keeps whatever motion it has physically.
    pub(crate) fn reboot(&mut self, now: Instant) {
        self.end_stream(now);
        let counts = self.stage_counts();
        self.ctl = BoxState::power_on(counts, self.resolution_mm, false, &self.nonvolatile);
        self.cycles = None;
        self.drive_now(0.0);
    }

    /// The hard stops and, with the servo off, the limit-switch cut.
    fn travel_check(&mut self) {
        if let Some(stop) = self.travel.stop_passed(self.stage_mm()) {
            let x = stop - self.start_position_mm;
            self.stage.plant_mut().set_position_mm(x);
            self.stats.hard_stop_hits += 1;
        }
        if !self.ctl.servo_on
            && self
                .travel
                .drives_into(self.switches(), self.stage.last_scheduled_volts())
        {
            self.ctl.open_loop_smo = 0;
            self.drive_now(0.0);
            self.stats.limit_switch_cuts += 1;
        }
    }

    /// An accepted `SMO` value whose last byte arrived at `arrival`: scheduled at the drive
    /// instant of the clock. Returns true if it answers a lockstep SYNC (wake the waiter).
    pub(crate) fn open_loop_output(&mut self, smo: i32, arrival: Instant) -> bool {
        let arrival_s = self.clock.follow_target(arrival).unwrap_or(0.0);
        let at = self
            .clock
            .drive_instant_s(arrival_s)
            .max(self.stage.time_s());
        self.drive_at(at, volts_from_smo(smo));
        self.ctl.open_loop_smo = smo;
        self.ctl.open_loop_drive = true;
        match self.clock.stream_mut() {
            Some(s) => {
                s.answered = true;
                true
            }
            None => false,
        }
    }

    /// The background tick: ends a paused stream, follows the wall clock, fires due
    /// `pty-close`/`can-close` faults.
    pub(crate) fn tick(&mut self, now: Instant) -> TickActions {
        if !self.syncing && self.clock.paused(now, self.ctl.open_loop_drive) {
            self.end_stream(now);
        }
        self.advance_to_now(now);
        let c = self.fault_clocks(now);
        self.note_faults(c);
        TickActions {
            close_gcs: self.faults.take_pty_close(c),
            close_can: self.faults.take_can_close(c),
        }
    }

    /// Samples both sensors for a SYNC (the clock has been dealt with) and records the truth.
    fn sample(&mut self, counter: Option<SyncCounter>, now: Instant) -> SyncSample {
        self.stats.syncs += 1;
        let t = self.stage.time_s();
        self.first_sync_s.get_or_insert(t);
        let c = self.fault_clocks(now);
        self.note_faults(c);
        let encoder_mm = self.encoder_mm();
        let state = self.stage.plant().state();
        let readings = self
            .sensors
            .read(encoder_mm, state.contact_force_n, &mut self.faults, c);
        let fault_edges = self.sensors.fault_edges(&self.faults, c);
        let truth = TruthSample {
            sync_counter: counter.map_or(0, SyncCounter::get),
            t_s: t,
            wall_s: self.clock.wall_s(now),
            x_mm: state.x_mm + self.start_position_mm,
            encoder_mm,
            force_n: state.contact_force_n,
            applied_volts: self.stage.applied_volts(),
            membrane_torn: state.torn,
        };
        self.stats.truth_samples += 1;
        if self.truth.len() < self.truth_capacity {
            self.truth.push(truth);
        } else if self.truth_capacity > 0 {
            // A full buffer; a capacity of 0 keeps no truth at all (nothing to drop).
            self.stats.truth_dropped += 1;
        }
        SyncSample {
            counter,
            readings,
            fault_edges,
        }
    }

    /// The ground truth so far.
    pub(crate) fn truth(&self) -> &[TruthSample] {
        &self.truth
    }

    /// What happens to the next frame of `node` under the faults (counted).
    pub(crate) fn frame_fate(&mut self, node: Node, now: Instant) -> Fate {
        let c = self.fault_clocks(now);
        self.note_faults(c);
        let fate = self.faults.frame_fate(node, c);
        match fate {
            Fate::Send => {}
            Fate::Drop => self.stats.frames_dropped_by_fault += 1,
            Fate::Delay(_) => self.stats.frames_delayed_by_fault += 1,
        }
        fate
    }

    /// Ends a lockstep stream (NMT start, servo on, a pause): the next SYNC begins a new one,
    /// and until then stage time follows the wall clock from where it stands.
    pub(crate) fn end_stream(&mut self, now: Instant) {
        let t = self.stage.time_s();
        self.clock.end_stream(t, now);
    }
}

/// A SYNC arrived: advance the stage as the clock says (waiting for the drive value of the
/// cycle before in a lockstep stream) and sample it.
pub(crate) fn handle_sync(shared: &Shared, counter: Option<SyncCounter>) -> SyncSample {
    let now = Instant::now();
    let mut rig = shared.lock();
    if rig.clock.mode() == Mode::Realtime {
        rig.advance_to_now(now);
    } else if rig.ctl.servo_on {
        // The box's own servo runs on the wall clock; SYNCs just sample the present.
        rig.end_stream(now);
        rig.advance_to_now(now);
    } else if rig.clock.stream().is_none() || rig.clock.paused(now, rig.ctl.open_loop_drive) {
        rig.end_stream(now);
        rig.advance_to_now(now);
        let t0 = rig.stage.time_s();
        rig.clock.begin_stream(t0, now);
        rig.stats.lockstep_streams += 1;
    } else {
        let waiting = rig.ctl.open_loop_drive && !rig.clock.stream().is_some_and(|s| s.answered);
        if waiting {
            rig.stats.lockstep_waits += 1;
            rig.syncing = true;
            let deadline = now + LOCKSTEP_WAIT_TIMEOUT;
            loop {
                let remaining = deadline.saturating_duration_since(Instant::now());
                if remaining.is_zero() {
                    rig.stats.lockstep_wait_timeouts += 1;
                    log::warn!("pum-mock: lockstep SYNC waited 250 ms for a drive value; going on");
                    break;
                }
                rig = shared
                    .drive_arrived
                    .wait_timeout(rig, remaining)
                    .unwrap_or_else(|p| p.into_inner())
                    .0;
                let answered = rig.clock.stream().is_some_and(|s| s.answered);
                if answered
                    || rig.ctl.servo_on
                    || rig.clock.stream().is_none()
                    || shared.shutdown.load(std::sync::atomic::Ordering::Relaxed)
                {
                    break;
                }
            }
            rig.syncing = false;
        }
        match rig.clock.stream().map(|s| s.n + 1) {
            Some(n) if !rig.ctl.servo_on => {
                let t = rig.clock.cycle_time_s(n).unwrap_or(rig.stage.time_s());
                if let Some(s) = rig.clock.stream_mut() {
                    s.n = n;
                }
                rig.advance_stage_to(t);
            }
            _ => {
                // The servo went on (or the stream ended) while we waited.
                rig.end_stream(Instant::now());
                rig.advance_to_now(Instant::now());
            }
        }
    }
    let done = Instant::now();
    let sample = rig.sample(counter, done);
    if let Some(s) = rig.clock.stream_mut() {
        s.answered = false;
        s.last_sync_done = done;
    }
    sample
}
