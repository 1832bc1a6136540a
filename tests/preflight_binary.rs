//! The pre-flight check over the real binaries: `pum-bridge track` against `pum-mock` in
//! lockstep at 800 Hz with one sample of delay (the case: `pum-mock --rate 800
//! --apply-delay 1`, `track --rate 800 --compensate 1 --pace free`). Table 1's ITSMAIBC chatters
//! there: the pre-flight refuses it before any motion (exit 2, the predicted figures in stderr and
//! report.json); `--no-preflight` runs it (it chatters, as predicted, and the live chatter watch
//! stops it); `--gains auto` passes
//! and runs within the targets, as predicted.

mod runtime_support;

use runtime_support::{BridgeArgs, MockProcess, texts};

/// `track` at 800 Hz compensating one sample, free pace, 3 s of a 1 Hz sine of 2 mm into `out`,
/// then `extra`.
fn track(mock: &MockProcess, out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    BridgeArgs::new("track", mock)
        .opt("--rate", 800)
        .opt("--compensate", 1)
        .opt("--pace", "free")
        .opt("--wave", "sine")
        .opt("--freq", 1)
        .opt("--amp", 2)
        .opt("--duration", 3)
        .out(out)
        .extend(extra)
        .run()
}

fn report(dir: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("report.json")).expect("report.json");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["runs"][0].clone()
}

