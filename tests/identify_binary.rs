//! `pum-bridge identify` (the real binary) against `pum-mock` (the real binary) over real ptys,
//! on a plant profile this test writes itself — no built-in profile, numbers of its own — in
//! lockstep with one sample of delay. Then the plant file it wrote is used: `track --plant
//! plant.toml --gains auto` on a fresh mock, whose pre-flight predicts the measured run.

mod runtime_support;

use pum_bridge::plant::PlantFile;
use runtime_support::{BridgeArgs, MockProcess, texts};

/// A stage of this test's own: a heavier tool than m663's, a weaker motor, more friction,
/// a narrower hysteresis, slower heat.
const PROFILE: &str = r#"
name = "identify-test-rig"
[nominal]
damping_per_s = 248.4
stiffness_per_s2 = 202.0
force_constant_mm_s2_per_v = 4940.0
[mismatch]
mass_ratio = 1.3
damping_ratio = 1.05
stiffness_ratio = 0.9
[friction]
breakaway_pos_v = 1.2
breakaway_neg_v = 0.9
sliding_pos_v = 0.85
sliding_neg_v = 0.65
stribeck_velocity_mm_s = 1.0
viscous_ratio = 0.03
[hysteresis]
bouc_wen_a = 1.0
width_mm = 0.04
force_v = 0.15
[heat]
time_constant_s = 2.0
velocity_scale_mm_s = 100.0
bias_v = 0.15
force_constant_loss = 0.04
[encoder]
resolution_um = 0.1
[drive]
limit_v = 10.0
force_constant_n_per_v = 0.2
[integration]
sample_period_s = 0.001
substeps_per_sample = 20
"#;

/// `pum-bridge identify` against `mock` over USB into `out`.
fn identify(mock: &MockProcess, out: &std::path::Path) -> std::process::Output {
    BridgeArgs::new("identify", mock).out(out).run()
}

fn relative(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

fn json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn identify_recovers_a_profile_the_test_wrote_and_its_plant_file_drives_track() {
    let tmp = tempfile::tempdir().unwrap();
    let profile = tmp.path().join("rig.toml");
    std::fs::write(&profile, PROFILE).unwrap();
    let profile_arg = profile.display().to_string();
    let mock = MockProcess::start(&["--profile", &profile_arg, "--apply-delay", "1"]);
    let out = tmp.path().join("identify");
    let output = identify(&mock, &out);
    let text = texts(&output);
    assert_eq!(output.status.code(), Some(0), "{text}");
    drop(mock);
    for file in [
        "trace.csv",
        "can.log",
        "serial.log",
        "report.md",
        "report.json",
        "plant.toml",
        "identify.json",
        "fig4_input.svg",
        "fig4_position.png",
        "fig5_friction.svg",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let id = json(&out.join("identify.json"));
    // The keys of the issue, and the truth: nominal × mismatch, per true mass.
    let (m, b, t) = (1.3, 1.05 * 248.4 / 1.3, 4940.0 / 1.3);
    let model = &id["model"];
    let got_b = model["damping_per_s"].as_f64().unwrap();
    let got_t = model["force_constant_mm_s2_per_v"].as_f64().unwrap();
    assert!(model["stiffness_per_s2"].as_f64().is_some());
    println!("b/m {got_b:.1} (true {b:.1}), T/m {got_t:.0} (true {t:.0}), m = {m}");
    assert!(
        relative(got_b, b) < 0.10 && relative(got_t, t) < 0.10,
        "{id}"
    );
    assert!(
        (model["delay_samples"].as_f64().unwrap() - 1.0).abs() < 0.1,
        "{id}"
    );
    let f = &id["friction"];
    for (key, truth) in [("breakaway_pos_v", 1.2), ("breakaway_neg_v", 0.9)] {
        let got = f[key].as_f64().unwrap();
        assert!(relative(got, truth) < 0.15, "{key} {got} vs {truth}");
    }
    assert!(f["sliding_pos_v"].as_f64().is_some() && f["sliding_neg_v"].as_f64().is_some());
    assert!(id["fit_percent"].as_f64().unwrap() >= 90.0, "{id}");
    assert!(
        id["validation_fit_percent"].as_f64().unwrap() >= 90.0,
        "{id}"
    );
    assert!(id["samples"].as_u64().unwrap() > 3000);
    assert!(id["run"]["completed"].as_bool().unwrap());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Identification") && report.contains("fig5_friction"));
    // The run obeyed its window: ±1.5 mm guarded, the stop 1 mm beyond.
    let run = &json(&out.join("report.json"))["runs"][0];
    assert_eq!(run["wave"], "identify");
    assert!(run["completed"].as_bool().unwrap(), "{run}");

    // The plant file: valid, the laws' model, its delay; track with it and auto gains.
    let plant_path = out.join("plant.toml");
    let plant = PlantFile::from_path(&plant_path).unwrap();
    assert_eq!(plant.delay.unwrap().rate_hz, 1000.0);
    let mock = MockProcess::start(&["--profile", &profile_arg, "--apply-delay", "1"]);
    let run_dir = tmp.path().join("track");
    let output = BridgeArgs::new("track", &mock)
        .opt("--plant", plant_path.display())
        .opt("--gains", "auto")
        .opt("--wave", "sine")
        .opt("--freq", 5)
        .opt("--amp", 2)
        .opt("--duration", 2)
        .out(&run_dir)
        .run();
    assert_eq!(output.status.code(), Some(0), "{}", texts(&output));
    let run = &json(&run_dir.join("report.json"))["runs"][0];
    let applied = run["compensation"]["applied_samples"].as_f64().unwrap();
    assert!(
        (applied - plant.delay_samples_at(1000.0).unwrap()).abs() < 1e-12,
        "{run}"
    );
    let p = &run["preflight"];
    assert_eq!(p["verdict"], "pass");
    assert_eq!(p["expected_delay"]["source"], "plant_file");
    let (measured, predicted) = (
        run["e_rms_mm"].as_f64().unwrap(),
        p["e_rms_mm"].as_f64().unwrap(),
    );
    println!("track --plant --gains auto, 5 Hz: e_rms {measured} mm, predicted {predicted} mm");
    assert!(relative(predicted, measured) <= 0.30, "{p} vs {measured}");
    assert!(
        run["controller_description"]
            .as_str()
            .unwrap()
            .contains("instead of (47)"),
        "{run}"
    );
}

/// The plan runs under the cycle's safety rules: an encoder that stops answering in the middle
/// of the square wave stops the motor like in `track`, and nothing is identified from half a
/// run (exit 1, the reason in identify.json, no plant.toml).
#[test]
fn a_sensor_fault_stops_the_plan_and_nothing_is_identified() {
    let mock = MockProcess::start(&["--fault", "drop-frames:node=encoder,at=1.0"]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("identify");
    let output = identify(&mock, &out);
    let text = texts(&output);
    assert_eq!(output.status.code(), Some(1), "{text}");
    assert!(!out.join("plant.toml").exists());
    let id = json(&out.join("identify.json"));
    let error = id["error"].as_str().unwrap();
    assert!(error.contains("did not complete"), "{error}");
    let run = &json(&out.join("report.json"))["runs"][0];
    assert_eq!(run["completed"], false, "{run}");
    assert!(run["stop"]["kind"].as_str().is_some(), "{run}");
    // The drive went to 0 within the fault's rule (the stop's zero cycle is recorded).
    assert!(
        run["stop"]["cycles_to_zero_drive"].as_u64().unwrap() <= 3,
        "{run}"
    );
}
