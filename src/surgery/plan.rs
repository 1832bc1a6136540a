//! The plan of a procedure from a start position, and with it every check that can be made before
//! any motion: each value in range, the limits consistent with each other, and every position,
//! velocity and acceleration the reference can reach — in the worst case — inside the limits.
//!
//! Where the approach ends is unknown until contact, so positions are intervals: the approach ends
//! anywhere between its start and its travel limit, and what follows inherits that interval. A
//! step entered while the reference still moves (after an approach, or after a trigger that fires
//! mid-step) starts with that velocity ([`super::trajectory`]); the plan takes the extreme entry
//! velocities. Velocity, acceleration and position of a [`QuinticMove`] are linear in its entry
//! position, entry velocity and distance, so their extremes over a box of those lie at its corners:
//! the plan evaluates the corners. The entry acceleration is taken as 0: an approach hands over
//! at constant velocity. If its trigger fires during the ramp, the next step also absorbs the
//! ramp's acceleration (at most 1.875·V/T_r, 18.75 mm/s² by default), which the plan does not
//! bound; the measured velocity limit still watches every sample.

use serde::Serialize;

use super::error::{Problem, Scope, ValidationError, scope_context};
use super::procedure::{
    AbortAction, Condition, Limits, MAX_DROP_WINDOW_MS, MAX_STEPS, MAX_TRIGGERS_PER_STEP,
    MoveTarget, Procedure, ProcedureStep, RetractPace, RetractTarget, StepKind, Then, Trigger,
};
use super::trajectory::{ApproachRamp, QuinticMove};
use crate::reference::PointToPoint;

/// Largest global sensor-loss tolerance accepted (samples): beyond 1 s at 1 kHz the motor would
/// run blind for longer than any step of a procedure lasts.
const MAX_SENSOR_LOSS_SAMPLES: u32 = 1000;

/// A closed interval of values; `min == max` when the value is known.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Lowest value.
    pub min: f64,
    /// Highest value.
    pub max: f64,
}

impl Interval {
    /// A known value.
    pub fn exact(x: f64) -> Self {
        Self { min: x, max: x }
    }

    /// The interval between `a` and `b`, in either order.
    pub fn between(a: f64, b: f64) -> Self {
        Self {
            min: a.min(b),
            max: a.max(b),
        }
    }

    /// The smallest interval holding both.
    pub fn hull(self, other: Interval) -> Self {
        Self {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Both ends.
    pub fn ends(self) -> [f64; 2] {
        [self.min, self.max]
    }
}

/// The plan of one step.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepPlan {
    /// Step name.
    pub name: String,
    /// `approach`, `move`, `dwell`, `retract`.
    pub kind: &'static str,
    /// Where the step can start (mm).
    pub start_mm: Interval,
    /// Where it ends when it runs to its end (mm); the approach: anywhere up to its travel limit.
    pub end_mm: Interval,
    /// end − start (mm).
    pub distance_mm: Interval,
    /// Every position the reference can pass in this step (mm).
    pub reachable_mm: Interval,
    /// How long it takes (s): a range when it depends on contact or on an early trigger.
    pub duration_s: Interval,
    /// The longest it can take (the approach: its timeout) (s).
    pub worst_case_duration_s: f64,
    /// Reference velocity at the step's start (mm/s).
    pub entry_velocity_mm_s: Interval,
    /// Largest |x_d'| (mm/s).
    pub peak_velocity_mm_s: f64,
    /// Largest |x_d''| (mm/s²).
    pub peak_acceleration_mm_s2: f64,
    /// The approach's travel limit, absolute (mm).
    pub travel_limit_mm: Option<f64>,
    /// When the approach's reference reaches its travel limit, started from rest (s).
    pub reference_at_travel_limit_s: Option<f64>,
    /// The approach's timeout (s).
    pub timeout_s: Option<f64>,
    /// The travel window in force during the step (global ∩ step) (mm).
    pub travel_window_mm: Interval,
    /// Triggers that go on, complete or record (the approach's `until` first).
    pub triggers: Vec<Trigger>,
    /// Triggers that abort.
    pub aborts: Vec<Trigger>,
}

/// The plan of a procedure from a start position.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// Procedure name.
    pub procedure: String,
    /// Where the run starts (mm).
    pub start_mm: f64,
    /// The global limits.
    pub limits: Limits,
    pub steps: Vec<StepPlan>,
    /// The on_abort sequence.
    pub on_abort: Vec<AbortAction>,
    /// Sum of the steps' worst-case durations (s), to compare with `limits.total_time_s`.
    pub worst_case_duration_s: f64,
    /// Every position the reference can pass (mm).
    pub reachable_mm: Interval,
    /// Largest |x_d'| of the whole procedure (mm/s).
    pub peak_velocity_mm_s: f64,
    /// Largest |x_d''| of the whole procedure (mm/s²).
    pub peak_acceleration_mm_s2: f64,
}

