//! The fault matrix's harness: the real `pum-bridge` binary (`track` or `surgery`) against the
//! mock started in this process with a fault (`pum_device_mock::start`, so the test reads the
//! mock's ground truth and counters), over real ptys; then the checks every case shares.
//!
//! Cycle bookkeeping. The mock records one [`TruthSample`] per SYNC it handles: the setup's
//! first-samples SYNC, then one per motion cycle. Motion cycle k is truth sample k + `offset`
//! (`offset` = SYNCs before the motion, normally 1). In lockstep with no apply delay the drive
//! handed over in cycle k acts on the plant over [t_k, t_k+1], so truth sample k + 1 + offset
//! carries it as `applied_volts`. An `at=S` fault starts at the first SYNC whose stage time,
//! counted from the first SYNC and rounded to nanoseconds, reaches S (device-mock's
//! fault_schedule.rs) — [`Run::onset_cycle`] finds that SYNC in the truth.
//!
//! After the bridge has exited, [`probe_applied_drive`] sends the mock one more SYNC through its
//! CAN side (with the bridge's own CAN input) so that the truth shows the drive the plant gets
//! after the shutdown: the run ends on the zero-drive cycle, and no SYNC of the run samples it.
#![allow(dead_code)]

#[path = "../runtime_support/mod.rs"]
mod runtime_support;

use std::process::Output;
use std::time::{Duration, Instant};

use pum_bridge::can::{CanSpec, SensorInput, SensorRxConfig};
use pum_device_mock::{Fault, MockConfig, MockHandle, MockStats, Mode, Scenario, TruthSample};
use pum_protocols::gcs::drive::volts_from_smo;
pub use runtime_support::{BridgeArgs, Folder, texts};
// For commands of a test file's own (edges_run.rs); the other files that include this harness
// have none.
#[allow(unused_imports)]
pub use runtime_support::{bridge, strings};

/// What the bridge runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// `track --wave sine --amp 2 --freq 5 --duration S` around the start at 9 mm (in real time
    /// `--amp 1 --freq 1`).
    Track {
        /// `--duration`, s.
        duration_s: f64,
    },
    /// `surgery --procedure scripts/vta-surgery.toml` (the membrane scenario in the mock).
    Surgery,
}

/// How the mock and the bridge keep time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Timing {
    /// Lockstep mock, `--pace free`: deterministic, faster than real time.
    Lockstep,
    /// Realtime mock, `--pace realtime`: the wall clock, 1 kHz.
    Realtime,
}

/// One finished run and what the mock saw.
pub struct Run {
    /// The bridge's exit status and output.
    pub output: Output,
    /// The run folder, read and checked file by file.
    pub folder: Folder,
    /// The mock's truth up to the bridge's exit (before any probe).
    pub truth: Vec<TruthSample>,
    /// The mock's counters at the bridge's exit.
    pub stats: MockStats,
    /// The truth sample of the probe SYNC after the run (None: the CAN side is gone).
    pub probe: Option<TruthSample>,
    /// The mock's counters after the probe.
    pub stats_after: MockStats,
    /// Truth samples before motion cycle 0.
    pub offset: usize,
    /// Keeps the run folder until the test ends.
    _tmp: tempfile::TempDir,
}

/// The mock for `motion` and `timing` with `faults` (the `--fault` syntax), its nodes behind
/// the emulated slcan adapter.
pub fn mock_config(motion: Motion, timing: Timing, faults: &[&str]) -> MockConfig {
    MockConfig {
        mode: match timing {
            Timing::Lockstep => Mode::default(),
            Timing::Realtime => Mode::Realtime,
        },
        scenario: match motion {
            Motion::Track { .. } => Scenario::Free,
            Motion::Surgery => Scenario::default_membrane(),
        },
        faults: faults
            .iter()
            .map(|f| f.parse::<Fault>().unwrap_or_else(|e| panic!("{f}: {e}")))
            .collect(),
        // The emulated hardware on the wall clock must not be starved by the host (below the
        // bridge's chain at 80; refused without privileges, which only costs jitter).
        rt_priority: match timing {
            Timing::Realtime => Some(70),
            Timing::Lockstep => None,
        },
        ..MockConfig::default()
    }
}

