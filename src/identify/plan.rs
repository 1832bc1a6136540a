//! The open-loop experiment of `identify`, planned before any motion, and its guard.
//!
//! The paper identifies the linear part "through the input-output data excited by a
//! multi-frequencies square wave" (Sec. 4.1) and shows the open-loop friction in Fig. 5. The
//! plan, in order (each phase is a phase index of the trace):
//!
//! 1. **settle** (0.2 s at 0 V): the first samples at rest.
//! 2. **estimation** (after a rest: every segment starts from rest, a state its simulation can
//!    start from): a square wave at 40, 20, 10 and 5 Hz, `square_periods` periods each, its
//!    pulse pairs at five levels from 0.5 to 1.4 × `square_v`. The plant's fast pole (≈ 240 /s,
//!    4 ms) is excited by the short half-periods, the velocity level (T/b) by the long ones, and
//!    the levels make the slider slide at different speeds (which separates b from friction).
//! 3. **validation** (after a rest): a different multi-frequency square wave, pulses of seeded
//!    random lengths from 8 to 60 ms at seeded random levels of 0.5…1.3 × `square_v`: data the
//!    estimator never saw.
//! 4. **centre**: ±`square_v`·0.5 towards the start until within 0.2 mm of it, then rest.
//! 5. **sweeps** (Fig. 5): for each amplitude A of `sweep_amplitudes_v`, four slow ramps 0 → ±A
//!    over `sweep_ramp_s`: +, +, −, −. Each ramp is preceded by a short pulse in the direction
//!    that sets its history — opposite for the first of a pair, the same for the second — and a
//!    rest. Why both histories: the stage's hysteresis (the mock's Bouc-Wen force, 0.2 V on
//!    m663) is left by the last motion and shifts the voltage at which the slider breaks away by
//!    its full amount either way; the mean of the two approaches is the friction alone, half
//!    their difference the hysteresis. A ramp ends (0 V, then a rest) as soon as the slider has
//!    travelled `sweep_travel_mm` or reaches the soft window's edge.
//!
//! **The guard**: the square waves reverse the drive whenever the position is beyond the soft
//! window (`window_mm` around the start) in the direction the drive pushes; the sweeps stop.
//! The run's hard position window (the safety rule of `track`) lies `safety margin` beyond it.
//! The drive therefore depends on the position — the recorded drive, not the plan, is the
//! estimator's input. [`OpenLoopDrive::drive`] is allocation-free: the plan is built before the
//! motion.

use super::IdentifyError;
use crate::control::SineDrive;

/// The phases of an identification run, as trace phase indices.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// At rest, 0 V.
    Settle,
    /// The estimation square wave.
    Estimation,
    /// The validation square wave.
    Validation,
    /// Back to the start.
    Centre,
    /// The pulse that sets a sweep's history.
    PreMove,
    /// A rest between moves.
    Rest,
    /// A slow voltage ramp.
    Sweep,
    /// After the plan: 0 V.
    Done,
    /// A sine of volts (the paper's Fig. 5 runs: the dead zone), unguarded: the run's position
    /// window is what stops it.
    OpenLoop,
}

impl Phase {
    /// All phases, in trace-index order.
    pub const ALL: [Phase; 9] = [
        Phase::Settle,
        Phase::Estimation,
        Phase::Validation,
        Phase::Centre,
        Phase::PreMove,
        Phase::Rest,
        Phase::Sweep,
        Phase::Done,
        Phase::OpenLoop,
    ];

    /// The trace's phase index.
    pub fn index(self) -> u16 {
        self as u16
    }

    /// The phase of a trace index.
    pub fn from_index(index: u16) -> Option<Phase> {
        Phase::ALL.get(usize::from(index)).copied()
    }

    /// The name in trace.csv.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Settle => "settle",
            Phase::Estimation => "estimation",
            Phase::Validation => "validation",
            Phase::Centre => "centre",
            Phase::PreMove => "pre_move",
            Phase::Rest => "rest",
            Phase::Sweep => "sweep",
            Phase::Done => "done",
            Phase::OpenLoop => "open_loop",
        }
    }
}

