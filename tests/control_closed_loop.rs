//! The laws in closed loop on the nominal plant (47), discretised exactly (ZOH), with an optional
//! delay between sampling and actuation and a constant input disturbance. Checks the behaviour
//! control.md reports: which gain sets are stable, what one sample of delay does to ITSMAIBC and
//! that the one-step predictor / delay-aware ESO repair it, at 1 kHz and at 800 Hz.

use pum_bridge::control::{
    BackwardDifference, ControlLaw, Controller, ControllerConfig, DelaySamples, GainSet, LawKind,
    NominalPlant, SamplePeriod, ZohModel, eso,
};
use pum_bridge::reference::{Reference, Sine};

/// Result of one run: error and drive statistics over the second half (after the transient).
#[derive(Debug)]
struct Run {
    e_max_mm: f64,
    #[allow(dead_code)] // printed in failure messages
    e_rms_mm: f64,
    /// Mean |u_k − u_{k−1}|: a ±10 V chatter shows as several volts.
    du_mean_v: f64,
}

fn run(
    config: ControllerConfig,
    plant_delay: f64,
    disturbance_v: f64,
    reference: &Reference,
    duration_s: f64,
) -> Run {
    let ts = config.sample_period.seconds();
    let mut law = Controller::new(&config);
    let mut velocity = BackwardDifference::new(config.sample_period);
    let delay = DelaySamples::new(plant_delay).unwrap();
    let (n, f) = (delay.whole(), delay.fraction());
    let first = ZohModel::new(NominalPlant::PAPER, f * ts);
    let rest = ZohModel::new(NominalPlant::PAPER, (1.0 - f) * ts);
    let mut history = vec![0.0; n + 2];
    let (mut x, mut v) = (0.0, 0.0);
    let steps = (duration_s / ts).round() as usize;
    let (mut e_max, mut e_sq, mut du_sum, mut count) = (0.0f64, 0.0, 0.0, 0usize);
    let mut u_prev = 0.0;
    for k in 0..steps {
        let t = k as f64 * ts;
        let measured = velocity.measure(x);
        let r = reference.sample(t + law.reference_lead_samples() * ts);
        let u = law.step(measured, r);
        history.rotate_right(1);
        history[0] = u;
        // Over [t_k, t_k + Ts) the motor sees u_{k−n−1} for f·Ts, then u_{k−n}.
        if f > 0.0 {
            (x, v) = first.propagate(x, v, history[n + 1] + disturbance_v);
        }
        (x, v) = rest.propagate(x, v, history[n] + disturbance_v);
        if k >= steps / 2 {
            let e = x - reference.sample(t + ts).position_mm;
            e_max = e_max.max(e.abs());
            e_sq += e * e;
            du_sum += (u - u_prev).abs();
            count += 1;
        }
        u_prev = u;
        assert!(x.is_finite());
    }
    Run {
        e_max_mm: e_max,
        e_rms_mm: (e_sq / count as f64).sqrt(),
        du_mean_v: du_sum / count as f64,
    }
}

fn config(law: LawKind, gains: GainSet, compensation: f64) -> ControllerConfig {
    ControllerConfig {
        delay_compensation: DelaySamples::new(compensation).unwrap(),
        ..ControllerConfig::new(law, gains)
    }
}

fn sine() -> Reference {
    Sine::new(1.0, 5.0).into()
}

#[test]
fn stable_gain_set_is_stable_for_every_law() {
    for law in LawKind::ALL {
        let r = run(config(law, GainSet::Stable, 0.0), 0.0, 0.3, &sine(), 1.0);
        assert!(r.e_max_mm < 0.05 && r.du_mean_v < 0.1, "{law}: {r:?}");
    }
}