#[test]
fn table_1_at_800_hz_with_a_sample_of_delay_is_refused_before_any_motion() {
    let mock = MockProcess::start(&["--rate", "800", "--apply-delay", "1"]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("refused");
    let output = track(&mock, &out, &["--gains", "stable"]);
    let text = texts(&output);
    assert_eq!(output.status.code(), Some(2), "{text}");
    assert!(
        text.contains("pre-flight") && text.contains("chatters") && text.contains("--gains auto"),
        "{text}"
    );
    let run = report(&out);
    let p = &run["preflight"];
    assert_eq!(p["verdict"], "refused", "{run}");
    assert!(p["saturated_fraction"].as_f64().unwrap() > 0.05, "{p}");
    assert!(p["mean_abs_du_v"].as_f64().unwrap() > 1.0, "{p}");
    assert_eq!(p["flags"]["chatter"], true, "{p}");
    assert!(p["e_rms_mm"].as_f64().unwrap() > 0.0 && p["e_max_mm"].as_f64().is_some());
    assert_eq!(p["expected_delay"]["samples"], 1.0);
    // Nothing moved: no drive but the setup's `SMO 1 0`.
    let serial = std::fs::read_to_string(out.join("serial.log")).unwrap();
    let drives: Vec<&str> = serial
        .lines()
        .filter(|l| l.contains("SMO 1 ") && !l.contains("SMO 1 0"))
        .collect();
    assert!(drives.is_empty(), "{drives:?}");
    assert!(!serial.contains("SVO 1 1"));

    // Overridden: it runs, chatters as predicted, and the live chatter watch stops it within a
    // tenth of a second (runtime/chatter_watch.rs): never a chattering run.
    let out = tmp.path().join("overridden");
    let output = track(&mock, &out, &["--gains", "stable", "--no-preflight"]);
    let text = texts(&output);
    assert_eq!(output.status.code(), Some(1), "{text}");
    assert!(text.contains("the control chattered"), "{text}");
    let run = report(&out);
    assert_eq!(run["preflight"]["verdict"], "overridden");
    assert_eq!(run["stop"]["kind"], "chatter", "{}", run["stop"]);
    let stopped_at = run["stop"]["t_s"].as_f64().unwrap();
    assert!(stopped_at < 0.15, "stopped at {stopped_at} s");
    // The trace shows the chatter it stopped: the drive between the rails, sample to sample.
    let folder = runtime_support::Folder::read(&out, &[]);
    let u = &folder.trace.u_volts;
    let k = run["stop"]["cycle"].as_u64().unwrap() as usize;
    let jumps = u[k - 40..k]
        .windows(2)
        .filter(|w| (w[1] - w[0]).abs() > 10.0)
        .count();
    assert!(
        jumps > 20,
        "{jumps} jumps over 10 V in the 40 samples before the stop"
    );
}

#[test]
fn auto_gains_pass_and_the_prediction_is_the_measurement() {
    let mock = MockProcess::start(&["--rate", "800", "--apply-delay", "1"]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("auto");
    let output = track(&mock, &out, &["--gains", "auto"]);
    assert_eq!(output.status.code(), Some(0), "{}", texts(&output));
    let run = report(&out);
    let p = &run["preflight"];
    assert_eq!(p["verdict"], "pass", "{p}");
    let (e, sat, du) = (
        run["e_rms_mm"].as_f64().unwrap(),
        run["saturated_fraction"].as_f64().unwrap(),
        run["chatter_v_per_sample"].as_f64().unwrap(),
    );
    println!("auto at 800 Hz, 1 sample: e_rms {e} mm, saturated {sat}, mean |du| {du} V");
    assert!(sat < 0.01 && du < 0.5 && e <= 0.005, "{run}");
    let predicted = p["e_rms_mm"].as_f64().unwrap();
    assert!(
        (predicted - e).abs() <= 0.3 * e,
        "predicted {predicted}, measured {e}"
    );
}

/// Realtime over RS-232 at 115200 and 800 Hz, the first measurement: the link budget
/// alone expects 0.90 samples; with the host's latency the pre-flight expects 1.1, where Table
/// 1's ITSMAIBC chatters — refused before any motion; `--gains auto` passes. (Only the
/// pre-flight is asserted: the realtime run itself belongs to a machine that holds 800 Hz.)
#[test]
fn realtime_rs232_at_800_hz_table_1_is_refused_and_auto_passes_the_preflight() {
    let mock = MockProcess::start(&["--mode", "realtime", "--link", "rs232:115200"]);
    let tmp = tempfile::tempdir().unwrap();
    let run = |name: &str, gains: &str| {
        let out = tmp.path().join(name);
        let output = BridgeArgs::without_link("track", &mock)
            .opt("--link", "rs232:115200")
            .opt("--rate", 800)
            .opt("--wave", "sine")
            .opt("--freq", 1)
            .opt("--amp", 2)
            .opt("--duration", 2)
            .opt("--naive-baseline-s", 0)
            .opt("--max-consecutive-misses", 5)
            .opt("--gains", gains)
            .out(&out)
            .run();
        (output, report(&out))
    };
    let (output, r) = run("stable", "stable");
    assert_eq!(output.status.code(), Some(2), "{}", texts(&output));
    let p = &r["preflight"];
    assert_eq!(p["verdict"], "refused", "{p}");
    assert_eq!(p["expected_delay"]["source"], "link_budget");
    let d = p["expected_delay"]["samples"].as_f64().unwrap();
    assert!((d - (1.128_472e-3 + 0.25e-3) * 800.0).abs() < 1e-3, "{d}");
    // `--compensate auto` compensates the delay the pre-flight expects (link + host).
    assert!(
        (p["compensated_samples"].as_f64().unwrap() - d).abs() < 1e-9,
        "{p}"
    );
    let (output, r) = run("auto", "auto");
    assert_eq!(r["preflight"]["verdict"], "pass", "{}", texts(&output));
}

/// ITSMAIBC's switching gain by (45) as printed only grows: over minutes it winds up into
/// chatter, even at the paper's conditions (1 kHz, no delay). The pre-flight simulates up to
/// ten minutes of a `track`, so a 200 s run with it is refused before any motion, naming
/// `--adaptation leaky:1`; with that adaptation the pre-flight passes and the run is as
/// predicted, without chatter from its first second to its last.
#[test]
fn a_long_run_that_winds_up_is_refused_and_a_forgetting_adaptation_runs_it() {
    let mock = MockProcess::start(&[]);
    let tmp = tempfile::tempdir().unwrap();
    let long = |out: &std::path::Path, extra: &[&str]| {
        BridgeArgs::new("track", &mock)
            .opt("--pace", "free")
            .opt("--freq", 1)
            .opt("--duration", 200)
            .out(out)
            .extend(extra)
            .run()
    };
    let out = tmp.path().join("dead-zone");
    let output = long(&out, &[]);
    let text = texts(&output);
    assert_eq!(output.status.code(), Some(2), "{text}");
    assert!(
        text.contains("chatters") && text.contains("--adaptation leaky:1"),
        "{text}"
    );
    let run = report(&out);
    assert_eq!(run["preflight"]["verdict"], "refused", "{run}");
    assert_eq!(run["preflight"]["simulated_s"], 200.0, "{run}");
    let serial = std::fs::read_to_string(out.join("serial.log")).unwrap();
    assert!(
        !serial
            .lines()
            .any(|l| l.contains("SMO 1 ") && !l.contains("SMO 1 0")),
        "a refused run drove the motor"
    );

    let out = tmp.path().join("leaky");
    let output = long(&out, &["--adaptation", "leaky:1"]);
    assert_eq!(output.status.code(), Some(0), "{}", texts(&output));
    let run = report(&out);
    let p = &run["preflight"];
    assert_eq!(p["verdict"], "pass", "{p}");
    assert!(p["mean_abs_du_v"].as_f64().unwrap() < 0.1, "{p}");
    // The whole run, and its last 20 s on their own: no wind-up.
    let measured = run["chatter_v_per_sample"].as_f64().unwrap();
    assert!(measured < 0.1, "{run}");
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let header: Vec<&str> = trace.lines().next().unwrap().split(',').collect();
    let col = header.iter().position(|c| *c == "u_volts").unwrap();
    let u: Vec<f64> = trace
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    let last = &u[u.len() - 20_000..];
    let du = last.windows(2).map(|w| (w[1] - w[0]).abs()).sum::<f64>() / (last.len() - 1) as f64;
    assert!(du < 0.1, "mean |Δu| over the last 20 s: {du} V per sample");
}

#[test]
fn realtime_an_eso_law_over_compensated_at_the_low_end_of_the_delay_is_refused() {
    // The link budget's 0.76 samples over USB are an upper end; the mock's bare pty adds 0.1.
    // AIBC + ESO compensating 0.5 passes at 0.76 but chatters at the low end (0.11: the wire and
    // the fastest host): refused before any motion, the low end's figures in report.json. The
    // law's own share of the estimate (--compensate auto: a quarter) passes at both ends.
    let mock = MockProcess::start(&["--mode", "realtime"]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("refused");
    let realtime = |out: &std::path::Path, compensate: &str| {
        BridgeArgs::new("track", &mock)
            .opt("--pace", "realtime")
            .opt("--controller", "aibc_eso")
            .opt("--compensate", compensate)
            .opt("--wave", "sine")
            .opt("--freq", 1)
            .opt("--amp", 1)
            .opt("--duration", 1)
            .out(out)
            .run()
    };
    let output = realtime(&out, "0.5");
    let text = texts(&output);
    assert_eq!(output.status.code(), Some(2), "{text}");
    assert!(
        text.contains("at the low end of the estimated delay") && text.contains("chatters"),
        "{text}"
    );
    let p = report(&out)["preflight"].clone();
    assert_eq!(p["verdict"], "refused", "{p}");
    // Where the estimate is, it passes; at its low end it chatters.
    assert_eq!(p["flags"]["chatter"], false, "{p}");
    let low = &p["low_end"];
    let at = low["delay_samples"].as_f64().unwrap();
    assert!((at - p["expected_delay"]["low_samples"].as_f64().unwrap()).abs() < 1e-12);
    assert!(at > 0.0 && at < 0.2, "{low}");
    assert_eq!(low["flags"]["chatter"], true, "{low}");
    assert!(low["mean_abs_du_v"].as_f64().unwrap() > 1.0, "{low}");
    let serial = std::fs::read_to_string(out.join("serial.log")).unwrap();
    assert!(!serial.contains("SVO 1 1"), "nothing moved");

    let out = tmp.path().join("auto");
    let output = realtime(&out, "auto");
    let p = report(&out)["preflight"].clone();
    assert_eq!(p["verdict"], "pass", "{p}\n{}", texts(&output));
    assert_eq!(p["low_end"]["flags"]["chatter"], false, "{p}");
    assert!((p["compensated_samples"].as_f64().unwrap() - 0.7587 / 4.0).abs() < 1e-3);
}