/// What the experiment does (all volts are drive volts, all positions relative to the start).
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyPlan {
    /// Loop period (s).
    pub sample_period_s: f64,
    /// Half-width of the soft window around the start (mm): the guard keeps the slider in it.
    pub window_mm: f64,
    /// Square-wave amplitude (V).
    pub square_v: f64,
    /// Frequencies of the estimation square wave (Hz), in order.
    pub square_frequencies_hz: Vec<f64>,
    /// Periods per frequency.
    pub square_periods: u32,
    /// Length of the validation segment (s).
    pub validation_s: f64,
    /// Seed of the validation pulse lengths.
    pub validation_seed: u64,
    /// Peak voltages of the sweeps (V).
    pub sweep_amplitudes_v: Vec<f64>,
    /// Time from 0 to the peak of a sweep (s).
    pub sweep_ramp_s: f64,
    /// A sweep ends after this much travel (mm).
    pub sweep_travel_mm: f64,
}

/// Longest the centring move may take before it gives up (s).
const CENTRE_TIMEOUT_S: f64 = 2.0;
/// The centring move stops within this distance of the start (mm).
const CENTRE_TOLERANCE_MM: f64 = 0.2;
/// Length of a sweep's history pulse (s): 6 ms at `square_v` moves the m663 slider 0.1–0.2 mm,
/// two to four Bouc-Wen widths, so the hysteresis saturates in the pulse's direction.
const PRE_MOVE_S: f64 = 0.006;
/// Rest after a move, before the next (s): the slider sticks within a few ms; 0.1 s leaves the
/// encoder quiet and the heat a little time.
const REST_S: f64 = 0.1;
/// The shortest and longest validation pulse (s).
const VALIDATION_PULSE_S: (f64, f64) = (0.008, 0.060);
/// The estimation's pulse amplitudes relative to `square_v`, a pair (+ then −) at each level in
/// turn: the slider slides at different speeds, which is what separates the viscous term b x'
/// from the sliding friction F sgn x' (at a single amplitude the velocity is nearly ± one level
/// and the two are collinear: b came out 20 % high on m663).
const SQUARE_LEVELS: [f64; 5] = [1.0, 0.5, 1.4, 0.75, 1.2];
/// The validation's amplitudes relative to `square_v`, drawn uniformly in this range.
const VALIDATION_LEVELS: (f64, f64) = (0.5, 1.3);
/// The settle at the start (s).
const SETTLE_S: f64 = 0.2;
/// Periods of each square-wave frequency: 16 make 6 s of estimation, four thermal time
/// constants of the mock's motor (1.5 s), so the fit sees the heat rise from cold *and settle*,
/// which is what pins the time constant down. With 8 (3 s, the rise alone) realtime fits put it
/// anywhere from 0.8 to 13.6 s, and the wrong heat bias made the validation simulation drift:
/// in a paired realtime comparison (m663, milder, heavy-tool, interleaved on fresh mocks) 8
/// periods gave τ 1.28–13.6 s and validation fits down to 80.7 % (2 of 8 below 90 %), 16 gave
/// τ 1.24–2.00 s and 91.1 % at the least (7 of 7 at 90 % or more). A motor that heats more
/// slowly wants more (`identify --square-periods`).
pub const DEFAULT_SQUARE_PERIODS: u32 = 16;

impl IdentifyPlan {
    /// The default experiment at `rate_hz`: ±1.5 mm soft window, 3 V square wave at 40, 20, 10,
    /// 5 Hz ([`DEFAULT_SQUARE_PERIODS`] periods each), 2 s validation, sweeps to 1, 2 and 3 V
    /// in 1 s.
    ///
    /// Why 3 V: well above the breakaway of every profile of the mock (≤ 2.1 V with hysteresis)
    /// so that friction is a fraction of the drive, and below the stuck-encoder rule's 3.5 V
    /// (runtime/stuck_encoder.rs), which a sweep held still by friction must not trip.
    pub fn new(rate_hz: f64) -> Self {
        Self {
            sample_period_s: 1.0 / rate_hz,
            window_mm: 1.5,
            square_v: 3.0,
            square_frequencies_hz: vec![40.0, 20.0, 10.0, 5.0],
            square_periods: DEFAULT_SQUARE_PERIODS,
            validation_s: 2.0,
            validation_seed: 0x5eed_1de7,
            sweep_amplitudes_v: vec![1.0, 2.0, 3.0],
            sweep_ramp_s: 1.0,
            sweep_travel_mm: 0.4,
        }
    }

