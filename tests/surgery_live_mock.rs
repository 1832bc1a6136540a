//! `pum-bridge surgery` live (the real binary) against the mock's membrane scenario (the mock
//! in this process, for its ground truth), over real ptys, free pace on the lockstep mock:
//! the nominal ventilation-tube run, an early tear, no contact within travel, over-force, and
//! sensor loss during the incision — each with the right outcome, reason and retract.

mod runtime_support;

use pum_device_mock::{Fault, MembraneParams, MockConfig, MockHandle, Scenario, TruthSample};
use runtime_support::{BridgeArgs, Folder, texts};

const TS: f64 = 1e-3;

struct Run {
    status: Option<i32>,
    folder: Folder,
    truth: Vec<TruthSample>,
    output: std::process::Output,
}

fn surgery(scenario: Scenario, faults: &[&str]) -> Run {
    let mock: MockHandle = pum_device_mock::start(MockConfig {
        scenario,
        faults: faults
            .iter()
            .map(|f| f.parse::<Fault>().expect("fault"))
            .collect(),
        ..MockConfig::default()
    })
    .expect("mock");
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = BridgeArgs::new("surgery", &mock)
        .opt(
            "--procedure",
            concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/vta-surgery.toml"),
        )
        .opt("--pace", "free")
        .out(&out)
        .run();
    let truth = mock.truth();
    drop(mock);
    println!("{}", texts(&output));
    let folder = Folder::read(&out, &["tracking", "error", "drive", "force", "procedure"]);
    std::mem::forget(tmp);
    Run {
        status: output.status.code(),
        folder,
        truth,
        output,
    }
}

fn phases(run: &Run) -> Vec<String> {
    run.folder.report["surgery"]["phases"]
        .as_array()
        .expect("phases")
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_owned())
        .collect()
}

fn membrane(tear_n: Option<f64>, stiffness_n_per_mm: f64) -> Scenario {
    Scenario::Membrane(MembraneParams {
        stiffness_n_per_mm,
        tear_force_n: tear_n,
        ..MembraneParams::pe_film(Scenario::DEFAULT_MEMBRANE_AT_MM)
    })
}

/// The last position of the trace is back near the start (the retract ran).
fn retracted(run: &Run) -> bool {
    let y = *run.folder.trace.position_mm.last().unwrap();
    (y - 9.0).abs() < 0.02
}

#[test]
fn the_nominal_procedure_completes_and_triggers_at_the_mocks_crossing() {
    let run = surgery(Scenario::default_membrane(), &[]);
    assert_eq!(run.status, Some(0), "{}", texts(&run.output));
    let s = &run.folder.report["surgery"];
    assert_eq!(s["outcome"], "completed");
    assert_eq!(
        phases(&run),
        [
            "approach",
            "myringotomy",
            "tube-insertion",
            "dwell",
            "retract"
        ]
    );
    // The truth has one sample per SYNC: the setup's first-samples SYNC, then one per cycle.
    let offset = run.truth.len() - run.folder.trace.len();
    let crossing = run
        .truth
        .iter()
        .position(|t| t.force_n >= 0.03)
        .expect("the true force crosses 0.03 N")
        - offset;
    let contact_k = (s["contact_time_s"].as_f64().unwrap() / TS).round() as usize;
    // The approach's trigger debounces over 3 samples: it fires on the third sample at or above.
    println!("true crossing at cycle {crossing}, trigger at cycle {contact_k}");
    assert!(
        contact_k.abs_diff(crossing + 2) <= 1,
        "trigger at {contact_k}, true crossing at {crossing} (+2 for the debounce)"
    );
    let f = s["force_at_trigger_n"].as_f64().unwrap();
    assert!((0.03..0.04).contains(&f), "{f}");
    assert!(run.folder.trace.phase.iter().any(|p| p == "myringotomy"));
    assert!(retracted(&run));
    assert_eq!(run.folder.run()["recorder_dropped"], 0);
    // The window the report shows is the one enforced: the procedure's limits first.
    assert!(
        run.folder
            .report_md
            .contains("| position window | 8.5000…11.5000 mm, the procedure's limits"),
        "{}",
        run.folder.report_md
    );
}

#[test]
fn an_early_tear_aborts_and_retracts() {
    let run = surgery(membrane(Some(0.02), 0.3), &[]);
    assert_eq!(run.status, Some(1), "{}", texts(&run.output));
    let s = &run.folder.report["surgery"];
    assert_eq!(s["outcome"], "aborted");
    let reason = s["abort_reason"].as_str().unwrap();
    assert!(reason.contains("early tear"), "{reason}");
    assert_eq!(
        phases(&run),
        ["approach", "on_abort.hold", "on_abort.retract"]
    );
    assert!(retracted(&run), "the retract brought the tool back");
    assert!(run.folder.serial_log.contains("-> <0x18>"), "#24 went out");
    assert!(String::from_utf8_lossy(&run.output.stderr).contains("early tear"));
}

#[test]
fn no_contact_within_travel_aborts_and_retracts() {
    let run = surgery(Scenario::Free, &[]);
    assert_eq!(run.status, Some(1), "{}", texts(&run.output));
    let s = &run.folder.report["surgery"];
    let reason = s["abort_reason"].as_str().unwrap();
    assert!(
        reason.contains("no contact within the approach"),
        "{reason}"
    );
    assert!(s["contact_time_s"].is_null());
    assert!(retracted(&run));
}

#[test]
fn over_force_aborts_and_retracts() {
    // A stiff membrane that never tears: the incision pushes the force past force_max_n.
    let run = surgery(membrane(None, 10.0), &[]);
    assert_eq!(run.status, Some(1), "{}", texts(&run.output));
    let s = &run.folder.report["surgery"];
    let reason = s["abort_reason"].as_str().unwrap();
    assert!(reason.contains("above the limit 0.3 N"), "{reason}");
    assert!(s["peak_force_n"].as_f64().unwrap() > 0.3);
    assert!(retracted(&run));
}

#[test]
fn sensor_loss_during_the_incision_aborts_without_a_blind_retract() {
    // Contact comes at about 1.15 s of procedure time; the incision lasts 0.35 s from there.
    let run = surgery(
        Scenario::default_membrane(),
        &["drop-frames:node=force,at=1.35"],
    );
    assert_eq!(run.status, Some(1), "{}", texts(&run.output));
    let s = &run.folder.report["surgery"];
    let reason = s["abort_reason"].as_str().unwrap();
    assert!(
        reason.contains("sensor reading lost during the incision"),
        "{reason}"
    );
    let names = phases(&run);
    assert_eq!(names[..2], ["approach", "myringotomy"]);
    assert!(!names.iter().any(|n| n == "on_abort.retract"), "{names:?}");
    assert!(!retracted(&run), "no retract without the force sensor");
    // The drive stayed 0 after the abort.
    let abort_k = run
        .folder
        .trace
        .phase
        .iter()
        .position(|p| p.starts_with("on_abort") || p == "stopped")
        .unwrap();
    assert!(run.folder.trace.smo[abort_k..].iter().all(|&v| v == 0));
}
