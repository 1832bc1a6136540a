//! Real time put back into a recording whose cycles did not keep it.
//!
//! On a host that holds the bridge for more than a period the cycle slips its deadlines
//! (runtime/deadline.rs): cycle k+1 samples 30 ms after cycle k, not 1 ms, and the box drives
//! the stage with u_k all that while. Indexed by cycle, such a recording says the stage covered
//! 30 ms of motion in one sample under u_k: the smoothed acceleration around it is wrong by the
//! factor, and the simulated model runs 29 samples short. So a gap is filled with the samples
//! the cycle did not take — the drive the box held, the position interpolated between the two
//! samples around it, flagged as filled — and the regression leaves out every row whose
//! derivatives or delayed drive reach a filled sample. The model's simulation runs through the
//! gap on the held drive, as the stage did.

use super::Recording;

/// A spacing above this many periods is a gap (a slip is more than one period late).
const GAP_PERIODS: f64 = 1.5;

/// `recording` with the gaps of `instants_s` (the real instant of each cycle's sample, s)
/// filled. Where the cycles kept their period it is `recording` unchanged.
pub fn with_real_time(recording: &Recording, instants_s: &[f64]) -> Recording {
    debug_assert_eq!(instants_s.len(), recording.len());
    let ts = recording.sample_period_s;
    let mut out = Recording::with_capacity(ts, recording.len());
    for k in 0..recording.len() {
        out.push(recording.phase[k], recording.u_v[k], recording.y_mm[k]);
        let Some(&next) = instants_s.get(k + 1) else {
            break;
        };
        let spacing = next - instants_s[k];
        if spacing > GAP_PERIODS * ts {
            let missed = (spacing / ts).round() as usize - 1;
            let (y0, y1) = (recording.y_mm[k], recording.y_mm[k + 1]);
            for j in 1..=missed {
                let w = j as f64 / (missed + 1) as f64;
                out.push_filled(recording.phase[k], recording.u_v[k], y0 + w * (y1 - y0));
            }
        }
    }
    out
}

/// Sample k has a filled sample within `reach` samples on either side.
pub fn near_filled(recording: &Recording, reach: usize) -> Vec<bool> {
    let n = recording.len();
    let mut near = vec![false; n];
    for k in (0..n).filter(|&k| recording.filled[k]) {
        for flag in &mut near[k.saturating_sub(reach)..(k + reach + 1).min(n)] {
            *flag = true;
        }
    }
    near
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::Phase;

    fn recording(y: &[f64]) -> Recording {
        let mut r = Recording::with_capacity(1e-3, y.len());
        for (k, &y) in y.iter().enumerate() {
            r.push(Phase::Estimation, k as f64, y);
        }
        r
    }

    #[test]
    fn a_regular_recording_is_unchanged_and_a_gap_is_filled_on_the_held_drive() {
        let r = recording(&[0.0, 1.0, 2.0, 6.0]);
        let jittered = [0.0, 1.2e-3, 1.9e-3, 3.1e-3];
        assert_eq!(with_real_time(&r, &jittered), r);
        // Cycle 2 sampled 4 ms after cycle 1: three samples were not taken.
        let slipped = with_real_time(&r, &[0.0, 1e-3, 5e-3, 6e-3]);
        assert_eq!(slipped.len(), 7);
        assert_eq!(slipped.u_v, vec![0.0, 1.0, 1.0, 1.0, 1.0, 2.0, 3.0]);
        assert_eq!(slipped.y_mm, vec![0.0, 1.0, 1.25, 1.5, 1.75, 2.0, 6.0]);
        assert_eq!(
            slipped.filled,
            vec![false, false, true, true, true, false, false]
        );
        let near = near_filled(&slipped, 1);
        assert_eq!(near, vec![false, true, true, true, true, true, false]);
    }
}