    /// Checks every number.
    pub fn validate(&self) -> Result<(), IdentifyError> {
        let positive = |name: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(IdentifyError::BadPlan { name, value })
            }
        };
        positive("sample_period_s", self.sample_period_s)?;
        positive("window_mm", self.window_mm)?;
        positive("square_v", self.square_v)?;
        positive("validation_s", self.validation_s)?;
        positive("sweep_ramp_s", self.sweep_ramp_s)?;
        positive("sweep_travel_mm", self.sweep_travel_mm)?;
        positive("square_periods", f64::from(self.square_periods))?;
        if self.square_v > crate::control::U_MAX_V {
            return Err(IdentifyError::BadPlan {
                name: "square_v",
                value: self.square_v,
            });
        }
        for &f in &self.square_frequencies_hz {
            positive("square_frequencies_hz", f)?;
            if f * 4.0 * self.sample_period_s > 1.0 {
                return Err(IdentifyError::BadPlan {
                    name: "square_frequencies_hz",
                    value: f,
                });
            }
        }
        if self.square_frequencies_hz.is_empty() {
            return Err(IdentifyError::BadPlan {
                name: "square_frequencies_hz",
                value: 0.0,
            });
        }
        for &a in &self.sweep_amplitudes_v {
            positive("sweep_amplitudes_v", a)?;
            if a > crate::control::U_MAX_V {
                return Err(IdentifyError::BadPlan {
                    name: "sweep_amplitudes_v",
                    value: a,
                });
            }
        }
        Ok(())
    }

    fn samples(&self, seconds: f64) -> u64 {
        (seconds / self.sample_period_s).round().max(1.0) as u64
    }

    /// The steps of the plan, in order (allocates; before the motion).
    pub fn steps(&self) -> Vec<PlanStep> {
        let mut steps = vec![PlanStep::Hold {
            phase: Phase::Settle,
            cycles: self.samples(SETTLE_S),
        }];
        let half = |f: f64| self.samples(0.5 / f);
        // Each segment starts at rest, so that its simulation starts from a known state.
        steps.push(PlanStep::Hold {
            phase: Phase::Rest,
            cycles: self.samples(REST_S),
        });
        let mut i = 0;
        for &f in &self.square_frequencies_hz {
            for _ in 0..2 * self.square_periods {
                let level = SQUARE_LEVELS[(i as usize / 2) % SQUARE_LEVELS.len()];
                steps.push(PlanStep::Pulse {
                    phase: Phase::Estimation,
                    volts: alternate(i, level * self.square_v),
                    cycles: half(f),
                });
                i += 1;
            }
        }
        steps.push(PlanStep::Hold {
            phase: Phase::Rest,
            cycles: self.samples(REST_S),
        });
        let mut rng = SplitMix64(self.validation_seed);
        let mut t = 0.0;
        let mut j = 0;
        while t < self.validation_s {
            let (lo, hi) = VALIDATION_PULSE_S;
            let length = lo + (hi - lo) * rng.unit();
            let (lo_v, hi_v) = VALIDATION_LEVELS;
            let level = lo_v + (hi_v - lo_v) * rng.unit();
            steps.push(PlanStep::Pulse {
                phase: Phase::Validation,
                volts: alternate(j, level * self.square_v),
                cycles: self.samples(length),
            });
            t += length;
            j += 1;
        }
        steps.push(PlanStep::Centre {
            volts: 0.5 * self.square_v,
            max_cycles: self.samples(CENTRE_TIMEOUT_S),
        });
        steps.push(PlanStep::Hold {
            phase: Phase::Rest,
            cycles: self.samples(REST_S),
        });
        for &amplitude in &self.sweep_amplitudes_v {
            for (direction, history) in [(1.0, -1.0), (1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                steps.push(PlanStep::Pulse {
                    phase: Phase::PreMove,
                    volts: history * self.square_v,
                    cycles: self.samples(PRE_MOVE_S),
                });
                steps.push(PlanStep::Hold {
                    phase: Phase::Rest,
                    cycles: self.samples(REST_S),
                });
                steps.push(PlanStep::Ramp {
                    peak_v: direction * amplitude,
                    cycles: self.samples(self.sweep_ramp_s),
                    travel_mm: self.sweep_travel_mm,
                });
                steps.push(PlanStep::Hold {
                    phase: Phase::Rest,
                    cycles: self.samples(REST_S),
                });
            }
        }
        steps
    }

    /// The longest the plan can take, in cycles (every step to its full length).
    pub fn max_cycles(&self) -> u64 {
        self.steps().iter().map(PlanStep::max_cycles).sum()
    }
}

