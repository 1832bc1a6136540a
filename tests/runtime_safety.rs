//! Faults over the real stack: `pum-bridge track` (the binary) against `pum-mock` (the binary)
//! with a fault injected; each stops the motor within the cycles stop_reason.rs states, exits 1
//! with the reason on stderr, and leaves a complete run folder (trace up to the stop, logs,
//! reports with the reason).

mod runtime_support;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use runtime_support::{BridgeArgs, Folder, MockProcess, bridge_exe, texts, wait};

/// `track` against `mock` over usb in `pace`, `duration` s, no naive baseline, into `out`.
fn track_args(mock: &MockProcess, out: &std::path::Path, pace: &str, duration: &str) -> BridgeArgs {
    BridgeArgs::new("track", mock)
        .opt("--pace", pace)
        .opt("--duration", duration)
        .opt("--naive-baseline-s", 0)
        .out(out)
}

/// The checks every stopped run passes: exit 1, the reason on stderr, in report.md and
/// report.json, the trace ends with the zero drive, `#24` in serial.log when the line lives.
fn stopped(output: &std::process::Output, out: &std::path::Path, kind: &str) -> Folder {
    assert_eq!(output.status.code(), Some(1), "{}", texts(output));
    let stderr = String::from_utf8_lossy(&output.stderr);
    let line = stderr
        .lines()
        .find(|l| l.starts_with("pum-bridge: aborted at cycle"))
        .unwrap_or_else(|| panic!("no abort line on stderr: {stderr}"));
    let folder = Folder::read(out, &["tracking", "error", "drive"]);
    let run = folder.run();
    assert_eq!(run["completed"], false);
    assert_eq!(run["stop"]["kind"], kind, "{}", run["stop"]);
    let reason = run["abort_reason"].as_str().expect("abort_reason");
    assert!(
        line.ends_with(reason),
        "stderr {line:?} vs report {reason:?}"
    );
    assert!(folder.report_md.contains("**ABORTED**"));
    assert!(folder.report_md.contains(reason));
    let last = folder.trace.len() - 1;
    assert_eq!(folder.trace.smo[last], 0, "the last cycle drives 0");
    assert_eq!(folder.trace.phase[last], "stopped");
    assert_eq!(run["recorder_dropped"], 0);
    folder
}

#[test]
fn sensor_loss_holds_once_and_stops_on_the_second_missing_sample() {
    let mock = MockProcess::start(&["--fault", "drop-frames:node=encoder,at=0.5"]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = track_args(&mock, &out, "free", "3").run();
    let folder = stopped(&output, &out, "sample_lost");
    let run = folder.run();
    let first_held = folder
        .trace
        .encoder_status
        .iter()
        .position(|s| s.name() == "held")
        .expect("one held sample");
    let stop_cycle = run["stop"]["cycle"].as_u64().unwrap() as usize;
    let zero_cycle = run["stop"]["zero_drive_cycle"].as_u64().unwrap() as usize;
    println!(
        "sensor loss: first missing {first_held}, stop {stop_cycle}, output 0 at {zero_cycle}"
    );
    assert_eq!(
        stop_cycle,
        first_held + 1,
        "the second consecutive miss stops"
    );
    assert_eq!(zero_cycle, stop_cycle, "output 0 on the cycle of the stop");
    assert_eq!(
        folder.trace.len(),
        zero_cycle + 1,
        "no cycle after the zero"
    );
    // The held cycle drove with the last position moved on by the last slope (the law ran),
    // the lost one drove 0 (the trace rounds to 0.1 µm: three rounded values).
    assert_eq!(folder.trace.encoder_status[stop_cycle].name(), "lost");
    let p = &folder.trace.position_mm;
    let extrapolated = 2.0 * p[first_held - 1] - p[first_held - 2];
    assert!(
        (p[first_held] - extrapolated).abs() < 1.6e-4,
        "held {} mm, extrapolated {extrapolated} mm",
        p[first_held]
    );
    assert_ne!(p[first_held], p[first_held - 1], "the stage was moving");
    assert!(folder.serial_log.contains("-> <0x18>"), "#24 in serial.log");
    assert!(run["shutdown"]["emergency_stop_written"].as_bool().unwrap());
}

#[test]
fn a_silent_box_stops_the_run() {
    let mock = MockProcess::start(&["--fault", "box-silent:at=1.0"]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = track_args(&mock, &out, "free", "5").run();
    let folder = stopped(&output, &out, "box_silent");
    let run = folder.run();
    let stop = &run["stop"];
    println!("box silent: stop {stop}");
    assert!(stop["cycles_to_zero_drive"].as_u64().unwrap() <= 1);
    assert!(folder.trace.len() < 5000, "stopped before the end");
}

#[test]
fn a_closed_pty_stops_the_run() {
    let mock = MockProcess::start(&["--fault", "pty-close:at=1.0"]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = track_args(&mock, &out, "free", "5").run();
    let folder = stopped(&output, &out, "serial_closed");
    let run = folder.run();
    println!("pty close: stop {}", run["stop"]);
    assert!(run["stop"]["cycles_to_zero_drive"].as_u64().unwrap() <= 1);
    let steps = run["shutdown"]["steps"].to_string();
    assert!(steps.contains("failed") || steps.contains("not"), "{steps}");
}

#[test]
fn ctrl_c_stops_the_run_and_writes_the_folder() {
    signal_stops_the_run(libc::SIGINT, "Ctrl-C");
}

#[test]
fn sigterm_stops_the_run_like_ctrl_c() {
    // A CI timeout or a service manager sends SIGTERM: the motor must stop the same safe way.
    signal_stops_the_run(libc::SIGTERM, "SIGTERM");
}

fn signal_stops_the_run(signal: libc::c_int, what: &str) {
    let mock = MockProcess::start(&[]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let child = Command::new(bridge_exe())
        .args(track_args(&mock, &out, "free", "60").args())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    // Wait until the motion runs (trace rows flushed), then Ctrl-C.
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        let rows = std::fs::read_to_string(out.join("trace.csv"))
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if rows > 500 {
            break;
        }
        assert!(Instant::now() < until, "the run did not start");
        std::thread::sleep(Duration::from_millis(50));
    }
    let sent = Instant::now();
    unsafe { libc::kill(child.id() as libc::pid_t, signal) };
    let output = wait(child);
    println!("{what}: exit after {:?}", sent.elapsed());
    let folder = stopped(&output, &out, "interrupted");
    assert!(folder.trace.len() < 60_000);
    assert!(folder.serial_log.contains("-> <0x18>"), "#24 in serial.log");
    let run = folder.run();
    assert_eq!(run["stop"]["cycles_to_zero_drive"], 0);
}

#[test]
fn a_rate_the_link_cannot_carry_is_refused_with_the_numbers() {
    let mock = MockProcess::start(&[]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let output = BridgeArgs::without_link("track", &mock)
        .opt("--link", "rs232:115200")
        .opt("--pace", "free")
        .opt("--duration", 1)
        .opt("--naive-baseline-s", 0)
        .out(&out)
        .run();
    assert_eq!(output.status.code(), Some(2), "{}", texts(&output));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("ceiling is 882 Hz") && stderr.contains("--force-rate"),
        "{stderr}"
    );
    // Nothing moved: no drive after the setup.
    let serial = std::fs::read_to_string(out.join("serial.log")).unwrap_or_default();
    assert!(!serial.contains("SVO 1 0"), "{serial}");
}
