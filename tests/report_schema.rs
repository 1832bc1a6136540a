//! The JSON Schemas in `docs/schema/` are the report types' own (schemars writes them from the
//! types that write report.json and soak.json, doc comments as descriptions), and what the real
//! binaries write follows them: a `track` run, a run the pre-flight refused (nothing moved), and a
//! soak, each checked by Python's `jsonschema`. `demo`'s reports are checked in demo_quick.rs.
//!
//! After changing a report type: `PUM_BLESS=1 cargo nextest run --test report_schema` rewrites
//! the schema files; review their diff like code.

mod runtime_support;

use std::path::Path;

use pum_bridge::report::run_report::{DemoReport, RunReport};
use pum_bridge::soak::SoakReport;
use runtime_support::{BridgeArgs, MockProcess, assert_follows_schema, bridge, strings, texts};

fn schema_text<T: schemars::JsonSchema>() -> String {
    serde_json::to_string_pretty(&schemars::schema_for!(T)).unwrap() + "\n"
}

#[test]
fn the_schemas_in_docs_are_the_report_types() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/schema");
    let bless = std::env::var_os("PUM_BLESS").is_some();
    for (file, text) in [
        ("report.schema.json", schema_text::<RunReport>()),
        ("demo-report.schema.json", schema_text::<DemoReport>()),
        ("soak.schema.json", schema_text::<SoakReport>()),
    ] {
        let path = dir.join(file);
        if bless {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&path, &text).unwrap();
            continue;
        }
        let committed =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            committed == text,
            "{} is not the schema of the types that write it: after changing a report type, \
             `PUM_BLESS=1 cargo nextest run --test report_schema` rewrites it",
            path.display()
        );
        // A schema that says nothing would pass any output: the top level names its fields and
        // requires some.
        let schema: serde_json::Value = serde_json::from_str(&committed).unwrap();
        assert!(
            schema["properties"]
                .as_object()
                .is_some_and(|p| p.len() >= 4)
                && schema["required"].as_array().is_some_and(|r| r.len() >= 2),
            "{file}: {}",
            schema["required"]
        );
    }
}

/// `track` in free pace (the link found by the bridge), `duration_s` of a 5 Hz sine of 1 mm into
/// `out`, then `extra`.
fn track(mock: &MockProcess, out: &Path, duration_s: &str, extra: &[&str]) -> std::process::Output {
    BridgeArgs::without_link("track", mock)
        .opt("--pace", "free")
        .opt("--wave", "sine")
        .opt("--freq", 5)
        .opt("--amp", 1)
        .opt("--duration", duration_s)
        .out(out)
        .extend(extra)
        .run()
}

#[test]
fn a_run_and_a_run_the_preflight_refused_follow_the_report_schema() {
    let tmp = tempfile::tempdir().unwrap();
    let mock = MockProcess::start(&[]);
    let ran = tmp.path().join("ran");
    let output = track(&mock, &ran, "0.4", &[]);
    assert_eq!(output.status.code(), Some(0), "{}", texts(&output));
    assert_follows_schema("report.schema.json", &ran.join("report.json"));
    drop(mock);

    // Table 1 at 800 Hz with a sample of delay: refused before any motion (preflight_binary.rs).
    let mock = MockProcess::start(&["--rate", "800", "--apply-delay", "1"]);
    let refused = tmp.path().join("refused");
    let output = track(
        &mock,
        &refused,
        "3",
        &["--rate", "800", "--compensate", "1", "--gains", "stable"],
    );
    assert_eq!(output.status.code(), Some(2), "{}", texts(&output));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(refused.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(report["runs"][0]["completed"], false);
    assert!(report["runs"][0]["preflight"].is_object(), "{report}");
    assert_follows_schema("report.schema.json", &refused.join("report.json"));
}

#[test]
fn a_soak_follows_the_soak_schema() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("soak");
    // One second of motion, no real-time settings: the schema, not the machine, is under test
    // (a segment that aborts on a loaded machine is in the schema too).
    let output = bridge(&strings(&[
        "soak",
        "--duration",
        "1",
        "--no-rt",
        "--rss-interval-s",
        "0.2",
        "--out",
        &out.display().to_string(),
    ]));
    let text = texts(&output);
    assert!(matches!(output.status.code(), Some(0 | 1)), "{text}");
    let soak: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("soak.json")).unwrap()).unwrap();
    assert!(soak["cycles"].as_u64().unwrap() > 0, "{text}");
    assert!(
        soak["bridge_added_parts_us"]["write"]["count"]
            .as_u64()
            .unwrap()
            > 0
    );
    assert_follows_schema("soak.schema.json", &out.join("soak.json"));
    // Each segment's own report.json follows the run schema.
    assert_follows_schema("report.schema.json", &out.join("segment-000/report.json"));
}
