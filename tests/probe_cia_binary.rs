//! `pum-bridge probe --sensors` (the real binary) against `pum-mock --sensor-profile cia`: each
//! node's identity, device type, error register and TPDO1 read over SDO as found, what the
//! start-up will change, the measurement after it — and a diagnosis, exit 1, when the nodes do
//! not fit the profile (another device profile; a layout the mapping does not carry).

mod runtime_support;

use std::path::Path;

use runtime_support::{BridgeArgs, MockProcess, texts};

fn probe(mock: &MockProcess, profile: &Path, json: bool) -> std::process::Output {
    let mut args = BridgeArgs::new("probe", mock)
        .opt("--sensors", profile.display())
        .opt("--measure-s", 0.2);
    if json {
        args = args.flag("--json");
    }
    args.run()
}

fn cia_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scripts/sensors-cia.toml"
    ))
    .unwrap()
}

#[test]
fn probe_reads_the_nodes_as_found_then_configures_and_measures_them() {
    let mock = MockProcess::start(&["--sensor-profile", "cia"]);
    let out = probe(
        &mock,
        Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/scripts/sensors-cia.toml"
        )),
        true,
    );
    assert_eq!(out.status.code(), Some(0), "{}", texts(&out));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(r["ok"], true);
    let (enc, force) = (&r["sdo"][0], &r["sdo"][1]);
    assert_eq!(enc["node"], "encoder node 1");
    assert_eq!(enc["identity"]["product_code"], 0x0406_0001);
    assert_eq!(force["identity"]["product_code"], 0x0401_0001);
    assert_eq!(
        enc["device_type"],
        "0x00080196 (CiA 406, additional information 0x0008)"
    );
    assert_eq!(force["error_register"], 0);
    // As found: from the shelf, event-driven, heartbeat off, both inputs mapped.
    assert_eq!(force["tpdo"]["transmission_type"], 255);
    assert_eq!(force["heartbeat_ms"], 0);
    assert_eq!(
        force["tpdo"]["mapping"],
        serde_json::json!(["0x6401:01/16", "0x6401:02/16"])
    );
    let changes: Vec<&str> = force["changes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert!(
        changes.contains(&"force node 2: TPDO1 mapping 0x6401:01/16 0x6401:02/16 → 0x6401:01/16"),
        "{changes:?}"
    );
    assert!(changes.contains(&"force node 2: TPDO1 transmission type 255 → 1"));
    assert_eq!(force["problems"], serde_json::json!([]));
    // Configured and measured after.
    assert_eq!(r["sensor_setup"]["pairing"], "sync_window");
    assert!(
        r["sensors"]
            .as_array()
            .unwrap()
            .iter()
            .all(|s| s["present"] == true)
    );
}

#[test]
fn a_node_that_does_not_fit_the_profile_is_diagnosed_and_fails_the_probe() {
    let tmp = tempfile::tempdir().unwrap();
    // The profile says the force node is a CiA 404 device: it is a CiA 401 one.
    let wrong_device = tmp.path().join("wrong-device.toml");
    std::fs::write(
        &wrong_device,
        cia_text().replacen("device_profile = 401", "device_profile = 404", 1),
    )
    .unwrap();
    let mock = MockProcess::start(&["--sensor-profile", "cia"]);
    let out = probe(&mock, &wrong_device, false);
    assert_eq!(out.status.code(), Some(1), "{}", texts(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(
            "force node 2: is a CiA 401 device (0x1000 = 0x00040191), the profile says CiA 404"
        ),
        "{stderr}"
    );
    drop(mock);
    // The profile reads a 16-bit position where the encoder maps 32 bits: the start-up accepts
    // it (nothing it writes is wrong), the diagnosis does not.
    let wrong_layout = tmp.path().join("wrong-layout.toml");
    std::fs::write(
        &wrong_layout,
        cia_text().replacen("type = \"i32\"", "type = \"i16\"", 1),
    )
    .unwrap();
    let mock = MockProcess::start(&["--sensor-profile", "cia"]);
    let out = probe(&mock, &wrong_layout, false);
    assert_eq!(out.status.code(), Some(1), "{}", texts(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(
            "MISMATCH encoder node 1: the profile reads a i16 at byte 0, but the mapping puts \
             0x6004:00/32 (32 bits) there"
        ),
        "{stdout}"
    );
}
