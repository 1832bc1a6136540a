//! The pre-flight check: before every live `track` and `surgery`, the run is simulated offline
//! — the same law, gains, rate, start and reference, on the plant in use, with the delay the
//! link is expected to add — and refused before any motion if the prediction carries a flag of
//! the run verdict ([`crate::metrics::verdict`], the same limits as the measured run's): it
//! diverges, saturates more than 5 % of the experiment, or chatters (mean |Δu| above 1 V per
//! sample). `--no-preflight` runs it anyway (the prediction is still made and reported, verdict
//! `overridden`).
//!
//! - **The plant in use**: the plant file's simulation plant (`--plant`: the identified model
//!   with its friction, hysteresis and heat, or a complete mock profile); without a file the
//!   mock's m663 profile — the documented model of the paper's stage ((47) with the tool's
//!   mismatch, friction, hysteresis and heat, docs/reference/control.md), the best model of an
//!   M-663 the bridge has before it is identified.
//! - **The expected delay** ([`expected_delay`]): the plant file's measured delay if it has
//!   one (converted to the run's rate); else, in realtime pace, the link budget's expected delay
//!   (RS-232: the write's wire time; USB: half a frame more) plus [`HOST_LATENCY_S`], the time
//!   from the SYNC to the write (the budget counts only the wire: at 800 Hz on RS-232 at 115200
//!   its 0.90 samples are a delay at which Table 1's ITSMAIBC still runs, 2.7 µm, while from 1.0
//!   samples on it chatters between the rails — which is what the issue measured on the
//!   realtime mock); in free pace (a lockstep mock,
//!   whose delay is virtual) the apply delay the mock states in its `*IDN?`, else the
//!   `--compensate` samples given, else 0.
//! - **The low end of an estimate**: a delay from the link budget is an upper end — a pty or a
//!   fast adapter adds next to nothing (the realtime mock's bare pty: 0.1 samples where the
//!   estimate over USB is 0.76) — so the run is simulated at its low end too, the drive's wire
//!   time plus [`HOST_LATENCY_MIN_S`], and refused if it fails there. The laws fail on opposite
//!   sides: ITSMAIBC under-compensated, the delay-aware ESO over-compensated (on (47): AIBC + ESO
//!   at a real 0.1 samples chatters at 9.1 V per sample compensating 0.38;
//!   `LawKind::share_of_estimated_delay`). A measured delay (plant file, lockstep mock) is
//!   simulated as it is.
//! - **A surgery** is simulated with `surgery::offline` on the mock's default membrane (the PE
//!   film 1 mm ahead of the start, tearing at 0.12 N), its figures over the whole procedure.
//!
//! The smooth drive of the fastest experiment (10 Hz, 2 mm triangle) on the slowest `auto` loop
//! (500 Hz, two samples) changes by 0.83 V per sample; a loop chattering between the rails by
//! 8–18 V per sample (issue 12: 16.5 V per sample at 800 Hz on RS-232).

use pum_device_mock::plant::{MembraneParams, PlantProfile};
use serde::Serialize;

use pum_protocols::gcs::MockClock;

use super::{MotionSpec, Pace, RunSpec};
use crate::control::{ControllerConfig, DelaySamples, MAX_DELAY_SAMPLES};
use crate::gcs::LinkBudget;
use crate::metrics::verdict::{CHATTER_FLAG_V_PER_SAMPLE, SATURATED_FLAG_FRACTION, Verdict};
use crate::metrics::{MetricSample, MetricsAccumulator};
use crate::sim::{Compensation, PlantModel, SimRun, simulate};
use crate::surgery::offline::{OfflineRig, run_offline};

/// The time from a SYNC to its drive value on the line, beyond the link's own (s): the sample
/// latency, SYNC → both samples, p50 ≈ 220 µs on the development machine against the realtime
/// mock (run_spec.rs), the law and the hand-over to the writer a few µs more. A rig's own is
/// what `identify` measures (a plant file's delay replaces the whole estimate).
pub const HOST_LATENCY_S: f64 = 0.25e-3;

/// The shortest time from a SYNC to its drive value on the line beyond the link's own (s): the
/// realtime mock over a bare pty, 0.1 samples at 1 kHz all told — the fastest chain measured.
pub const HOST_LATENCY_MIN_S: f64 = 0.1e-3;