fn alternate(i: u32, volts: f64) -> f64 {
    if i.is_multiple_of(2) { volts } else { -volts }
}

/// One step of the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlanStep {
    /// 0 V for `cycles`.
    Hold {
        /// Its phase.
        phase: Phase,
        /// Length.
        cycles: u64,
    },
    /// A constant drive for `cycles` (reversed by the guard outside the soft window).
    Pulse {
        /// Its phase.
        phase: Phase,
        /// The drive (V).
        volts: f64,
        /// Length.
        cycles: u64,
    },
    /// u = A sin 2πft from the step's start, for `cycles`; never guarded.
    Sine {
        /// The waveform.
        drive: SineDrive,
        /// The loop period (s).
        period_s: f64,
        /// Length.
        cycles: u64,
    },
    /// Towards the start at `volts` until within the tolerance, then done.
    Centre {
        /// Drive magnitude (V).
        volts: f64,
        /// Gives up after this many cycles.
        max_cycles: u64,
    },
    /// A ramp from 0 to `peak_v` over `cycles`, ending early after `travel_mm` of travel.
    Ramp {
        /// The peak (V), signed.
        peak_v: f64,
        /// Length of the ramp.
        cycles: u64,
        /// Travel that ends it (mm).
        travel_mm: f64,
    },
}

impl PlanStep {
    fn max_cycles(&self) -> u64 {
        match *self {
            PlanStep::Hold { cycles, .. }
            | PlanStep::Pulse { cycles, .. }
            | PlanStep::Ramp { cycles, .. }
            | PlanStep::Sine { cycles, .. } => cycles,
            PlanStep::Centre { max_cycles, .. } => max_cycles,
        }
    }

    fn phase(&self) -> Phase {
        match *self {
            PlanStep::Hold { phase, .. } | PlanStep::Pulse { phase, .. } => phase,
            PlanStep::Centre { .. } => Phase::Centre,
            PlanStep::Ramp { .. } => Phase::Sweep,
            PlanStep::Sine { .. } => Phase::OpenLoop,
        }
    }
}

/// One cycle's open-loop drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// The drive (V).
    pub volts: f64,
    /// The phase it belongs to.
    pub phase: Phase,
    /// True when the guard changed the planned drive this cycle.
    pub guarded: bool,
}

/// The plan executed cycle by cycle, with the guard. Built before the motion; `drive` does not
/// allocate.
#[derive(Debug, Clone)]
pub struct OpenLoopDrive {
    steps: Vec<PlanStep>,
    centre_mm: f64,
    window_mm: f64,
    step: usize,
    /// Cycles spent in the current step.
    in_step: u64,
    /// The sign the guard imposes on the current pulse (±1, 1 = as planned).
    flip: f64,
    /// Where the current ramp started (mm), once it started.
    ramp_start_mm: Option<f64>,
    /// The current ramp was stopped by its travel or the window.
    ramp_stopped: bool,
    guard_reversals: u64,
    guard_stops: u64,
}

impl OpenLoopDrive {
    /// The plan around `centre_mm` (where the run starts, absolute).
    pub fn new(plan: &IdentifyPlan, centre_mm: f64) -> Result<Self, IdentifyError> {
        plan.validate()?;
        if !centre_mm.is_finite() {
            return Err(IdentifyError::BadPlan {
                name: "centre_mm",
                value: centre_mm,
            });
        }
        Ok(Self {
            steps: plan.steps(),
            centre_mm,
            window_mm: plan.window_mm,
            step: 0,
            in_step: 0,
            flip: 1.0,
            ramp_start_mm: None,
            ramp_stopped: false,
            guard_reversals: 0,
            guard_stops: 0,
        })
    }