/// Wall-clock runs of one test binary, one at a time: under plain `cargo test` the tests of a
/// binary run on parallel threads, and two realtime runs on a 2-core machine starve each
/// other's 1 kHz loops (nextest's `wall-clock` test group does the same across binaries).
static WALL_CLOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Starts the mock with `faults` and runs the bridge against it.
pub fn run(motion: Motion, timing: Timing, faults: &[&str], extra: &[&str]) -> Run {
    let _one_at_a_time = match timing {
        Timing::Realtime => Some(WALL_CLOCK.lock().unwrap_or_else(|p| p.into_inner())),
        Timing::Lockstep => None,
    };
    let mock =
        pum_device_mock::start(mock_config(motion, timing, faults)).expect("the mock starts");
    run_against(&mock, motion, timing, extra)
}

/// Runs the bridge against a running mock (see [`run`]).
pub fn run_against(mock: &MockHandle, motion: Motion, timing: Timing, extra: &[&str]) -> Run {
    let tmp = tempfile::tempdir().expect("temp dir");
    let out = tmp.path().join("run");
    let pace = match timing {
        Timing::Lockstep => "free",
        Timing::Realtime => "realtime",
    };
    let args = match motion {
        Motion::Track { duration_s } => {
            // On the wall clock a slower, smaller wave: a shared host that stalls the loop and
            // the mock for milliseconds (seen: SYNC → samples p90 1 ms, loops 30 ms behind) can
            // make a 5 Hz 2 mm run chatter or leave its window before the fault fires at 1 s —
            // a correct stop, but not the fault under test.
            let (freq_hz, amp_mm) = match timing {
                Timing::Lockstep => (5, 2),
                Timing::Realtime => (1, 1),
            };
            BridgeArgs::new("track", mock)
                .opt("--wave", "sine")
                .opt("--amp", amp_mm)
                .opt("--freq", freq_hz)
                .opt("--duration", duration_s)
                .opt("--naive-baseline-s", 0)
        }
        Motion::Surgery => BridgeArgs::new("surgery", mock).opt(
            "--procedure",
            concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/vta-surgery.toml"),
        ),
    };
    let output = args.opt("--pace", pace).out(&out).extend(extra).run();
    let truth = mock.truth();
    let stats = mock.stats();
    let probe = probe_applied_drive(mock);
    let stats_after = mock.stats();
    println!("{}", texts(&output));
    println!("mock: {stats}");
    let plots: &[&str] = match motion {
        Motion::Track { .. } => &["tracking", "error", "drive"],
        Motion::Surgery => &["tracking", "error", "drive", "force", "procedure"],
    };
    let folder = Folder::read(&out, plots);
    // Motion cycle 0 is the truth sample with its SYNC counter; every later one follows it.
    let counters = sync_counters(&out.join("trace.csv"));
    let offset = truth
        .iter()
        .position(|t| Some(&t.sync_counter) == counters.first())
        .expect("the mock saw the motion's first SYNC");
    for (k, (c, t)) in counters.iter().zip(&truth[offset..]).enumerate() {
        assert_eq!(
            *c, t.sync_counter,
            "cycle {k}: trace and truth disagree on the SYNC"
        );
    }
    Run {
        output,
        folder,
        truth,
        stats,
        probe,
        stats_after,
        offset,
        _tmp: tmp,
    }
}