/// How much of a long `track` the pre-flight simulates (s), at least three periods of the
/// reference. Not the first minute only: ITSMAIBC's switching gain by (45) as printed only ever
/// grows, and on a 1 Hz, 2 mm sine it winds up into chatter over minutes, not seconds
/// (lockstep on the m663 mock, stable gains, 1 kHz, no delay: mean |Δu| 0.03 V per sample in
/// the first 40 s, 1.35 V at 60–80 s, 9 V from 220 s on; 4.5 V over 300 s, 14 % at the rails).
/// A prediction of the first 60 s passed such a run. Ten minutes of simulation take ≈ 1.3 s on
/// the development machine; a run of hours is predicted by its first ten minutes.
pub const TRACK_HORIZON_S: f64 = 600.0;

/// The stretch of a `track` of `duration_s` at `frequency_hz` the pre-flight simulates, at
/// most what the simulation takes at `rate_hz`.
pub fn track_horizon_s(duration_s: f64, frequency_hz: f64, rate_hz: f64) -> f64 {
    let periods = 3.0 / frequency_hz.max(1e-6);
    let most = 0.95 * crate::sim::MAX_STEPS as f64 / rate_hz.max(1.0);
    duration_s.min(TRACK_HORIZON_S.max(periods)).min(most)
}

/// Where the expected delay came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum DelaySource {
    /// The plant file's `[delay]`, measured by `identify`.
    PlantFile,
    /// The link budget's expected delay plus the host's latency (realtime pace).
    LinkBudget,
    /// The lockstep mock's own apply delay (free pace: its `*IDN?` states it).
    LockstepMock,
    /// `--compensate SAMPLES` (free pace: a lockstep mock's delay is what it was told).
    Compensation,
    /// Nothing says there is a delay (free pace, `--compensate auto|off`).
    None,
}

/// The delay the run expects between sampling and the drive taking effect.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ExpectedDelay {
    /// Samples of the run's period (at most 8).
    pub samples: f64,
    /// Where it came from.
    pub source: DelaySource,
    /// The shortest the delay can be when `samples` is an estimate's upper end (the link
    /// budget's): the drive's wire time and [`HOST_LATENCY_MIN_S`]; None for a measured delay.
    pub low_samples: Option<f64>,
}

/// The link budget's upper end of the delay in samples at `rate_hz`: the link's expected delay
/// plus [`HOST_LATENCY_S`].
pub fn link_budget_samples(budget: &LinkBudget, rate_hz: f64) -> f64 {
    (budget.expected_delay_s + HOST_LATENCY_S) * rate_hz
}

/// The delay `spec` expects on a link with `budget`, at the resolved `pace`, against a box
/// whose `*IDN?` said `mock_clock` (see the module doc).
pub fn expected_delay(
    spec: &RunSpec,
    budget: &LinkBudget,
    pace: Pace,
    mock_clock: Option<MockClock>,
) -> ExpectedDelay {
    let measured = spec
        .plant
        .as_ref()
        .and_then(|p| p.delay_samples_at(spec.rate_hz));
    let (samples, source) = match (measured, pace, mock_clock, spec.compensate) {
        (Some(d), _, _, _) => (d, DelaySource::PlantFile),
        (None, Pace::Realtime, _, _) => (
            link_budget_samples(budget, spec.rate_hz),
            DelaySource::LinkBudget,
        ),
        (
            None,
            Pace::Free,
            Some(MockClock::Lockstep {
                apply_delay_samples,
            }),
            _,
        ) => (apply_delay_samples, DelaySource::LockstepMock),
        (None, Pace::Free, _, Compensation::Samples(d)) => (d.samples(), DelaySource::Compensation),
        (None, Pace::Free, _, _) => (0.0, DelaySource::None),
    };
    let low_samples = (source == DelaySource::LinkBudget)
        .then(|| ((budget.drive_wire_time_s + HOST_LATENCY_MIN_S) * spec.rate_hz).min(samples));
    ExpectedDelay {
        samples: samples.clamp(0.0, MAX_DELAY_SAMPLES),
        source,
        low_samples: low_samples.map(|d| d.clamp(0.0, MAX_DELAY_SAMPLES)),
    }
}

