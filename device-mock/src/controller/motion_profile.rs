//! The box's trajectory generator: trapezoidal point-to-point moves from `VEL`/`ACC`/`DEC`
//! (`MOV`, `MVR`, `HLT`), and constant-velocity jogs (the search phases of a reference move).
//!
//! It is re-planned on the fly every servo tick from where the reference is now (position and
//! velocity), so a new target, a new velocity or a halt mid-move just bends the trajectory:
//! - the velocity allowed at a distance d before the target is min(VEL, √(2·DEC·d)), the braking
//!   curve that stops exactly on the target;
//! - below it the velocity rises at ACC; moving away from the target it falls at DEC first;
//! - when a step would reach or pass the target the reference snaps onto it and stops.

/// Where the reference is and how it moves, box coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Kinematics {
    /// Reference position, mm.
    pub position_mm: f64,
    /// Reference velocity, mm/s.
    pub velocity_mm_s: f64,
    /// Reference acceleration over the last step, mm/s².
    pub acceleration_mm_s2: f64,
}

/// Velocity and acceleration limits of a move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MotionLimits {
    /// `VEL`, mm/s.
    pub velocity_mm_s: f64,
    /// `ACC`, mm/s².
    pub acceleration_mm_s2: f64,
    /// `DEC`, mm/s².
    pub deceleration_mm_s2: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Goal {
    /// At rest.
    Idle,
    /// Towards a target, stopping on it.
    Point { target_mm: f64 },
    /// At a constant velocity (0: come to a stop and stay there).
    Jog { velocity_mm_s: f64 },
}

/// The trajectory generator.
#[derive(Clone, Debug)]
pub(crate) struct MotionProfile {
    p_mm: f64,
    v_mm_s: f64,
    goal: Goal,
}

impl MotionProfile {
    /// At rest at `position_mm`.
    pub(crate) fn at_rest(position_mm: f64) -> Self {
        MotionProfile {
            p_mm: position_mm,
            v_mm_s: 0.0,
            goal: Goal::Idle,
        }
    }

    /// True while the reference moves or has a target it has not reached.
    pub(crate) fn is_moving(&self) -> bool {
        self.goal != Goal::Idle || self.v_mm_s != 0.0
    }

    /// The reference now.
    #[cfg(test)]
    pub(crate) fn position_mm(&self) -> f64 {
        self.p_mm
    }

    /// The reference velocity now.
    #[cfg(test)]
    pub(crate) fn velocity_mm_s(&self) -> f64 {
        self.v_mm_s
    }

    /// Move to `target_mm`, starting from the present reference and velocity.
    pub(crate) fn move_to(&mut self, target_mm: f64) {
        self.goal = Goal::Point { target_mm };
    }

    /// Move at a constant velocity until told otherwise (0: stop at DEC and stay).
    pub(crate) fn jog(&mut self, velocity_mm_s: f64) {
        self.goal = Goal::Jog { velocity_mm_s };
    }

    /// `HLT`: brake at DEC from the present velocity; returns where the reference will stop.
    pub(crate) fn halt(&mut self, deceleration_mm_s2: f64) -> f64 {
        let v = self.v_mm_s;
        let stop = self.p_mm + v * v.abs() / (2.0 * deceleration_mm_s2);
        if v == 0.0 {
            self.goal = Goal::Idle;
        } else {
            self.goal = Goal::Point { target_mm: stop };
        }
        stop
    }

    /// `STP`, `#24`, servo on: the reference stops dead at `position_mm` (the measured position,
    /// so that the servo does not jump).
    pub(crate) fn stop_at(&mut self, position_mm: f64) {
        self.p_mm = position_mm;
        self.v_mm_s = 0.0;
        self.goal = Goal::Idle;
    }

    /// Shifts the reference by `delta_mm` (the box's coordinates changed under it: a reference
    /// found, `POS` with `RON 0`).
    pub(crate) fn shift(&mut self, delta_mm: f64) {
        self.p_mm += delta_mm;
        if let Goal::Point { target_mm } = &mut self.goal {
            *target_mm += delta_mm;
        }
    }

