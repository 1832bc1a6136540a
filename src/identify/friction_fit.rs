//! The breakaway level per direction from the slow voltage sweeps (the paper's Fig. 5).
//!
//! A sweep ramps the drive slowly from 0 while the slider is stuck; it breaks away when the net
//! force exceeds the static friction: T u − k (x − x₀) − k_h w = ±T F_s±. Per sweep:
//!
//! - the breakaway instant: the last sample at which the encoder still reads the sweep's first
//!   count, plus half a sample (the slider leaves within the next interval);
//! - the drive then acting: the ramp's value applied at that instant, the input delay taken
//!   into account (u_j acts over [t_j + d·Ts, t_{j+1} + d·Ts));
//! - `raw_v`: that drive, signed in the sweep's direction — what Fig. 5 plots;
//! - `corrected_v`: the same less the spring, the hysteresis force and the heat of the linear
//!   fit at the breakaway (w and θ from the measured path): the static friction alone,
//!   F_s = ±[(1 − loss·θ) u − (k x + k_h w)/T − bias·θ].
//!
//! Each direction is swept after a motion each way (plan.rs): the breakaway of a direction is
//! the mean of its corrected values, and the half-difference of the raw values of the two
//! histories is a second, direct measure of the hysteresis force.

use super::linear_fit::LinearFit;
use super::{IdentifyError, Phase, Recording, heat, hysteresis};

/// Counts the encoder must move (in the sweep's direction) for the slider to count as moving:
/// 3 counts = 0.3 µm, above any count flicker.
const MOTION_COUNTS: f64 = 3.0;

/// One sweep.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct Sweep {
    /// +1 (towards +x) or −1.
    pub direction: f64,
    /// The direction of the motion before it (+1, −1).
    pub history: f64,
    /// The largest drive the sweep reached (V, signed): its peak, or where it stopped.
    pub peak_v: f64,
    /// The drive at breakaway, signed in the sweep's direction (V); None: it never moved.
    pub raw_v: Option<f64>,
    /// The same less spring and hysteresis (V).
    pub corrected_v: Option<f64>,
    /// First and last sample of the sweep.
    pub samples: (usize, usize),
    /// The breakaway sample, if any.
    pub breakaway_sample: Option<usize>,
}

/// What the sweeps give.
#[derive(Debug, Clone, PartialEq)]
pub struct Breakaway {
    /// Static friction towards +x (V).
    pub pos_v: f64,
    /// Static friction towards −x, as a magnitude (V).
    pub neg_v: f64,
    /// Half the difference of the two histories' raw breakaways, averaged (V); None without a
    /// pair.
    pub hysteresis_v: Option<f64>,
    /// Every sweep.
    pub sweeps: Vec<Sweep>,
}

/// Reads the sweeps of `recording` (`raw_v`: the encoder's raw velocity), with the linear fit
/// `fit` and the centre `x0_mm`.
pub fn fit(
    recording: &Recording,
    raw_v: &[f64],
    fit: &LinearFit,
    x0_mm: f64,
) -> Result<Breakaway, IdentifyError> {
    let ts = recording.sample_period_s;
    let count = 1e-4;
    let w = (fit.hysteresis_width_mm > 0.0)
        .then(|| hysteresis::states(&recording.y_mm, fit.hysteresis_width_mm));
    let k_h = if fit.hysteresis_width_mm > 0.0 {
        fit.hysteresis_v * fit.force_constant / fit.hysteresis_width_mm
    } else {
        0.0
    };
    let theta = (fit.heat_time_constant_s > 0.0).then(|| {
        heat::states(raw_v, ts, fit.heat_time_constant_s)
            .into_iter()
            .map(|t| t / heat::VELOCITY_SCALE_MM_S)
            .collect::<Vec<f64>>()
    });
    let pre_moves = recording.runs(Phase::PreMove);
    let mut sweeps = Vec::new();
    for run in recording.runs(Phase::Sweep) {
        let (first, last) = (run.start, run.end - 1);
        let peak_v = recording.u_v[last];
        let direction = peak_v.signum();
        if direction == 0.0 {
            continue;
        }
        let history = pre_moves
            .iter()
            .rev()
            .find(|p| p.end <= first)
            .map_or(0.0, |p| recording.u_v[p.start].signum());
        let y0 = recording.y_mm[first];
        let moved = run
            .clone()
            .find(|&k| (recording.y_mm[k] - y0) * direction >= MOTION_COUNTS * count - 1e-9);
        let (raw_v, corrected_v, breakaway_sample) = match moved {
            Some(k) => {
                let still = (first..k)
                    .rev()
                    .find(|&j| ((recording.y_mm[j] - y0) * direction) < 0.5 * count)
                    .unwrap_or(first);
                let t = (still as f64 + 0.5) * ts;
                // The drive acting at t: u_j with t ∈ [t_j + d Ts, t_{j+1} + d Ts).
                let j = (t / ts - fit.delay_samples).floor().max(0.0) as usize;
                let u = recording.u_v[j.min(recording.len() - 1)];
                let spring = fit.stiffness_per_s2 * (recording.y_mm[still] - x0_mm);
                let hyst = w.as_ref().map_or(0.0, |w| k_h * w[still]);
                let th = theta.as_ref().map_or(0.0, |t| t[still]);
                let corrected = direction
                    * ((1.0 - fit.heat_loss * th) * u
                        - (spring + hyst) / fit.force_constant
                        - fit.heat_bias_v * th);
                (Some(direction * u), Some(corrected), Some(still))
            }
            None => (None, None, None),
        };
        sweeps.push(Sweep {
            direction,
            history,
            peak_v,
            raw_v,
            corrected_v,
            samples: (first, last),
            breakaway_sample,
        });
    }
    let level = |direction: f64, name: &'static str| {
        let values: Vec<f64> = sweeps
            .iter()
            .filter(|s| s.direction == direction)
            .filter_map(|s| s.corrected_v)
            .collect();
        if values.is_empty() {
            let max_v = sweeps
                .iter()
                .filter(|s| s.direction == direction)
                .map(|s| s.peak_v.abs())
                .fold(0.0, f64::max);
            return Err(IdentifyError::NoBreakaway {
                direction: name,
                max_v,
            });
        }
        Ok(values.iter().sum::<f64>() / values.len() as f64)
    };
    let pos_v = level(1.0, "towards +x")?;
    let neg_v = level(-1.0, "towards −x")?;
    // Consecutive sweeps of one direction, the first after a motion the other way, the second
    // after one the same way (the plan's order).
    let halves: Vec<f64> = sweeps
        .windows(2)
        .filter(|p| {
            p[0].direction == p[1].direction
                && p[0].history == -p[0].direction
                && p[1].history == p[1].direction
        })
        .filter_map(|p| Some(0.5 * (p[1].raw_v? - p[0].raw_v?)))
        .collect();
    let hysteresis_v =
        (!halves.is_empty()).then(|| halves.iter().sum::<f64>() / halves.len() as f64);
    Ok(Breakaway {
        pos_v,
        neg_v,
        hysteresis_v,
        sweeps,
    })
}
