//! A run folder read back as a scientist would, from the real binaries (`pum-bridge track`
//! against `pum-mock` over real ptys): the trace read by the column table the folder documents
//! (trace.md), one cycle lined up with its SYNC frame in can.log and its `SMO` line in serial.log
//! through the origins report.json records, and the record's provenance.

mod runtime_support;

use std::collections::HashMap;

use runtime_support::{BridgeArgs, MockProcess, texts};

/// The column names of the first Markdown table (`| `name` | unit | meaning |` rows).
fn documented_columns(markdown: &str) -> Vec<String> {
    markdown
        .lines()
        .skip_while(|l| !l.starts_with("| column | unit | meaning |"))
        .take_while(|l| l.starts_with('|'))
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split_once("` |"))
        .map(|(name, _)| name.to_owned())
        .collect()
}

/// candump's `(seconds.micros)` as µs since the epoch.
fn candump_us(line: &str) -> u64 {
    let stamp = line
        .strip_prefix('(')
        .and_then(|l| l.split_once(')'))
        .map(|(s, _)| s)
        .expect("a candump stamp");
    let (s, us) = stamp.split_once('.').expect("seconds.micros");
    s.parse::<u64>().unwrap() * 1_000_000 + us.parse::<u64>().unwrap()
}

/// serial.log's `   s.micros` as µs since its origin.
fn serial_us(line: &str) -> u64 {
    let stamp = line.split_whitespace().next().expect("a stamp");
    let (s, us) = stamp.split_once('.').expect("seconds.micros");
    s.parse::<u64>().unwrap() * 1_000_000 + us.parse::<u64>().unwrap()
}