#[test]
fn paper_gains_of_aibc_and_pidsmc_fail_as_control_md_says() {
    // AIBC + ESO: ±10 V chatter while the error still looks small.
    let r = run(
        config(LawKind::AibcEso, GainSet::Paper, 0.0),
        0.0,
        0.3,
        &sine(),
        1.0,
    );
    assert!(r.du_mean_v > 5.0 && r.e_max_mm < 0.05, "{r:?}");
    // PIDSMC + ESO: violently unstable.
    let r = run(
        config(LawKind::PidsmcEso, GainSet::Paper, 0.0),
        0.0,
        0.3,
        &sine(),
        1.0,
    );
    assert!(r.e_max_mm > 0.5, "{r:?}");
    // The two laws Table 1 leaves alone behave the same in both sets.
    for law in [LawKind::PidEso, LawKind::Itsmaibc] {
        let paper = run(config(law, GainSet::Paper, 0.0), 0.0, 0.3, &sine(), 1.0);
        let stable = run(config(law, GainSet::Stable, 0.0), 0.0, 0.3, &sine(), 1.0);
        assert_eq!(paper.e_max_mm, stable.e_max_mm, "{law}");
    }
}

#[test]
fn one_sample_of_delay_breaks_itsmaibc_and_the_predictor_repairs_it() {
    let clean = run(
        config(LawKind::Itsmaibc, GainSet::Paper, 0.0),
        0.0,
        0.3,
        &sine(),
        1.0,
    );
    let quarter = run(
        config(LawKind::Itsmaibc, GainSet::Paper, 0.0),
        0.25,
        0.3,
        &sine(),
        1.0,
    );
    let delayed = run(
        config(LawKind::Itsmaibc, GainSet::Paper, 0.0),
        1.0,
        0.3,
        &sine(),
        1.0,
    );
    assert!(clean.e_max_mm < 1e-3 && clean.du_mean_v < 0.1, "{clean:?}");
    assert!(quarter.e_max_mm > 2.0 * clean.e_max_mm, "{quarter:?}");
    assert!(
        delayed.e_max_mm > 0.1 && delayed.du_mean_v > 1.0,
        "{delayed:?}"
    );
    for delay in [0.25, 0.5, 1.0, 1.5] {
        let r = run(
            config(LawKind::Itsmaibc, GainSet::Paper, delay),
            delay,
            0.3,
            &sine(),
            1.0,
        );
        assert!(
            r.e_max_mm < 0.01 && r.du_mean_v < 0.2,
            "predictor at {delay}: {r:?}"
        );
    }
}

#[test]
fn delay_aware_eso_repairs_one_sample_of_delay() {
    for law in [LawKind::PidEso, LawKind::AibcEso, LawKind::PidsmcEso] {
        let clean = run(config(law, GainSet::Stable, 0.0), 0.0, 0.3, &sine(), 1.0);
        let delayed = run(config(law, GainSet::Stable, 0.0), 1.0, 0.3, &sine(), 1.0);
        let repaired = run(config(law, GainSet::Stable, 1.0), 1.0, 0.3, &sine(), 1.0);
        assert!(delayed.du_mean_v > 1.0, "{law} uncompensated: {delayed:?}");
        assert!(
            repaired.e_max_mm < 1.5 * clean.e_max_mm && repaired.du_mean_v < 0.1,
            "{law}: {repaired:?}"
        );
    }
}

/// The link budget's realtime estimate over USB: half a frame plus 0.25 ms for the host, at
/// 1 kHz (src/gcs/link_budget.rs; the realtime report's `compensation.applied_samples`).
const USB_ESTIMATE_SAMPLES: f64 = 0.7587;

