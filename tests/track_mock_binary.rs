//! `pum-bridge track` (the real binary) against `pum-mock` (the real binary, a separate process)
//! over real ptys: the run folder is complete and well-formed, and in lockstep the full stack
//! gives the tracking errors of the in-process simulation of the same configuration — with no
//! delay, and with one sample of delay on both sides (mock `--apply-delay 1`, bridge
//! `--compensate 1`, simulation delay 1 compensated).

mod runtime_support;

use pum_bridge::control::{ControllerConfig, DelaySamples, GainSet, LawKind};
use pum_bridge::reference::{Reference, Sine, Triangle};
use pum_bridge::sim::{Compensation, SimRun, simulate};
use runtime_support::{BridgeArgs, Folder, MockProcess, assert_settled, texts};

/// Where the mock's stage rests at power-on (and the run starts).
const START_MM: f64 = 9.0;

/// The in-process simulation of the same run, in the stage coordinates the full stack works in
/// (the plant's zero at the mock's start, the reference and the law's origin around it).
fn stage_run(config: ControllerConfig, reference: Reference, duration_s: f64) -> SimRun {
    SimRun {
        origin_mm: START_MM,
        stage_zero_mm: START_MM,
        ..SimRun::new(config, reference, duration_s)
    }
}

/// `track` in free pace into `out`, then `extra`.
fn track(mock: &MockProcess, out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    BridgeArgs::new("track", mock)
        .opt("--pace", "free")
        .out(out)
        .extend(extra)
        .run()
}

/// The full stack's e_rms and e_max against the simulation's: within 2 %, and the traces
/// compared count by count.
fn compare(folder: &Folder, sim: &pum_bridge::sim::SimResult) -> (f64, f64, bool) {
    let run = folder.run();
    let e_rms = run["e_rms_mm"].as_f64().expect("e_rms_mm");
    let e_max = run["e_max_mm"].as_f64().expect("e_max_mm");
    let m = sim.metrics.expect("simulation metrics");
    assert_eq!(run["start_position_mm"], START_MM);
    // The experiment's rows; the run's end (the phase `end`) follows them.
    let experiment = folder
        .trace
        .phase
        .iter()
        .take_while(|p| *p == "track")
        .count();
    assert_eq!(run["experiment_cycles"].as_u64(), Some(experiment as u64));
    let identical = experiment == sim.trace.len()
        && folder
            .trace
            .position_mm
            .iter()
            .zip(&sim.trace)
            .all(|(y, row)| (y * 1e4).round() as i64 == (row.position_mm * 1e4).round() as i64)
        && folder
            .trace
            .smo
            .iter()
            .zip(&sim.trace)
            .all(|(a, row)| *a == row.smo);
    if let Some(k) = (0..folder.trace.len().min(sim.trace.len())).find(|&k| {
        (folder.trace.position_mm[k] * 1e4).round() as i64
            != (sim.trace[k].position_mm * 1e4).round() as i64
            || folder.trace.smo[k] != sim.trace[k].smo
    }) {
        println!(
            "first difference at k = {k}: stack {} mm / {} counts, simulation {} mm / {} counts",
            folder.trace.position_mm[k],
            folder.trace.smo[k],
            sim.trace[k].position_mm,
            sim.trace[k].smo
        );
    }
    println!(
        "full stack e_rms {e_rms:.6} e_max {e_max:.6} | simulation e_rms {:.6} e_max {:.6} | identical traces: {identical}",
        m.e_rms_mm, m.e_max_mm
    );
    assert!(
        (e_rms - m.e_rms_mm).abs() <= 0.02 * m.e_rms_mm,
        "e_rms {e_rms} vs simulated {}",
        m.e_rms_mm
    );
    assert!(
        (e_max - m.e_max_mm).abs() <= 0.02 * m.e_max_mm,
        "e_max {e_max} vs simulated {}",
        m.e_max_mm
    );
    assert_eq!(run["samples"].as_u64(), Some(m.samples as u64));
    (e_rms, e_max, identical)
}

