//! The real binaries with off-the-shelf CANopen sensors: `pum-bridge track` and `surgery` with
//! `--sensors scripts/sensors-cia.toml` against `pum-mock --sensor-profile cia` (a CiA 406
//! encoder and a CiA 401 analog input, configured over SDO at start, no SYNC echo) over slcan on
//! real ptys, beside the same runs on the default catalogue: the same tracking errors (the
//! encoder's step is the catalogue's 0.1 µm; the force is quantised by the analog input to
//! 114.4 µN), the report saying which pairing ran — and a node that refuses a start-up write
//! stopping the run before any motion, with the abort's meaning in the line.

mod runtime_support;

use std::path::{Path, PathBuf};

use runtime_support::{BridgeArgs, Folder, MockProcess, texts};

/// One count of the analog input in N: (10 V / 32767) × (1.5 N / 4 V).
const ANALOG_STEP_N: f64 = 3.75 / 32767.0;

fn cia_profile() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/sensors-cia.toml")
}

/// `track` in free pace, 2 s of a 5 Hz sine of 2 mm into `out`, on `sensors` if given.
fn track(mock: &MockProcess, out: &Path, sensors: Option<&Path>) -> std::process::Output {
    let mut args = BridgeArgs::new("track", mock)
        .opt("--pace", "free")
        .opt("--wave", "sine")
        .opt("--freq", 5)
        .opt("--amp", 2)
        .opt("--duration", 2)
        .out(out);
    if let Some(s) = sensors {
        args = args.opt("--sensors", s.display());
    }
    args.run()
}

#[test]
fn track_on_cia_devices_gives_the_catalogues_tracking_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let cia = MockProcess::start(&["--sensor-profile", "cia"]);
    let out = track(&cia, &tmp.path().join("cia"), Some(&cia_profile()));
    assert_eq!(out.status.code(), Some(0), "{}", texts(&out));
    drop(cia);
    let catalogue = MockProcess::start(&[]);
    let out_c = track(&catalogue, &tmp.path().join("catalogue"), None);
    assert_eq!(out_c.status.code(), Some(0), "{}", texts(&out_c));
    drop(catalogue);

    let f = Folder::read(&tmp.path().join("cia"), &["tracking", "error", "drive"]);
    let c = Folder::read(
        &tmp.path().join("catalogue"),
        &["tracking", "error", "drive"],
    );
    let (r, rc) = (f.run(), c.run());
    let e = |run: &serde_json::Value, k: &str| run[k].as_f64().unwrap();
    println!(
        "CiA profile: e_rms {:.6} mm, e_max {:.6} mm; catalogue: e_rms {:.6} mm, e_max {:.6} mm",
        e(r, "e_rms_mm"),
        e(r, "e_max_mm"),
        e(rc, "e_rms_mm"),
        e(rc, "e_max_mm")
    );
    // The encoder reads in the catalogue's 0.1 µm: within one count (in fact equal).
    for k in ["e_rms_mm", "e_max_mm"] {
        assert!(
            (e(r, k) - e(rc, k)).abs() <= 1e-4,
            "{k}: {} vs {}",
            e(r, k),
            e(rc, k)
        );
    }
    assert_eq!(f.trace.len(), c.trace.len());
    // Sample for sample the same stage — unless a loaded machine held a sample in one run (a
    // partner sample later than the free pace's 20 ms is missing, and the law then sees the
    // held position: another, equally valid run).
    let missing = |run: &serde_json::Value| run["timing"]["missing_samples"].as_u64().unwrap();
    println!(
        "missing samples: CiA {}, catalogue {}",
        missing(r),
        missing(rc)
    );
    if missing(r) == 0 && missing(rc) == 0 {
        assert_eq!(f.trace.position_mm, c.trace.position_mm);
    }
    // The force at rest (0 N) reads within one analog count.
    assert!(
        f.trace.force_n.iter().all(|x| x.abs() <= ANALOG_STEP_N),
        "{:?}",
        &f.trace.force_n[..5]
    );
    // Which pairing ran, and what the start-up did, in both reports.
    let s = &r["bus"]["sensors"];
    assert_eq!(s["pairing"], "sync_window");
    assert_eq!(s["startup"].as_array().unwrap().len(), 2);
    assert_eq!(s["sdo"]["transfers"], 31);
    assert!(s["startup_ms"].as_f64().unwrap() > 0.0);
    assert_eq!(rc["bus"]["sensors"]["pairing"], "sync_counter");
    assert!(
        f.report_md.contains("sync window") || f.report_md.contains("by time"),
        "{}",
        f.report_md
    );
    assert!(
        c.report_md.contains("by the SYNC counter"),
        "{}",
        c.report_md
    );
    // The start-up's SDO frames are in the candump log, before the first SYNC.
    let log = std::fs::read_to_string(f.dir.join("can.log")).unwrap();
    let first_sync = log.lines().position(|l| l.contains(" 080#")).unwrap();
    let sdo = log
        .lines()
        .filter(|l| l.contains(" 601#") || l.contains(" 602#"))
        .count();
    assert_eq!(sdo, 31);
    assert!(
        log.lines()
            .take(first_sync)
            .filter(|l| l.contains(" 581#"))
            .count()
            > 10
    );
}

