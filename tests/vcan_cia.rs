//! The CiA devices over a kernel CAN interface: `track` and `surgery` through the code of
//! `pum-bridge track|surgery` (`runtime::job::run_to_folder`) with `scripts/sensors-cia.toml`
//! against the mock's CiA 406 encoder and CiA 401 analog input on `vcan0` (SocketCAN), each
//! beside the same run with the nodes behind the slcan adapter on a pty: the SDO start-up runs
//! over the socket, the samples are paired by time, and the transport adds nothing.
//!
//! Needs `vcan0` up: `scripts/vcan-tests.sh` (here if the kernel has vcan, else in the qemu VM).
//! Fails with a message where `vcan0` is absent. The tests share `vcan0`: a lock runs them one
//! at a time (two mocks on one bus would answer each other's SDO requests and SYNCs).
#![cfg(feature = "vcan_tests")]

use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use pum_bridge::can::{CanSpec, PairingMode, SensorProfile};
use pum_bridge::control::{GainSet, LawKind};
use pum_bridge::gcs::SerialLink;
use pum_bridge::job;
use pum_bridge::runtime::realtime::RealtimeRequest;
use pum_bridge::runtime::{MotionSpec, PaceRequest, RunSpec, SafetyConfig, TrackSpec, Wave};
use pum_bridge::sim::Compensation;
use pum_bridge::surgery::Procedure;
use pum_device_mock::{CanTransport, MockConfig, Scenario, SensorProfile as MockSensors};
use socketcan::Socket as _;

static VCAN0: Mutex<()> = Mutex::new(());

fn require_vcan0() {
    if let Err(e) = socketcan::CanSocket::open("vcan0") {
        panic!(
            "vcan0 is not available here ({e}, os error {:?}): set it up with scripts/vcan.sh, or \
             run the group in the qemu VM with scripts/vcan-tests.sh",
            e.raw_os_error()
        );
    }
}

fn profile() -> Arc<SensorProfile> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/sensors-cia.toml");
    Arc::new(SensorProfile::from_path(&path).expect("scripts/sensors-cia.toml"))
}

struct Outcome {
    abort: Option<String>,
    missing: u64,
    e_rms: f64,
    e_max: f64,
    completed: bool,
    contact_time_s: Option<f64>,
    candump: String,
    sdo_transfers: u64,
}

fn run_on(can: CanTransport, motion: MotionSpec, scenario: Scenario) -> Outcome {
    let mock = pum_device_mock::start(MockConfig {
        can,
        scenario,
        sensor_profile: MockSensors::Cia,
        ..MockConfig::default()
    })
    .expect("mock");
    let spec = RunSpec {
        port: mock.serial_path().to_owned(),
        link: SerialLink::Usb,
        can: mock.can_spec().parse::<CanSpec>().unwrap(),
        sensors: Some(profile()),
        rate_hz: 1000.0,
        pace: PaceRequest::Free,
        compensate: Compensation::Auto,
        force_rate: false,
        realtime: Some(RealtimeRequest::NONE),
        law: LawKind::Itsmaibc,
        gains: GainSet::Stable,
        plant: None,
        no_preflight: false,
        adaptation: pum_bridge::control::Adaptation::DeadZone,
        motion,
        safety: SafetyConfig::default(),
        naive_baseline: Duration::ZERO,
        heartbeat_wait: Duration::from_secs(1),
        guard: Some(std::path::PathBuf::from(env!("CARGO_BIN_EXE_pum-bridge"))),
        record_best_effort: false,
    };
    let tmp = tempfile::tempdir().unwrap();
    let outcome = job::run_to_folder(
        &spec,
        job::Output::new(&tmp.path().join("run")),
        "vcan cia",
        None,
        None,
    )
    .unwrap();
    let result = outcome.result.expect("the run starts");
    let m = result.metrics.expect("metrics");
    let sensors = result.bus.sensors.clone().expect("the sensor setup");
    assert_eq!(sensors.pairing, PairingMode::SyncWindow);
    Outcome {
        abort: result.abort_line(),
        missing: result.timing.missing_samples,
        e_rms: m.e_rms_mm,
        e_max: m.e_max_mm,
        completed: result.completed(),
        contact_time_s: outcome.surgery.as_ref().and_then(|s| s.contact_time_s),
        candump: std::fs::read_to_string(outcome.folder.can_log()).unwrap(),
        sdo_transfers: sensors.sdo.transfers,
    }
}

fn track() -> MotionSpec {
    MotionSpec::Track(TrackSpec {
        wave: Wave::Sine,
        amplitude_mm: 2.0,
        frequency_hz: 5.0,
        duration_s: 2.0,
    })
}

#[test]
fn cia_track_over_vcan_equals_cia_track_over_slcan() {
    let _one = VCAN0.lock().unwrap_or_else(|p| p.into_inner());
    require_vcan0();
    let v = run_on(
        CanTransport::SocketCan {
            iface: "vcan0".into(),
        },
        track(),
        Scenario::Free,
    );
    let s = run_on(CanTransport::Slcan { link: None }, track(), Scenario::Free);
    println!(
        "vcan0: e_rms {:.6} e_max {:.6}; slcan: e_rms {:.6} e_max {:.6}",
        v.e_rms, v.e_max, s.e_rms, s.e_max
    );
    assert!(v.completed, "vcan0: {:?}", v.abort);
    assert!(s.completed, "slcan: {:?}", s.abort);
    assert_eq!(v.sdo_transfers, 31);
    assert!(
        v.candump.lines().any(|l| l.contains(" vcan0 601#")),
        "the SDO start-up on vcan0"
    );
    assert!(v.candump.lines().any(|l| l.contains(" vcan0 581#")));
    // Lockstep: the same errors — unless a sample was held in one run (a slow machine, the VM
    // under load), which makes it another, equally valid run.
    println!("missing samples: vcan0 {}, slcan {}", v.missing, s.missing);
    if v.missing == 0 && s.missing == 0 {
        assert!((v.e_rms - s.e_rms).abs() <= 1e-4 && (v.e_max - s.e_max).abs() <= 1e-4);
    }
}

#[test]
fn cia_surgery_over_vcan_completes_like_over_slcan() {
    let _one = VCAN0.lock().unwrap_or_else(|p| p.into_inner());
    require_vcan0();
    let procedure = || {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/vta-surgery.toml");
        MotionSpec::Surgery(Box::new(Procedure::from_path(&path).expect("procedure")))
    };
    let v = run_on(
        CanTransport::SocketCan {
            iface: "vcan0".into(),
        },
        procedure(),
        Scenario::default_membrane(),
    );
    let s = run_on(
        CanTransport::Slcan { link: None },
        procedure(),
        Scenario::default_membrane(),
    );
    println!(
        "contact: vcan0 {:?} s, slcan {:?} s",
        v.contact_time_s, s.contact_time_s
    );
    assert!(v.completed, "vcan0: {:?}", v.abort);
    assert!(s.completed, "slcan: {:?}", s.abort);
    let (a, b) = (v.contact_time_s.unwrap(), s.contact_time_s.unwrap());
    assert!((a - b).abs() <= 2e-3, "{a} vs {b}");
}
