//! Host faults, the output: a bridge that goes away never leaves the motor driven. The real
//! `pum-bridge` binary against the mock in this process (its ground truth and counters show what
//! the box got and what the plant was driven with):
//!
//! - `kill -9` of the bridge mid-run (lockstep and realtime `track`, lockstep `surgery`): the
//!   output guard (`pum-bridge guard`, src/runtime/output_guard.rs) writes `SMO 1 0` and `#24`;
//!   the mock counts the `#24`, the next SYNC's truth shows 0 V, the guard's line is on stderr
//!   and in the run folder's guard.log;
//! - a panic in the cycle thread: the session catches it and stops the motor the normal way,
//!   exit 1, the panic's message in the one-line reason; the guard is stood down;
//! - an abort (a crash nothing in the process survives): the guard stops the motor.
//!
//! The reaction time after a SIGKILL — from the kill to the mock holding the `#24` — is printed
//! per kill (p50/max with `PUM_GUARD_KILLS=20`, default 3), never asserted.

mod fault_support;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use fault_support::{BridgeArgs, probe_applied_drive};
use pum_device_mock::{MockConfig, MockHandle, Mode, Scenario};

fn bridge_exe() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_pum-bridge"))
}

/// A bridge run in progress, its stderr collected.
struct Running {
    child: Child,
    stderr: std::thread::JoinHandle<String>,
    motion: mpsc::Receiver<()>,
    out: PathBuf,
    _tmp: tempfile::TempDir,
}