/// `surgery` with the shipped procedure in free pace into `out`, on `sensors` if given.
fn surgery(mock: &MockProcess, out: &Path, sensors: Option<&Path>) -> std::process::Output {
    let mut args = BridgeArgs::new("surgery", mock)
        .opt(
            "--procedure",
            concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/vta-surgery.toml"),
        )
        .opt("--pace", "free")
        .out(out);
    if let Some(s) = sensors {
        args = args.opt("--sensors", s.display());
    }
    args.run()
}

#[test]
fn surgery_on_cia_devices_completes_like_on_the_catalogue() {
    let tmp = tempfile::tempdir().unwrap();
    let cia = MockProcess::start(&["--sensor-profile", "cia", "--scenario", "membrane"]);
    let out = surgery(&cia, &tmp.path().join("cia"), Some(&cia_profile()));
    assert_eq!(out.status.code(), Some(0), "{}", texts(&out));
    drop(cia);
    let catalogue = MockProcess::start(&["--scenario", "membrane"]);
    let out_c = surgery(&catalogue, &tmp.path().join("catalogue"), None);
    assert_eq!(out_c.status.code(), Some(0), "{}", texts(&out_c));
    drop(catalogue);
    let plots = ["tracking", "error", "drive", "force", "procedure"];
    let f = Folder::read(&tmp.path().join("cia"), &plots);
    let c = Folder::read(&tmp.path().join("catalogue"), &plots);
    let (s, sc) = (&f.report["surgery"], &c.report["surgery"]);
    assert_eq!(s["outcome"], "completed");
    let phases = |s: &serde_json::Value| -> Vec<String> {
        s["phases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["name"].as_str().unwrap().to_owned())
            .collect()
    };
    assert_eq!(phases(s), phases(sc));
    let g = |s: &serde_json::Value, k: &str| s[k].as_f64().unwrap();
    println!(
        "contact: CiA {:.4} s at {:.4} N, catalogue {:.4} s at {:.4} N; peak force {:.4} / {:.4} N",
        g(s, "contact_time_s"),
        g(s, "force_at_trigger_n"),
        g(sc, "contact_time_s"),
        g(sc, "force_at_trigger_n"),
        g(s, "peak_force_n"),
        g(sc, "peak_force_n")
    );
    // The trigger sees the force in steps of 114.4 µN: the same contact within a cycle or two
    // (the membrane's force rises ~0.3 N/mm × the approach speed per cycle).
    assert!((g(s, "contact_time_s") - g(sc, "contact_time_s")).abs() <= 2e-3);
    assert!((g(s, "force_at_trigger_n") - g(sc, "force_at_trigger_n")).abs() <= 2e-3);
    assert_eq!(f.run()["bus"]["sensors"]["pairing"], "sync_window");
}

#[test]
fn a_refused_start_up_write_stops_the_run_before_motion_with_the_abort_meaning() {
    let tmp = tempfile::tempdir().unwrap();
    // Map the heartbeat time into TPDO1: the encoder refuses it (0x1017 is not mappable).
    let text = std::fs::read_to_string(cia_profile()).unwrap().replacen(
        "u32 = 0x60040020",
        "u32 = 0x10170010",
        1,
    );
    let profile = tmp.path().join("bad-mapping.toml");
    std::fs::write(&profile, text).unwrap();
    let mock = MockProcess::start(&[
        "--sensor-profile",
        "cia",
        "--truth-trace",
        tmp.path().join("truth.csv").to_str().unwrap(),
    ]);
    let out = track(&mock, &tmp.path().join("run"), Some(&profile));
    assert_eq!(out.status.code(), Some(1), "{}", texts(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(
            "encoder node 1: the start-up write 0x1A00:01 = 0x10170010 (TPDO1 entry 1: position \
             value 0x6004:00, 32 bits) failed"
        ),
        "{stderr}"
    );
    assert!(
        stderr.contains("0x06040041 (object cannot be mapped to the PDO)"),
        "{stderr}"
    );
    let dir = tmp.path().join("run");
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        md.contains("could not start") && md.contains("0x06040041"),
        "{md}"
    );
    let serial = std::fs::read_to_string(dir.join("serial.log")).unwrap();
    assert!(
        !serial.contains("-> SVO 1 "),
        "nothing was switched: {serial}"
    );
    assert!(
        !serial.contains("-> SMO 1 "),
        "nothing was driven: {serial}"
    );
    let can = std::fs::read_to_string(dir.join("can.log")).unwrap();
    assert!(!can.contains(" 080#"), "no SYNC went out");
    assert!(
        can.contains(" 000#0200"),
        "the nodes were stopped (NMT stop all)"
    );
    assert!(!can.contains(" 000#0100"), "and never started");
}

#[test]
fn a_sensor_fault_on_a_cia_node_is_an_emcy_that_stops_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    let mock = MockProcess::start(&[
        "--sensor-profile",
        "cia",
        "--fault",
        "sensor-fault:node=encoder,at=0.5",
    ]);
    let out = track(&mock, &tmp.path().join("run"), Some(&cia_profile()));
    assert_eq!(out.status.code(), Some(1), "{}", texts(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("sent EMCY 0x7300"), "{stderr}");
    let f = Folder::read(&tmp.path().join("run"), &["tracking", "error", "drive"]);
    assert_eq!(f.run()["stop"]["kind"], "emcy");
    // The EMCY answers the SYNC 0.5 s of stage time after the first one — the setup's
    // first-samples SYNC, so motion cycle 499 —; the cycle that reads it stops the motor.
    let cycle = f.run()["stop"]["cycle"].as_u64().unwrap();
    assert!((499..=500).contains(&cycle), "stopped at cycle {cycle}");
}

/// A shelf device rarely sits at the catalogue's ids: with the nodes at 5 and 6 (the mock's
/// `--cia-node-ids`, the profile rewritten to match) a fault names the node by its own id.
#[test]
fn a_fault_names_the_node_by_the_id_the_profile_gives_it() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(cia_profile()).unwrap();
    let moved = text
        .replace("node_id = 1", "node_id = 5")
        .replace("node_id = 2", "node_id = 6")
        .replace("0x081", "0x085")
        .replace("0x082", "0x086")
        .replace("181", "185")
        .replace("182", "186");
    let profile = tmp.path().join("sensors-5-6.toml");
    std::fs::write(&profile, moved).unwrap();
    let mock = MockProcess::start(&[
        "--sensor-profile",
        "cia",
        "--cia-node-ids",
        "5,6",
        "--fault",
        "sensor-fault:node=force,at=0.5",
    ]);
    let out = track(&mock, &tmp.path().join("run"), Some(&profile));
    assert_eq!(out.status.code(), Some(1), "{}", texts(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("the force node (id 6) sent EMCY 0x7300"),
        "{stderr}"
    );
    assert!(!stderr.contains("(id 2)"), "{stderr}");
    let f = Folder::read(&tmp.path().join("run"), &[]);
    let text = f.run()["stop"]["text"].as_str().unwrap().to_owned();
    assert!(text.contains("force node (id 6)"), "{text}");
    assert!(
        f.report_md.contains("force node (id 6)"),
        "report.md names the node by its id"
    );
}

/// A node that is faulty before the start: the setup refuses at the first samples, names the
/// node, and nothing moves.
#[test]
fn a_node_faulty_before_the_start_stops_the_setup_at_the_first_samples() {
    let tmp = tempfile::tempdir().unwrap();
    let mock = MockProcess::start(&["--fault", "sensor-fault:node=force,at=0"]);
    let out = track(&mock, &tmp.path().join("run"), None);
    assert_eq!(out.status.code(), Some(1), "{}", texts(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(
            "the run could not start: first samples: the force node (id 2) reports a sensor fault"
        ),
        "{stderr}"
    );
}
