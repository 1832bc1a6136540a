//! The simulation on the mock's m663 plant reproduces what control.md states about the laws at
//! 1 kHz. Honest physics checks: the thresholds separate "works" from "does not" by a wide margin
//! (a working loop moves its drive by ≈ 0.1 V per sample and never sits at ±10 V on a sine; a
//! chattering one moves it by volts), they are not tuned to the figures.

use pum_bridge::control::{ControllerConfig, DelaySamples, GainSet, LawKind};
use pum_bridge::metrics::RunMetrics;
use pum_bridge::reference::Sine;
use pum_bridge::sim::{Compensation, SimResult, SimRun, simulate};

/// The sine set of Table 2: 1, 5, 10 Hz at 2 mm. Two seconds covers the first-period window
/// and a second of steady tracking at 1 Hz.
const FREQUENCIES_HZ: [f64; 3] = [1.0, 5.0, 10.0];
const DURATION_S: f64 = 2.0;

fn run(
    law: LawKind,
    gains: GainSet,
    frequency_hz: f64,
    delay: f64,
    compensation: Compensation,
) -> SimResult {
    let run = SimRun::new(
        ControllerConfig::new(law, gains),
        Sine::new(2.0, frequency_hz).into(),
        DURATION_S,
    )
    .with_delay(DelaySamples::new(delay).unwrap(), compensation);
    simulate(&run).unwrap()
}

fn metrics(result: &SimResult, what: &str) -> RunMetrics {
    assert!(
        !result.diverged(),
        "{what}: diverged at {:?}",
        result.diverged_at_s
    );
    result
        .metrics
        .unwrap_or_else(|| panic!("{what}: no metrics window"))
}

/// Stable: tracks within 0.2 mm (PID + ESO's 10 Hz lag is 0.16 mm), never saturates, drive smooth.
fn assert_works(m: &RunMetrics, what: &str) {
    assert!(m.e_max_mm < 0.2, "{what}: {m:?}");
    assert_eq!(m.saturated_fraction, 0.0, "{what}: {m:?}");
    assert!(m.chatter_v_per_sample < 0.5, "{what}: {m:?}");
}

#[test]
fn stable_gains_without_delay_are_stable_for_every_law_and_sine() {
    for law in LawKind::ALL {
        for f in FREQUENCIES_HZ {
            let what = format!("{law} stable {f} Hz");
            let r = run(law, GainSet::Stable, f, 0.0, Compensation::Off);
            assert_works(&metrics(&r, &what), &what);
        }
    }
}

#[test]
fn paper_gains_make_pidsmc_diverge() {
    // T·D_c = 49: the D term is delayed acceleration feedback (control.md).
    for f in FREQUENCIES_HZ {
        let r = run(
            LawKind::PidsmcEso,
            GainSet::Paper,
            f,
            0.0,
            Compensation::Off,
        );
        let t_s = r
            .diverged_at_s
            .unwrap_or_else(|| panic!("{f} Hz: {:?}", r.metrics));
        assert!(t_s < 0.5, "{f} Hz diverged only at {t_s} s");
        let at_limit = r
            .trace
            .iter()
            .filter(|row| row.u_volts.abs() == 10.0)
            .count();
        assert!(
            at_limit * 2 > r.trace.len(),
            "{f} Hz: bang-bang on the way out"
        );
    }
}

#[test]
fn paper_gains_make_aibc_chatter_behind_a_small_error() {
    // The deceptive case: e_rms within the paper's range, the drive slamming between ±10 V.
    for f in FREQUENCIES_HZ {
        let what = format!("aibc_eso paper {f} Hz");
        let m = metrics(
            &run(LawKind::AibcEso, GainSet::Paper, f, 0.0, Compensation::Off),
            &what,
        );
        assert!(m.e_rms_mm < 0.01, "{what}: the error looks small: {m:?}");
        assert!(m.chatter_v_per_sample > 2.0, "{what}: {m:?}");
        assert!(m.saturated_fraction > 0.05, "{what}: {m:?}");
        // The fix of the stable set removes it.
        let fixed = metrics(
            &run(LawKind::AibcEso, GainSet::Stable, f, 0.0, Compensation::Off),
            &what,
        );
        assert_works(&fixed, &format!("{what}, k1 = 700"));
    }
}

#[test]
fn one_sample_of_delay_breaks_itsmaibc_and_the_predictor_restores_it() {
    for f in FREQUENCIES_HZ {
        let clean = metrics(
            &run(LawKind::Itsmaibc, GainSet::Paper, f, 0.0, Compensation::Off),
            "clean",
        );
        let delayed = run(LawKind::Itsmaibc, GainSet::Paper, f, 1.0, Compensation::Off);
        let broken = delayed.diverged()
            || delayed.metrics.is_some_and(|m| {
                m.chatter_v_per_sample > 1.0
                    && m.saturated_fraction > 0.2
                    && m.e_max_mm > 10.0 * clean.e_max_mm
            });
        assert!(
            broken,
            "{f} Hz, delay 1, uncompensated: {:?}",
            delayed.metrics
        );
        let what = format!("itsmaibc {f} Hz, delay 1, predictor");
        let repaired = metrics(
            &run(
                LawKind::Itsmaibc,
                GainSet::Paper,
                f,
                1.0,
                Compensation::Auto,
            ),
            &what,
        );
        assert_works(&repaired, &what);
        // Restored, though not to the undelayed figure: the predictor runs on (47), not on m663.
        assert!(
            repaired.e_max_mm < 0.03,
            "{what}: {repaired:?} (clean {clean:?})"
        );
    }
}

#[test]
fn compensating_a_delay_that_is_not_there_is_not_free() {
    // A wrong delay estimate is a model error of its own: the predictor for one sample on a loop
    // without delay still tracks, but worse than the law without predictor.
    let clean = metrics(
        &run(
            LawKind::Itsmaibc,
            GainSet::Paper,
            5.0,
            0.0,
            Compensation::Off,
        ),
        "clean",
    );
    let wrong = run(
        LawKind::Itsmaibc,
        GainSet::Paper,
        5.0,
        0.0,
        Compensation::Samples(DelaySamples::ONE),
    );
    let wrong = metrics(&wrong, "predictor without delay");
    assert!(wrong.e_rms_mm > clean.e_rms_mm, "{wrong:?} vs {clean:?}");
}