    /// A sine of volts for `cycles` at `period_s`, then 0 V, around `centre_mm`: no soft window,
    /// the run's position window is what stops a drive that goes too far.
    pub fn sine(
        drive: SineDrive,
        period_s: f64,
        cycles: u64,
        centre_mm: f64,
    ) -> Result<Self, IdentifyError> {
        for (name, value, ok) in [
            ("amplitude_v", drive.amplitude_v, drive.is_valid()),
            ("frequency_hz", drive.frequency_hz, drive.is_valid()),
            ("period_s", period_s, period_s.is_finite() && period_s > 0.0),
            ("centre_mm", centre_mm, centre_mm.is_finite()),
        ] {
            if !ok {
                return Err(IdentifyError::BadPlan { name, value });
            }
        }
        Ok(Self {
            steps: vec![PlanStep::Sine {
                drive,
                period_s,
                cycles,
            }],
            centre_mm,
            window_mm: f64::INFINITY,
            step: 0,
            in_step: 0,
            flip: 1.0,
            ramp_start_mm: None,
            ramp_stopped: false,
            guard_reversals: 0,
            guard_stops: 0,
        })
    }

    /// True once every step has run.
    pub fn is_finished(&self) -> bool {
        self.step >= self.steps.len()
    }

    /// How often the guard reversed a pulse and stopped a ramp.
    pub fn guard_counts(&self) -> (u64, u64) {
        (self.guard_reversals, self.guard_stops)
    }

    fn advance(&mut self) {
        self.step += 1;
        self.in_step = 0;
        self.flip = 1.0;
        self.ramp_start_mm = None;
        self.ramp_stopped = false;
    }

    /// The drive of the next cycle, given the position just sampled (absolute mm).
    pub fn drive(&mut self, position_mm: f64) -> Drive {
        loop {
            let Some(&step) = self.steps.get(self.step) else {
                return Drive {
                    volts: 0.0,
                    phase: Phase::Done,
                    guarded: false,
                };
            };
            if self.in_step >= step.max_cycles() {
                self.advance();
                continue;
            }
            let offset = position_mm - self.centre_mm;
            let drive = match step {
                PlanStep::Hold { phase, .. } => Drive {
                    volts: 0.0,
                    phase,
                    guarded: false,
                },
                PlanStep::Pulse { phase, volts, .. } => {
                    let planned = volts * self.flip;
                    let mut guarded = false;
                    if offset * planned > 0.0 && offset.abs() > self.window_mm {
                        self.flip = -self.flip;
                        self.guard_reversals += 1;
                        guarded = true;
                    }
                    Drive {
                        volts: volts * self.flip,
                        phase,
                        guarded,
                    }
                }
                PlanStep::Sine {
                    drive, period_s, ..
                } => Drive {
                    volts: drive.volts_at(self.in_step as f64 * period_s),
                    phase: Phase::OpenLoop,
                    guarded: false,
                },
                PlanStep::Centre { volts, .. } => {
                    if offset.abs() <= CENTRE_TOLERANCE_MM {
                        self.advance();
                        continue;
                    }
                    Drive {
                        volts: -offset.signum() * volts,
                        phase: Phase::Centre,
                        guarded: false,
                    }
                }
                PlanStep::Ramp {
                    peak_v,
                    cycles,
                    travel_mm,
                } => {
                    let start = *self.ramp_start_mm.get_or_insert(position_mm);
                    let travelled = (position_mm - start).abs() >= travel_mm;
                    let outside = offset * peak_v > 0.0 && offset.abs() > self.window_mm;
                    if !self.ramp_stopped && (travelled || outside) {
                        self.ramp_stopped = true;
                        self.guard_stops += u64::from(outside && !travelled);
                    }
                    if self.ramp_stopped {
                        self.advance();
                        continue;
                    }
                    Drive {
                        volts: peak_v * (self.in_step + 1) as f64 / cycles as f64,
                        phase: Phase::Sweep,
                        guarded: false,
                    }
                }
            };
            debug_assert_eq!(drive.phase, step.phase());
            self.in_step += 1;
            return drive;
        }
    }
}

/// SplitMix64: the validation pulse lengths, reproducible from the seed.
struct SplitMix64(u64);

