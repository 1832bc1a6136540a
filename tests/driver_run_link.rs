//! The run link (writer and reader threads) against a reactive box on a real pty: drive values
//! go out in order without waiting for answers, `ERR?` is polled and parsed, an emergency stop
//! overtakes the queue and latches, a stuck line shows as refused values, and silence, garbage
//! and a closing pty are reported as events.

mod driver_support;

use std::time::{Duration, Instant};

use driver_support::{ReactiveBox, Seen};
use pum_bridge::gcs::{
    C867, DriveRefused, DriverConfig, LinkEvent, LinkSide, RunLinkConfig, RunLinkStats, SerialLink,
    format_serial_log_line,
};
use pum_protocols::gcs::SingleByte;
use std::sync::atomic::Ordering;

fn connect(peer: &ReactiveBox) -> C867 {
    C867::connect(
        &peer.path,
        SerialLink::Usb,
        DriverConfig {
            answer_timeout: Duration::from_millis(300),
            ..DriverConfig::default()
        },
    )
    .expect("connect")
}

/// Polls every 20 ms; a queue deep enough (1 s of values) that a test thread paced at
/// sub-ms intervals never overruns a writer that the shared machine descheduled for a while.
fn fast_polls() -> RunLinkConfig {
    RunLinkConfig {
        queue_capacity: 1024,
        error_poll_interval: Some(Duration::from_millis(20)),
        poll_answer_timeout: Duration::from_millis(200),
        ..RunLinkConfig::default()
    }
}

/// Collects events until `until` says stop or `timeout` passes.
fn collect(
    events: &crossbeam_channel::Receiver<LinkEvent>,
    timeout: Duration,
    mut until: impl FnMut(&[LinkEvent]) -> bool,
) -> Vec<LinkEvent> {
    let deadline = Instant::now() + timeout;
    let mut got = Vec::new();
    while !until(&got) {
        match events.recv_deadline(deadline) {
            Ok(e) => got.push(e),
            Err(_) => break,
        }
    }
    got
}

fn smo_lines(peer: &ReactiveBox) -> Vec<String> {
    peer.lines()
        .into_iter()
        .filter(|l| l.starts_with("SMO"))
        .collect()
}

#[test]
fn drive_values_go_out_in_order_and_polls_are_answered() {
    let peer = ReactiveBox::start();
    let driver = connect(&peer);
    let (log_tx, log_rx) = crossbeam_channel::bounded(100_000);
    let link = driver
        .into_run_link(RunLinkConfig {
            transcript: Some(log_tx),
            ..fast_polls()
        })
        .unwrap();
    let start = Instant::now();
    let values: Vec<i32> = (0..500).map(|k| (k * 131 % 65_533) - 32_766).collect();
    for (cycle, &smo) in values.iter().enumerate() {
        link.drive(cycle as u64, smo).unwrap();
        std::thread::sleep(Duration::from_micros(500));
    }
    let events = collect(link.events(), Duration::from_secs(5), |got| {
        got.iter()
            .filter(|e| matches!(e, LinkEvent::DriveWritten { .. }))
            .count()
            == values.len()
            && got
                .iter()
                .filter(|e| matches!(e, LinkEvent::ErrorCode { .. }))
                .count()
                >= 3
    });
    let written: Vec<(u64, i32, Instant)> = events
        .iter()
        .filter_map(|e| match e {
            LinkEvent::DriveWritten { cycle, smo, at, .. } => Some((*cycle, *smo, *at)),
            _ => None,
        })
        .collect();
    assert_eq!(written.len(), values.len());
    for (k, (cycle, smo, _)) in written.iter().enumerate() {
        assert_eq!((*cycle, *smo), (k as u64, values[k]));
    }
    assert!(
        written.windows(2).all(|w| w[0].2 <= w[1].2),
        "write stamps go forward"
    );
    let codes: Vec<i32> = events
        .iter()
        .filter_map(|e| match e {
            LinkEvent::ErrorCode { code, .. } => Some(*code),
            _ => None,
        })
        .collect();
    assert!(
        codes.len() >= 3 && codes.iter().all(|&c| c == 0),
        "{codes:?}"
    );
    let (mut driver, stats, _) = link.finish().unwrap();
    assert_eq!(stats.drives_written, 500);
    assert_eq!(stats.drives_refused_queue_full, 0);
    assert!(
        stats.polls_written >= stats.poll_answers && stats.poll_answers >= 3,
        "{stats:?}"
    );
    assert_eq!(stats.garbage, 0);
    // The box saw exactly the values, in order.
    let expected: Vec<String> = values.iter().map(|v| format!("SMO 1 {v}")).collect();
    assert_eq!(smo_lines(&peer), expected);
    // The driver works again after the run.
    assert!(driver.error().unwrap().is_ok());
    drop(driver);
    let log: Vec<String> = log_rx
        .try_iter()
        .map(|e| format_serial_log_line(&e, start))
        .collect();
    assert!(
        log.iter().any(|l| l.ends_with("-> SMO 1 -32766<0x0A>")),
        "{:?}",
        &log[..5]
    );
    assert!(log.iter().any(|l| l.ends_with("-> ERR?<0x0A>")));
    assert!(log.iter().any(|l| l.ends_with("<- 0<0x0A>")));
    peer.stop();
}