/// The `sync_counter` column of a trace.csv.
fn sync_counters(path: &std::path::Path) -> Vec<u8> {
    let text = std::fs::read_to_string(path).expect("trace.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let i = header
        .iter()
        .position(|&c| c == "sync_counter")
        .expect("a sync_counter column");
    lines
        .map(|l| {
            l.split(',')
                .nth(i)
                .and_then(|v| v.parse().ok())
                .expect("a counter")
        })
        .collect()
}

/// One more SYNC to the mock, through the bridge's own CAN input, once the bridge has exited:
/// the truth sample it adds shows the drive the plant gets after the shutdown. None when the
/// mock's CAN side is gone (a `can-close` fault): the bus cannot be opened, or the SYNC reaches
/// no node within 2 s.
pub fn probe_applied_drive(mock: &MockHandle) -> Option<TruthSample> {
    let spec: CanSpec = mock.can_spec().parse().expect("the mock's --can");
    let before = mock.truth().len();
    let mut input = SensorInput::connect(&spec, SensorRxConfig::default()).ok()?;
    input.master.send_sync().ok()?;
    let until = Instant::now() + Duration::from_secs(2);
    while mock.truth().len() == before && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = input.shutdown();
    mock.truth().get(before).copied()
}

impl Run {
    /// The report's entry of the run.
    pub fn report(&self) -> &serde_json::Value {
        self.folder.run()
    }

    /// stderr as text.
    pub fn stderr(&self) -> String {
        String::from_utf8_lossy(&self.output.stderr).into_owned()
    }

    /// The truth sample of motion cycle k.
    pub fn truth_at(&self, k: usize) -> &TruthSample {
        &self.truth[k + self.offset]
    }

    /// The motion cycle of the first SYNC at or after `at_s` stage seconds after the first SYNC
    /// (what an `at=` fault counts from).
    pub fn onset_cycle(&self, at_s: f64) -> usize {
        let first = self.truth[0].t_s;
        let at_ns = (at_s * 1e9).round() as i64;
        let i = self
            .truth
            .iter()
            .position(|t| ((t.t_s - first) * 1e9).round() as i64 >= at_ns)
            .unwrap_or_else(|| panic!("no SYNC at or after {at_s} s: the fault never fired"));
        assert!(
            i >= self.offset,
            "the fault fired before the motion (SYNC {i})"
        );
        i - self.offset
    }

    /// Lockstep: the plant got exactly the drive the trace says the bridge handed over, cycle
    /// for cycle, up to and including the last cycle's SYNC (the mock executed every `SMO`).
    pub fn assert_plant_followed_the_drive(&self, cycles: std::ops::Range<usize>) {
        for k in cycles {
            if k == 0 {
                continue;
            }
            let applied = self.truth_at(k).applied_volts;
            let handed = volts_from_smo(self.folder.trace.smo[k - 1]);
            assert_eq!(
                applied,
                handed,
                "cycle {k}: the plant got {applied} V, the bridge handed over {handed} V in \
                 cycle {}",
                k - 1
            );
        }
    }

    /// The drive the plant gets after the run (the probe SYNC's truth).
    pub fn drive_after_run_volts(&self) -> f64 {
        self.probe
            .expect("the probe SYNC after the run reached the mock")
            .applied_volts
    }
}

/// What a stopped run must show.
#[derive(Debug, Clone, Copy)]
pub struct Stopped<'a> {
    /// `stop.kind` in report.json.
    pub kind: &'a str,
    /// Words the one stderr line must contain (the node, the fault).
    pub words: &'a [&'a str],
    /// The box answered after the output reset: the line says "output 0 at cycle N" (else it
    /// says the motor may still be driven).
    pub confirmed: bool,
    /// The serial line is alive: `#24` reached the box.
    pub line_alive: bool,
}

/// The cycles of a stop, read from the run folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StopCycles {
    /// The cycle that detected the fault.
    pub detected: usize,
    /// The cycle whose output was the zero drive.
    pub zero: usize,
}

/// The checks of every stopped run: exit 1; one line on stderr with the words, equal to
/// report.json's `abort_reason` and shown in report.md; the trace ends with the stop (track) or
/// holds 0 after it (surgery, until an on_abort retract); `#24` written, escaped in serial.log,
/// executed by the box; nothing dropped.
pub fn assert_stopped(run: &Run, expect: Stopped<'_>) -> StopCycles {
    assert_eq!(run.output.status.code(), Some(1), "{}", texts(&run.output));
    let stderr = run.stderr();
    let lines: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("pum-bridge: "))
        .collect();
    assert_eq!(
        lines.len(),
        1,
        "one line on stderr says what happened: {lines:?}"
    );
    let line = lines[0];
    assert!(line.starts_with("pum-bridge: aborted at cycle "), "{line}");
    for w in expect.words {
        assert!(line.contains(w), "the stderr line lacks {w:?}: {line}");
    }
    let report = run.report();
    assert_eq!(report["completed"], false);
    assert_eq!(report["stop"]["kind"], expect.kind, "{}", report["stop"]);
    let reason = report["abort_reason"].as_str().expect("abort_reason");
    assert_eq!(line, format!("pum-bridge: {reason}"));
    assert!(run.folder.report_md.contains("**ABORTED**"), "report.md");
    assert!(
        run.folder.report_md.contains(reason),
        "report.md lacks the reason"
    );
    assert_eq!(
        reason.contains("output 0 at cycle"),
        expect.confirmed,
        "confirmed stop ({}) vs {reason}",
        expect.confirmed
    );
    assert_eq!(
        reason.contains("the motor may still be driven"),
        !expect.confirmed,
        "{reason}"
    );
    // trace.csv: one row per cycle run, the last rows show the stop.
    let trace = &run.folder.trace;
    assert_eq!(report["cycles"].as_u64(), Some(trace.len() as u64));
    assert_eq!(report["trace_rows"].as_u64(), Some(trace.len() as u64));
    assert_eq!(report["recorder_dropped"], 0);
    let detected = report["stop"]["cycle"].as_u64().expect("stop.cycle") as usize;
    let zero = report["stop"]["zero_drive_cycle"]
        .as_u64()
        .expect("zero_drive_cycle") as usize;
    assert!(zero >= detected && zero < trace.len());
    assert_eq!(trace.smo[zero], 0);
    if report["wave"] != "surgery" {
        assert_eq!(zero + 1, trace.len(), "track ends on its zero-drive cycle");
        assert_eq!(trace.phase[zero], "stopped");
    }
    // `#24`: escaped in the transcript, and what the box did with it.
    let shutdown = &report["shutdown"];
    if expect.line_alive {
        assert!(
            run.folder.serial_log.contains("-> <0x18>"),
            "#24 (0x18) escaped in serial.log"
        );
        assert_eq!(shutdown["emergency_stop_written"], true);
        assert!(run.stats.command_count("#24") >= 1, "the box got #24");
    }
    StopCycles { detected, zero }
}