    /// Advances the reference by `dt_s`.
    pub(crate) fn step(&mut self, dt_s: f64, lim: MotionLimits) -> Kinematics {
        let v0 = self.v_mm_s;
        match self.goal {
            Goal::Idle => {
                self.v_mm_s = 0.0;
            }
            Goal::Jog { velocity_mm_s } => {
                let rate = if velocity_mm_s.abs() > v0.abs() && velocity_mm_s * v0 >= 0.0 {
                    lim.acceleration_mm_s2
                } else {
                    lim.deceleration_mm_s2
                };
                let dv = (velocity_mm_s - v0).clamp(-rate * dt_s, rate * dt_s);
                self.v_mm_s = v0 + dv;
                self.p_mm += 0.5 * (v0 + self.v_mm_s) * dt_s;
                if velocity_mm_s == 0.0 && self.v_mm_s == 0.0 {
                    self.goal = Goal::Idle;
                }
            }
            Goal::Point { target_mm } => {
                let d = target_mm - self.p_mm;
                if d == 0.0 && v0 == 0.0 {
                    self.goal = Goal::Idle;
                } else {
                    let dir = if d != 0.0 { d.signum() } else { -v0.signum() };
                    let allowed = lim
                        .velocity_mm_s
                        .min((2.0 * lim.deceleration_mm_s2 * d.abs()).sqrt());
                    let v = if v0 * dir < 0.0 {
                        // Moving away from the target: brake first.
                        v0 + dir * lim.deceleration_mm_s2 * dt_s
                    } else if v0.abs() < allowed {
                        dir * (v0.abs() + lim.acceleration_mm_s2 * dt_s).min(allowed)
                    } else {
                        // On or above the braking curve: follow it down.
                        dir * allowed
                    };
                    let p = self.p_mm + 0.5 * (v0 + v) * dt_s;
                    if (target_mm - p) * dir <= 0.0 {
                        self.p_mm = target_mm;
                        self.v_mm_s = 0.0;
                        self.goal = Goal::Idle;
                    } else {
                        self.p_mm = p;
                        self.v_mm_s = v;
                    }
                }
            }
        }
        Kinematics {
            position_mm: self.p_mm,
            velocity_mm_s: self.v_mm_s,
            acceleration_mm_s2: (self.v_mm_s - v0) / dt_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIM: MotionLimits = MotionLimits {
        velocity_mm_s: 10.0,
        acceleration_mm_s2: 200.0,
        deceleration_mm_s2: 100.0,
    };
    const DT: f64 = 1e-4;

    fn run(p: &mut MotionProfile, max_steps: usize) -> (usize, f64) {
        let mut peak_v: f64 = 0.0;
        for i in 0..max_steps {
            let k = p.step(DT, LIM);
            peak_v = peak_v.max(k.velocity_mm_s.abs());
            assert!(k.acceleration_mm_s2.abs() <= 200.0 * 1.001 || i == 0 || !p.is_moving());
            if !p.is_moving() {
                return (i + 1, peak_v);
            }
        }
        panic!("the move did not finish");
    }

    #[test]
    fn a_trapezoid_takes_the_time_its_limits_say() {
        let mut p = MotionProfile::at_rest(0.0);
        p.move_to(5.0);
        let (steps, peak) = run(&mut p, 1_000_000);
        // 0.05 s up at 200, 0.1 s down at 100, cruise (5 − 0.25 − 0.5) / 10 = 0.425 s.
        let t = steps as f64 * DT;
        assert!((t - 0.575).abs() < 0.002, "{t}");
        assert!((peak - 10.0).abs() < 1e-9);
        assert_eq!(p.position_mm(), 5.0);
    }

    #[test]
    fn a_new_target_behind_reverses_smoothly_and_halt_stops_at_dec() {
        let mut p = MotionProfile::at_rest(0.0);
        p.move_to(5.0);
        for _ in 0..2000 {
            p.step(DT, LIM);
        }
        assert!((p.velocity_mm_s() - 10.0).abs() < 1e-9);
        p.move_to(-1.0);
        let (_, _) = run(&mut p, 1_000_000);
        assert_eq!(p.position_mm(), -1.0);

        let mut p = MotionProfile::at_rest(0.0);
        p.move_to(5.0);
        for _ in 0..2000 {
            p.step(DT, LIM);
        }
        let from = p.position_mm();
        let stop = p.halt(100.0);
        assert!((stop - from - 0.5).abs() < 1e-9, "v²/2d = 0.5 mm");
        run(&mut p, 1_000_000);
        assert_eq!(p.position_mm(), stop);
    }

    #[test]
    fn a_jog_ramps_to_its_velocity_and_a_zero_jog_stops() {
        let mut p = MotionProfile::at_rest(1.0);
        p.jog(-2.0);
        for _ in 0..1000 {
            p.step(DT, LIM);
        }
        assert_eq!(p.velocity_mm_s(), -2.0);
        p.jog(0.0);
        run(&mut p, 1_000_000);
        assert!(p.position_mm() < 1.0);
        p.shift(0.5);
        assert!(!p.is_moving());
    }
}