/// Where the reference can be when a step starts.
#[derive(Debug, Clone)]
struct Entry {
    position_mm: Interval,
    /// Extreme entry velocities (mm/s).
    velocity_mm_s: Interval,
}

impl Procedure {
    /// Checks everything that can be checked before motion and plans the steps from `start_mm`.
    /// The loader calls it with the declared `start_mm`, the sequencer with the actual start.
    pub fn plan(&self, start_mm: f64) -> Result<Plan, ValidationError> {
        Validator { p: self }.plan(start_mm)
    }
}

impl Procedure {
    /// The longest the on_abort sequence can take (s): its holds, and a retract across the
    /// whole travel window at its velocity and the acceleration limit.
    pub fn on_abort_worst_case_s(&self) -> f64 {
        let l = &self.limits;
        self.on_abort
            .actions
            .iter()
            .map(|a| match *a {
                AbortAction::Hold { duration_s } => duration_s,
                AbortAction::Retract { velocity_mm_s, .. } => PointToPoint::shortest_duration_s(
                    l.travel_max_mm - l.travel_min_mm,
                    velocity_mm_s,
                    l.acceleration_max_mm_s2,
                ),
                _ => 0.0,
            })
            .sum()
    }

    /// Checks the procedure's travel window against the stage's travel as the box reports it
    /// (`TMN?`, `TMX?`; 0 and 18 mm on the M-663.465): the runtime calls it before any motion.
    pub fn check_stage_travel(&self, tmn_mm: f64, tmx_mm: f64) -> Result<(), ValidationError> {
        let v = Validator { p: self };
        let l = self.limits;
        for (key, value_mm) in [
            ("travel_min_mm", l.travel_min_mm),
            ("travel_max_mm", l.travel_max_mm),
        ] {
            // NaN limits from a confused box fail this comparison too.
            if !(tmn_mm <= value_mm && value_mm <= tmx_mm) {
                return Err(v.error(
                    Scope::Limits,
                    key,
                    Problem::OutsideStageTravel {
                        value_mm,
                        tmn_mm,
                        tmx_mm,
                    },
                ));
            }
        }
        Ok(())
    }
}

struct Validator<'a> {
    p: &'a Procedure,
}

