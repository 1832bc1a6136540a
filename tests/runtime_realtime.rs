//! A short realtime run: `pum-mock --mode realtime` (the plant on the wall clock) and
//! `pum-bridge track --pace realtime` at 1 kHz. Only the structure of the timing figures is
//! checked (this machine is shared and noisy: figures are reported, never asserted); the 60 s
//! run of the report is `scripts`-free: `pum-bridge track --pace realtime --duration 60 ...`.

mod runtime_support;

use std::path::Path;

use runtime_support::{BridgeArgs, Folder, MockProcess, assert_settled, texts};

/// The two wall-clock runs of this file one at a time under plain `cargo test` too, whose
/// threads would run them side by side (nextest runs them in its `wall-clock` group).
static WALL_CLOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn wall_clock() -> std::sync::MutexGuard<'static, ()> {
    WALL_CLOCK.lock().unwrap_or_else(|p| p.into_inner())
}

/// The realtime track of these tests: `pum-mock --mode realtime`, `track --pace realtime` of a
/// 1 Hz, 1 mm sine for `duration_s` into `out`, `more` for the rest of the arguments. A slow
/// wave: a shared host that stalls the loop and the mock for milliseconds can make a faster one
/// chatter or leave its window (a correct stop, but these tests are about other things);
/// ITSMAIBC survived that in the fault matrix where PID + ESO did not. The realtime rule on
/// missed samples (5 in a row) as a user gets it: with 1000 a CI run drove 90 ms on held
/// samples into the limit switch when the suite's load delayed the encoder's frames (the tests
/// now run alone, see .config/nextest.toml). Completed: exit 0, or 3 when the verdict flags the
/// control (on a loaded machine more than 1 % of the cycles may run on a held sample).
fn realtime_track(
    out: &Path,
    duration_s: u32,
    more: impl FnOnce(BridgeArgs) -> BridgeArgs,
    env: &[(&str, &str)],
) {
    let _alone = wall_clock();
    let mock = MockProcess::start(&["--mode", "realtime", "--rt-priority", "70"]);
    let args = BridgeArgs::new("track", &mock)
        .opt("--pace", "realtime")
        .opt("--duration", duration_s)
        .opt("--wave", "sine")
        .opt("--freq", 1)
        .opt("--amp", 1)
        .out(out);
    let output = more(args).run_with_env(env);
    assert!(
        matches!(output.status.code(), Some(0 | 3)),
        "{}",
        texts(&output)
    );
}

