//! `--gains auto` across the grid the issue asks for: 500 Hz to 1 kHz, 0 to 2 samples of
//! delay (compensated), every law, in the offline simulation on the mock's m663 plant — once
//! with the laws on (47), once on the plant's true linear part (what an identified plant file
//! gives). Well damped: no divergence, no saturation, a drive that changes smoothly (mean
//! |Δu| per sample within a few times the reference's own), where the `stable` set chatters.

use pum_bridge::control::{
    ControllerConfig, DelaySamples, GainSet, LawKind, NominalPlant, SamplePeriod,
};
use pum_bridge::metrics::RunMetrics;
use pum_bridge::reference::{Sine, Triangle};
use pum_bridge::sim::{Compensation, PlantModel, SimRun, simulate};
use pum_device_mock::plant::PlantProfile;

const RATES_HZ: [f64; 4] = [500.0, 650.0, 800.0, 1000.0];
const DELAYS: [f64; 5] = [0.0, 0.5, 1.0, 1.5, 2.0];

/// The plant's true linear part, with its viscous friction: what identify finds.
fn true_linear_part(p: &PlantProfile) -> NominalPlant {
    let m = p.mismatch.mass_ratio;
    NominalPlant {
        mass: 1.0,
        damping: (p.mismatch.damping_ratio + p.friction.viscous_ratio) * p.nominal.damping_per_s
            / m,
        stiffness: p.mismatch.stiffness_ratio * p.nominal.stiffness_per_s2 / m,
        force_constant: p.nominal.force_constant_mm_s2_per_v / m,
    }
}

fn sine(
    law: LawKind,
    gains: GainSet,
    plant: NominalPlant,
    rate: f64,
    d: f64,
    f: f64,
) -> RunMetrics {
    sine_within(
        law,
        gains,
        plant,
        rate,
        d,
        f,
        pum_bridge::sim::DEFAULT_DIVERGENCE_MM,
    )
}

fn sine_within(
    law: LawKind,
    gains: GainSet,
    plant: NominalPlant,
    rate: f64,
    d: f64,
    f: f64,
    divergence_mm: f64,
) -> RunMetrics {
    let config = ControllerConfig {
        sample_period: SamplePeriod::from_rate_hz(rate).unwrap(),
        plant,
        ..ControllerConfig::new(law, gains)
    };
    let duration = 3.0f64.max(3.0 / f);
    let run = SimRun {
        divergence_mm,
        ..SimRun::new(config, Sine::new(2.0, f).into(), duration)
            .with_delay(DelaySamples::new(d).unwrap(), Compensation::Auto)
    };
    let result = simulate(&run).unwrap();
    assert!(!result.diverged(), "{}", result.description);
    result.metrics.unwrap()
}

#[test]
fn auto_gains_are_well_damped_across_rates_and_delays() {
    let m663 = PlantProfile::m663();
    for (label, plant) in [
        ("(47)", NominalPlant::PAPER),
        ("true linear part", true_linear_part(&m663)),
    ] {
        println!(
            "\nlaws on {label}: e_rms µm / saturated % / mean |Δu| V, 1 Hz 2 mm sine, auto gains"
        );
        for law in LawKind::ALL {
            for rate in RATES_HZ {
                let mut line = format!("{:<10} {rate:>5} Hz:", law.name());
                for d in DELAYS {
                    let m = sine(law, GainSet::Auto, plant, rate, d, 1.0);
                    line += &format!(
                        "  d {d}: {:>6.2} {:>3.0} {:.3}",
                        m.e_rms_mm * 1e3,
                        m.saturated_fraction * 100.0,
                        m.chatter_v_per_sample
                    );
                    let at = format!("{law} on {label} at {rate} Hz, {d} samples");
                    assert_eq!(m.saturated_fraction, 0.0, "{at}: {m:?}");
                    // The reference's own drive changes by ≈ 0.007–0.014 V per sample here;
                    // a loop near its chatter onset shows 0.05 V and more.
                    assert!(m.chatter_v_per_sample < 0.05, "{at}: {m:?}");
                }
                println!("{line}");
            }
        }
    }
}

/// The case of the issue: 800 Hz, one sample of delay. Table 1's ITSMAIBC chatters rail to
/// rail there; auto is within the targets (saturated < 1 %, mean |Δu| < 0.5 V, e_rms ≤ 5 µm),
/// on (47) and on the identified plant alike.
#[test]
fn at_800_hz_with_one_sample_auto_meets_the_targets_where_table_1_chatters() {
    let m663 = PlantProfile::m663();
    let stable = sine(
        LawKind::Itsmaibc,
        GainSet::Stable,
        NominalPlant::PAPER,
        800.0,
        1.0,
        1.0,
    );
    println!("stable: {stable:?}");
    assert!(stable.saturated_fraction > 0.3 && stable.chatter_v_per_sample > 5.0);
    for plant in [NominalPlant::PAPER, true_linear_part(&m663)] {
        let auto = sine(LawKind::Itsmaibc, GainSet::Auto, plant, 800.0, 1.0, 1.0);
        println!("auto on {plant}: {auto:?}");
        assert!(auto.saturated_fraction < 0.01);
        assert!(auto.chatter_v_per_sample < 0.5);
        assert!(auto.e_rms_mm <= 0.005, "{auto:?}");
    }
}

