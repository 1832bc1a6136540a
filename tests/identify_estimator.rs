//! The estimator on data simulated in-process from the mock's plants (`identify::offline`,
//! which drives `pum_device_mock::plant` exactly as the lockstep mock does), on every profile:
//! m663, milder, stronger and the two added for this (heavy-tool, incline), with and without
//! delay, at 1 kHz and at the RS-232 rate of 800 Hz.
//!
//! The targets (issue 12): b/m and T/m of the profile's true linear part (nominal × mismatch,
//! per true mass) within 10 %, the breakaway voltages within 15 %, fit ≥ 90 % on validation.

use pum_bridge::identify::gaps::with_real_time;
use pum_bridge::identify::offline::{run_offline, run_offline_slipping};
use pum_bridge::identify::{IdentifyError, IdentifyPlan, Phase, Recording, identify};
use pum_bridge::plant::PlantFile;
use pum_device_mock::plant::PlantProfile;

const START_MM: f64 = 9.0;

/// (b/m, k/m, T/m) of the profile's true linear part: nominal × mismatch, per true mass.
fn truth(p: &PlantProfile) -> (f64, f64, f64) {
    let m = p.mismatch.mass_ratio;
    (
        p.mismatch.damping_ratio * p.nominal.damping_per_s / m,
        p.mismatch.stiffness_ratio * p.nominal.stiffness_per_s2 / m,
        p.nominal.force_constant_mm_s2_per_v / m,
    )
}

