//! `pum-bridge demo` as the real binary with a reduced set (`--quick`: two experiments of 1 s,
//! a reduced set of the figures' runs — ITSMAIBC sweeps at 1 and 2 mm, the fixed switching gain,
//! open-loop drives of 2 and 4 V — and the ventilation-tube procedure): the run folder holds a
//! sub-folder per experiment with its trace, logs, plots and reports, and at the top the summary
//! figures, report.md showing them before the tables, and report.json, with the full-stack
//! figures beside the simulation's and the paper's; each sub-folder's run.mcap holds the whole
//! run (read back with the `mcap` crate here, and with Python's `mcap` package by
//! scripts/check_run_mcap.py): its `/cycle` messages equal trace.csv row for row.

mod figure_support;
mod runtime_support;

use std::path::Path;

use figure_support::{assert_figure, summary_figures};
use runtime_support::{
    Folder, assert_cycles_equal_trace, assert_settled, bridge, python_env, read_mcap, strings,
    texts,
};

/// run.mcap against the folder's text files: `/cycle` row for row, `/can` and `/gcs` line for
/// line, one `/run`, the `/events` lines (which must contain `expected_events`, in order).
fn check_mcap(dir: &Path, expected_events: &[&str]) {
    let messages = read_mcap(&dir.join("run.mcap"));
    let of = |topic: &'static str| messages.iter().filter(move |m| m.topic == topic);
    let rows = assert_cycles_equal_trace(of("/cycle").map(|m| &m.json), &dir.join("trace.csv"));
    assert!(rows > 1000, "{}: {rows} rows", dir.display());
    let lines = |name: &str| {
        std::fs::read_to_string(dir.join(name))
            .unwrap()
            .lines()
            .count()
    };
    assert_eq!(of("/can").count(), lines("can.log"), "{}", dir.display());
    assert_eq!(of("/gcs").count(), lines("serial.log"), "{}", dir.display());
    assert_eq!(of("/run").count(), 1);
    let events: Vec<String> = of("/events")
        .map(|m| {
            format!(
                "{}: {}",
                m.json["name"].as_str().unwrap(),
                m.json["message"].as_str().unwrap()
            )
        })
        .collect();
    let mut next = 0;
    for e in &events {
        if next < expected_events.len() && e.contains(expected_events[next]) {
            next += 1;
        }
    }
    assert_eq!(
        next,
        expected_events.len(),
        "{}: /events lack {:?} (in this order): {events:#?}",
        dir.display(),
        expected_events.get(next)
    );
    // Log times: Unix ns, /cycle in cycle order.
    let times: Vec<u64> = of("/cycle").map(|m| m.log_time).collect();
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "{}", dir.display());
    assert!(times[0] > 1_600_000_000_000_000_000);
}

/// scripts/check_run_mcap.py over `dirs`, with Python's `mcap` package (the tests' venv).
fn check_with_python(dirs: &[std::path::PathBuf]) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/check_run_mcap.py");
    let out = std::process::Command::new(python_env())
        .arg(&script)
        .args(dirs)
        .output()
        .expect("the venv's python runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "scripts/check_run_mcap.py:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    print!("{}", String::from_utf8_lossy(&out.stdout));
}