/// Starts `pum-bridge ARGS --out DIR` with `env`.
fn start(args: BridgeArgs, env: &[(&str, &str)]) -> Running {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let mut cmd = Command::new(bridge_exe());
    cmd.args(args.out(&out).args())
        .env("RUST_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().expect("spawn pum-bridge");
    let stderr = child.stderr.take().unwrap();
    let (tx, motion) = mpsc::channel();
    let stderr = std::thread::spawn(move || {
        let mut all = String::new();
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains("motion begins") {
                let _ = tx.send(());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    Running {
        child,
        stderr,
        motion,
        out,
        _tmp: tmp,
    }
}

impl Running {
    /// Waits for the motion and for `cycles` SYNCs of it at the mock.
    fn wait_for_motion(&mut self, mock: &MockHandle, cycles: usize) {
        assert!(
            self.try_wait_for_motion(mock, cycles),
            "the run ended on its own"
        );
    }

    /// As [`wait_for_motion`](Self::wait_for_motion); false when the bridge ended first (a
    /// realtime run on a loaded machine may stop on missed samples before the kill comes).
    fn try_wait_for_motion(&mut self, mock: &MockHandle, cycles: usize) -> bool {
        let until = Instant::now() + Duration::from_secs(30);
        loop {
            if self.child.try_wait().unwrap().is_some() {
                return false;
            }
            if self.motion.try_recv().is_ok() {
                break;
            }
            assert!(Instant::now() < until, "the motion never began");
            std::thread::sleep(Duration::from_millis(2));
        }
        while mock.truth().len() < cycles {
            if self.child.try_wait().unwrap().is_some() {
                return false;
            }
            assert!(Instant::now() < until, "the run made no progress");
            std::thread::sleep(Duration::from_millis(2));
        }
        true
    }

    /// Waits for the bridge's exit; its status code (None: killed by a signal) and stderr.
    fn wait(mut self) -> (Option<i32>, String, PathBuf, tempfile::TempDir) {
        let status = self.child.wait().unwrap();
        (
            status.code(),
            self.stderr.join().unwrap(),
            self.out,
            self._tmp,
        )
    }
}

/// Waits until the mock has received `#24` `count` times; the time from `since`.
fn wait_for_stop_all(mock: &MockHandle, count: u64, since: Instant) -> Duration {
    let until = since + Duration::from_secs(5);
    loop {
        if mock.stats().command_count("#24") >= count {
            return since.elapsed();
        }
        assert!(
            Instant::now() < until,
            "the box never got #24 after the kill"
        );
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// The checks after the guard acted: the plant gets 0 V, its line on stderr and in guard.log.
fn assert_guard_acted(mock: &MockHandle, stderr: &str, out: &Path) {
    let after = probe_applied_drive(mock).expect("the probe SYNC after the kill");
    assert_eq!(
        after.applied_volts, 0.0,
        "the plant is still driven: {after:?}"
    );
    let line = stderr
        .lines()
        .find(|l| l.starts_with("pum-bridge guard: "))
        .unwrap_or_else(|| panic!("no guard line on stderr:\n{stderr}"));
    assert!(line.contains("wrote SMO 1 0 and #24"), "{line}");
    assert!(line.contains("the stop took effect"), "{line}");
    let log = std::fs::read_to_string(out.join("guard.log")).expect("guard.log");
    assert!(log.contains("wrote SMO 1 0 and #24"), "{log}");
}

/// A track against `mock` that is still running when the test ends it: 60 s of a 1 Hz sine of
/// 2 mm.
fn track(mock: &MockHandle) -> BridgeArgs {
    BridgeArgs::new("track", mock)
        .opt("--wave", "sine")
        .opt("--freq", 1)
        .opt("--amp", 2)
        .opt("--duration", 60)
}

fn kill9(child: &Child) -> Instant {
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGKILL) };
    Instant::now()
}

#[test]
fn a_killed_lockstep_track_leaves_the_motor_at_0_v() {
    let mock = pum_device_mock::start(MockConfig::default()).unwrap();
    let mut run = start(track(&mock), &[]);
    run.wait_for_motion(&mock, 500);
    // The slider is driven when the bridge dies: the last drives were not zero.
    let killed = kill9(&run.child);
    let reaction = wait_for_stop_all(&mock, 1, killed);
    let (status, stderr, out, _tmp) = run.wait();
    assert_eq!(status, None, "killed by SIGKILL");
    assert_guard_acted(&mock, &stderr, &out);
    println!(
        "lockstep: #24 at the box {} µs after the kill",
        reaction.as_micros()
    );
}

#[test]
fn a_killed_realtime_track_leaves_the_motor_at_0_v() {
    let kills: usize = std::env::var("PUM_GUARD_KILLS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let mut reactions = Vec::new();
    let mut attempts = 0;
    while reactions.len() < kills {
        attempts += 1;
        assert!(
            attempts <= 3 * kills,
            "the realtime runs kept ending on their own"
        );
        let mock = pum_device_mock::start(MockConfig {
            mode: Mode::Realtime,
            rt_priority: Some(70),
            ..MockConfig::default()
        })
        .unwrap();
        // A slow wave with PID + ESO and a generous miss tolerance: on a loaded machine a 1 kHz
        // realtime loop stalls now and then, and this test is about the kill, not about that.
        let args = track(&mock)
            .opt("--controller", "pid_eso")
            .opt("--max-consecutive-misses", 1000)
            .opt("--naive-baseline-s", 0);
        let mut run = start(args, &[]);
        if !run.try_wait_for_motion(&mock, 300) {
            continue;
        }
        let killed = kill9(&run.child);
        reactions.push(wait_for_stop_all(&mock, 1, killed));
        let (status, stderr, out, _tmp) = run.wait();
        assert_eq!(status, None, "killed by SIGKILL:\n{stderr}");
        assert_guard_acted(&mock, &stderr, &out);
    }
    reactions.sort();
    println!(
        "realtime: #24 at the box after the kill, over {kills} kills: p50 {} µs, max {} µs \
         (all: {:?})",
        reactions[reactions.len() / 2].as_micros(),
        reactions.last().unwrap().as_micros(),
        reactions.iter().map(|d| d.as_micros()).collect::<Vec<_>>()
    );
}

#[test]
fn a_killed_surgery_leaves_the_motor_at_0_v() {
    let mock = pum_device_mock::start(MockConfig {
        scenario: Scenario::default_membrane(),
        ..MockConfig::default()
    })
    .unwrap();
    let procedure = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/vta-surgery.toml");
    let surgery = BridgeArgs::new("surgery", &mock).opt("--procedure", procedure);
    let mut run = start(surgery, &[]);
    run.wait_for_motion(&mock, 400);
    let killed = kill9(&run.child);
    wait_for_stop_all(&mock, 1, killed);
    let (status, stderr, out, _tmp) = run.wait();
    assert_eq!(status, None);
    assert_guard_acted(&mock, &stderr, &out);
}

#[test]
fn a_panic_in_the_cycle_thread_stops_the_motor_and_names_the_panic() {
    let mock = pum_device_mock::start(MockConfig::default()).unwrap();
    let run = start(track(&mock), &[("PUM_BRIDGE_INJECT", "panic:400")]);
    let (status, stderr, out, _tmp) = run.wait();
    assert_eq!(status, Some(1), "{stderr}");
    let line = stderr
        .lines()
        .find(|l| l.starts_with("pum-bridge: aborted"))
        .unwrap_or_else(|| panic!("no abort line:\n{stderr}"));
    assert!(line.contains("aborted at cycle 400"), "{line}");
    assert!(line.contains("the bridge panicked"), "{line}");
    assert!(line.contains("injected at cycle 400"), "{line}");
    // The normal stop path: #24 from the bridge itself, the guard stood down.
    assert!(mock.stats().command_count("#24") >= 1);
    assert!(!stderr.contains("pum-bridge guard:"), "{stderr}");
    assert!(!out.join("guard.log").exists());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["runs"][0]["stop"]["kind"], "panicked");
    let after = probe_applied_drive(&mock).unwrap();
    assert_eq!(after.applied_volts, 0.0);
}

#[test]
fn a_crash_nothing_in_the_process_survives_is_caught_by_the_guard() {
    let mock = pum_device_mock::start(MockConfig::default()).unwrap();
    let run = start(track(&mock), &[("PUM_BRIDGE_INJECT", "abort:400")]);
    let since = Instant::now();
    let (status, stderr, out, _tmp) = run.wait();
    assert_eq!(status, None, "SIGABRT:\n{stderr}");
    wait_for_stop_all(&mock, 1, since);
    assert_guard_acted(&mock, &stderr, &out);
}