fn relative(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

#[test]
fn every_profile_is_recovered_within_the_targets() {
    let cases = [
        (PlantProfile::m663(), 1000.0, 0.0),
        (PlantProfile::m663(), 1000.0, 1.0),
        (PlantProfile::m663(), 800.0, 1.0),
        (PlantProfile::milder(), 1000.0, 0.5),
        (PlantProfile::stronger(), 1000.0, 1.0),
        (PlantProfile::stronger(), 800.0, 1.0),
        (PlantProfile::heavy_tool(), 1000.0, 1.0),
        (PlantProfile::heavy_tool(), 800.0, 1.0),
        (PlantProfile::incline(), 1000.0, 1.0),
        (PlantProfile::incline(), 800.0, 1.3),
    ];
    println!(
        "{:<16} {:>5} {:>4} | {:>6} {:>6} | {:>6} {:>6} | {:>5} {:>5} | {:>5} {:>5} | {:>5} {:>5} | {:>5} {:>5}",
        "profile",
        "Hz",
        "d",
        "b/m",
        "err%",
        "T/m",
        "err%",
        "Fs+",
        "err%",
        "Fs-",
        "err%",
        "d^",
        "",
        "fit",
        "val"
    );
    for (profile, rate, delay) in cases {
        let plan = IdentifyPlan::new(rate);
        let recording = run_offline(&profile, &plan, delay, START_MM).unwrap();
        let id = identify(&recording, START_MM).unwrap();
        let (b, _k, t) = truth(&profile);
        let n = &id.plant.nominal;
        let f = id.plant.friction.as_ref().unwrap();
        let (eb, et) = (relative(n.damping, b), relative(n.force_constant, t));
        let fs = &profile.friction;
        let (ep, en) = (
            relative(f.breakaway_pos_v, fs.breakaway_pos_v),
            relative(f.breakaway_neg_v, fs.breakaway_neg_v),
        );
        let d = id.plant.delay.unwrap().samples;
        println!(
            "{:<16} {rate:>5} {delay:>4} | {:>6.1} {:>6.2} | {:>6.0} {:>6.2} | {:>5.3} {:>5.1} | {:>5.3} {:>5.1} | {d:>5.2} {:>5} | {:>5.1} {:>5.1}",
            profile.name,
            n.damping,
            eb * 100.0,
            n.force_constant,
            et * 100.0,
            f.breakaway_pos_v,
            ep * 100.0,
            f.breakaway_neg_v,
            en * 100.0,
            "",
            id.fit_percent(),
            id.validation_fit_percent()
        );
        let name = format!("{} at {rate} Hz, delay {delay}", profile.name);
        assert!(
            eb < 0.10 && et < 0.10,
            "{name}: b {} T {}",
            n.damping,
            n.force_constant
        );
        assert!(ep < 0.15 && en < 0.15, "{name}: breakaway {f:?}");
        assert!(
            id.validation_fit_percent() >= 90.0,
            "{name}: {}",
            id.validation_fit_percent()
        );
        assert!(id.fit_percent() >= 90.0, "{name}: {}", id.fit_percent());
        assert!((d - delay).abs() < 0.1, "{name}: delay {d}");
        // The file identify writes reads back to the same model.
        let back = PlantFile::from_toml_str(&id.plant.to_toml(), "plant.toml").unwrap();
        assert_eq!(back, id.plant, "{name}");
    }
}

/// Without friction, hysteresis or heat the model is the linear plant, almost exactly — the
/// estimator's own bias, apart from the physics it models.
#[test]
fn a_linear_plant_is_recovered_to_a_percent() {
    let mut p = PlantProfile::m663();
    p.friction.breakaway_pos_v = 0.0;
    p.friction.breakaway_neg_v = 0.0;
    p.friction.sliding_pos_v = 0.0;
    p.friction.sliding_neg_v = 0.0;
    p.friction.viscous_ratio = 0.0;
    p.hysteresis.force_v = 0.0;
    p.heat.bias_v = 0.0;
    p.heat.force_constant_loss = 0.0;
    let recording = run_offline(&p, &IdentifyPlan::new(1000.0), 1.0, START_MM).unwrap();
    let id = identify(&recording, START_MM).unwrap();
    let (b, k, t) = truth(&p);
    let n = id.plant.nominal;
    assert!(relative(n.damping, b) < 0.01, "{n:?}");
    assert!(relative(n.force_constant, t) < 0.01, "{n:?}");
    assert!(relative(n.stiffness, k) < 0.05, "{n:?}");
    assert!(id.linear.sliding_pos_v.abs() < 0.01 && id.linear.sliding_neg_v.abs() < 0.01);
    assert!(id.validation_fit_percent() > 98.0);
}

/// The hysteresis and the heat are found as the mock has them; the two histories of the
/// sweeps differ by twice the hysteresis force.
#[test]
fn hysteresis_and_heat_are_found_on_m663() {
    let p = PlantProfile::m663();
    let recording = run_offline(&p, &IdentifyPlan::new(1000.0), 1.0, START_MM).unwrap();
    let id = identify(&recording, START_MM).unwrap();
    let h = id.plant.hysteresis.clone().unwrap();
    assert!(relative(h.force_v, p.hysteresis.force_v) < 0.2, "{h:?}");
    assert!(relative(h.width_mm, p.hysteresis.width_mm) < 0.4, "{h:?}");
    let sweeps = id.breakaway.hysteresis_v.unwrap();
    assert!(relative(sweeps, p.hysteresis.force_v) < 0.1, "{sweeps}");
    let heat = id.plant.heat.clone().unwrap();
    assert!(
        relative(heat.time_constant_s, p.heat.time_constant_s) < 0.2,
        "{heat:?}"
    );
    assert!(relative(heat.bias_v, p.heat.bias_v) < 0.2, "{heat:?}");
    // The sweeps: both directions, both histories, the raw breakaway differing by history.
    let s = &id.breakaway.sweeps;
    assert_eq!(s.len(), 12);
    let moved = |dir: f64, hist: f64| {
        s.iter()
            .rev()
            .filter(|x| x.direction == dir && x.history == hist)
            .find_map(|x| x.raw_v)
            .unwrap()
    };
    assert!(moved(1.0, 1.0) - moved(1.0, -1.0) > 0.3);
    assert!(moved(-1.0, -1.0) - moved(-1.0, 1.0) > 0.3);
}

#[test]
fn a_recording_without_its_segments_is_refused() {
    let p = PlantProfile::m663();
    let mut recording = run_offline(&p, &IdentifyPlan::new(1000.0), 0.0, START_MM).unwrap();
    let cut = recording
        .phase
        .iter()
        .position(|p| *p == Phase::Validation)
        .unwrap();
    let mut short = Recording {
        sample_period_s: recording.sample_period_s,
        phase: recording.phase[..cut].to_vec(),
        u_v: recording.u_v[..cut].to_vec(),
        y_mm: recording.y_mm[..cut].to_vec(),
        filled: recording.filled[..cut].to_vec(),
    };
    assert_eq!(
        identify(&short, START_MM).unwrap_err(),
        IdentifyError::MissingPhase {
            phase: "validation"
        }
    );
    short.u_v.pop();
    assert!(matches!(
        identify(&short, START_MM),
        Err(IdentifyError::Ragged { .. })
    ));
    // A stage that never breaks away below 3 V towards −x.
    recording
        .u_v
        .iter_mut()
        .zip(&recording.phase)
        .for_each(|(u, ph)| {
            if *ph == Phase::Sweep && *u < 0.0 {
                *u = 0.0;
            }
        });
    let stuck: Vec<f64> = recording.y_mm.clone();
    let mut y = stuck;
    let mut frozen = None;
    for (k, ph) in recording.phase.iter().enumerate() {
        if *ph == Phase::Sweep && recording.u_v[k] == 0.0 {
            let at = *frozen.get_or_insert(y[k]);
            y[k] = at;
        } else {
            frozen = None;
        }
    }
    recording.y_mm = y;
    assert!(matches!(
        identify(&recording, START_MM),
        Err(IdentifyError::NoBreakaway {
            direction: "towards −x",
            ..
        })
    ));
}

/// A host that holds the loop: five slips of 30 ms in the estimation segment, one in the
/// validation segment (the live cycle slips its deadlines, the box keeps the last drive). Read
/// by cycle, the recording puts 31 ms of motion into one sample; with the gaps filled from the
/// sample instants and left out of the regression the targets hold.
#[test]
fn a_host_that_slips_the_loop_is_identified_on_real_time() {
    let profile = PlantProfile::m663();
    let plan = IdentifyPlan::new(1000.0);
    let plain = run_offline(&profile, &plan, 1.0, START_MM).unwrap();
    let estimation = plain
        .runs(Phase::Estimation)
        .into_iter()
        .max_by_key(|r| r.len())
        .unwrap();
    let validation = plain
        .runs(Phase::Validation)
        .into_iter()
        .max_by_key(|r| r.len())
        .unwrap();
    let step = estimation.len() as u64 / 6;
    let mut slips: Vec<(u64, f64)> = (1..=5)
        .map(|i| (estimation.start as u64 + i * step, 0.030))
        .collect();
    slips.push((validation.start as u64 + validation.len() as u64 / 2, 0.030));
    let (by_cycle, instants) =
        run_offline_slipping(&profile, &plan, 1.0, START_MM, &slips).unwrap();
    let filled = with_real_time(&by_cycle, &instants);
    assert_eq!(
        filled.len(),
        by_cycle.len() + 6 * 30,
        "30 samples filled per slip"
    );
    assert_eq!(filled.filled.iter().filter(|f| **f).count(), 6 * 30);

    let (b, _k, t) = truth(&profile);
    // (relative error of b/m, of T/m, validation fit %), printed.
    let errors = |label: &str, id: &pum_bridge::identify::Identification| {
        let n = &id.plant.nominal;
        let (eb, et) = (relative(n.damping, b), relative(n.force_constant, t));
        let val = id.validation_fit_percent();
        println!(
            "{label}: b/m {:.1} ({:.1} %), T/m {:.0} ({:.1} %), validation {val:.1} %",
            n.damping,
            eb * 100.0,
            n.force_constant,
            et * 100.0
        );
        (eb, et, val)
    };
    let (eb, et, val) = errors("gaps filled", &identify(&filled, START_MM).unwrap());
    assert!(eb < 0.10 && et < 0.10, "b/m {eb}, T/m {et}");
    assert!(val >= 90.0, "validation {val}");

    // The same recording read by cycle, as before: what the filling is for.
    match identify(&by_cycle, START_MM) {
        Ok(naive) => {
            let (nb, nt, nval) = errors("by cycle", &naive);
            assert!(
                nb.max(nt) > eb.max(et) && nval < val,
                "reading by cycle was no worse: the test would not see the gaps"
            );
        }
        Err(e) => println!("by cycle: refused ({e})"),
    }
}