/// The pre-flight's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PreflightVerdict {
    /// Within every limit.
    Pass,
    /// Outside a limit: the run was refused.
    Refused,
    /// Outside a limit, run anyway (`--no-preflight`).
    Overridden,
}

/// What the pre-flight predicted (report.json's `"preflight"`).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PreflightReport {
    /// Predicted e_rms over the experiment's window (mm).
    pub e_rms_mm: f64,
    /// Predicted e_max (mm).
    pub e_max_mm: f64,
    /// Predicted share of the window at the drive limit.
    pub saturated_fraction: f64,
    /// Predicted mean |u_k − u_{k−1}| (V per sample).
    pub mean_abs_du_v: f64,
    pub verdict: PreflightVerdict,
    /// Why it is not `pass` (empty when it is).
    pub reasons: Vec<String>,
    /// When the prediction diverged (s), if it did.
    pub diverged_at_s: Option<f64>,
    /// The plant simulated.
    pub plant: String,
    /// The law as simulated (its one-line description).
    pub controller: String,
    /// The delay simulated.
    pub expected_delay: ExpectedDelay,
    /// The delay the law compensates (samples).
    pub compensated_samples: f64,
    /// The same run simulated at the low end of an estimated delay (None: the delay was
    /// measured, or the two ends coincide).
    pub low_end: Option<PreflightLowEnd>,
    /// How long a stretch of the run was simulated (s): a long `track`'s first
    /// [`TRACK_HORIZON_S`] (three reference periods at least), a surgery whole.
    pub simulated_s: f64,
    /// ITSMAIBC with (45) as printed, whose switching gain only grows: a refusal suggests a
    /// forgetting adaptation too.
    #[serde(skip)]
    pub winding_adaptation: bool,
    /// The flags of the prediction (the run verdict's).
    pub flags: Verdict,
    /// The limits applied: saturated share of the experiment …
    pub saturation_limit: f64,
    /// … and mean |Δu| (V per sample).
    pub chatter_limit_v: f64,
}

/// The prediction at the low end of an estimated delay.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PreflightLowEnd {
    /// The delay simulated (samples).
    pub delay_samples: f64,
    /// Predicted e_rms (mm).
    pub e_rms_mm: f64,
    /// Predicted e_max (mm).
    pub e_max_mm: f64,
    /// Predicted share of the window at the drive limit.
    pub saturated_fraction: f64,
    /// Predicted mean |u_k − u_{k−1}| (V per sample).
    pub mean_abs_du_v: f64,
    /// The flags of this prediction.
    pub flags: Verdict,
}

impl PreflightReport {
    /// The refusal's message: the predicted figures and what to do.
    pub fn refusal(&self) -> String {
        format!(
            "pre-flight: the offline simulation of this run ({} on {}, {:.3} samples of delay \
             from the {}, {} compensated) {}. At that delay: e_rms {:.2} µm, e_max {:.2} µm, \
             {:.1} % of the experiment at ±10 V (limit {:.0} %), mean |Δu| {:.3} V per sample \
             (limit {:.3}). Nothing moved. Try {}--gains auto (designed for the rate and the \
             delay), --compensate auto (each law's share of an estimated delay), another --rate, \
             --link usb (a shorter delay), or a plant file of this stage from `identify` \
             (--plant); --no-preflight runs it anyway",
            self.controller,
            self.plant,
            self.expected_delay.samples,
            match self.expected_delay.source {
                DelaySource::PlantFile => "plant file",
                DelaySource::LinkBudget => "link budget and the host's latency",
                DelaySource::LockstepMock => "lockstep mock's *IDN?",
                DelaySource::Compensation => "--compensate",
                DelaySource::None => "nothing (free pace)",
            },
            self.compensated_samples,
            self.reasons.join(", "),
            self.e_rms_mm * 1e3,
            self.e_max_mm * 1e3,
            self.saturated_fraction * 100.0,
            self.saturation_limit * 100.0,
            self.mean_abs_du_v,
            self.chatter_limit_v,
            if self.winding_adaptation {
                "--adaptation leaky:1 (ITSMAIBC's switching gain by (45) only grows and winds \
                 up over minutes), "
            } else {
                ""
            },
        )
    }
}