/// A column of trace.csv by name (the stamps TraceColumns does not read).
fn trace_column(folder: &std::path::Path, name: &str) -> Vec<Option<u64>> {
    let text = std::fs::read_to_string(folder.join("trace.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().ok())
        .collect()
}

#[test]
fn a_stalled_cycle_slips_the_deadlines_instead_of_racing_to_catch_up() {
    // PUM_BRIDGE_INJECT=stall:N sleeps 30 ms before cycle N waits for its deadline. Caught up,
    // the 30 missed deadlines would run back to back (SYNC every ~0.15 ms, the reference
    // sweeping 30 ms of the wave in 5 ms); slipped, cycle N is due when it woke and N + j a
    // j periods later. Only lower bounds of time are asserted: a slow machine cannot break them.
    const N: usize = 1500;
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    realtime_track(
        &out,
        2,
        |a| a,
        &[("PUM_BRIDGE_INJECT", &format!("stall:{N}"))],
    );
    let folder = Folder::read(&out, &[]);
    let t = &folder.run()["timing"];
    assert!(t["overruns"].as_u64().unwrap() >= 1, "{t}");
    // Cycle N woke at least 29 ms after its deadline (30 ms of sleep from the end of cycle
    // N − 1, which ended at most a period before it): the grid slipped by that at least.
    let slipped = t["slipped_ms"].as_f64().unwrap();
    assert!(slipped >= 29.0, "slipped {slipped} ms");
    let sync = trace_column(&out, "sync_sent_us");
    let queued = trace_column(&out, "drive_queued_us");
    let before = queued[N - 1].expect("cycle N - 1 handed its drive over");
    for j in [1, 5, 20] {
        let at = sync[N + j].unwrap();
        let gap_ms = (at - before) as f64 / 1e3;
        println!("SYNC of cycle N + {j}: {gap_ms:.3} ms after cycle N - 1's drive");
        assert!(
            gap_ms >= 30.0 + j as f64,
            "cycle N + {j} ran {gap_ms:.3} ms after cycle N - 1: caught up, not slipped"
        );
    }
    // The run's time is the control's: t_s = k·Ts in every row, the stall notwithstanding.
    assert_eq!(folder.trace.t_s[N + 20], (N + 20) as f64 * 1e-3);
}

#[test]
fn a_realtime_run_reports_jitter_latency_and_the_naive_baseline() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    realtime_track(&out, 3, |a| a.opt("--naive-baseline-s", 0.5), &[]);
    let folder = Folder::read(&out, &["tracking", "error", "drive"]);
    assert_eq!(folder.run()["completed"], true);
    // 3 s of experiment at 1 kHz, then the end: 250 ms to the peak of the 1 Hz sine, 500 ms
    // back to the start, 200 ms of hold.
    assert_eq!(folder.run()["experiment_cycles"], 3000);
    assert_eq!(folder.run()["planned_cycles"], 3000 + 950);
    assert_settled(&folder.trace, 3000 + 950, "settle");
    let t = &folder.run()["timing"];
    println!("{}", serde_json::to_string_pretty(t).unwrap());
    assert_eq!(t["real_time"], true);
    assert_eq!(t["pace"], "realtime");
    for key in [
        "period_jitter_us_p50",
        "period_jitter_us_p99",
        "period_jitter_us_max",
        "latency_us_p50",
        "latency_us_p99",
        "samples_in_us_p50",
        "bridge_added_us_p50",
        "bridge_added_us_p99",
        "bridge_added_us_p999",
        "latency_us_p999",
        "naive_sleep_jitter_us_p99",
        "jitter_ratio_vs_naive",
        "effective_delay_samples",
    ] {
        assert!(t[key].is_number(), "timing.{key} = {}", t[key]);
    }
    assert_eq!(
        t["period_error"]["count"].as_u64(),
        Some(folder.trace.len() as u64 - 1),
        "one period error per cycle after the first (3000 + 950 of the end, then the settle)"
    );
    assert_eq!(t["recorder_dropped"], 0);
    // What the bridge adds is a part of SYNC → written (the samples come first).
    assert!(t["bridge_added_us_p50"].as_u64() <= t["latency_us_p50"].as_u64());
    // The default realtime settings were tried for the whole chain, and each thread reported.
    let rt = &folder.run()["realtime"];
    let threads: Vec<&str> = rt["threads"]
        .as_array()
        .expect("realtime.threads")
        .iter()
        .map(|t| t["thread"].as_str().unwrap())
        .collect();
    assert_eq!(
        threads,
        ["cycle", "can-rx", "gcs-writer", "gcs-reader"],
        "{rt}"
    );
    assert_eq!(rt["threads"][1]["priority"], 79);
    // Auto compensation in realtime pace: ITSMAIBC takes the whole expected delay (the link's,
    // USB: half a frame, 0.509 ms, and the host's 0.25 ms); the ESO laws a quarter of it
    // (LawKind::share_of_estimated_delay, the offline grid in control_closed_loop.rs). How well
    // the run then goes is the host's as much as the law's: printed, not asserted.
    let c = &folder.run()["compensation"];
    assert!(
        (c["applied_samples"].as_f64().unwrap() - 0.7587).abs() < 1e-3,
        "{c}"
    );
    println!(
        "mean |du| {} V per sample",
        folder.run()["chatter_v_per_sample"]
    );
    // The SYNC → written stamps are in the trace too.
    assert!(
        folder
            .trace
            .latency_us
            .iter()
            .filter(|l| l.is_some())
            .count()
            > 2900
    );
}

/// A plant file's delay is what the host did while identify ran. In realtime ITSMAIBC, whose
/// predictor holds over-compensated and not under-compensated, compensates the link budget's
/// upper end when that is the longer; an ESO law the measured delay (it chatters
/// over-compensated). The pre-flight simulates the measured delay with that compensation.
#[test]
fn itsmaibc_compensates_the_budget_over_a_shorter_measured_delay() {
    let tmp = tempfile::tempdir().unwrap();
    let plant = tmp.path().join("plant.toml");
    // The mock's m663, its linear part as identify finds it, and a delay as a pty makes it.
    std::fs::write(
        &plant,
        "[nominal]\ndamping_per_s = 248.4\nstiffness_per_s2 = 149.3\n\
         force_constant_mm_s2_per_v = 4295.7\n\n[delay]\nsamples = 0.12\nrate_hz = 1000.0\n",
    )
    .unwrap();
    for (law, applied) in [("itsmaibc", 0.7587), ("aibc_eso", 0.12)] {
        let out = tmp.path().join(law);
        realtime_track(
            &out,
            1,
            |a| {
                a.opt("--controller", law)
                    .opt("--plant", plant.display())
                    .opt("--gains", "auto")
            },
            &[],
        );
        let folder = Folder::read(&out, &[]);
        let run = folder.run();
        let c = &run["compensation"];
        assert!(
            (c["applied_samples"].as_f64().unwrap() - applied).abs() < 1e-3,
            "{law}: {c}"
        );
        let note = c["note"].as_str().unwrap();
        assert_eq!(
            note.contains("upper end"),
            law == "itsmaibc",
            "{law}: {note}"
        );
        let p = &run["preflight"];
        assert_eq!(p["expected_delay"]["source"], "plant_file", "{p}");
        assert_eq!(p["expected_delay"]["samples"], 0.12, "{p}");
        assert_eq!(p["verdict"], "pass", "{p}");
    }
}