#[test]
fn track_writes_a_complete_run_folder_and_equals_the_simulation() {
    let mock = MockProcess::start(&[]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = track(
        &mock,
        &out,
        &[
            "--wave",
            "sine",
            "--freq",
            "5",
            "--amp",
            "2",
            "--duration",
            "2",
            "--controller",
            "itsmaibc",
            "--gains",
            "stable",
        ],
    );
    assert_eq!(output.status.code(), Some(0), "{}", texts(&output));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains(&format!("run folder: {}", out.display())),
        "{stdout}"
    );
    let folder = Folder::read(&out, &["tracking", "error", "drive"]);
    // One row per cycle: 2 s at 1 kHz, then the end (src/runtime/track_end.rs): 50 ms to the
    // peak at 2.05 s, 100 ms back to the start, 200 ms of hold.
    // Then the settle: 0 V from the next cycle on, watched until it took effect.
    let settle = assert_settled(&folder.trace, 2000 + 350, "settle");
    assert!(folder.trace.phase[..2000].iter().all(|p| p == "track"));
    assert!(folder.trace.phase[2000..2350].iter().all(|p| p == "end"));
    assert_eq!(folder.run()["experiment_cycles"], 2000);
    assert_eq!(folder.run()["planned_cycles"], 2350);
    // The end: the reference reaches the peak, then the start; the slider follows it back and
    // rests there under a drive friction holds.
    let last = folder.trace.len() - 1;
    assert!((folder.trace.reference_mm[2050] - (START_MM + 2.0)).abs() < 1e-9);
    assert_eq!(folder.trace.reference_mm[last], START_MM);
    // Over the hold the law hunts against stick-slip friction: ±2.5 µm around the start under
    // less than 1 V (measured 8.9982…9.0025 mm); the zero drive leaves the slider there.
    let hold = last - 100..=last;
    assert!(
        folder.trace.position_mm[hold.clone()]
            .iter()
            .all(|y| (y - START_MM).abs() < 0.005),
        "back at the start: {:?} mm",
        &folder.trace.position_mm[hold.clone()]
    );
    assert!(
        folder.trace.u_volts[hold.clone()]
            .iter()
            .all(|u| u.abs() < 1.5),
        "no more than friction's worth of drive in the hold: {:?} V",
        &folder.trace.u_volts[hold]
    );
    assert!(
        folder
            .trace
            .latency_us
            .iter()
            .filter(|l| l.is_some())
            .count()
            > 1990
    );
    // Every cycle's drive went over the line (the settle's zeros too), plus the setup's and the
    // shutdown's SMO 1 0.
    assert_eq!(
        folder.smo_lines(),
        2350 + settle + 2,
        "SMO lines in serial.log"
    );
    // SYNC + two TPDOs per cycle on the bus (and the setup's SYNC, NMT, heartbeats).
    let syncs = std::fs::read_to_string(out.join("can.log"))
        .unwrap()
        .lines()
        .filter(|l| l.contains(" 080#"))
        .count();
    assert_eq!(
        syncs,
        2350 + settle + 1,
        "SYNCs in can.log (the settle's and the first samples' SYNC too)"
    );
    assert!(folder.can_lines > 3 * 2350);
    let run = folder.run();
    for key in [
        "wave",
        "frequency_hz",
        "amplitude_mm",
        "controller",
        "gains",
        "rate_hz",
        "e_rms_mm",
        "e_max_mm",
        "samples",
        "timing",
        "recorder_dropped",
    ] {
        assert!(!run[key].is_null(), "report.json lacks {key}");
    }
    assert_eq!(run["wave"], "sine");
    assert_eq!(run["controller"], "itsmaibc");
    assert_eq!(run["gains"], "stable");
    assert_eq!(run["rate_hz"], 1000.0);
    assert_eq!(run["recorder_dropped"], 0);
    assert_eq!(run["completed"], true);
    assert!(folder.report["surgery"].is_null());
    let timing = &run["timing"];
    for key in [
        "period_jitter_us_p99",
        "latency_us_p50",
        "latency_us_p99",
        "late_samples",
        "missing_samples",
    ] {
        assert!(!timing[key].is_null(), "timing lacks {key}");
    }
    assert_eq!(timing["missing_samples"], 0);
    assert_eq!(timing["real_time"], false, "free pace is not real time");
    assert!(folder.report_md.contains("C-867.160"));
    assert!(folder.report_md.contains("NOT real-time"));
    // The shutdown: output 0 and ERR? after the run, servo left off.
    let shutdown = run["shutdown"]["steps"].to_string();
    assert!(shutdown.contains("SMO 1 0: output 0"), "{shutdown}");
    assert!(shutdown.contains("servo left off"), "{shutdown}");
    assert_eq!(run["shutdown"]["final_error_code"], 0);

    let config = ControllerConfig::new(LawKind::Itsmaibc, GainSet::Stable);
    let sine = Sine {
        offset_mm: START_MM,
        ..Sine::new(2.0, 5.0)
    };
    let sim = simulate(&stage_run(config, sine.into(), 2.0)).unwrap();
    let (_, _, identical) = compare(&folder, &sim);
    assert!(
        identical,
        "the mock and the simulation share DrivenStage and ClosedLoop: the traces must be identical"
    );
}

