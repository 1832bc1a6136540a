//! The edges of a run, over the real `pum-bridge` binary and the mock's ground truth
//! (issue "Safety and honesty at the edges of a run"):
//!
//! - the last cycle writes 0 under the cycle's own watch, and the end position the report
//!   gives is read after that zero took effect — it equals the mock's truth;
//! - `--pace` must fit the box: free pace against a box on the wall clock is refused, realtime
//!   pace against a lockstep mock is refused, and `auto` (the default) matches the box;
//! - a run that completes while its control chatters or saturates carries the verdict flags and
//!   exits 3;
//! - bad arguments make no run folder; `--overwrite` replaces an earlier run's folder only;
//! - swapped ports are named as such, and a correct probe right after a wrong one passes.

mod fault_support;

use fault_support::{
    BridgeArgs, Motion, Timing, assert_completed, bridge, run, run_against, strings, texts,
};
use pum_device_mock::{MockConfig, Mode};

#[test]
fn a_completed_track_ends_at_0_v_watched_and_reports_where_the_slider_stopped() {
    let run = run(
        Motion::Track { duration_s: 1.0 },
        Timing::Lockstep,
        &[],
        &[],
    );
    assert_completed(&run);
    let report = run.report();
    let trace = &run.folder.trace;
    let planned = report["planned_cycles"].as_u64().unwrap() as usize;
    let last = trace.len() - 1;
    // From the first settle cycle on the bridge hands over 0, and the plant gets 0: the zero
    // acts on [t_k, t_k+1], i.e. from truth sample k + 1 on, up to the run's last SYNC.
    for k in planned..=last {
        assert_eq!(trace.smo[k], 0);
    }
    for k in planned + 1..=last {
        assert_eq!(run.truth_at(k).applied_volts, 0.0, "cycle {k}");
    }
    // The end position is the encoder at the last cycle, after the zero took effect, and it is
    // where the slider really is (the truth of that SYNC, and the probe's after the exit).
    let end = &report["end"];
    assert_eq!(end["cycle"].as_u64(), Some(last as u64));
    assert!(end["cycles_after_zero"].as_u64().unwrap() >= 5);
    let end_mm = end["position_mm"].as_f64().unwrap();
    assert_eq!(end_mm, trace.position_mm[last]);
    assert!((end_mm - run.truth_at(last).encoder_mm).abs() < 1e-9);
    let after = run.probe.expect("the probe SYNC after the exit");
    assert_eq!(after.applied_volts, 0.0);
    assert!(
        (after.x_mm - end_mm).abs() < 0.001,
        "the slider stood where the report says: {} vs {end_mm} mm",
        after.x_mm
    );
    let stdout = String::from_utf8_lossy(&run.output.stdout);
    assert!(
        stdout.contains(&format!("ended at {end_mm:.4} mm")),
        "{stdout}"
    );
    assert!(run.folder.report_md.contains("Ended at "), "report.md");
}

#[test]
fn free_pace_is_refused_against_a_box_on_the_wall_clock() {
    let mock = pum_device_mock::start(MockConfig {
        mode: Mode::Realtime,
        ..MockConfig::default()
    })
    .unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let out = BridgeArgs::new("track", &mock)
        .opt("--pace", "free")
        .out(&tmp.path().join("run"))
        .run();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}", texts(&out));
    assert!(
        stderr.contains("--pace free runs only against a lockstep mock"),
        "{stderr}"
    );
    assert!(mock.truth().is_empty(), "no SYNC was sent");
    assert_eq!(mock.stats().command_count("SMO"), 0, "no drive was written");
}

#[test]
fn realtime_pace_is_refused_against_a_lockstep_mock_and_auto_matches_it() {
    let mock = pum_device_mock::start(MockConfig::default()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let track = |pace: Option<&str>, dir: &str| {
        let mut args = BridgeArgs::new("track", &mock)
            .opt("--duration", 0.2)
            .out(&tmp.path().join(dir));
        if let Some(p) = pace {
            args = args.opt("--pace", p);
        }
        args.run()
    };
    let out = track(Some("realtime"), "a");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}", texts(&out));
    assert!(
        stderr.contains("this mock runs lockstep") && stderr.contains("--pace free"),
        "{stderr}"
    );
    // The default, `auto`, runs it in free pace to the end.
    let out = track(None, "b");
    assert_eq!(out.status.code(), Some(0), "{}", texts(&out));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("b/report.json")).unwrap())
            .unwrap();
    assert_eq!(report["runs"][0]["pace"], "free");
}