#[test]
fn a_run_folder_lines_up_by_its_recorded_origins_and_says_where_it_came_from() {
    let mock = MockProcess::start(&["--apply-delay", "1"]);
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let args = BridgeArgs::new("track", &mock)
        .opt("--pace", "free")
        .opt("--compensate", 1)
        .opt("--wave", "sine")
        .opt("--freq", 2)
        .opt("--amp", 1)
        .opt("--duration", 1)
        .opt("--controller", "itsmaibc")
        .out(&out);
    let output = args.run();
    assert_eq!(output.status.code(), Some(0), "{}", texts(&output));
    drop(mock);

    // The trace by its documented columns, in the documented order.
    let trace_md = std::fs::read_to_string(out.join("trace.md")).expect("trace.md");
    let columns = documented_columns(&trace_md);
    assert!(columns.len() >= 18, "{columns:?}");
    let mut reader = csv::Reader::from_path(out.join("trace.csv")).unwrap();
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_owned)
        .collect();
    assert_eq!(header, columns, "trace.csv's header is trace.md's table");
    let docs = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/trace.md"))
        .expect("docs/trace.md");
    assert_eq!(
        documented_columns(&docs),
        columns,
        "docs/trace.md documents the same"
    );
    let rows: Vec<HashMap<String, String>> = reader
        .records()
        .map(|r| {
            header
                .iter()
                .cloned()
                .zip(r.unwrap().iter().map(str::to_owned))
                .collect()
        })
        .collect();
    assert!(rows.len() > 1000, "{} rows", rows.len());
    let us = |row: &HashMap<String, String>, c: &str| row[c].parse::<u64>().ok();
    // The stamps are in the order their names say.
    for row in &rows {
        if let (Some(q), Some(w)) = (us(row, "drive_queued_us"), us(row, "drive_written_us")) {
            assert!(
                q <= w,
                "cycle {}: queued {q} after written {w}",
                row["cycle"]
            );
        }
        // Values at their precision: the encoder's count, no float noise.
        let position = &row["position_mm"];
        assert_eq!(
            position.split_once('.').map(|(_, d)| d.len()),
            Some(4),
            "{position}"
        );
    }

    // report.json: provenance and the time base.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let p = &report["provenance"];
    assert_eq!(p["tool"], "pum-bridge");
    assert_eq!(p["version"], env!("CARGO_PKG_VERSION"));
    let rev = p["git_revision"].as_str().unwrap();
    assert!(
        rev == "unknown"
            || rev
                .trim_end_matches("+dirty")
                .bytes()
                .filter(u8::is_ascii_hexdigit)
                .count()
                == 40,
        "{rev}"
    );
    let command: Vec<&str> = p["command_line"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    assert_eq!(
        &command[1..],
        &args.args().iter().map(String::as_str).collect::<Vec<_>>()[..]
    );
    assert!(!p["host"].as_str().unwrap().is_empty());
    let version = std::process::Command::new(runtime_support::bridge_exe())
        .arg("--version")
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&version.stdout).trim(),
        format!("pum-bridge {} (git {rev})", env!("CARGO_PKG_VERSION")),
        "--version names the build the record names"
    );
    let started = p["started"]["utc"].as_str().unwrap();
    assert!(
        started.starts_with("20") && started.ends_with('Z'),
        "{started}"
    );
    let run = &report["runs"][0];
    assert_eq!(run["box"]["model"], "C-867.160");
    assert_eq!(run["plant"]["force_constant"], 4940.0);
    assert!(run["gain_values"].is_object(), "{}", run["gain_values"]);
    assert_eq!(run["gains"], "stable");
    let tb = &report["time_base"];
    let serial_origin_ns = tb["serial_log_origin"]["unix_ns"].as_u64().unwrap();
    let cycle0_ns = tb["cycle0"]["unix_ns"].as_u64().unwrap();
    assert_eq!(p["started"], tb["serial_log_origin"]);
    assert!(
        cycle0_ns > serial_origin_ns,
        "cycle 0 comes after the line was opened"
    );
    let report_md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for words in [rev, tb["cycle0"]["utc"].as_str().unwrap(), "| host |"] {
        assert!(report_md.contains(words), "report.md lacks {words}");
    }

    // One cycle lined up across the three files.
    let can_log = std::fs::read_to_string(out.join("can.log")).unwrap();
    let serial_log = std::fs::read_to_string(out.join("serial.log")).unwrap();
    let k = 500;
    let row = &rows[k];
    assert_eq!(row["cycle"], k.to_string());
    // The SYNC frame: can.log's time is sync_unix_us, and cycle 0 + sync_sent_us.
    let sync_unix_us = us(row, "sync_unix_us").expect("sync_unix_us");
    let sync_sent_us = us(row, "sync_sent_us").unwrap();
    assert!(sync_unix_us.abs_diff(cycle0_ns / 1000 + sync_sent_us) <= 1);
    let counter: u8 = row["sync_counter"].parse().unwrap();
    let sync_line = format!("080#{counter:02X}");
    let syncs: Vec<&str> = can_log
        .lines()
        .filter(|l| l.ends_with(&sync_line) && candump_us(l).abs_diff(sync_unix_us) <= 1)
        .collect();
    assert_eq!(
        syncs.len(),
        1,
        "cycle {k}'s SYNC ({sync_line} at {sync_unix_us} µs)"
    );
    // The encoder's answer to it follows in can.log (TPDO 0x181, the counter at byte 5).
    let tpdo = can_log
        .lines()
        .skip_while(|l| *l != syncs[0])
        .find(|l| l.contains(" 181#"))
        .expect("the encoder's TPDO after the SYNC");
    assert_eq!(
        &tpdo[tpdo.len() - 6..tpdo.len() - 4],
        format!("{counter:02X}")
    );
    // The SMO line: serial.log's origin + its time = cycle 0 + drive_written_us.
    let written_us = us(row, "drive_written_us").expect("drive_written_us");
    let smo_line = format!("-> SMO 1 {}<0x0A>", row["smo"]);
    let at_us = cycle0_ns / 1000 + written_us;
    let smo: Vec<&str> = serial_log
        .lines()
        .filter(|l| {
            l.ends_with(&smo_line) && (serial_origin_ns / 1000 + serial_us(l)).abs_diff(at_us) <= 2
        })
        .collect();
    assert_eq!(smo.len(), 1, "cycle {k}'s {smo_line} at {at_us} µs");

    // serial.log: one line per command and per whole answer (`*IDN?`'s 80-odd bytes on one).
    let idn = serial_log
        .lines()
        .skip_while(|l| !l.ends_with("-> *IDN?<0x0A>"))
        .nth(1)
        .expect("the *IDN? answer");
    assert!(
        idn.contains("<- (c)2015 Physik Instrumente (PI) GmbH & Co. KG, C-867.160, ")
            && idn.ends_with("<0x0A>"),
        "{idn}"
    );
    for line in serial_log.lines() {
        let text = line
            .split_once(" -> ")
            .or(line.split_once(" <- "))
            .unwrap()
            .1;
        assert!(
            text.ends_with("<0x0A>") || text == "<0x18>",
            "a line that is no whole message: {line}"
        );
    }
}
