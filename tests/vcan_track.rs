//! A lockstep `track` run of 2500 cycles with the sensor nodes on a kernel CAN interface
//! (`vcan0`, SocketCAN) and the box on a pty, through the same code as `pum-bridge track`
//! (`runtime::job::run_to_folder`), against the mock in this process: the tracking errors equal
//! those of the same run with the nodes behind the slcan adapter on a pty — the transport adds
//! nothing — and the run folder's candump log names `vcan0`.
//!
//! Needs `vcan0` up: `scripts/vcan-tests.sh` (here if the kernel has vcan, else in the qemu VM).
//! Fails with a message where `vcan0` is absent.
#![cfg(feature = "vcan_tests")]

use std::time::Duration;

use pum_bridge::can::CanSpec;
use pum_bridge::control::{GainSet, LawKind};
use pum_bridge::gcs::SerialLink;
use pum_bridge::job;
use pum_bridge::runtime::realtime::RealtimeRequest;
use pum_bridge::runtime::{MotionSpec, PaceRequest, RunSpec, SafetyConfig, TrackSpec, Wave};
use pum_bridge::sim::Compensation;
use pum_device_mock::{CanTransport, MockConfig};
use socketcan::Socket as _;

/// Under the `vcan_tests` feature a missing `vcan0` is a failure, not a skip (as socketcan-rs's
/// own vcan tests do): the group must not pass where it did not run.
fn require_vcan0() {
    if let Err(e) = socketcan::CanSocket::open("vcan0") {
        panic!(
            "vcan0 is not available here ({e}, os error {:?}): set it up with scripts/vcan.sh, or \
             run the group in the qemu VM with scripts/vcan-tests.sh",
            e.raw_os_error()
        );
    }
}

/// (e_rms, e_max, (experiment, planned, run cycles), candump text).
type Run = (f64, f64, (u64, u64, u64), String);

/// One 2.5 s run on the given transport: (e_rms, e_max, (experiment, planned, run cycles), candump
/// text), or the number of samples held when a sample missed the lockstep's wait.
fn track_on(can: CanTransport) -> Result<Run, u64> {
    let mock = pum_device_mock::start(MockConfig {
        can,
        ..MockConfig::default()
    })
    .expect("mock");
    let spec = RunSpec {
        port: mock.serial_path().to_owned(),
        link: SerialLink::Usb,
        can: mock.can_spec().parse::<CanSpec>().unwrap(),
        sensors: None,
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
        motion: MotionSpec::Track(TrackSpec {
            wave: Wave::Sine,
            amplitude_mm: 2.0,
            frequency_hz: 5.0,
            duration_s: 2.5,
        }),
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
        "vcan track",
        None,
        None,
    )
    .unwrap();
    let result = outcome.result.expect("the run starts");
    assert!(result.completed(), "{:?}", result.abort_line());
    assert_eq!(result.timing.recorder_dropped, 0);
    if result.timing.missing_samples > 0 {
        return Err(result.timing.missing_samples);
    }
    let m = result.metrics.expect("metrics");
    let candump = std::fs::read_to_string(outcome.folder.can_log()).unwrap();
    Ok((
        m.e_rms_mm,
        m.e_max_mm,
        (
            result.experiment_cycles,
            result.planned_cycles,
            result.cycles,
        ),
        candump,
    ))
}

/// A pair of runs (vcan0, then slcan) in which no sample was held. A held sample (the VM
/// descheduled past the lockstep's 400 ms wait: TCG on a loaded host) makes another, equally
/// valid run that cannot equal the other transport's; such a pair is run again, three times at
/// most, and the test fails if none is clean.
fn clean_pair() -> (Run, Run) {
    for attempt in 1..=3 {
        let v = track_on(CanTransport::SocketCan {
            iface: "vcan0".into(),
        });
        let s = track_on(CanTransport::Slcan { link: None });
        match (v, s) {
            (Ok(v), Ok(s)) => return (v, s),
            (v, s) => println!(
                "attempt {attempt}: samples held: vcan0 {:?}, slcan {:?}; again",
                v.err(),
                s.err()
            ),
        }
    }
    panic!("three pairs of lockstep runs, none without a held sample");
}

#[test]
fn track_over_vcan_equals_track_over_slcan() {
    require_vcan0();
    let ((rms_v, max_v, cycles, candump), (rms_s, max_s, _, _)) = clean_pair();
    println!("vcan0: e_rms {rms_v:.6} e_max {max_v:.6}; slcan: e_rms {rms_s:.6} e_max {max_s:.6}");
    // 2.5 s of experiment, then the end: to the trough at 2.55 s, 100 ms back, 200 ms of hold.
    let (experiment, planned, ran) = cycles;
    assert_eq!((experiment, planned), (2500, 2500 + 350));
    // Then the settle: the zero drive written, its delay passed, and the samples watched after.
    use pum_bridge::runtime::cycle::{MAX_SETTLE_CYCLES, SETTLE_SAMPLES};
    let settle = ran - planned;
    assert!(
        (SETTLE_SAMPLES + 1..=MAX_SETTLE_CYCLES).contains(&settle),
        "{settle} settle cycles after the {planned} planned"
    );
    assert!(
        candump.lines().any(|l| l.contains(" vcan0 080#")),
        "SYNCs on vcan0"
    );
    assert_eq!(
        (rms_v, max_v),
        (rms_s, max_s),
        "lockstep: the transport adds nothing"
    );
}