#[test]
fn a_chattering_run_completes_with_its_verdict_flags_and_exit_3() {
    // 0.4 samples of delay, uncompensated: the stable gains chatter on the 5 Hz sine (≈ 2.3 V
    // per sample, above the verdict's 1 V, below the live watch's 4 V, which stops chatter
    // between the rails: tests/preflight_binary.rs). The pre-flight refuses this run; --no-preflight
    // runs it anyway, to its end.
    let mock = pum_device_mock::start(MockConfig {
        mode: Mode::Lockstep {
            apply_delay_samples: 0.4,
        },
        ..MockConfig::default()
    })
    .unwrap();
    let run = run_against(
        &mock,
        Motion::Track { duration_s: 1.0 },
        Timing::Lockstep,
        &["--compensate", "0", "--no-preflight"],
    );
    let report = run.report();
    assert_eq!(report["completed"], true, "{}", texts(&run.output));
    assert_eq!(run.output.status.code(), Some(3), "{}", texts(&run.output));
    assert_eq!(report["preflight"]["verdict"], "overridden");
    let flags = report["verdict"]["flags"].as_array().unwrap();
    assert!(
        flags.iter().any(|f| f == "chatter"),
        "{}",
        report["verdict"]
    );
    assert_eq!(report["verdict"]["well_behaved"], false);
    let stdout = String::from_utf8_lossy(&run.output.stdout);
    assert!(stdout.contains("verdict: NOT WELL BEHAVED"), "{stdout}");
    assert!(
        run.stderr()
            .contains("the run completed, but the control was not well behaved (exit 3)"),
        "{}",
        run.stderr()
    );
    assert!(
        run.folder
            .report_md
            .contains("**Verdict**: NOT WELL BEHAVED"),
        "report.md"
    );
}

#[test]
fn bad_arguments_make_no_run_folder() {
    let tmp = tempfile::tempdir().unwrap();
    // No box and no bus exist at these paths: the arguments are refused before either is looked
    // for, and before the folder is made.
    let track_nowhere = || {
        BridgeArgs::at(
            "track",
            "/dev/pum-absent-box",
            "slcan:/dev/pum-absent-adapter",
        )
    };
    for (flag, value, says) in [
        ("--rate", "0", "--rate 0 Hz"),
        ("--duration", "0", "--duration 0 s"),
        ("--amp", "20", "--amp 20 mm"),
        ("--freq", "400", "--freq 400 Hz"),
        ("--compensate", "9", "delay"),
    ] {
        let dir = tmp.path().join(format!("run{flag}"));
        let out = track_nowhere().opt(flag, value).out(&dir).run();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}: {stderr}");
        assert!(stderr.contains(says), "{flag} {value}: {stderr}");
        assert!(!dir.exists(), "{flag} {value}: the folder was made");
    }
    // A rate the link cannot carry is refused the same way (115200 baud, 1 kHz).
    let dir = tmp.path().join("budget");
    let out = track_nowhere().opt("--baud", 115200).out(&dir).run();
    assert_eq!(out.status.code(), Some(2), "{}", texts(&out));
    assert!(!dir.exists());
}

#[test]
fn overwrite_replaces_an_earlier_run_folder_and_nothing_else() {
    let mock = pum_device_mock::start(MockConfig::default()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let track = |extra: &[&str]| {
        BridgeArgs::new("track", &mock)
            .opt("--duration", 0.2)
            .out(&dir)
            .extend(extra)
            .run()
    };
    assert_eq!(track(&[]).status.code(), Some(0));
    let again = track(&[]);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--overwrite"));
    assert_eq!(track(&["--overwrite"]).status.code(), Some(0));
    // A folder of other files is never deleted.
    let other = tmp.path().join("notes");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("thesis.tex"), "x").unwrap();
    let out = bridge(&strings(&[
        "paper",
        "--duration",
        "0.2",
        "--out",
        &other.display().to_string(),
        "--overwrite",
    ]));
    assert_eq!(out.status.code(), Some(2), "{}", texts(&out));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is not an earlier run's folder"));
    assert!(other.join("thesis.tex").is_file());
    // And `paper --out` refuses a folder with files in it, like every run.
    let out = bridge(&strings(&[
        "paper",
        "--duration",
        "0.2",
        "--out",
        &other.display().to_string(),
    ]));
    assert_eq!(out.status.code(), Some(2), "{}", texts(&out));
    assert!(String::from_utf8_lossy(&out.stderr).contains("exists and is not empty"));
}

#[test]
fn swapped_ports_are_named_and_leave_the_box_ready_for_the_next_probe() {
    let mock = pum_device_mock::start(MockConfig::default()).unwrap();
    let box_port = mock.serial_path().display().to_string();
    let adapter = mock.can_spec();
    let adapter_path = adapter.strip_prefix("slcan:").unwrap().to_owned();
    let probe = |port: &str, can: &str| {
        BridgeArgs::at("probe", port, can)
            .opt("--measure-s", 0.2)
            .run()
    };
    // The adapter's port as the box's, the box's as the adapter's.
    let out = probe(&adapter_path, &format!("slcan:{box_port}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{}", texts(&out));
    assert!(
        stderr.contains("answers like an slcan adapter (USB-CAN), not a C-867"),
        "{stderr}"
    );
    assert!(
        stderr.contains("this is not an slcan adapter: it answered like a GCS box"),
        "{stderr}"
    );
    // The right way round, at once: the box's input was cleared, nothing is left of the slcan
    // lines the wrong probe wrote into it.
    let out = probe(&box_port, &adapter);
    assert_eq!(out.status.code(), Some(0), "{}", texts(&out));
}
