//! `--sensors FILE`: the shipped profiles load (the catalogue's is exactly the catalogue the
//! bridge reads without it), and a wrong file is refused naming its line and key — an unknown
//! key, NaN, a duplicate COB-ID, … — by the library and by the binary with exit status 2.

mod runtime_support;

use std::path::{Path, PathBuf};

use pum_bridge::can::{
    PairingMode, ProfileProblem, SdoValue, SensorProfile, SensorProfileError,
    sensor_profile_file::load,
};
use pum_protocols::can::ObjectAddress;
use runtime_support::{BridgeArgs, texts};

fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scripts")
        .join(name)
}

fn cia_text() -> String {
    std::fs::read_to_string(script("sensors-cia.toml")).unwrap()
}

fn refused(text: &str) -> SensorProfileError {
    load(text, Path::new("bad.toml")).expect_err("the profile is refused")
}

/// `(line, key, problem)` of an `Invalid` error.
fn invalid(e: SensorProfileError) -> (usize, String, ProfileProblem) {
    match e {
        SensorProfileError::Invalid {
            line, key, problem, ..
        } => (line, key, problem),
        other => panic!("not a refused value: {other}"),
    }
}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("{needle:?} not in the text"))
        + 1
}

#[test]
fn the_shipped_profiles_load() {
    let cia = SensorProfile::from_path(&script("sensors-cia.toml")).unwrap();
    assert_eq!(cia.pairing, PairingMode::SyncWindow);
    assert_eq!(cia.encoder.device_profile, Some(406));
    assert_eq!(cia.force.device_profile, Some(401));
    assert_eq!(cia.encoder.startup.len(), 7);
    assert_eq!(
        cia.force.startup[2].object,
        ObjectAddress::new(0x1a00, 0x01)
    );
    assert_eq!(cia.force.startup[2].value, SdoValue::U32(0x6401_0110));
    // 0.5 V → 1638 counts reads as 0 N within one count (114.4 µN).
    let f = cia.force.pdo.value.physical(1638);
    assert!(f.abs() < 114.4e-6, "{f}");
    assert_eq!(cia.heartbeat_timeout().as_millis(), 300);

    let mut catalogue = SensorProfile::from_path(&script("sensors-catalogue.toml")).unwrap();
    catalogue.file = None;
    assert_eq!(catalogue, SensorProfile::catalogue());
}

#[test]
fn an_unknown_key_is_named_with_its_line() {
    let text = cia_text().replacen("node_id = 1", "nod_id = 1", 1);
    let e = refused(&text);
    let message = e.to_string();
    assert_eq!(e.line(), Some(line_of(&text, "nod_id")), "{message}");
    assert!(message.contains("unknown field `nod_id`"), "{message}");
    assert!(message.contains("node_id"), "the allowed keys: {message}");
    assert!(message.starts_with("bad.toml: line "), "{message}");
}

#[test]
fn nan_and_infinity_are_refused() {
    let text = cia_text().replace("scale = 1.1444441053498947e-4", "scale = nan");
    let (line, key, problem) = invalid(refused(&text));
    assert_eq!(key, "force.pdo.value.scale");
    assert_eq!(line, line_of(&text, "scale = nan"));
    assert!(matches!(problem, ProfileProblem::NotFinite { value } if value.is_nan()));
    let text = cia_text().replace("offset = -0.1875", "offset = -inf");
    let (_, key, _) = invalid(refused(&text));
    assert_eq!(key, "force.pdo.value.offset");
}