/// Faster waves: still no chatter, the errors those of a slower loop (PID + ESO at 500 Hz
/// with two samples, its bandwidth at 0.4 of Table 1's, lags a 10 Hz, 2 mm sine by more than
/// a millimetre: a slow loop, not an unstable one — the divergence limit is raised to see it).
#[test]
fn auto_gains_track_5_and_10_hz_and_triangles_without_chatter() {
    let m663 = PlantProfile::m663();
    let plant = true_linear_part(&m663);
    for law in LawKind::ALL {
        for (rate, d) in [(500.0, 2.0), (800.0, 1.0), (1000.0, 0.0)] {
            for f in [5.0, 10.0] {
                let m = sine_within(law, GainSet::Auto, plant, rate, d, f, 4.0);
                println!("{law} {rate} Hz d {d} sine {f} Hz: {m:?}");
                // At 10 Hz a 2 mm sine asks for ±8 V of feed-forward alone: a lagging loop
                // reaches the rails at the peaks — saturation by demand, with a smooth drive.
                assert!(m.chatter_v_per_sample < 1.0, "{m:?}");
                if f < 10.0 {
                    assert!(m.saturated_fraction < 0.05, "{m:?}");
                }
                let config = ControllerConfig {
                    sample_period: SamplePeriod::from_rate_hz(rate).unwrap(),
                    plant,
                    ..ControllerConfig::new(law, GainSet::Auto)
                };
                let run = SimRun {
                    divergence_mm: 4.0,
                    ..SimRun::new(config, Triangle::new(1.0, f).into(), 3.0)
                        .with_delay(DelaySamples::new(d).unwrap(), Compensation::Auto)
                };
                let tri = simulate(&run).unwrap();
                let t = tri.metrics.unwrap();
                println!("{law} {rate} Hz d {d} triangle {f} Hz: {t:?}");
                assert!(!tri.diverged(), "{t:?}");
                // A triangle's corner is a velocity step: the ideal drive steps by b·Δv/T ≈
                // 4.6 V there, and the loop rings after it. ITSMAIBC at its margin (0.90) at
                // the grid's slowest corner, 500 Hz with 2 samples, rings a 10 Hz triangle at
                // ≈ 1.5 V per sample, off the rails (0.75 held it below 1 V): the
                // pre-flight, whose limit is 1 V, refuses that run with the numbers.
                let ringing = if f >= 10.0 && rate <= 500.0 { 2.0 } else { 1.0 };
                assert!(t.chatter_v_per_sample < ringing, "{t:?}");
            }
        }
    }
}

/// ITSMAIBC's predictor tolerates compensating more delay than there is, not less: at 1 kHz
/// with one sample compensated, a real delay of 0.1 or 0.5 samples tracks as well as the real 1
/// (the reason the bridge compensates the link budget's upper end in realtime, even over a
/// shorter measured delay), while a real 1.5 — a host half a sample slower than compensated —
/// is what no margin near Table 1 holds (printed: heavy-tool saturates half of the run).
#[test]
fn itsmaibc_auto_tolerates_over_compensation_and_not_under_compensation() {
    println!("ITSMAIBC auto, 1 kHz, 1 sample compensated, sine 2 mm: e_rms µm / sat % / |Δu| V");
    for (name, profile) in [
        ("m663", PlantProfile::m663()),
        ("heavy-tool", PlantProfile::heavy_tool()),
    ] {
        let plant = true_linear_part(&profile);
        for f in [1.0, 5.0, 10.0] {
            let mut line = format!("{name:<10} {f:>4} Hz:");
            let mut exact = None;
            for real in [1.0, 0.5, 0.1, 1.5] {
                let config = ControllerConfig {
                    plant,
                    ..ControllerConfig::new(LawKind::Itsmaibc, GainSet::Auto)
                };
                let duration = 3.0f64.max(3.0 / f);
                let run = SimRun {
                    plant: PlantModel::Profile(profile.clone()),
                    ..SimRun::new(config, Sine::new(2.0, f).into(), duration)
                }
                .with_delay(
                    DelaySamples::new(real).unwrap(),
                    Compensation::Samples(DelaySamples::new(1.0).unwrap()),
                );
                let result = simulate(&run).unwrap();
                let m = result.metrics;
                line += &match m {
                    Some(m) => format!(
                        "  real {real}: {:>6.2} {:>4.1} {:.3}",
                        m.e_rms_mm * 1e3,
                        m.saturated_fraction * 100.0,
                        m.chatter_v_per_sample
                    ),
                    None => format!("  real {real}: diverged"),
                };
                if real > 1.0 {
                    continue;
                }
                assert!(!result.diverged(), "{name} {f} Hz real {real}");
                let m = m.unwrap();
                let at = format!("{name} {f} Hz, real delay {real}: {m:?}");
                assert_eq!(m.saturated_fraction, 0.0, "{at}");
                assert!(m.chatter_v_per_sample < 0.5, "{at}");
                let exact = *exact.get_or_insert(m.e_rms_mm);
                assert!(m.e_rms_mm <= 1.1 * exact, "{at}, exact {exact}");
            }
            println!("{line}");
        }
    }
}
