//! The reference pieces a procedure is made of, each starting from the state the previous one
//! left the reference in, so that x_d and x_d' are continuous at every step change.
//!
//! Why blend instead of stopping: at contact the approach moves at its constant velocity. A step
//! whose reference started from rest there would make x_d' jump by the approach velocity, and the
//! law kicks on ė = v − x_d': σ2 = k1 ė + … jumps, and (46) passes it through φ' = −ξ1 σ2 − …
//! and −ξ2 z at once, (ξ1 + ξ2)·k1·Δx_d'/(T·k1) = 1100·Δx_d'/4940 ≈ 0.22 V for a 1 mm/s jump.
//! Stopping first with a short minimum-jerk stop avoids the kick but brings the slider to rest
//! against the membrane, where the M-663's stick–slip (breakaway 1.00 V, sliding 0.70 V, control.md)
//! holds it until the law has wound up the extra 0.3 V, and then releases it with a jerk — the
//! opposite of a clean incision. So the next step starts *moving*: a [`QuinticMove`] is the
//! minimum-jerk quintic from the entry state (x0, v0, a0) to rest at its target (the general
//! solution of the six boundary conditions), which with v0 = a0 = 0 is the rest-to-rest quintic of
//! [`crate::reference::PointToPoint`]. The approach itself leaves rest with an [`ApproachRamp`]
//! (velocity along the smoothstep quintic), and a dwell entered while moving brakes smoothly to rest
//! over its duration.

use crate::control::ReferenceSample;

/// Samples per piece for locating extrema before refining (root brackets of the derivative).
const BRACKETS: usize = 256;

/// Minimum-jerk move from an entry state (x0, v0, a0) to rest at x1 over `duration_s`.
///
/// With τ = t/D, d = x1 − x0, V = v0·D, A = a0·D²: x = Σ b_i τ^i with b0 = x0, b1 = V, b2 = A/2,
/// b3 = 10d − 6V − 1.5A, b4 = −15d + 8V + 1.5A, b5 = 6d − 3V − 0.5A, which gives x(1) = x1 and
/// x'(1) = x''(1) = 0. Before τ = 0 it is at its entry position, from τ = 1 on at rest at x1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuinticMove {
    duration_s: f64,
    /// b0…b5 in τ.
    b: [f64; 6],
    v0_mm_s: f64,
    a0_mm_s2: f64,
}

impl QuinticMove {
    /// The move; `duration_s` must be positive (the caller validated it).
    pub fn new(
        start_mm: f64,
        start_velocity_mm_s: f64,
        start_acceleration_mm_s2: f64,
        end_mm: f64,
        duration_s: f64,
    ) -> Self {
        debug_assert!(duration_s > 0.0, "duration {duration_s}");
        let d = end_mm - start_mm;
        let v = start_velocity_mm_s * duration_s;
        let a = start_acceleration_mm_s2 * duration_s * duration_s;
        Self {
            duration_s,
            b: [
                start_mm,
                v,
                a / 2.0,
                10.0 * d - 6.0 * v - 1.5 * a,
                -15.0 * d + 8.0 * v + 1.5 * a,
                6.0 * d - 3.0 * v - 0.5 * a,
            ],
            v0_mm_s: start_velocity_mm_s,
            a0_mm_s2: start_acceleration_mm_s2,
        }
    }

    /// Duration (s).
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Start position (mm).
    pub fn start_mm(&self) -> f64 {
        self.b[0]
    }

    /// End position (mm).
    pub fn end_mm(&self) -> f64 {
        self.b.iter().sum()
    }

