//! The amplitude sweeps of the paper's Figs. 12 and 16: a 5 Hz sine at amplitudes from 0.5 to
//! 4 mm and a 5 Hz triangle from 0.5 to 2.5 mm, in steps of 0.5 mm, all four laws; e_rms against
//! the amplitude, with the paper's ITSMAIBC range beside it ([`super::published::SWEEP_RANGES`]).
//!
//! Every point is one closed-loop run of the same kind as a cell of Tables 2 and 3
//! ([`PaperCell::sim_run`]: the gains, delay, compensation, drive quantisation and plant of the
//! options); only its figures are kept (52 traces of a long run would be ~0.5 GB).

use crate::control::LawKind;
use crate::metrics::RunMetrics;
use crate::sim::{SimError, simulate};

use super::experiment::{PaperCell, PaperWave, RunFlags, RunOutcome};
use super::{PaperOptions, parallel::parallel_map};

/// The frequency of both sweeps (Hz).
pub const SWEEP_FREQUENCY_HZ: f64 = 5.0;

/// Fig. 12: the sine amplitudes (mm).
pub const SINE_AMPLITUDES_MM: [f64; 8] = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0];

/// Fig. 16: the triangle amplitudes (mm).
pub const TRIANGLE_AMPLITUDES_MM: [f64; 5] = [0.5, 1.0, 1.5, 2.0, 2.5];

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// PaperWave, frequency, amplitude, law.
    pub spec: PaperCell,
    /// The figures over the window; `None` if the run diverged (a truncated window is no
    /// result) or ended before its window.
    pub metrics: Option<RunMetrics>,
    /// The figures up to the divergence, for the drive columns of a diverged run.
    pub partial_metrics: Option<RunMetrics>,
    /// When the run diverged (s).
    pub diverged_at_s: Option<f64>,
    /// Chatter, saturation, divergence.
    pub flags: RunFlags,
}

/// Both sweeps' runs: sine then triangle, by amplitude, the laws in table order.
pub fn sweep_specs() -> Vec<PaperCell> {
    let waves = [
        (PaperWave::Sine, &SINE_AMPLITUDES_MM[..]),
        (PaperWave::Triangle, &TRIANGLE_AMPLITUDES_MM[..]),
    ];
    let mut specs = Vec::new();
    for (wave, amplitudes) in waves {
        for &amplitude_mm in amplitudes {
            for law in LawKind::ALL {
                specs.push(PaperCell {
                    wave,
                    frequency_hz: SWEEP_FREQUENCY_HZ,
                    amplitude_mm,
                    law,
                });
            }
        }
    }
    specs
}

/// Runs both sweeps under `options` (its amplitude is not used: each point has its own), in
/// parallel.
pub fn run_sweeps(options: &PaperOptions) -> Result<Vec<SweepPoint>, (PaperCell, SimError)> {
    let specs = sweep_specs();
    let results = parallel_map(&specs, |spec| {
        let run = spec.sim_run(options);
        let result = simulate(&run)?;
        let outcome = RunOutcome {
            spec: *spec,
            run,
            result,
            published: None,
        };
        Ok(SweepPoint {
            spec: *spec,
            metrics: outcome.tracking_metrics(),
            partial_metrics: outcome.result.metrics,
            diverged_at_s: outcome.result.diverged_at_s,
            flags: outcome.flags(),
        })
    });
    specs
        .into_iter()
        .zip(results)
        .map(|(spec, r)| r.map_err(|e| (spec, e)))
        .collect()
}

/// The points of one wave and law, by amplitude.
pub fn line_of(points: &[SweepPoint], wave: PaperWave, law: LawKind) -> Vec<&SweepPoint> {
    points
        .iter()
        .filter(|p| p.spec.wave == wave && p.spec.law == law)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eight_sine_and_five_triangle_amplitudes_for_every_law() {
        let specs = sweep_specs();
        assert_eq!(specs.len(), (8 + 5) * 4);
        for wave in PaperWave::ALL {
            let amplitudes: Vec<f64> = specs
                .iter()
                .filter(|s| s.wave == wave && s.law == LawKind::Itsmaibc)
                .map(|s| s.amplitude_mm)
                .collect();
            // Steps of 0.5 mm at most, from 0.5 mm.
            assert_eq!(amplitudes[0], 0.5);
            assert!(amplitudes.windows(2).all(|w| w[1] - w[0] <= 0.5 + 1e-12));
            let last = *amplitudes.last().unwrap();
            assert_eq!(last, if wave == PaperWave::Sine { 4.0 } else { 2.5 });
        }
        assert!(specs.iter().all(|s| s.frequency_hz == 5.0));
    }
}