#[test]
fn an_estimated_delay_is_compensated_by_the_share_each_law_survives() {
    // The estimate is an upper end: the real delay may be a tenth of a sample (a pty) or all of
    // it (a USB frame). The delay-aware ESO over-compensated chatters — on (47) at a real 0.1
    // samples AIBC + ESO runs at 0.13 V per sample compensating 0.3 and at 9.1 V compensating
    // 0.38; under-compensated it holds down to 0.1 of a real 0.76 — so the ESO laws take a
    // quarter of an estimate (0.19 samples) and hold at both ends; ITSMAIBC's predictor, the
    // other way round (it chatters under-compensated, 5 V per sample compensating 0.38 of 0.76),
    // takes all of it.
    for law in LawKind::ALL {
        let share = law.share_of_estimated_delay();
        let compensated = share * USB_ESTIMATE_SAMPLES;
        for real in [0.1, USB_ESTIMATE_SAMPLES] {
            let r = run(
                config(law, GainSet::Stable, compensated),
                real,
                0.3,
                &sine(),
                1.0,
            );
            assert!(
                r.du_mean_v < 0.5 && r.e_max_mm < 0.05,
                "{law} compensating {compensated:.3} of a real {real} samples: {r:?}"
            );
        }
        if share < 1.0 {
            let whole = run(
                config(law, GainSet::Stable, USB_ESTIMATE_SAMPLES),
                0.1,
                0.3,
                &sine(),
                1.0,
            );
            assert!(
                whole.du_mean_v > 2.0,
                "{law} compensating the whole estimate of a 0.1-sample delay chatters: {whole:?}"
            );
        }
    }
}

#[test]
fn laws_work_at_800_hz_with_the_eso_scaled_to_the_rate() {
    let ts = SamplePeriod::from_rate_hz(800.0).unwrap();
    let scaled = eso::bandwidth_for_rate_hz(ts);
    assert!((scaled - 96.0).abs() < 1e-9);
    for law in LawKind::ALL {
        let c = ControllerConfig {
            sample_period: ts,
            eso_bandwidth_hz: scaled,
            ..config(law, GainSet::Stable, 0.0)
        };
        let r = run(c, 0.0, 0.3, &sine(), 1.0);
        assert!(
            r.e_max_mm < 0.05 && r.du_mean_v < 0.1,
            "{law} at 800 Hz: {r:?}"
        );
    }
    for rate in [900.0, 700.0, 500.0] {
        let ts = SamplePeriod::from_rate_hz(rate).unwrap();
        for law in [LawKind::PidEso, LawKind::AibcEso, LawKind::PidsmcEso] {
            let c = ControllerConfig {
                sample_period: ts,
                eso_bandwidth_hz: eso::bandwidth_for_rate_hz(ts),
                ..config(law, GainSet::Stable, 0.0)
            };
            let r = run(c, 0.0, 0.3, &sine(), 1.0);
            assert!(
                r.e_max_mm < 0.05 && r.du_mean_v < 0.1,
                "{law} at {rate} Hz: {r:?}"
            );
        }
    }
}

#[test]
fn the_paper_eso_is_at_its_limit_at_1_khz() {
    // 150 Hz forward-Euler ESO: fine at 1 kHz, ±10 V chatter at 900 Hz for all three ESO laws.
    let ts = SamplePeriod::from_rate_hz(900.0).unwrap();
    for law in [LawKind::PidEso, LawKind::AibcEso, LawKind::PidsmcEso] {
        let r = run(
            ControllerConfig {
                sample_period: ts,
                ..config(law, GainSet::Stable, 0.0)
            },
            0.0,
            0.3,
            &sine(),
            1.0,
        );
        assert!(r.du_mean_v > 5.0, "{law}: {r:?}");
    }
    // ITSMAIBC has no observer; its own limit lies near 770 Hz.
    for (rate, stable) in [(800.0, true), (720.0, false)] {
        let ts = SamplePeriod::from_rate_hz(rate).unwrap();
        let c = ControllerConfig {
            sample_period: ts,
            ..config(LawKind::Itsmaibc, GainSet::Paper, 0.0)
        };
        let r = run(c, 0.0, 0.3, &sine(), 1.0);
        assert_eq!(r.du_mean_v < 0.1, stable, "itsmaibc at {rate} Hz: {r:?}");
    }
}