    /// x_d, x_d', x_d'' at `t_s` from the move's start.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        if t_s <= 0.0 {
            return ReferenceSample {
                position_mm: self.b[0],
                velocity_mm_s: self.v0_mm_s,
                acceleration_mm_s2: self.a0_mm_s2,
            };
        }
        if t_s >= self.duration_s {
            return ReferenceSample {
                position_mm: self.end_mm(),
                ..ReferenceSample::default()
            };
        }
        let d = self.duration_s;
        let tau = t_s / d;
        let [b0, b1, b2, b3, b4, b5] = self.b;
        ReferenceSample {
            position_mm: b0 + tau * (b1 + tau * (b2 + tau * (b3 + tau * (b4 + tau * b5)))),
            velocity_mm_s: (b1
                + tau * (2.0 * b2 + tau * (3.0 * b3 + tau * (4.0 * b4 + tau * 5.0 * b5))))
                / d,
            acceleration_mm_s2: (2.0 * b2 + tau * (6.0 * b3 + tau * (12.0 * b4 + tau * 20.0 * b5)))
                / (d * d),
        }
    }

    /// Lowest and highest position on the way (mm): the move can overshoot its target when it is
    /// entered fast towards it.
    pub fn position_range_mm(&self) -> (f64, f64) {
        let p = self.b;
        extrema(&p, &derivative(&p))
    }

    /// Largest |x_d'| on the way (mm/s).
    pub fn peak_velocity_mm_s(&self) -> f64 {
        let v = derivative(&self.b);
        let (lo, hi) = extrema(&v, &derivative(&v));
        lo.abs().max(hi.abs()) / self.duration_s
    }

    /// Largest |x_d''| on the way (mm/s²).
    pub fn peak_acceleration_mm_s2(&self) -> f64 {
        let a = derivative(&derivative(&self.b));
        let (lo, hi) = extrema(&a, &derivative(&a));
        lo.abs().max(hi.abs()) / (self.duration_s * self.duration_s)
    }
}

/// Coefficients of dp/dτ (one shorter, padded with 0).
fn derivative(p: &[f64; 6]) -> [f64; 6] {
    let mut d = [0.0; 6];
    for i in 1..6 {
        d[i - 1] = i as f64 * p[i];
    }
    d
}

fn eval(p: &[f64; 6], tau: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, c| acc * tau + c)
}

/// Min and max of polynomial `p` over τ ∈ [0, 1], given its derivative `dp`: the ends, the
/// bracket points, and every root of `dp` found by bisection between brackets of opposite sign.
fn extrema(p: &[f64; 6], dp: &[f64; 6]) -> (f64, f64) {
    let mut lo = eval(p, 0.0).min(eval(p, 1.0));
    let mut hi = eval(p, 0.0).max(eval(p, 1.0));
    let mut previous_tau = 0.0;
    let mut previous_slope = eval(dp, 0.0);
    for i in 1..=BRACKETS {
        let tau = i as f64 / BRACKETS as f64;
        let slope = eval(dp, tau);
        let x = eval(p, tau);
        lo = lo.min(x);
        hi = hi.max(x);
        if previous_slope * slope < 0.0 {
            let (mut a, mut b) = (previous_tau, tau);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if eval(dp, a) * eval(dp, m) <= 0.0 {
                    b = m;
                } else {
                    a = m;
                }
            }
            let x = eval(p, 0.5 * (a + b));
            lo = lo.min(x);
            hi = hi.max(x);
        }
        previous_tau = tau;
        previous_slope = slope;
    }
    (lo, hi)
}

/// The approach: from (x0, v0) the velocity goes to `velocity_mm_s` along the smoothstep quintic
/// s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ over `ramp_s`, then stays constant.
///
/// v = v0 + Δv·s(τ), x = x0 + v0 t + Δv·T_r·(2.5τ⁴ − 3τ⁵ + τ⁶), a = Δv/T_r·30τ²(1 − τ)²; the
/// peak acceleration is 1.875·|Δv|/T_r at τ = ½. Before t = 0 it rests at x0 with v0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApproachRamp {
    start_mm: f64,
    start_velocity_mm_s: f64,
    velocity_mm_s: f64,
    ramp_s: f64,
}

impl ApproachRamp {
    /// The ramp; `ramp_s` must be positive (validated by the caller).
    pub fn new(start_mm: f64, start_velocity_mm_s: f64, velocity_mm_s: f64, ramp_s: f64) -> Self {
        debug_assert!(ramp_s > 0.0, "ramp {ramp_s}");
        Self {
            start_mm,
            start_velocity_mm_s,
            velocity_mm_s,
            ramp_s,
        }
    }