impl Validator<'_> {
    fn error(&self, scope: Scope, key: &'static str, problem: Problem) -> ValidationError {
        let name = scope
            .step()
            .and_then(|i| self.p.steps.get(i))
            .map(|s| s.name.as_str());
        ValidationError {
            scope,
            key,
            context: scope_context(scope, name),
            problem: Box::new(problem),
            related: None,
        }
    }

    fn finite(&self, scope: Scope, key: &'static str, value: f64) -> Result<f64, ValidationError> {
        if value.is_finite() {
            Ok(value)
        } else {
            Err(self.error(scope, key, Problem::NotFinite { value }))
        }
    }

    fn positive(
        &self,
        scope: Scope,
        key: &'static str,
        value: f64,
    ) -> Result<f64, ValidationError> {
        self.finite(scope, key, value)?;
        if value > 0.0 {
            Ok(value)
        } else {
            Err(self.error(scope, key, Problem::NotPositive { value }))
        }
    }

    fn plan(&self, start_mm: f64) -> Result<Plan, ValidationError> {
        let p = self.p;
        if p.name.trim().is_empty() {
            return Err(self.error(Scope::Procedure, "name", Problem::Empty));
        }
        self.finite(Scope::Procedure, "start_mm", p.start_mm)?;
        self.finite(Scope::Procedure, "start_mm", start_mm)?;
        let limits = self.limits()?;
        if !(limits.travel_min_mm..=limits.travel_max_mm).contains(&start_mm) {
            return Err(self.error(
                Scope::Procedure,
                "start_mm",
                Problem::OutsideWindow {
                    what: "the start".into(),
                    lo_mm: start_mm,
                    hi_mm: start_mm,
                    min_mm: limits.travel_min_mm,
                    max_mm: limits.travel_max_mm,
                },
            ));
        }
        if p.steps.is_empty() {
            return Err(self.error(Scope::Document, "steps", Problem::NoSteps));
        }
        if p.steps.len() > MAX_STEPS {
            return Err(self.error(
                Scope::Document,
                "steps",
                Problem::TooManySteps {
                    count: p.steps.len(),
                    max: MAX_STEPS,
                },
            ));
        }
        for (i, step) in p.steps.iter().enumerate() {
            if step.name.trim().is_empty() {
                return Err(self.error(Scope::Step(i), "name", Problem::Empty));
            }
            if let Some(first) = p.steps[..i].iter().position(|s| s.name == step.name) {
                let mut e = self.error(
                    Scope::Step(i),
                    "name",
                    Problem::DuplicateStepName {
                        name: step.name.clone(),
                        first: first + 1,
                    },
                );
                e.related = Some((Scope::Step(first), "name"));
                return Err(e);
            }
            self.triggers(i, step, &limits)?;
        }

        let mut entry = Entry {
            position_mm: Interval::exact(start_mm),
            velocity_mm_s: Interval::exact(0.0),
        };
        let mut steps = Vec::with_capacity(p.steps.len());
        for (i, step) in p.steps.iter().enumerate() {
            let (plan, next) = self.step(i, step, &limits, start_mm, &entry)?;
            steps.push(plan);
            entry = next;
        }

        let worst_case_duration_s: f64 = steps.iter().map(|s| s.worst_case_duration_s).sum();
        if worst_case_duration_s > limits.total_time_s * (1.0 + 1e-12) {
            let breakdown = steps
                .iter()
                .map(|s| format!("{} {:.3} s", s.name, s.worst_case_duration_s))
                .collect::<Vec<_>>()
                .join(" + ");
            return Err(self.error(
                Scope::Limits,
                "total_time_s",
                Problem::TotalTimeExceeded {
                    limit_s: limits.total_time_s,
                    worst_s: worst_case_duration_s,
                    breakdown,
                },
            ));
        }
        self.on_abort(&limits)?;
        let reachable_mm = steps
            .iter()
            .fold(Interval::exact(start_mm), |r, s| r.hull(s.reachable_mm));
        Ok(Plan {
            procedure: p.name.clone(),
            start_mm,
            limits,
            peak_velocity_mm_s: steps
                .iter()
                .map(|s| s.peak_velocity_mm_s)
                .fold(0.0, f64::max),
            peak_acceleration_mm_s2: steps
                .iter()
                .map(|s| s.peak_acceleration_mm_s2)
                .fold(0.0, f64::max),
            steps,
            on_abort: p.on_abort.actions.clone(),
            worst_case_duration_s,
            reachable_mm,
        })
    }

    fn limits(&self) -> Result<Limits, ValidationError> {
        let l = self.p.limits;
        let s = Scope::Limits;
        self.finite(s, "travel_min_mm", l.travel_min_mm)?;
        self.finite(s, "travel_max_mm", l.travel_max_mm)?;
        if l.travel_min_mm >= l.travel_max_mm {
            let mut e = self.error(
                s,
                "travel_max_mm",
                Problem::TravelWindowInverted {
                    min_mm: l.travel_min_mm,
                    max_mm: l.travel_max_mm,
                },
            );
            e.related = Some((s, "travel_min_mm"));
            return Err(e);
        }
        self.positive(s, "force_max_n", l.force_max_n)?;
        self.positive(s, "velocity_max_mm_s", l.velocity_max_mm_s)?;
        self.positive(s, "acceleration_max_mm_s2", l.acceleration_max_mm_s2)?;
        self.positive(s, "total_time_s", l.total_time_s)?;
        if l.sensor_loss_samples > MAX_SENSOR_LOSS_SAMPLES {
            return Err(self.error(
                s,
                "sensor_loss_samples",
                Problem::OutOfRange {
                    value: f64::from(l.sensor_loss_samples),
                    requirement: format!("at most {MAX_SENSOR_LOSS_SAMPLES}"),
                },
            ));
        }
        Ok(l)
    }

    /// Per-trigger checks of step `i`.
    fn triggers(
        &self,
        i: usize,
        step: &ProcedureStep,
        limits: &Limits,
    ) -> Result<(), ValidationError> {
        if step.trigger_count() > MAX_TRIGGERS_PER_STEP {
            return Err(self.error(
                Scope::Step(i),
                "triggers",
                Problem::TooManyTriggers {
                    count: step.trigger_count(),
                    max: MAX_TRIGGERS_PER_STEP,
                },
            ));
        }
        let is_approach = matches!(step.kind, StepKind::Approach(_));
        for (n, trigger) in step.all_triggers().enumerate() {
            let scope = match (is_approach, n) {
                (true, 0) => Scope::Until(i),
                (true, n) => Scope::Trigger(i, n - 1),
                (false, n) => Scope::Trigger(i, n),
            };
            self.trigger(scope, trigger, limits)?;
            if scope == Scope::Until(i) && !matches!(trigger.then, Then::Next | Then::Complete) {
                return Err(self.error(
                    scope,
                    "then",
                    Problem::UntilMustAdvance {
                        then: trigger.then.name().to_owned(),
                    },
                ));
            }
        }
        Ok(())
    }

    fn trigger_force(
        &self,
        scope: Scope,
        key: &'static str,
        force_n: f64,
        limits: &Limits,
    ) -> Result<(), ValidationError> {
        self.positive(scope, key, force_n)?;
        if force_n >= limits.force_max_n {
            let mut e = self.error(
                scope,
                key,
                Problem::TriggerForceAtLimit {
                    force_n,
                    limit_n: limits.force_max_n,
                },
            );
            e.related = Some((Scope::Limits, "force_max_n"));
            return Err(e);
        }
        Ok(())
    }

    fn trigger(&self, scope: Scope, t: &Trigger, limits: &Limits) -> Result<(), ValidationError> {
        let at_least_one = |key: &'static str, n: u32| {
            if n == 0 {
                Err(self.error(
                    scope,
                    key,
                    Problem::OutOfRange {
                        value: 0.0,
                        requirement: "at least 1 sample".into(),
                    },
                ))
            } else {
                Ok(())
            }
        };
        match t.condition {
            Condition::ForceAbove {
                force_above_n,
                debounce_samples,
            } => {
                self.trigger_force(scope, "force_above_n", force_above_n, limits)?;
                at_least_one("debounce_samples", debounce_samples)?;
            }
            Condition::ForceBelow {
                force_below_n,
                debounce_samples,
            } => {
                self.trigger_force(scope, "force_below_n", force_below_n, limits)?;
                at_least_one("debounce_samples", debounce_samples)?;
            }
            Condition::ForceDrop {
                drop_percent,
                within_ms,
                from_at_least_n,
            } => {
                self.finite(scope, "drop_percent", drop_percent)?;
                if !(drop_percent > 0.0 && drop_percent < 100.0) {
                    return Err(self.error(
                        scope,
                        "drop_percent",
                        Problem::OutOfRange {
                            value: drop_percent,
                            requirement: "between 0 and 100 (exclusive)".into(),
                        },
                    ));
                }
                self.positive(scope, "within_ms", within_ms)?;
                if within_ms > MAX_DROP_WINDOW_MS {
                    return Err(self.error(
                        scope,
                        "within_ms",
                        Problem::OutOfRange {
                            value: within_ms,
                            requirement: format!("at most {MAX_DROP_WINDOW_MS} ms"),
                        },
                    ));
                }
                self.trigger_force(scope, "from_at_least_n", from_at_least_n, limits)?;
            }
            Condition::PositionReached { target } => match target {
                super::procedure::PositionTarget::Absolute { position_mm } => {
                    self.finite(scope, "position_mm", position_mm)?;
                }
                super::procedure::PositionTarget::Relative { distance_mm } => {
                    self.finite(scope, "distance_mm", distance_mm)?;
                }
            },
            Condition::Timeout { after_s } => {
                self.positive(scope, "after_s", after_s)?;
            }
            Condition::SensorLoss { tolerance_samples } => {
                if tolerance_samples > limits.sensor_loss_samples {
                    let mut e = self.error(
                        scope,
                        "tolerance_samples",
                        Problem::ToleranceAboveGlobal {
                            samples: tolerance_samples,
                            global: limits.sensor_loss_samples,
                        },
                    );
                    e.related = Some((Scope::Limits, "sensor_loss_samples"));
                    return Err(e);
                }
            }
        }
        match &t.reason {
            Some(r) if r.trim().is_empty() => Err(self.error(scope, "reason", Problem::Empty)),
            None if t.then == Then::Abort => {
                Err(self.error(scope, "reason", Problem::AbortWithoutReason))
            }
            _ => Ok(()),
        }
    }

    /// The travel window of step `i`, its own limits checked against the global window.
    fn window(
        &self,
        i: usize,
        step: &ProcedureStep,
        limits: &Limits,
    ) -> Result<Interval, ValidationError> {
        let scope = Scope::Step(i);
        let mut window = Interval {
            min: limits.travel_min_mm,
            max: limits.travel_max_mm,
        };
        for (key, value) in [
            ("travel_min_mm", step.travel_min_mm),
            ("travel_max_mm", step.travel_max_mm),
        ] {
            let Some(value) = value else { continue };
            self.finite(scope, key, value)?;
            if !(limits.travel_min_mm..=limits.travel_max_mm).contains(&value) {
                let mut e = self.error(
                    scope,
                    key,
                    Problem::StepLimitOutsideWindow {
                        value_mm: value,
                        min_mm: limits.travel_min_mm,
                        max_mm: limits.travel_max_mm,
                    },
                );
                e.related = Some((Scope::Limits, key));
                return Err(e);
            }
            if key == "travel_min_mm" {
                window.min = value;
            } else {
                window.max = value;
            }
        }
        if window.min >= window.max {
            let mut e = self.error(
                scope,
                "travel_max_mm",
                Problem::TravelWindowInverted {
                    min_mm: window.min,
                    max_mm: window.max,
                },
            );
            e.related = Some((scope, "travel_min_mm"));
            return Err(e);
        }
        Ok(window)
    }

    fn inside(
        &self,
        scope: Scope,
        key: &'static str,
        what: String,
        reachable: Interval,
        window: Interval,
    ) -> Result<(), ValidationError> {
        // 1 nm of slack: a move planned exactly to the limit is inside it.
        const SLACK_MM: f64 = 1e-6;
        if reachable.min < window.min - SLACK_MM || reachable.max > window.max + SLACK_MM {
            return Err(self.error(
                scope,
                key,
                Problem::OutsideWindow {
                    what,
                    lo_mm: reachable.min,
                    hi_mm: reachable.max,
                    min_mm: window.min,
                    max_mm: window.max,
                },
            ));
        }
        Ok(())
    }

    fn velocity_limit(
        &self,
        scope: Scope,
        key: &'static str,
        velocity_mm_s: f64,
        limits: &Limits,
    ) -> Result<(), ValidationError> {
        self.positive(scope, key, velocity_mm_s)?;
        if velocity_mm_s > limits.velocity_max_mm_s {
            let mut e = self.error(
                scope,
                key,
                Problem::VelocityAboveLimit {
                    velocity_mm_s,
                    limit_mm_s: limits.velocity_max_mm_s,
                },
            );
            e.related = Some((Scope::Limits, "velocity_max_mm_s"));
            return Err(e);
        }
        Ok(())
    }

    /// Plans step `i` from `entry`; returns its plan and the entry of the next step.
    fn step(
        &self,
        i: usize,
        step: &ProcedureStep,
        limits: &Limits,
        start_mm: f64,
        entry: &Entry,
    ) -> Result<(StepPlan, Entry), ValidationError> {
        let scope = Scope::Step(i);
        let window = self.window(i, step, limits)?;
        let early_next = step
            .all_triggers()
            .skip(usize::from(matches!(step.kind, StepKind::Approach(_))))
            .any(|t| t.then == Then::Next);
        let completes_early = step.all_triggers().any(|t| t.then == Then::Complete);
        let mut plan = StepPlan {
            name: step.name.clone(),
            kind: step.kind.name(),
            start_mm: entry.position_mm,
            end_mm: entry.position_mm,
            distance_mm: Interval::exact(0.0),
            reachable_mm: entry.position_mm,
            duration_s: Interval::exact(0.0),
            worst_case_duration_s: 0.0,
            entry_velocity_mm_s: entry.velocity_mm_s,
            peak_velocity_mm_s: entry
                .velocity_mm_s
                .min
                .abs()
                .max(entry.velocity_mm_s.max.abs()),
            peak_acceleration_mm_s2: 0.0,
            travel_limit_mm: None,
            reference_at_travel_limit_s: None,
            timeout_s: None,
            travel_window_mm: window,
            triggers: step
                .all_triggers()
                .filter(|t| t.then != Then::Abort)
                .cloned()
                .collect(),
            aborts: step
                .all_triggers()
                .filter(|t| t.then == Then::Abort)
                .cloned()
                .collect(),
        };
        let what = format!("step `{}`", step.name);
        let mut exit_velocity = Interval::exact(0.0);
        match &step.kind {
            StepKind::Approach(a) => {
                self.velocity_limit(scope, "velocity_mm_s", a.velocity_mm_s, limits)?;
                self.positive(scope, "ramp_s", a.ramp_s)?;
                self.positive(scope, "max_distance_mm", a.max_distance_mm)?;
                self.positive(scope, "timeout_s", a.timeout_s)?;
                let limit_mm = entry.position_mm.max + a.max_distance_mm;
                // Entered backwards, the ramp first brakes: it can dip by at most |v0|·T_r.
                let dip_mm = entry.velocity_mm_s.min.min(0.0) * a.ramp_s;
                plan.reachable_mm = Interval {
                    min: entry.position_mm.min + dip_mm,
                    max: limit_mm,
                };
                self.inside(
                    scope,
                    "max_distance_mm",
                    format!("the travel limit of {what}"),
                    plan.reachable_mm,
                    window,
                )?;
                plan.end_mm = Interval {
                    min: entry.position_mm.min,
                    max: limit_mm,
                };
                plan.distance_mm = Interval {
                    min: 0.0,
                    max: a.max_distance_mm,
                };
                plan.duration_s = Interval {
                    min: 0.0,
                    max: a.timeout_s,
                };
                // The travel limit is on the measured position, which can lag its reference: the
                // timeout is what bounds the step.
                plan.worst_case_duration_s = a.timeout_s;
                plan.timeout_s = Some(a.timeout_s);
                plan.travel_limit_mm = Some(limit_mm);
                plan.reference_at_travel_limit_s =
                    ApproachRamp::new(0.0, 0.0, a.velocity_mm_s, a.ramp_s)
                        .time_to_cover_s(a.max_distance_mm);
                plan.peak_velocity_mm_s = plan.peak_velocity_mm_s.max(a.velocity_mm_s);
                plan.peak_acceleration_mm_s2 = entry
                    .velocity_mm_s
                    .ends()
                    .iter()
                    .map(|v0| ApproachRamp::new(0.0, *v0, a.velocity_mm_s, a.ramp_s))
                    .map(|r| r.peak_acceleration_mm_s2())
                    .fold(0.0, f64::max);
                if plan.peak_acceleration_mm_s2 > limits.acceleration_max_mm_s2 * (1.0 + 1e-9) {
                    let mut e = self.error(
                        scope,
                        "ramp_s",
                        Problem::PeakAccelerationAboveLimit {
                            step: step.name.clone(),
                            peak_mm_s2: plan.peak_acceleration_mm_s2,
                            limit_mm_s2: limits.acceleration_max_mm_s2,
                        },
                    );
                    e.related = Some((Scope::Limits, "acceleration_max_mm_s2"));
                    return Err(e);
                }
                exit_velocity = entry.velocity_mm_s.hull(Interval::exact(a.velocity_mm_s));
            }
            StepKind::Move(m) => {
                let duration_s = self.positive(scope, "duration_s", m.duration_s)?;
                let (key, end) = match m.target {
                    MoveTarget::By { distance_mm } => {
                        self.finite(scope, "distance_mm", distance_mm)?;
                        ("distance_mm", Target::By(distance_mm))
                    }
                    MoveTarget::To { position_mm } => {
                        self.finite(scope, "to_mm", position_mm)?;
                        ("to_mm", Target::To(position_mm))
                    }
                };
                self.quintic(
                    scope,
                    (key, "duration_s"),
                    &what,
                    &mut plan,
                    entry,
                    limits,
                    window,
                    Timing::Fixed(duration_s),
                    end,
                )?;
                plan.duration_s = Interval::exact(duration_s);
                plan.worst_case_duration_s = duration_s;
            }
            StepKind::Dwell(d) => {
                let duration_s = self.positive(scope, "duration_s", d.duration_s)?;
                // Entered moving, a dwell brakes to rest over its duration: v0·D/2 further on.
                self.quintic(
                    scope,
                    ("duration_s", "duration_s"),
                    &what,
                    &mut plan,
                    entry,
                    limits,
                    window,
                    Timing::Fixed(duration_s),
                    Target::Brake(duration_s),
                )?;
                plan.duration_s = Interval::exact(duration_s);
                plan.worst_case_duration_s = duration_s;
            }
            StepKind::Retract(r) => {
                let end = match r.target {
                    RetractTarget::Start => Target::To(start_mm),
                    RetractTarget::By { distance_mm } => {
                        Target::By(-self.positive(scope, "distance_mm", distance_mm)?)
                    }
                };
                let end_key = match r.target {
                    RetractTarget::Start => "to",
                    RetractTarget::By { .. } => "distance_mm",
                };
                let (pace_key, timing) = match r.pace {
                    RetractPace::Velocity { velocity_mm_s } => {
                        self.velocity_limit(scope, "velocity_mm_s", velocity_mm_s, limits)?;
                        (
                            "velocity_mm_s",
                            Timing::Velocity {
                                velocity_mm_s,
                                acceleration_max_mm_s2: limits.acceleration_max_mm_s2,
                            },
                        )
                    }
                    RetractPace::Duration { duration_s } => (
                        "duration_s",
                        Timing::Fixed(self.positive(scope, "duration_s", duration_s)?),
                    ),
                };
                let (lo, hi) = self.quintic(
                    scope,
                    (end_key, pace_key),
                    &what,
                    &mut plan,
                    entry,
                    limits,
                    window,
                    timing,
                    end,
                )?;
                plan.duration_s = Interval { min: lo, max: hi };
                plan.worst_case_duration_s = hi;
            }
        }
        if early_next {
            // A trigger may hand over anywhere on the way, at any velocity the step reaches.
            exit_velocity = exit_velocity.hull(Interval {
                min: -plan.peak_velocity_mm_s,
                max: plan.peak_velocity_mm_s,
            });
            plan.end_mm = plan.end_mm.hull(plan.reachable_mm);
            plan.duration_s.min = 0.0;
        }
        if completes_early {
            // `complete` brakes at the acceleration limit: 0.75·v²/a_max further on.
            let v = plan.peak_velocity_mm_s;
            let brake_mm = 0.75 * v * v / limits.acceleration_max_mm_s2;
            let reach = Interval {
                min: plan.reachable_mm.min - brake_mm,
                max: plan.reachable_mm.max + brake_mm,
            };
            self.inside(
                scope,
                "then",
                format!("the braking after `complete` in {what}"),
                reach,
                window,
            )?;
            plan.reachable_mm = reach;
            plan.duration_s.min = 0.0;
        }
        let next = Entry {
            position_mm: plan.end_mm,
            velocity_mm_s: exit_velocity,
        };
        Ok((plan, next))
    }

    /// Plans a quintic step over the corners of its entry box; returns the (min, max) duration.
    #[allow(clippy::too_many_arguments)]
    fn quintic(
        &self,
        scope: Scope,
        (window_key, peak_key): (&'static str, &'static str),
        what: &str,
        plan: &mut StepPlan,
        entry: &Entry,
        limits: &Limits,
        window: Interval,
        timing: Timing,
        target: Target,
    ) -> Result<(f64, f64), ValidationError> {
        let mut end = None::<Interval>;
        let mut distance = None::<Interval>;
        let mut reachable = entry.position_mm;
        let (mut d_lo, mut d_hi) = (f64::INFINITY, 0.0f64);
        let (mut peak_v, mut peak_a) = (0.0f64, 0.0f64);
        let mut worst_v = (0.0, 0.0, 0.0, 0.0); // (peak, |distance|, duration, entry)
        for x0 in entry.position_mm.ends() {
            for v0 in entry.velocity_mm_s.ends() {
                let x1 = match target {
                    Target::By(d) => x0 + d,
                    Target::To(x) => x,
                    Target::Brake(duration_s) => x0 + v0 * duration_s / 2.0,
                };
                let grow = |i: Option<Interval>, x: f64| {
                    Some(i.map_or(Interval::exact(x), |i| i.hull(Interval::exact(x))))
                };
                end = grow(end, x1);
                distance = grow(distance, x1 - x0);
                let Some(d) = timing.duration_s(x1 - x0) else {
                    d_lo = d_lo.min(0.0);
                    continue;
                };
                d_lo = d_lo.min(d);
                d_hi = d_hi.max(d);
                let q = QuinticMove::new(x0, v0, 0.0, x1, d);
                let (lo, hi) = q.position_range_mm();
                reachable = reachable.hull(Interval { min: lo, max: hi });
                let v = q.peak_velocity_mm_s();
                if v > peak_v {
                    peak_v = v;
                    worst_v = (v, (x1 - x0).abs(), d, v0);
                }
                peak_a = peak_a.max(q.peak_acceleration_mm_s2());
            }
        }
        plan.end_mm = end.unwrap_or(entry.position_mm);
        plan.distance_mm = distance.unwrap_or(Interval::exact(0.0));
        plan.reachable_mm = reachable;
        plan.peak_velocity_mm_s = plan.peak_velocity_mm_s.max(peak_v);
        plan.peak_acceleration_mm_s2 = peak_a;
        if d_lo == f64::INFINITY {
            d_lo = 0.0;
        }
        self.inside(scope, window_key, what.to_owned(), reachable, window)?;
        // The rest-to-rest peak 1.875·|d|/T is linear in |d| and v0, so the corners hold it.
        if peak_v > limits.velocity_max_mm_s * (1.0 + 1e-12) {
            let (peak_mm_s, distance_mm, duration_s, entry_mm_s) = worst_v;
            let mut e = self.error(
                scope,
                peak_key,
                Problem::PeakVelocityAboveLimit {
                    step: plan.name.clone(),
                    peak_mm_s,
                    distance_mm,
                    duration_s,
                    entry_mm_s,
                    limit_mm_s: limits.velocity_max_mm_s,
                },
            );
            e.related = Some((Scope::Limits, "velocity_max_mm_s"));
            return Err(e);
        }
        if peak_a > limits.acceleration_max_mm_s2 * (1.0 + 1e-9) {
            let mut e = self.error(
                scope,
                peak_key,
                Problem::PeakAccelerationAboveLimit {
                    step: plan.name.clone(),
                    peak_mm_s2: peak_a,
                    limit_mm_s2: limits.acceleration_max_mm_s2,
                },
            );
            e.related = Some((Scope::Limits, "acceleration_max_mm_s2"));
            return Err(e);
        }
        Ok((d_lo, d_hi))
    }

    fn on_abort(&self, limits: &Limits) -> Result<(), ValidationError> {
        let actions = &self.p.on_abort.actions;
        match actions.first() {
            Some(AbortAction::OutputZero) => {}
            first => {
                return Err(self.error(
                    Scope::OnAbort(0),
                    "action",
                    Problem::OnAbortMustStartWithOutputZero {
                        action: first.map_or("(none)", |a| a.name()).to_owned(),
                    },
                ));
            }
        }
        for (j, action) in actions.iter().enumerate() {
            let scope = Scope::OnAbort(j);
            match *action {
                AbortAction::Hold { duration_s } => {
                    self.positive(scope, "duration_s", duration_s)?;
                }
                AbortAction::Retract { velocity_mm_s, .. } => {
                    if j + 1 != actions.len() {
                        return Err(self.error(scope, "action", Problem::RetractNotLast));
                    }
                    self.velocity_limit(scope, "velocity_mm_s", velocity_mm_s, limits)?;
                }
                AbortAction::OutputZero | AbortAction::StopAll => {}
            }
        }
        Ok(())
    }
}