#[test]
fn one_sample_of_delay_on_both_sides_matches_the_simulation() {
    let mock = MockProcess::start(&["--apply-delay", "1"]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = track(
        &mock,
        &out,
        &[
            "--wave",
            "triangle",
            "--freq",
            "1",
            "--amp",
            "2",
            "--duration",
            "2",
            "--controller",
            "itsmaibc",
            "--compensate",
            "1",
        ],
    );
    assert_eq!(output.status.code(), Some(0), "{}", texts(&output));
    let folder = Folder::read(&out, &["tracking", "error", "drive"]);
    assert_eq!(folder.run()["compensation"]["applied_samples"], 1.0);
    let config = ControllerConfig::new(LawKind::Itsmaibc, GainSet::Stable);
    let triangle = Triangle {
        offset_mm: START_MM,
        ..Triangle::new(2.0, 1.0)
    };
    let sim = simulate(
        &stage_run(config, triangle.into(), 2.0).with_delay(DelaySamples::ONE, Compensation::Auto),
    )
    .unwrap();
    let (_, _, identical) = compare(&folder, &sim);
    assert!(
        identical,
        "delay 1 on both sides: the traces must be identical"
    );
    // In plant coordinates the simulation differs from the stack in the last bit (counts × 10⁻⁴
    // against (counts + 90000) / 10⁴ − 9): here that flips one SMO rounding at k = 1722, and
    // the errors still agree within 2 %.
    let plant = simulate(
        &SimRun::new(config, Reference::from(Triangle::new(2.0, 1.0)), 2.0)
            .with_delay(DelaySamples::ONE, Compensation::Auto),
    )
    .unwrap();
    let m = plant.metrics.unwrap();
    let e_max = folder.run()["e_max_mm"].as_f64().unwrap();
    assert!(
        (e_max - m.e_max_mm).abs() <= 0.02 * m.e_max_mm,
        "{e_max} vs {}",
        m.e_max_mm
    );
    // Without the compensation the same delay gives another (worse) run: the delay is real.
    let mock = MockProcess::start(&["--apply-delay", "1"]);
    let out = tmp.path().join("uncompensated");
    let output = track(
        &mock,
        &out,
        &[
            "--wave",
            "triangle",
            "--freq",
            "1",
            "--amp",
            "2",
            "--duration",
            "2",
            "--controller",
            "itsmaibc",
            "--compensate",
            "off",
        ],
    );
    // The pre-flight knows the delay (the lockstep mock states it) and predicts what it does
    // uncompensated: it refuses the run before any motion (runtime/preflight.rs).
    assert_eq!(output.status.code(), Some(2), "{}", texts(&output));
    assert!(texts(&output).contains("pre-flight"), "{}", texts(&output));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let preflight = &report["runs"][0]["preflight"];
    assert_eq!(preflight["verdict"], "refused", "{preflight}");
    assert_eq!(preflight["expected_delay"]["samples"], 1.0);
    assert_eq!(preflight["compensated_samples"], 0.0);
    // Overridden, the run shows what the prediction said: the delay is real.
    let out = tmp.path().join("uncompensated-anyway");
    let args = [
        "--wave",
        "triangle",
        "--freq",
        "1",
        "--amp",
        "2",
        "--duration",
        "2",
        "--controller",
        "itsmaibc",
        "--compensate",
        "off",
        "--no-preflight",
    ];
    let output = track(&mock, &out, &args);
    let folder_off = Folder::read(&out, &[]);
    let e_off = folder_off.run()["e_rms_mm"].as_f64();
    let e_on = folder.run()["e_rms_mm"].as_f64().unwrap();
    println!(
        "delay 1: compensated e_rms {e_on:.6}, uncompensated {e_off:?} (exit {:?})",
        output.status.code()
    );
    assert!(
        output.status.code() == Some(1) || e_off.is_some_and(|e| e > e_on),
        "an uncompensated sample of delay must hurt ITSMAIBC: {}",
        texts(&output)
    );
}

/// Runs back to back on one mock start where the first did: the end of a run brings the
/// slider to rest at its start before the output goes to 0 (src/runtime/track_end.rs). Cut off
/// at full speed instead (the reference at the start going up at 62.8 mm/s), the slider coasted
/// 87 µm per run (9.0000, 9.0870, 9.1733 mm) and walked towards the limit.
#[test]
fn consecutive_track_runs_start_where_the_first_did() {
    let mock = MockProcess::start(&[]);
    let tmp = tempfile::tempdir().unwrap();
    let mut starts = Vec::new();
    for (i, wave) in ["sine", "triangle", "sine"].iter().enumerate() {
        let out = tmp.path().join(format!("run{i}"));
        let output = track(
            &mock,
            &out,
            &[
                "--wave",
                wave,
                "--freq",
                "5",
                "--amp",
                "2",
                "--duration",
                "1",
            ],
        );
        assert_eq!(output.status.code(), Some(0), "{}", texts(&output));
        let folder = Folder::read(&out, &[]);
        starts.push(folder.run()["start_position_mm"].as_f64().unwrap());
    }
    println!("start positions: {starts:?} mm");
    assert_eq!(starts[0], START_MM);
    for s in &starts[1..] {
        assert!(
            (s - START_MM).abs() < 0.005,
            "each run ends at rest at its start: {starts:?}"
        );
    }
}