    /// x_d, x_d', x_d'' at `t_s` from the ramp's start.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        let (x0, v0, v1, tr) = (
            self.start_mm,
            self.start_velocity_mm_s,
            self.velocity_mm_s,
            self.ramp_s,
        );
        let dv = v1 - v0;
        if t_s <= 0.0 {
            return ReferenceSample {
                position_mm: x0,
                velocity_mm_s: v0,
                acceleration_mm_s2: 0.0,
            };
        }
        if t_s >= tr {
            return ReferenceSample {
                position_mm: x0 + v0 * tr + dv * tr * 0.5 + v1 * (t_s - tr),
                velocity_mm_s: v1,
                acceleration_mm_s2: 0.0,
            };
        }
        let tau = t_s / tr;
        let tau2 = tau * tau;
        let one_minus = 1.0 - tau;
        ReferenceSample {
            position_mm: x0 + v0 * t_s + dv * tr * tau2 * tau2 * (2.5 + tau * (-3.0 + tau)),
            velocity_mm_s: v0 + dv * tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau)),
            acceleration_mm_s2: dv / tr * 30.0 * tau2 * one_minus * one_minus,
        }
    }

    /// 1.875·|Δv|/T_r (mm/s²).
    pub fn peak_acceleration_mm_s2(&self) -> f64 {
        1.875 * (self.velocity_mm_s - self.start_velocity_mm_s).abs() / self.ramp_s
    }

    /// When the reference has covered `distance_mm` (forward), if it ever does (s).
    pub fn time_to_cover_s(&self, distance_mm: f64) -> Option<f64> {
        let covered = |t: f64| self.sample(t).position_mm - self.start_mm;
        if distance_mm <= 0.0 {
            return Some(0.0);
        }
        if self.velocity_mm_s <= 0.0 {
            return None;
        }
        let end_of_ramp = covered(self.ramp_s);
        if distance_mm >= end_of_ramp {
            return Some(self.ramp_s + (distance_mm - end_of_ramp) / self.velocity_mm_s);
        }
        // Inside the ramp the position is monotonic when v0 ≥ 0; bisect.
        let (mut a, mut b) = (0.0, self.ramp_s);
        for _ in 0..80 {
            let m = 0.5 * (a + b);
            if covered(m) < distance_mm {
                a = m;
            } else {
                b = m;
            }
        }
        Some(0.5 * (a + b))
    }
}

/// The reference of the current phase: one of the pieces, started at `t0_s` (procedure time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PhaseReference {
    /// Standing at a position.
    Hold {
        /// Where (mm).
        position_mm: f64,
    },
    /// An approach ramp started at `t0_s`.
    Ramp {
        /// Start (procedure time, s).
        t0_s: f64,
        ramp: ApproachRamp,
    },
    /// A quintic started at `t0_s`.
    Quintic {
        /// Start (procedure time, s).
        t0_s: f64,
        /// The move.
        quintic: QuinticMove,
    },
}