/// The checks of a `track` run that must complete despite its fault: exit 0, no abort line,
/// every planned cycle in the trace and the settle after them, nothing dropped.
pub fn assert_completed(run: &Run) {
    assert_eq!(run.output.status.code(), Some(0), "{}", texts(&run.output));
    assert!(
        !run.stderr().contains("pum-bridge: aborted"),
        "{}",
        run.stderr()
    );
    let report = run.report();
    assert_eq!(report["completed"], true);
    assert!(report["stop"].is_null());
    // A `track` run: every planned cycle, then the settle at 0 V.
    let planned = report["planned_cycles"].as_u64().expect("planned_cycles") as usize;
    runtime_support::assert_settled(&run.folder.trace, planned, "settle");
    assert_eq!(report["recorder_dropped"], 0);
}

/// The first line of serial.log from the box (`<-`) during the motion (after the first
/// nonzero drive) that is not a whole `ERR?` answer (an integer and LF): the evidence of a
/// serial fault on the wire.
pub fn first_odd_answer(serial_log: &str) -> Option<&str> {
    let drive = |l: &str| l.contains("-> SMO 1 ") && !l.contains("-> SMO 1 0<0x0A>");
    serial_log.lines().skip_while(|l| !drive(l)).find(|l| {
        l.split_once(" <- ").is_some_and(|(_, text)| {
            !text
                .strip_suffix("<0x0A>")
                .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
        })
    })
}

/// `SMO` lines with a value other than 0 that serial.log shows after the line `evidence`.
pub fn nonzero_drives_after(serial_log: &str, evidence: &str) -> usize {
    let mut lines = serial_log.lines().skip_while(|l| *l != evidence);
    assert!(
        lines.next().is_some(),
        "serial.log has no line {evidence:?}"
    );
    lines
        .filter(|l| l.contains("-> SMO 1 ") && !l.contains("-> SMO 1 0<0x0A>"))
        .count()
}

/// The trace's encoder counts (0.1 µm) of cycle k.
pub fn counts(run: &Run, k: usize) -> i64 {
    (run.folder.trace.position_mm[k] * 1e4).round() as i64
}

/// The stuck-encoder rule of src/runtime/stuck_encoder.rs, recomputed from the trace: the first
/// cycle from `from` whose counts equal those of the 3 cycles before it while the drive handed
/// over in each of those was ≥ 3.5 V with one sign.
pub fn stuck_rule_cycle(run: &Run, from: usize) -> usize {
    let trace = &run.folder.trace;
    (from + 3..trace.len())
        .find(|&c| {
            let u = |j: usize| trace.u_volts[j];
            (c - 3..c).all(|j| counts(run, j) == counts(run, c) && u(j).abs() >= 3.5)
                && (c - 3..c).all(|j| u(j).signum() == u(c - 1).signum())
        })
        .expect("the stuck rule holds somewhere")
}

/// The mock's faults that fired, one line each.
pub fn fired(stats: &MockStats) -> String {
    stats.faults_fired.join("; ")
}