#[test]
fn a_cob_id_used_twice_is_named_with_the_first_user() {
    let text = cia_text().replace("cob_id = 0x182", "cob_id = 0x181");
    let e = refused(&text);
    let message = e.to_string();
    let (line, key, problem) = invalid(e);
    assert_eq!(key, "force.pdo.cob_id");
    assert_eq!(line, line_of(&text, "[force.pdo]") + 1);
    assert_eq!(
        problem,
        ProfileProblem::DuplicateCobId {
            cob_id: 0x181,
            other: format!(
                "`encoder.pdo.cob_id` (line {})",
                line_of(&text, "[encoder.pdo]") + 1
            ),
        }
    );
    assert!(
        message.contains("= 0x181 is already used by `encoder.pdo.cob_id`"),
        "{message}"
    );
    // A node id whose heartbeat another node has; a PDO on the bridge's SYNC.
    let text = cia_text().replace("node_id = 2", "node_id = 1");
    let (_, key, problem) = invalid(refused(&text));
    assert_eq!(key, "force.node_id");
    assert!(matches!(
        problem,
        ProfileProblem::DuplicateCobId { cob_id: 0x701, .. }
    ));
    let text = cia_text().replace("cob_id = 0x182", "cob_id = 0x080");
    let (_, _, problem) = invalid(refused(&text));
    assert_eq!(
        problem,
        ProfileProblem::DuplicateCobId {
            cob_id: 0x080,
            other: "the bridge's SYNC".into()
        }
    );
}

#[test]
fn other_refusals_name_their_key() {
    for (from, to, key) in [
        (
            "pairing = \"sync_window\"",
            "pairing = \"sync_counter\"",
            "profile.pairing",
        ),
        (
            "pairing = \"sync_window\"",
            "pairing = \"fast\"",
            "profile.pairing",
        ),
        ("node_id = 1", "node_id = 200", "encoder.node_id"),
        ("type = \"i16\"", "type = \"f32\"", "force.pdo.value.type"),
        ("scale = 0.0001", "scale = 0", "encoder.pdo.value.scale"),
        ("dlc = 2", "dlc = 1", "force.pdo.dlc"),
        (
            "object = \"0x1A00:01\"",
            "object = \"1A00\"",
            "encoder.startup.object",
        ),
        (
            "u16 = 100\nnote = \"heartbeat every 100 ms\"\n\n[[encoder.expect]]",
            "u16 = 50\nnote = \"heartbeat every 100 ms\"\n\n[[encoder.expect]]",
            "encoder.startup.object",
        ),
        (
            "u32 = 0x60040020",
            "u32 = 0x60040020\nu8 = 1",
            "encoder.startup.object",
        ),
        (
            "u8 = 0\nnote = \"TPDO1 mapping: no entries\"",
            "u8 = 300\nnote = \"TPDO1 mapping: no entries\"",
            "encoder.startup.u8",
        ),
    ] {
        let text = cia_text().replacen(from, to, 1);
        assert_ne!(text, cia_text(), "{from:?} is in the file");
        let e = refused(&text);
        let message = e.to_string();
        let (_, k, _) = invalid(e);
        assert_eq!(k, key, "{message}");
        assert!(message.contains(&format!("key `{key}`")), "{message}");
    }
    // SDO entries for a node without an SDO server.
    let text = cia_text().replacen("device_profile = 401\n", "", 1);
    let (_, key, problem) = invalid(refused(&text));
    assert_eq!(key, "force.startup.object");
    assert_eq!(problem, ProfileProblem::SdoWithoutDeviceProfile);
}

#[test]
fn the_binary_refuses_a_bad_profile_with_exit_2_before_touching_anything() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, cia_text().replace("cob_id = 0x182", "cob_id = 0x181")).unwrap();
    let port = tmp.path().join("no-such-port");
    let can = "slcan:/nonexistent";
    for command in [
        BridgeArgs::at("track", &port, can).out(&tmp.path().join("run")),
        BridgeArgs::at("probe", &port, can),
        BridgeArgs::at("surgery", &port, can)
            .opt("--procedure", script("vta-surgery.toml").display())
            .out(&tmp.path().join("run2")),
    ] {
        let out = command.opt("--sensors", bad.display()).run();
        assert_eq!(out.status.code(), Some(2), "{}", texts(&out));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr
                .contains("key `force.pdo.cob_id` = 0x181 is already used by `encoder.pdo.cob_id`"),
            "{}",
            texts(&out)
        );
        assert!(
            !tmp.path().join("run").exists(),
            "no run folder for bad input"
        );
    }
}