impl PhaseReference {
    /// x_d, x_d', x_d'' at procedure time `t_s`; past a quintic's end it rests at its end.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        match self {
            PhaseReference::Hold { position_mm } => ReferenceSample {
                position_mm: *position_mm,
                ..ReferenceSample::default()
            },
            PhaseReference::Ramp { t0_s, ramp } => ramp.sample(t_s - t0_s),
            PhaseReference::Quintic { t0_s, quintic } => quintic.sample(t_s - t0_s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::PointToPoint;

    #[test]
    fn quintic_meets_its_six_boundary_conditions() {
        let q = QuinticMove::new(10.1, 1.0, 2.0, 10.45, 0.35);
        let s0 = q.sample(1e-12);
        assert!((s0.position_mm - 10.1).abs() < 1e-9);
        assert!((s0.velocity_mm_s - 1.0).abs() < 1e-6);
        assert!((s0.acceleration_mm_s2 - 2.0).abs() < 1e-6);
        let s1 = q.sample(0.35 - 1e-12);
        assert!((s1.position_mm - 10.45).abs() < 1e-9);
        assert!(s1.velocity_mm_s.abs() < 1e-6 && s1.acceleration_mm_s2.abs() < 1e-6);
        assert!((q.end_mm() - 10.45).abs() < 1e-12);
    }

    #[test]
    fn from_rest_it_is_the_point_to_point_quintic() {
        let q = QuinticMove::new(1.0, 0.0, 0.0, -2.0, 0.3);
        let p = PointToPoint::new(1.0, -2.0, 0.3).unwrap();
        for i in 0..=300 {
            let t = i as f64 * 1e-3;
            let (a, b) = (q.sample(t), p.sample(t));
            assert!((a.position_mm - b.position_mm).abs() < 1e-12, "{t}");
            assert!((a.velocity_mm_s - b.velocity_mm_s).abs() < 1e-9, "{t}");
            assert!(
                (a.acceleration_mm_s2 - b.acceleration_mm_s2).abs() < 1e-6,
                "{t}"
            );
        }
        assert!((q.peak_velocity_mm_s() - p.peak_velocity_mm_s()).abs() < 1e-9);
        assert!((q.peak_acceleration_mm_s2() - p.peak_acceleration_mm_s2()).abs() < 1e-6);
    }

    #[test]
    fn peaks_and_range_are_the_sampled_extremes() {
        // Entered fast towards a near target: overshoots and comes back.
        let q = QuinticMove::new(0.0, 5.0, 0.0, 0.2, 0.3);
        let (mut lo, mut hi, mut v, mut a) = (f64::MAX, f64::MIN, 0.0f64, 0.0f64);
        for i in 0..=300_000 {
            let s = q.sample(0.3 * i as f64 / 300_000.0);
            lo = lo.min(s.position_mm);
            hi = hi.max(s.position_mm);
            v = v.max(s.velocity_mm_s.abs());
            a = a.max(s.acceleration_mm_s2.abs());
        }
        let (rlo, rhi) = q.position_range_mm();
        assert!(hi > 0.2 + 1e-3, "the case must overshoot: {hi}");
        assert!(
            (rlo - lo).abs() < 1e-9 && (rhi - hi).abs() < 1e-9,
            "{rlo} {rhi}"
        );
        assert!((q.peak_velocity_mm_s() - v).abs() < 1e-6 * v);
        assert!((q.peak_acceleration_mm_s2() - a).abs() < 1e-6 * a);
    }

    #[test]
    fn ramp_is_continuous_and_reaches_its_velocity() {
        let r = ApproachRamp::new(9.0, 0.0, 1.0, 0.1);
        let h = 1e-6;
        for t in [0.01, 0.05, 0.099, 0.1, 0.2, 1.0] {
            let (a, b) = (r.sample(t - h), r.sample(t + h));
            let s = r.sample(t);
            assert!(((b.position_mm - a.position_mm) / (2.0 * h) - s.velocity_mm_s).abs() < 1e-6);
            assert!(
                ((b.velocity_mm_s - a.velocity_mm_s) / (2.0 * h) - s.acceleration_mm_s2).abs()
                    < 1e-3
            );
        }
        assert_eq!(r.sample(0.5).velocity_mm_s, 1.0);
        // Half the ramp's length is lost to the ramp: at 1 mm/s, 50 µm.
        assert!((r.sample(1.0).position_mm - (9.0 + 1.0 - 0.05)).abs() < 1e-12);
        assert!((r.peak_acceleration_mm_s2() - 18.75).abs() < 1e-12);
        let t = r.time_to_cover_s(1.8).unwrap();
        assert!((t - 1.85).abs() < 1e-12, "{t}");
        let t = r.time_to_cover_s(0.01).unwrap();
        assert!((r.sample(t).position_mm - 9.01).abs() < 1e-9);
    }
}