/// Why a pre-flight could not even be simulated.
#[derive(Debug, thiserror::Error)]
pub enum PreflightError {
    /// The offline simulation refused the run.
    #[error("pre-flight simulation: {0}")]
    Sim(#[from] crate::sim::SimError),
    /// The offline surgery refused the procedure.
    #[error("pre-flight simulation of the procedure: {0}")]
    Surgery(#[from] crate::surgery::offline::OfflineError),
}

/// The plant the pre-flight simulates for `spec`.
pub fn plant_in_use(spec: &RunSpec) -> PlantProfile {
    spec.plant
        .as_ref()
        .map_or_else(PlantProfile::m663, |p| p.simulation_profile())
}

/// Predicts the run of `spec` with the law `controller` (as it will run: period, gains, ESO,
/// compensation) from `start_mm`, with the `delay` expected; |e| beyond `window_margin_mm` is a
/// divergence (the run's position window). With `spec.no_preflight` a refusal is reported as
/// `overridden`.
pub fn predict(
    spec: &RunSpec,
    controller: &ControllerConfig,
    start_mm: f64,
    delay: ExpectedDelay,
    window_margin_mm: f64,
) -> Result<PreflightReport, PreflightError> {
    let profile = plant_in_use(spec);
    let low = delay
        .low_samples
        .filter(|&low| (low - delay.samples).abs() > 1e-9);
    // The two ends on the two cores: a long track's ten minutes take ≈ 1.3 s each.
    let (at_expected, at_low) = std::thread::scope(|scope| {
        let low_end = low.map(|low| {
            let profile = &profile;
            scope.spawn(move || {
                simulate_at(spec, profile, controller, start_mm, low, window_margin_mm)
            })
        });
        let expected = simulate_at(
            spec,
            &profile,
            controller,
            start_mm,
            delay.samples,
            window_margin_mm,
        );
        let low_end = low_end.map(|h| h.join().expect("the low-end simulation panicked"));
        (expected, low_end)
    });
    let (metrics, diverged_at_s, simulated_s) = at_expected?;
    let flags = Verdict::assess(metrics, diverged_at_s.is_some(), 0.0);
    let (e_rms_mm, e_max_mm, saturated_fraction, mean_abs_du_v) =
        metrics.map_or((f64::NAN, f64::NAN, 0.0, 0.0), |m| {
            (
                m.e_rms_mm,
                m.e_max_mm,
                m.saturated_fraction,
                m.chatter_v_per_sample,
            )
        });
    let mut reasons = Vec::new();
    if let Some(t) = diverged_at_s {
        reasons.push(format!(
            "diverges (|e| beyond {window_margin_mm} mm at t = {t:.3} s)"
        ));
    }
    if flags.saturated {
        reasons.push(format!(
            "saturates {:.1} % of the experiment",
            saturated_fraction * 100.0
        ));
    }
    if flags.chatter {
        reasons.push(format!("chatters ({mean_abs_du_v:.3} V per sample)"));
    }
    let low_end = match (low, at_low) {
        (Some(delay_samples), Some(result)) => {
            let (m, diverged, _) = result?;
            let flags = Verdict::assess(m, diverged.is_some(), 0.0);
            let (e_rms_mm, e_max_mm, saturated_fraction, mean_abs_du_v) =
                m.map_or((f64::NAN, f64::NAN, 0.0, 0.0), |m| {
                    (
                        m.e_rms_mm,
                        m.e_max_mm,
                        m.saturated_fraction,
                        m.chatter_v_per_sample,
                    )
                });
            let mut low_reasons = Vec::new();
            if diverged.is_some() {
                low_reasons.push("diverges".to_owned());
            }
            if flags.saturated {
                low_reasons.push(format!("saturates {:.1} %", saturated_fraction * 100.0));
            }
            if flags.chatter {
                low_reasons.push(format!("chatters ({mean_abs_du_v:.3} V per sample)"));
            }
            if !low_reasons.is_empty() {
                reasons.push(format!(
                    "at the low end of the estimated delay ({delay_samples:.3} samples: a link \
                     that adds nothing but its wire time) it {}",
                    low_reasons.join(" and ")
                ));
            }
            Some(PreflightLowEnd {
                delay_samples,
                e_rms_mm,
                e_max_mm,
                saturated_fraction,
                mean_abs_du_v,
                flags,
            })
        }
        _ => None,
    };
    let verdict = match (reasons.is_empty(), spec.no_preflight) {
        (true, _) => PreflightVerdict::Pass,
        (false, false) => PreflightVerdict::Refused,
        (false, true) => PreflightVerdict::Overridden,
    };
    Ok(PreflightReport {
        e_rms_mm,
        e_max_mm,
        saturated_fraction,
        mean_abs_du_v,
        verdict,
        reasons,
        diverged_at_s,
        plant: match &spec.plant {
            Some(file) => format!("{} ({})", profile.name, file.label()),
            None => format!("{} (the mock's reference plant; no --plant)", profile.name),
        },
        controller: controller.to_string(),
        expected_delay: delay,
        compensated_samples: controller.delay_compensation.samples(),
        low_end,
        simulated_s,
        winding_adaptation: controller.law == crate::control::LawKind::Itsmaibc
            && controller.adaptation == crate::control::Adaptation::DeadZone,
        flags,
        saturation_limit: SATURATED_FLAG_FRACTION,
        chatter_limit_v: CHATTER_FLAG_V_PER_SAMPLE,
    })
}

/// One simulation of the run at `delay_samples` of physical delay: its metrics, when it
/// diverged, how long a stretch was simulated.
fn simulate_at(
    spec: &RunSpec,
    profile: &PlantProfile,
    controller: &ControllerConfig,
    start_mm: f64,
    delay_samples: f64,
    window_margin_mm: f64,
) -> Result<(Option<crate::metrics::RunMetrics>, Option<f64>, f64), PreflightError> {
    let physical = DelaySamples::new(delay_samples).map_err(crate::sim::SimError::from)?;
    Ok(match &spec.motion {
        MotionSpec::Track(t) => {
            let horizon_s = track_horizon_s(t.duration_s, t.frequency_hz, spec.rate_hz);
            let reference = t.wave.reference(t.amplitude_mm, t.frequency_hz, start_mm);
            let run = SimRun {
                origin_mm: start_mm,
                stage_zero_mm: start_mm,
                plant: PlantModel::Profile(profile.clone()),
                divergence_mm: window_margin_mm,
                ..SimRun::new(
                    ControllerConfig {
                        delay_compensation: DelaySamples::ZERO,
                        ..*controller
                    },
                    reference,
                    horizon_s,
                )
                .with_delay(
                    physical,
                    Compensation::Samples(controller.delay_compensation),
                )
            };
            let result = simulate(&run)?;
            (result.metrics, result.diverged_at_s, horizon_s)
        }
        MotionSpec::Identify(_) | MotionSpec::OpenLoop(_) => (None, None, 0.0),
        MotionSpec::Surgery(procedure) => {
            let rig = OfflineRig {
                profile: profile.clone(),
                membrane: Some(MembraneParams::pe_film(1.0).tearing_at(0.12)),
                controller: *controller,
                start_mm,
                apply_delay_samples: physical.samples(),
            };
            let run = run_offline(procedure, &rig, |_, _, _| {})?;
            let mut acc = MetricsAccumulator::new(0.0, crate::control::U_MAX_V);
            let mut diverged = None;
            for s in &run.samples {
                acc.push(MetricSample {
                    t_s: s.t_s,
                    error_mm: s.error_mm,
                    u_volts: s.volts,
                });
                let within = s.error_mm.abs() <= window_margin_mm;
                if diverged.is_none() && !within {
                    diverged = Some(s.t_s);
                }
            }
            let simulated_s = run.samples.last().map_or(0.0, |s| s.t_s);
            (acc.finish(), diverged, simulated_s)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_track_is_predicted_by_its_first_ten_minutes_or_three_periods() {
        // Short runs whole; an hour of 1 Hz by its first ten minutes.
        assert_eq!(track_horizon_s(10.0, 1.0, 1000.0), 10.0);
        assert_eq!(track_horizon_s(3600.0, 1.0, 1000.0), TRACK_HORIZON_S);
        // A slow reference: three of its periods.
        assert_eq!(track_horizon_s(3600.0, 0.002, 1000.0), 1500.0);
        // Never more than the simulation takes (MAX_STEPS samples).
        let most = track_horizon_s(1e6, 1e-4, 1000.0);
        assert!(most * 1000.0 < crate::sim::MAX_STEPS as f64, "{most}");
        assert!(most > 1000.0, "{most}");
    }
}
