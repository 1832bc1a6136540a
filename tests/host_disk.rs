//! Host faults, the record: a full disk never loses a run silently. The real `pum-bridge`
//! binary, its `--out` on a small tmpfs mounted in a mount namespace of its own (`unshare -m`
//! as root, `unshare -rm` otherwise: no privileges needed where user namespaces are allowed),
//! against the mock in this process:
//!
//! - a planned run whose record does not fit is refused before anything moves (exit 2, the
//!   numbers), and no folder is made;
//! - a disk that fills during the run (another writer takes the rest of the tmpfs once the
//!   trace has grown) stops the motor (exit 1, the line names the file and the error), and no
//!   report file is left empty or cut: each is complete or absent.

mod fault_support;

use std::path::Path;
use std::process::{Command, Output};

use fault_support::{BridgeArgs, probe_applied_drive};
use pum_device_mock::MockConfig;

/// Mounts a tmpfs of `size` at DIR inside a new mount namespace, optionally fills it once
/// DIR/run/trace.csv has `fill_at` bytes, runs the command, then lists what the folder holds.
const WRAPPER: &str = r#"
set -u
dir=$1; size=$2; fill_at=$3; shift 3
mount -t tmpfs -o size="$size" tmpfs "$dir" || exit 97
if [ "$fill_at" -gt 0 ]; then
  (
    while :; do
      s=$(stat -c %s "$dir/run/trace.csv" 2>/dev/null || echo 0)
      [ "$s" -ge "$fill_at" ] && break
      sleep 0.01
    done
    cat /dev/zero > "$dir/filler" 2>/dev/null
    echo "== filled at trace.csv $s bytes"
  ) &
fi
"$@"
rc=$?
wait
echo "== folder"
for f in "$dir"/run/*; do [ -e "$f" ] && echo "$(stat -c %s "$f") $(basename "$f")"; done
if [ -f "$dir/run/report.json" ]; then echo "== report.json"; cat "$dir/run/report.json"; fi
exit $rc
"#;

/// Runs `pum-bridge ARGS(dir)` with `dir` a tmpfs of `size` (the same path inside the namespace).
fn on_small_disk(size: &str, fill_at: u64, args: impl Fn(&Path) -> Vec<String>) -> Output {
    let tmp = tempfile::tempdir().unwrap();
    let args = args(tmp.path());
    let root = unsafe { libc::geteuid() } == 0;
    let out = Command::new("unshare")
        .args(if root { &["-m"][..] } else { &["-rm"][..] })
        .args(["sh", "-c", WRAPPER, "sh"])
        .arg(tmp.path())
        .arg(size)
        .arg(fill_at.to_string())
        .arg(env!("CARGO_BIN_EXE_pum-bridge"))
        .args(&args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("unshare (util-linux) runs");
    assert_ne!(
        out.status.code(),
        Some(97),
        "cannot mount a tmpfs in a mount namespace here (needs root, or unprivileged user \
         namespaces): {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `track` against `mock` at `--freq 5` for `duration_s` s, into DIR/run.
fn track(mock: &pum_device_mock::MockHandle, dir: &Path, duration_s: &str) -> Vec<String> {
    BridgeArgs::new("track", mock)
        .opt("--freq", 5)
        .opt("--duration", duration_s)
        .out(&dir.join("run"))
        .into_vec()
}

#[test]
fn a_record_that_does_not_fit_is_refused_before_motion() {
    let mock = pum_device_mock::start(MockConfig::default()).unwrap();
    let out = on_small_disk("300k", 0, |dir| track(&mock, dir, "5"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stdout}\n{stderr}");
    assert!(stderr.contains("would not fit"), "{stderr}");
    assert!(stderr.contains("MB free"), "{stderr}");
    assert!(mock.truth().is_empty(), "nothing was asked of the sensors");
    assert_eq!(
        mock.stats().commands_total(),
        0,
        "nothing was sent to the box"
    );
    assert!(
        !stdout.contains("trace.csv"),
        "no folder was made: {stdout}"
    );
}

#[test]
fn a_disk_that_fills_during_the_run_stops_the_motor_and_leaves_no_cut_report() {
    let mock = pum_device_mock::start(MockConfig::default()).unwrap();
    let out = on_small_disk("16m", 100_000, |dir| track(&mock, dir, "5"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stdout.contains("== filled at"), "{stdout}");
    assert_eq!(out.status.code(), Some(1), "{stdout}\n{stderr}");
    let line = stderr
        .lines()
        .find(|l| l.starts_with("pum-bridge: aborted"))
        .unwrap_or_else(|| panic!("no abort line:\n{stderr}"));
    assert!(
        line.contains("the run's record could not be written"),
        "{line}"
    );
    assert!(line.contains("No space left on device"), "{line}");
    assert!(
        line.contains(".csv") || line.contains(".log") || line.contains(".mcap"),
        "names the file: {line}"
    );
    // The summary went to stderr too: the folder may not hold the reports.
    assert!(stderr.contains("pum-bridge: run folder: "), "{stderr}");
    // Every report file is complete or absent: none is empty or cut.
    let listing: Vec<(u64, &str)> = stdout
        .split("== folder\n")
        .nth(1)
        .unwrap()
        .lines()
        .take_while(|l| !l.starts_with("=="))
        .filter_map(|l| {
            let (size, name) = l.split_once(' ')?;
            Some((size.parse().ok()?, name))
        })
        .collect();
    for (size, name) in &listing {
        if name.starts_with("report.") || name.ends_with(".svg") || name.ends_with(".png") {
            assert!(*size > 0, "{name} is empty: {listing:?}");
        }
        assert!(
            !name.contains(".part."),
            "a partial file was left: {listing:?}"
        );
    }
    if let Some(json) = stdout.split("== report.json\n").nth(1) {
        let report: serde_json::Value = serde_json::from_str(json).expect("report.json whole");
        assert_eq!(report["runs"][0]["stop"]["kind"], "record_write_failed");
    }
    // The motor: #24 reached the box, and the plant gets 0 V after the run.
    assert!(mock.stats().command_count("#24") >= 1);
    let after = probe_applied_drive(&mock).expect("the probe SYNC");
    assert_eq!(after.applied_volts, 0.0);
}
