//! Ctrl-C before the motion: at every stage of the setup, from the first check to the last step
//! before the first SYNC, a SIGINT means nothing moves — the real `pum-bridge` binary against
//! the mock in this process, whose ground truth shows the drive the plant got.
//!
//! The bridge's test seam `PUM_BRIDGE_PAUSE_AFTER=<stage>` (src/runtime/setup.rs) holds the
//! setup 400 ms after one stage and says so on stderr; the test sends SIGINT when it reads that
//! line, so the signal lands in exactly that window. Each case checks: exit 1 with the
//! "before the motion began; nothing moved" line, no nonzero `SMO` in serial.log, every truth
//! sample of the mock at 0 V with the slider where it started, and a complete run folder.

mod runtime_support;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use pum_bridge::runtime::setup::{PAUSE_AFTER_ENV, SetupStage};
use pum_device_mock::{MockConfig, MockHandle, Mode, Scenario};
use runtime_support::{BridgeArgs, CHILD_TIMEOUT, bridge_exe};

/// What was left after a run that a SIGINT hit.
struct Interrupted {
    status: Option<i32>,
    stderr: String,
    serial_log: String,
    report: serde_json::Value,
}

/// Runs `pum-bridge ARGS --out DIR` with the setup held after `stage`, and sends SIGINT when
/// the bridge says it holds there.
fn interrupt_at(args: BridgeArgs, stage: SetupStage) -> Interrupted {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let mut child = Command::new(bridge_exe())
        .args(args.out(&out).args())
        .env("RUST_LOG", "info")
        .env(PAUSE_AFTER_ENV, stage.name())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn pum-bridge");
    let pid = child.id() as libc::pid_t;
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains(&format!("after stage {}", stage.name())) {
                let _ = tx.send(());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    rx.recv_timeout(Duration::from_secs(30))
        .unwrap_or_else(|_| panic!("the bridge never held after stage {}", stage.name()));
    // SAFETY: kill(2) on our own child's pid.
    unsafe { libc::kill(pid, libc::SIGINT) };
    let until = Instant::now() + CHILD_TIMEOUT;
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < until, "pum-bridge did not exit");
        std::thread::sleep(Duration::from_millis(10));
    };
    let stderr = reader.join().unwrap();
    let serial_log = std::fs::read_to_string(out.join("serial.log")).expect("serial.log");
    let report = std::fs::read_to_string(out.join("report.json")).expect("report.json");
    assert!(out.join("report.md").is_file(), "report.md");
    assert!(out.join("can.log").is_file(), "can.log");
    Interrupted {
        status: status.code(),
        stderr,
        serial_log,
        report: serde_json::from_str(&report).expect("report.json parses"),
    }
}

/// The checks every stage shares.
fn assert_nothing_moved(mock: &MockHandle, run: &Interrupted, stage: SetupStage) {
    let what = format!("SIGINT after stage {}:\n{}", stage.name(), run.stderr);
    assert_eq!(run.status, Some(1), "{what}");
    assert!(
        run.stderr
            .contains("interrupted (Ctrl-C) before the motion began; nothing moved"),
        "{what}"
    );
    assert!(!run.stderr.contains("motion begins"), "{what}");
    assert_eq!(run.report["runs"][0]["completed"], false, "{what}");
    for line in run.serial_log.lines().filter(|l| l.contains("-> SMO 1 ")) {
        assert!(
            line.contains("-> SMO 1 0<0x0A>"),
            "a drive was written: {line}"
        );
    }
    let truth = mock.truth();
    for t in &truth {
        assert_eq!(t.applied_volts, 0.0, "{what}: the plant was driven: {t:?}");
        assert!(
            (t.x_mm - 9.0).abs() < 1e-9,
            "{what}: the slider moved: {t:?}"
        );
    }
    // Every SYNC the bridge sent is a setup SYNC (the first samples': at most three tries).
    assert!(truth.len() <= 3, "{what}: {} SYNCs", truth.len());
}

/// The track every case runs against `mock`: 2 s of a 5 Hz sine of 2 mm.
fn track(mock: &MockHandle) -> BridgeArgs {
    BridgeArgs::new("track", mock)
        .opt("--wave", "sine")
        .opt("--freq", 5)
        .opt("--amp", 2)
        .opt("--duration", 2)
}

#[test]
fn a_sigint_at_any_stage_of_a_track_setup_moves_nothing() {
    for stage in SetupStage::ALL {
        // The naive baseline is measured in realtime pace only: that stage runs against the
        // mock on the wall clock, the others against the lockstep mock.
        let mode = match stage {
            SetupStage::Baseline => Mode::Realtime,
            _ => Mode::default(),
        };
        let mock = pum_device_mock::start(MockConfig {
            mode,
            ..MockConfig::default()
        })
        .expect("mock");
        let run = interrupt_at(track(&mock), stage);
        assert_nothing_moved(&mock, &run, stage);
        println!("track, SIGINT after {}: nothing moved", stage.name());
    }
}

#[test]
fn a_sigint_during_the_naive_baseline_ends_it_at_once() {
    // A 60 s baseline, interrupted as it begins: the run must end long before the baseline
    // would have (30 s is half of it: a functional bound, not a speed figure).
    let mock = pum_device_mock::start(MockConfig {
        mode: Mode::Realtime,
        ..MockConfig::default()
    })
    .expect("mock");
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let args = track(&mock).opt("--naive-baseline-s", 60).out(&out);
    let mut child = Command::new(bridge_exe())
        .args(args.args())
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn pum-bridge");
    let stderr = BufReader::new(child.stderr.take().unwrap());
    let mut text = String::new();
    let mut signalled = None;
    for line in stderr.lines().map_while(Result::ok) {
        if signalled.is_none() && line.contains("measuring a naive sleep loop") {
            // SAFETY: kill(2) on our own child's pid.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
            signalled = Some(Instant::now());
        }
        text.push_str(&line);
        text.push('\n');
    }
    let status = child.wait().unwrap();
    let after = signalled.expect("the baseline began").elapsed();
    assert_eq!(status.code(), Some(1), "{text}");
    assert!(
        text.contains("interrupted (Ctrl-C) before the motion began; nothing moved"),
        "{text}"
    );
    assert!(
        after < Duration::from_secs(30),
        "the 60 s baseline ran on for {after:?} after the SIGINT"
    );
    assert!(mock.truth().iter().all(|t| t.applied_volts == 0.0));
    println!("exit {:.3} s after the SIGINT", after.as_secs_f64());
}

#[test]
fn a_sigint_at_any_stage_of_a_surgery_setup_moves_nothing() {
    let procedure = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/vta-surgery.toml");
    for stage in [
        SetupStage::BoxConnected,
        SetupStage::Heartbeats,
        SetupStage::FirstSamples,
        SetupStage::Prepared,
        SetupStage::Realtime,
    ] {
        let mock = pum_device_mock::start(MockConfig {
            scenario: Scenario::default_membrane(),
            ..MockConfig::default()
        })
        .expect("mock");
        let surgery = BridgeArgs::new("surgery", &mock).opt("--procedure", procedure);
        let run = interrupt_at(surgery, stage);
        assert_nothing_moved(&mock, &run, stage);
        assert!(
            run.report["surgery"].is_null(),
            "no procedure ran: {}",
            run.report
        );
    }
}