#[test]
fn the_quick_demo_writes_the_run_folder_with_the_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("demo");
    let output = bridge(&strings(&[
        "demo",
        "--quick",
        "--out",
        &out.display().to_string(),
    ]));
    assert_eq!(output.status.code(), Some(0), "{}", texts(&output));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains(&format!("run folder: {}", out.display())),
        "{stdout}"
    );
    assert!(stdout.contains("sine_5hz_itsmaibc") && stdout.contains("triangle_5hz_pid_eso"));
    assert!(
        stdout.contains("identical"),
        "full stack vs simulation: {stdout}"
    );
    assert!(
        stdout.contains("surgery vta-ventilation-tube: Completed"),
        "{stdout}"
    );
    for name in ["sine_5hz_itsmaibc", "triangle_5hz_pid_eso"] {
        let f = Folder::read(&out.join(name), &["tracking", "error", "drive"]);
        // 1 s at 1 kHz, then the end: to the peak (50 ms), back (100 ms), a hold (200 ms).
        assert_eq!(f.run()["experiment_cycles"], 1000, "{name}: 1 s at 1 kHz");
        assert_eq!(f.run()["planned_cycles"], 1000 + 350, "{name}: and the end");
        assert_settled(&f.trace, 1000 + 350, "settle");
        assert_eq!(f.run()["completed"], true);
    }
    let surgery = Folder::read(
        &out.join("surgery_vta"),
        &["tracking", "error", "drive", "force", "procedure"],
    );
    assert_eq!(surgery.report["surgery"]["outcome"], "completed");

    // run.mcap: the whole run in each folder.
    for name in ["sine_5hz_itsmaibc", "triangle_5hz_pid_eso"] {
        check_mcap(
            &out.join(name),
            &[
                "phase: 0.000 s (cycle 0): the motion begins in phase `track`",
                "phase: 1.000 s (cycle 1000): phase `end`",
                "phase: 1.350 s (cycle 1350): phase `settle`",
                "end: the run completed",
            ],
        );
    }
    check_mcap(
        &out.join("surgery_vta"),
        &[
            "the motion begins in phase `approach`",
            "trigger: ",
            "procedure: ",
            "end: the run completed",
        ],
    );
    check_with_python(&[
        out.join("sine_5hz_itsmaibc"),
        out.join("triangle_5hz_pid_eso"),
        out.join("surgery_vta"),
    ]);

    // The runs of the figures, each a complete folder of its own.
    let extra = [
        "sweeps/sine_5hz_1mm_itsmaibc",
        "sweeps/sine_5hz_2mm_itsmaibc",
        "sweeps/triangle_5hz_1mm_itsmaibc",
        "sweeps/triangle_5hz_2mm_itsmaibc",
        "adaptive/fixed20_sine_5hz",
        "open_loop/2v",
        "open_loop/4v",
    ];
    for name in extra {
        let f = Folder::read(&out.join(name), &["tracking", "error", "drive"]);
        assert_eq!(f.run()["completed"], true, "{name}");
    }
    let open_loop = Folder::read(&out.join("open_loop/4v"), &["drive"]);
    assert_eq!(open_loop.run()["wave"], "open_loop");
    assert_eq!(open_loop.run()["open_loop_drive"]["amplitude_v"], 4.0);
    // No law ran: for 1 s the drive is the sine of volts, count for count; then it settles at 0.
    assert_eq!(open_loop.run()["experiment_cycles"], 1000);
    assert_settled(&open_loop.trace, 1000, "settle");
    let drive = pum_bridge::control::SineDrive::new(4.0, 5.0);
    for k in 0..1000 {
        let expected = pum_protocols::gcs::drive::smo_from_volts(
            drive.volts_at(open_loop.trace.t_s[k]),
            32766,
        );
        assert_eq!(open_loop.trace.smo[k], expected, "cycle {k}");
        assert_eq!(open_loop.trace.phase[k], "open_loop", "cycle {k}");
    }
    let moved = open_loop
        .trace
        .position_mm
        .iter()
        .fold(0.0f64, |m, y| m.max((y - 9.0).abs()));
    assert!(
        moved > 1.0,
        "4 V open loop moves the slider by millimetres: {moved}"
    );
    let sweep = Folder::read(&out.join("sweeps/sine_5hz_1mm_itsmaibc"), &[]);
    assert_eq!(sweep.run()["amplitude_mm"], 1.0);
    assert_eq!(sweep.run()["simulation"]["identical_trace"], true);
    let fixed = Folder::read(&out.join("adaptive/fixed20_sine_5hz"), &[]);
    assert!(
        fixed.run()["controller_description"]
            .as_str()
            .unwrap()
            .contains("fixed Υ = 20"),
        "{}",
        fixed.run()
    );
    assert_eq!(fixed.run()["simulation"]["identical_trace"], true);

    // The summary figures at the top, shown inline by report.md before the tables.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    let figures = summary_figures(&[("sine", 5), ("triangle", 5)]);
    let table_at = md.find("## Tracking").expect("the tracking table");
    for (stem, size) in &figures {
        assert_figure(&out, stem, *size);
        let at = md
            .find(&format!("![{stem}]({stem}.svg)"))
            .unwrap_or_else(|| panic!("report.md does not show {stem}"));
        assert!(at < table_at, "{stem} comes before the tables");
    }
    // The table links every experiment; no list repeats it.
    assert!(
        !md.lines().any(|l| l.starts_with("- [")),
        "a list repeating the table:\n{md}"
    );
    assert!(
        md.contains("| 4 | [open_loop/4v](open_loop/4v/report.md)"),
        "{md}"
    );
    assert!(
        md.contains("identical"),
        "open loop against its simulation: {md}"
    );

    let top: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    // The demo's top report and an experiment's own follow their schemas (docs/schema/).
    runtime_support::assert_follows_schema("demo-report.schema.json", &out.join("report.json"));
    let experiment = top["runs"][0]["name"]
        .as_str()
        .expect("the first run's name");
    runtime_support::assert_follows_schema(
        "report.schema.json",
        &out.join(experiment).join("report.json"),
    );
    // The demo's record says where it came from, as each run's does.
    assert_eq!(top["provenance"]["tool"], "pum-bridge");
    assert!(top["provenance"]["command_line"].as_array().unwrap().len() > 1);
    assert!(
        std::fs::read_to_string(out.join("report.md"))
            .unwrap()
            .contains("| command | `")
    );
    let runs = top["runs"].as_array().unwrap();
    assert_eq!(
        runs.len(),
        2 + extra.len() + 1,
        "two experiments, the figures' runs and the surgery"
    );
    for (run, name) in runs[2..].iter().zip(extra) {
        assert_eq!(run["name"], name);
    }
    let sine = &runs[0];
    assert_eq!(sine["name"], "sine_5hz_itsmaibc");
    assert_eq!(sine["wave"], "sine");
    assert_eq!(sine["frequency_hz"], 5.0);
    assert_eq!(sine["amplitude_mm"], 2.0);
    assert_eq!(sine["controller"], "itsmaibc");
    assert_eq!(sine["gains"], "stable");
    assert_eq!(sine["recorder_dropped"], 0);
    let stack = sine["e_rms_mm"].as_f64().unwrap();
    let sim = sine["simulation"]["e_rms_mm"].as_f64().unwrap();
    assert!((stack - sim).abs() <= 0.02 * sim, "{stack} vs {sim}");
    assert_eq!(sine["paper"]["e_rms_mm"], 0.0033);
    assert_eq!(top["surgery"]["outcome"], "completed");
    assert_eq!(top["surgery"]["phases"].as_array().unwrap().len(), 5);
    assert!(top["demo"]["wall_time_s"].as_f64().unwrap() > 0.0);
    assert!(
        md.contains("| [sine_5hz_itsmaibc](sine_5hz_itsmaibc/report.md)"),
        "{md}"
    );
    assert!(
        md.contains("fresh mock"),
        "the report says each experiment ran on a fresh mock"
    );
    assert!(md.contains("Surgery: vta-ventilation-tube"));
}
