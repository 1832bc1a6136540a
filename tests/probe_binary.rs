//! `pum-bridge probe` as the real binary against peers on real ptys: a minimal box on one, an
//! slcan adapter with both nodes on the other. Exit 0 and a JSON object when all answer; exit
//! 1 and a message naming what is missing otherwise.

mod can_support;
mod driver_support;
mod runtime_support;

use std::sync::atomic::Ordering;

use can_support::{Acks, SlcanPeer};
use driver_support::ReactiveBox;
use runtime_support::BridgeArgs;

#[test]
fn probe_exits_0_with_a_json_object_when_the_box_and_both_sensors_answer() {
    let gcs = ReactiveBox::start();
    let can = SlcanPeer::start(Acks::Cr);
    // RS-232 at the factory baud, said explicitly (a pty alone is taken as usb: probe_mock.rs).
    let out = BridgeArgs::at("probe", &gcs.path, &can.spec())
        .opt("--baud", 115200)
        .flag("--json")
        .opt("--measure-s", 0.5)
        .run();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "stdout {stdout}\nstderr {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_str(&stdout).expect("one JSON object");
    assert_eq!(json["ok"], true);
    assert_eq!(json["box"]["model"], "C-867.160");
    assert_eq!(json["box"]["stage"], "M-663.465");
    assert_eq!(json["box"]["travel"]["max_mm"], 18.0);
    assert_eq!(json["box"]["max_motor_output"], 32767);
    assert_eq!(json["box"]["servo_on"], false);
    assert_eq!(json["box"]["referenced"], false);
    assert_eq!(json["box"]["error"]["code"], 0);
    assert_eq!(json["can"]["backend"], "slcan");
    assert_eq!(json["sensors"][0]["name"], "encoder");
    assert_eq!(json["sensors"][1]["name"], "force");
    for node in [0, 1] {
        let s = &json["sensors"][node];
        assert_eq!(s["present"], true, "{s}");
        assert_eq!(s["heartbeat_state"], "Operational", "{s}");
        let counts = &s["counts"];
        let seen = counts["on_time"].as_u64().unwrap() + counts["late"].as_u64().unwrap();
        assert!(seen > 0, "{s}");
    }
    // The first encoder sample answers the first SYNC: 90 000 counts = 9 mm, counter 1.
    assert_eq!(json["sensors"][0]["sample"]["value"], 9.0);
    assert_eq!(json["sensors"][0]["sample"]["unit"], "mm");
    assert_eq!(json["sensors"][0]["sample"]["sync_counter"], 1);
    assert!(json["can"]["syncs_sent"].as_u64().unwrap() >= 400);
    assert!(json["can"]["bus_load"]["bits_per_s"].as_f64().unwrap() > 0.0);
    assert!(
        json["can"]["serial_line"]["received_bytes_per_s"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    assert_eq!(
        json["link_budget"]["verdict"], "refused",
        "115200 cannot carry 1 kHz"
    );
    assert_eq!(json["link_budget"]["suggested_rate_hz"], 800);
    gcs.stop();
    can.stop();
}

#[test]
fn probe_prints_a_table_by_default() {
    let gcs = ReactiveBox::start();
    let can = SlcanPeer::start(Acks::Cr);
    let out = BridgeArgs::at("probe", &gcs.path, &can.spec())
        .opt("--link", "usb")
        .opt("--measure-s", 0.2)
        .run();
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    for row in [
        "box       C-867.160",
        "stage     M-663.465",
        "encoder   node 1: heartbeat Operational",
        "force     node 2:",
        "bus load  ",
        "link      usb at 1000 Hz",
        "result    ok",
    ] {
        assert!(stdout.contains(row), "no {row:?} in\n{stdout}");
    }
    gcs.stop();
    can.stop();
}

#[test]
fn probe_against_a_missing_port_exits_1_naming_it() {
    let can = SlcanPeer::start(Acks::Cr);
    let out = BridgeArgs::at("probe", "/dev/ttyNOPE-pum-probe", &can.spec())
        .opt("--measure-s", 0.2)
        .run();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("the box does not answer: /dev/ttyNOPE-pum-probe does not exist"),
        "{stderr}"
    );
    // The sensors were still probed, and they are fine.
    assert!(!stderr.contains("no samples"), "{stderr}");
    can.stop();
}

#[test]
fn probe_names_a_silent_sensor_and_what_to_check() {
    let gcs = ReactiveBox::start();
    let can = SlcanPeer::start(Acks::Cr);
    can.switches
        .mute_force_samples
        .store(true, Ordering::Relaxed);
    can.switches
        .mute_force_heartbeat
        .store(true, Ordering::Relaxed);
    let out = BridgeArgs::at("probe", &gcs.path, &can.spec())
        .flag("--json")
        .opt("--measure-s", 0.2)
        .run();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("no samples from the force sensor (node 2, TPDO 0x182); it sends nothing: check its power, the bus termination"),
        "{stderr}"
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["ok"], false);
    assert_eq!(json["sensors"][0]["present"], true);
    assert_eq!(json["sensors"][1]["present"], false);
    assert_eq!(json["box"]["model"], "C-867.160");
    gcs.stop();
    can.stop();
}

#[test]
fn probe_names_a_missing_can_interface_or_kernel_can() {
    // On a kernel without CAN (this build machine) the message is that; on one with CAN (a lab
    // PC, the vcan VM) an interface that does not exist is named as such. Either way: exit 1.
    let has_can = socketcan::Socket::open_iface(0)
        .map(|_: socketcan::CanSocket| ())
        .is_ok();
    let gcs = ReactiveBox::start();
    let out = BridgeArgs::at("probe", &gcs.path, "socketcan:pumabsent0")
        .opt("--measure-s", 0.2)
        .run();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let expected = if has_can {
        "socketcan:pumabsent0: no interface pumabsent0"
    } else {
        "this kernel has no CAN support (socket(AF_CAN) fails)"
    };
    assert!(stderr.contains(expected), "{stderr}");
    gcs.stop();
}

#[test]
fn bad_arguments_exit_2_with_what_is_wrong() {
    let out = BridgeArgs::at("probe", "/dev/x", "vcan0").run();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("expected socketcan:IFACE or slcan:PATH[@BAUD]"),
        "{stderr}"
    );
    let out = BridgeArgs::at("probe", "/dev/x", "slcan:/dev/y")
        .opt("--baud", 9600)
        .opt("--link", "usb")
        .run();
    assert_eq!(out.status.code(), Some(2));
}
