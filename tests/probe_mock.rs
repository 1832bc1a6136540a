//! `pum-bridge probe` as the real binary against the mock (`pum_device_mock::start`, in this
//! test's process; the binary opens its ptys like a box and an adapter): exit 0 and one JSON
//! object with every field; a missing port exits 1 and names it; a box that falls silent exits 1.

use pum_device_mock::{Fault, MockConfig, MockHandle};

mod runtime_support;
use runtime_support::BridgeArgs;

fn mock(faults: &[&str]) -> MockHandle {
    pum_device_mock::start(MockConfig {
        faults: faults.iter().map(|f| f.parse::<Fault>().unwrap()).collect(),
        ..MockConfig::default()
    })
    .expect("mock starts")
}

#[test]
fn probe_against_the_mock_exits_0_with_every_field() {
    let handle = mock(&[]);
    let out = BridgeArgs::new("probe", &handle).flag("--json").run();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "stdout {stdout}\nstderr {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(json["ok"], true);
    let b = &json["box"];
    assert_eq!(b["model"], "C-867.160");
    assert_eq!(b["stage"], "M-663.465");
    assert_eq!(b["axes"], serde_json::json!(["1"]));
    assert_eq!(b["travel"]["min_mm"], 0.0);
    assert_eq!(b["travel"]["max_mm"], 18.0);
    assert_eq!(b["max_motor_output"], 32767);
    assert_eq!(b["referenced"], false);
    assert_eq!(b["error"]["code"], 0);
    assert_eq!(b["link"], "usb");
    for (i, unit, value) in [(0, "mm", 9.0), (1, "N", 0.0)] {
        let s = &json["sensors"][i];
        assert_eq!(s["present"], true, "{s}");
        assert_eq!(s["heartbeat_state"], "Operational", "{s}");
        assert_eq!(s["sample"]["unit"], unit);
        assert!(
            (s["sample"]["value"].as_f64().unwrap() - value).abs() < 1e-3,
            "{s}"
        );
        assert!(s["heartbeats"].as_u64().unwrap() >= 5, "{s}");
        let c = &s["counts"];
        let total = c["on_time"].as_u64().unwrap() + c["missing"].as_u64().unwrap();
        assert_eq!(total, json["can"]["syncs_sent"].as_u64().unwrap(), "{s}");
    }
    assert_eq!(json["can"]["syncs_sent"], 1000);
    let load = json["can"]["bus_load"]["percent_of_1_mbit"]
        .as_f64()
        .unwrap();
    assert!(load > 10.0 && load < 40.0, "{load}");
    assert_eq!(json["link_budget"]["verdict"], "fits");
    assert!(json["problems"].as_array().unwrap().is_empty());
    let stats = handle.shutdown();
    assert_eq!(stats.syncs, 1000);
    assert_eq!(stats.command_count("CST?"), 1);
}

#[test]
fn probe_against_a_missing_port_exits_1_and_names_it() {
    let handle = mock(&[]);
    let out = BridgeArgs::at("probe", "/dev/ttyUSB-pum-missing", &handle.can_spec())
        .opt("--measure-s", 0.2)
        .run();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("/dev/ttyUSB-pum-missing does not exist"),
        "{stderr}"
    );
    handle.shutdown();
}

#[test]
fn probe_against_a_silent_box_exits_1_and_says_what_to_check() {
    let handle = mock(&["box-silent:after=0.0"]);
    // No --link: the mock's pty is taken as usb, what the mock emulates, and said so.
    let out = BridgeArgs::without_link("probe", &handle)
        .opt("--measure-s", 0.2)
        .run();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("link: usb (the port is a pty, as pum-mock's, which emulates usb"),
        "{stderr}"
    );
    assert!(
        stderr.contains(
            "the box does not answer: ERR? (the connect's first query): no answer within"
        ),
        "{stderr}"
    );
    assert!(
        stderr.contains("the link (usb; a box on RS-232 needs --link rs232:BAUD)"),
        "{stderr}"
    );
    handle.shutdown();
}