impl SplitMix64 {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plan_has_every_phase_and_a_bounded_length() {
        let plan = IdentifyPlan::new(1000.0);
        let steps = plan.steps();
        for phase in [
            Phase::Settle,
            Phase::Estimation,
            Phase::Validation,
            Phase::Centre,
            Phase::PreMove,
            Phase::Rest,
            Phase::Sweep,
        ] {
            assert!(steps.iter().any(|s| s.phase() == phase), "{phase:?}");
        }
        let seconds = plan.max_cycles() as f64 * 1e-3;
        assert!((20.0..30.0).contains(&seconds), "{seconds} s");
        assert_eq!(
            steps
                .iter()
                .filter(|s| matches!(s, PlanStep::Ramp { .. }))
                .count(),
            12
        );
        for (i, p) in Phase::ALL.iter().enumerate() {
            assert_eq!(Phase::from_index(i as u16), Some(*p));
        }
    }

    #[test]
    fn a_sine_drive_is_one_unguarded_step_then_zero() {
        let sine = SineDrive::new(3.0, 5.0);
        let mut d = OpenLoopDrive::sine(sine, 1e-3, 200, 9.0).unwrap();
        for k in 0..200u64 {
            // Far outside any window: a sine step is never reversed.
            let out = d.drive(9.0 + 4.0 * (k as f64 / 200.0));
            assert_eq!(out.volts, sine.volts_at(k as f64 * 1e-3), "cycle {k}");
            assert_eq!(out.phase, Phase::OpenLoop);
            assert!(!out.guarded);
        }
        // The step's cycles are spent: the next drive is the plan's end, 0 V.
        let end = d.drive(9.0);
        assert_eq!((end.volts, end.phase), (0.0, Phase::Done));
        assert!(d.is_finished());
        assert_eq!(d.guard_counts(), (0, 0));
        assert!(OpenLoopDrive::sine(SineDrive::new(0.0, 5.0), 1e-3, 10, 9.0).is_err());
        assert!(OpenLoopDrive::sine(sine, f64::NAN, 10, 9.0).is_err());
        assert!(OpenLoopDrive::sine(sine, 1e-3, 10, f64::INFINITY).is_err());
    }

    #[test]
    fn the_guard_reverses_a_pulse_beyond_the_window_and_stops_a_ramp() {
        let plan = IdentifyPlan::new(1000.0);
        let mut drive = OpenLoopDrive::new(&plan, 9.0).unwrap();
        // Through the settle.
        for _ in 0..200 {
            assert_eq!(drive.drive(9.0).volts, 0.0);
        }
        let mut first = drive.drive(9.0);
        while first.phase == Phase::Rest {
            first = drive.drive(9.0);
        }
        assert_eq!((first.phase, first.volts), (Phase::Estimation, 3.0));
        // Beyond the window on the side the pulse pushes to: reversed, and it stays reversed.
        let out = drive.drive(9.0 + 1.6);
        assert!(out.guarded && out.volts == -3.0, "{out:?}");
        assert_eq!(drive.drive(9.0 + 1.4).volts, -3.0);
        assert_eq!(drive.guard_counts(), (1, 0));
        // Skip to the first sweep ramp.
        let mut d = drive.drive(9.0);
        let mut guard = 0;
        while d.phase != Phase::Sweep {
            d = drive.drive(9.0);
            guard += 1;
            assert!(guard < 100_000);
        }
        assert!(d.volts > 0.0 && d.volts < 0.01, "{d:?}");
        // The ramp ends after its travel: the next drive is the rest.
        let after = drive.drive(9.0 + 0.41);
        assert_eq!((after.phase, after.volts), (Phase::Rest, 0.0));
        assert!(!drive.is_finished());
    }

    #[test]
    fn bad_plans_are_refused() {
        let mut plan = IdentifyPlan::new(1000.0);
        plan.square_v = 12.0;
        assert!(OpenLoopDrive::new(&plan, 0.0).is_err());
        let mut plan = IdentifyPlan::new(1000.0);
        plan.square_frequencies_hz = vec![400.0];
        assert!(plan.validate().is_err());
        let plan = IdentifyPlan::new(1000.0);
        assert!(OpenLoopDrive::new(&plan, f64::NAN).is_err());
    }
}