/// Drives `n` values paced at 500 µs; per value, whether its `DriveWritten` was already in the
/// event channel when `drive` returned (only a write by the calling thread can be).
fn drive_and_see_who_wrote(
    config: RunLinkConfig,
    n: u64,
) -> (Vec<bool>, RunLinkStats, Vec<String>) {
    let peer = ReactiveBox::start();
    let link = connect(&peer).into_run_link(config).unwrap();
    let mut at_return = Vec::new();
    for cycle in 0..n {
        link.drive(cycle, (cycle as i32) * 7).unwrap();
        let written_now = link
            .events()
            .try_iter()
            .any(|e| matches!(e, LinkEvent::DriveWritten { cycle: c, .. } if c == cycle));
        at_return.push(written_now);
        std::thread::sleep(Duration::from_micros(500));
    }
    std::thread::sleep(Duration::from_millis(100));
    let (_driver, stats, _) = link.finish().unwrap();
    let lines = smo_lines(&peer);
    peer.stop();
    (at_return, stats, lines)
}

#[test]
fn a_free_line_is_written_by_the_calling_thread_and_the_order_holds() {
    let expected: Vec<String> = (0..400).map(|k| format!("SMO 1 {}", k * 7)).collect();
    let (at_return, stats, lines) = drive_and_see_who_wrote(fast_polls(), 400);
    assert_eq!(lines, expected, "every value once, in order");
    assert_eq!(stats.drives_written, 400);
    let through = at_return.iter().filter(|&&w| w).count() as u64;
    // Written before `drive` returned is exactly what the counter calls write-through.
    assert_eq!(through, stats.drives_written_through, "{stats:?}");
    // A value falls back to the writer only while a poll holds the line (µs every 20 ms).
    assert!(
        through >= 300,
        "only {through} of 400 written through: {stats:?}"
    );
    assert_eq!(stats.drives_superseded, 0);

    // Without write-through the writer thread writes them all, after `drive` returned.
    let (at_return, stats, lines) = drive_and_see_who_wrote(
        RunLinkConfig {
            write_through: false,
            ..fast_polls()
        },
        400,
    );
    assert_eq!(lines, expected);
    assert_eq!(stats.drives_written_through, 0, "{stats:?}");
    assert_eq!(stats.drives_written, 400);
    drop(at_return);
}

#[test]
fn an_emergency_stop_overtakes_the_queue_and_latches() {
    let peer = ReactiveBox::start();
    let driver = connect(&peer);
    let link = driver.into_run_link(fast_polls()).unwrap();
    for cycle in 0..50 {
        link.drive(cycle, 1000).unwrap();
        std::thread::sleep(Duration::from_micros(300));
    }
    link.emergency_stop().unwrap();
    // Whatever comes after the stop must never reach the box.
    std::thread::sleep(Duration::from_millis(20));
    let mut discarded = 0;
    for cycle in 50..100 {
        if link.drive(cycle, 2000).is_ok() {
            discarded += 1;
        }
        std::thread::sleep(Duration::from_micros(300));
    }
    assert_eq!(
        discarded, 50,
        "the writer keeps taking values after the stop"
    );
    std::thread::sleep(Duration::from_millis(50));
    let events = collect(link.events(), Duration::from_secs(3), |got| {
        got.iter()
            .any(|e| matches!(e, LinkEvent::ErrorCode { code: 10, .. }))
    });
    assert!(
        events
            .iter()
            .any(|e| matches!(e, LinkEvent::EmergencyStopWritten { .. }))
    );
    assert!(
        events
            .iter()
            .any(|e| matches!(e, LinkEvent::ErrorCode { code: 10, .. })),
        "the poll after #24 reports error 10: {events:?}"
    );
    let (_driver, stats, _) = link.finish().unwrap();
    assert_eq!(stats.emergency_stops_written, 1);
    // Values still queued when #24 overtook them are discarded too.
    assert!(
        (discarded..=discarded + 50).contains(&stats.drives_discarded_after_stop),
        "{stats:?}"
    );
    let seen = peer.seen.lock().unwrap().clone();
    let stop_at = seen
        .iter()
        .position(|(_, s)| *s == Seen::Single(SingleByte::StopAll))
        .expect("the box saw #24");
    assert!(
        seen[stop_at..]
            .iter()
            .all(|(_, s)| !matches!(s, Seen::Line(l) if l.starts_with(b"SMO"))),
        "no SMO after #24"
    );
    assert!(
        seen[..stop_at]
            .iter()
            .filter(|(_, s)| matches!(s, Seen::Line(l) if l.starts_with(b"SMO")))
            .count()
            <= 50
    );
    drop(seen);
    peer.stop();
}