/// How long a quintic step takes.
#[derive(Debug, Clone, Copy)]
enum Timing {
    /// A given duration (s).
    Fixed(f64),
    /// A retract at a peak velocity, stretched to the acceleration limit.
    Velocity {
        velocity_mm_s: f64,
        acceleration_max_mm_s2: f64,
    },
}

impl Timing {
    /// The duration for `distance_mm`; None: no motion, the step takes no time.
    fn duration_s(self, distance_mm: f64) -> Option<f64> {
        match self {
            Timing::Fixed(d) => Some(d),
            Timing::Velocity {
                velocity_mm_s,
                acceleration_max_mm_s2,
            } => retract_duration_s(distance_mm, velocity_mm_s, acceleration_max_mm_s2),
        }
    }
}

/// Where a quintic step goes, per corner of its entry box.
#[derive(Debug, Clone, Copy)]
enum Target {
    /// Relative (mm).
    By(f64),
    /// Absolute (mm).
    To(f64),
    /// A dwell's brake over its duration (s): to x0 + v0·D/2.
    Brake(f64),
}

/// Duration of a retract of `distance_mm` at peak velocity `velocity_mm_s`, stretched to keep the
/// acceleration limit ([`PointToPoint::shortest_duration_s`]); None for no distance.
pub fn retract_duration_s(
    distance_mm: f64,
    velocity_mm_s: f64,
    acceleration_max_mm_s2: f64,
) -> Option<f64> {
    // Below 1 nm there is nothing to retract (the encoder resolves 100 nm).
    if distance_mm.abs() < 1e-6 {
        return None;
    }
    Some(PointToPoint::shortest_duration_s(
        distance_mm,
        velocity_mm_s,
        acceleration_max_mm_s2,
    ))
}