#[test]
fn a_stuck_line_refuses_drive_values_and_counts_them() {
    let peer = ReactiveBox::start();
    let driver = connect(&peer);
    let link = driver
        .into_run_link(RunLinkConfig {
            error_poll_interval: None,
            write_timeout: Duration::from_millis(20),
            ..RunLinkConfig::default()
        })
        .unwrap();
    peer.behaviour.stop_reading.store(true, Ordering::Relaxed);
    std::thread::sleep(Duration::from_millis(30));
    // The pty holds some tens of kB; 20 000 lines of 13 bytes are more than it takes. Paced
    // at 50 µs, a flowing line keeps up (a write takes a few µs); this one stops taking bytes.
    let mut refused = 0u64;
    for cycle in 0..20_000 {
        std::thread::sleep(Duration::from_micros(50));
        match link.drive(cycle, -32_766) {
            Ok(()) => {}
            Err(DriveRefused::QueueFull { capacity }) => {
                assert_eq!(capacity, 8);
                refused += 1;
            }
            Err(other) => panic!("{other:?}"),
        }
    }
    assert!(refused > 0, "nothing was refused");
    let stats = link.stats();
    assert_eq!(stats.drives_refused_queue_full, refused);
    assert_eq!(stats.drives_queued + refused, 20_000);
    assert!(stats.max_queue_depth >= 1, "{stats:?}");
    peer.behaviour.stop_reading.store(false, Ordering::Relaxed);
    let (_driver, stats, events) = link.finish().unwrap();
    assert!(
        stats.drives_written > 1000,
        "the line took bytes at first: {stats:?}"
    );
    assert!(stats.drives_written < stats.drives_queued, "{stats:?}");
    assert!(stats.write_failures > 0, "{stats:?}");
    assert!(events.try_iter().any(|e| matches!(
        e,
        LinkEvent::WriteFailed {
            command: "SMO",
            kind: std::io::ErrorKind::TimedOut,
            ..
        }
    )));
    peer.stop();
}

#[test]
fn silence_and_garbage_during_the_run_are_reported() {
    let peer = ReactiveBox::start();
    let driver = connect(&peer);
    let link = driver.into_run_link(fast_polls()).unwrap();
    peer.behaviour.garbage_next.store(true, Ordering::Relaxed);
    let events = collect(link.events(), Duration::from_secs(3), |got| {
        got.iter().any(|e| matches!(e, LinkEvent::Garbage { .. }))
            && got
                .iter()
                .any(|e| matches!(e, LinkEvent::ErrorCode { code: 0, .. }))
    });
    let garbage = events
        .iter()
        .find_map(|e| match e {
            LinkEvent::Garbage { got, .. } => Some(*got),
            _ => None,
        })
        .expect("garbage reported");
    assert_eq!(garbage.as_bytes(), b"\xff\xfegarbage");
    peer.behaviour.silent.store(true, Ordering::Relaxed);
    let events = collect(link.events(), Duration::from_secs(3), |got| {
        got.iter()
            .any(|e| matches!(e, LinkEvent::PollUnanswered { .. }))
    });
    let waited = events.iter().find_map(|e| match e {
        LinkEvent::PollUnanswered { waited_ms, .. } => Some(*waited_ms),
        _ => None,
    });
    assert!(waited.is_some_and(|w| w >= 200), "{events:?}");
    let (_driver, stats, _) = link.finish().unwrap();
    assert!(
        stats.polls_unanswered >= 1 && stats.garbage == 1,
        "{stats:?}"
    );
    peer.stop();
}

#[test]
fn a_closing_pty_ends_both_threads_with_closed_events() {
    let peer = ReactiveBox::start();
    let driver = connect(&peer);
    let link = driver.into_run_link(fast_polls()).unwrap();
    link.drive(0, 5).unwrap();
    std::thread::sleep(Duration::from_millis(50));
    peer.behaviour.close_next.store(true, Ordering::Relaxed);
    let mut cycle = 1;
    let events = collect(link.events(), Duration::from_secs(5), |got| {
        let _ = link.drive(cycle, 5);
        cycle += 1;
        let sides: Vec<LinkSide> = got
            .iter()
            .filter_map(|e| match e {
                LinkEvent::Closed { side, .. } => Some(*side),
                _ => None,
            })
            .collect();
        sides.contains(&LinkSide::Reader) && sides.contains(&LinkSide::Writer)
    });
    let closed = events
        .iter()
        .filter(|e| matches!(e, LinkEvent::Closed { .. }))
        .count();
    assert_eq!(closed, 2, "{events:?}");
    // With the writer gone, drive values are refused by name.
    let refused = (0..100).find_map(|k| link.drive(10_000 + k, 0).err());
    assert!(
        matches!(
            refused,
            Some(DriveRefused::WriterGone | DriveRefused::QueueFull { .. })
        ),
        "{refused:?}"
    );
    let (mut driver, _, _) = link.finish().unwrap();
    assert!(driver.error().unwrap_err().is_closed());
    peer.stop();
}
