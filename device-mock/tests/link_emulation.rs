//! The serial link's time: at rs232:115200 a 1 kHz stream of 13-byte `SMO` lines does not fit
//! (13 bytes per ms need 130 kbit/s) and falls ever further behind; over USB it does not.
//! Answers leave at the UART rate too. Over USB in its 1 ms frames (`usb:frame`) the stream keeps
//! up, each line waiting for its frame, and a long answer takes a frame per 64 bytes.
//!
//! The assertions are physics lower bounds that a slow machine cannot violate (2000 lines of
//! 13 bytes cannot have crossed a 115200 line in less than 2.257 s); the backlog's growth is
//! printed as a figure.

mod common;

use std::io::Write;
use std::time::{Duration, Instant};

use common::{Gcs, mock};
use pum_device_mock::{Link, MockConfig, MockHandle};

const LINES: usize = 2000;
/// 10 bit times per byte at 115200 baud.
const BYTE_S: f64 = 10.0 / 115_200.0;

/// Writes LINES 13-byte SMO lines at 1 kHz; returns (seconds from the first write until the box
/// had executed all of them, the backlog sampled every 250 ms while writing).
fn smo_stream(m: &MockHandle) -> (f64, Vec<f64>) {
    let mut g = Gcs::open(m);
    let mut writer = g.port.try_clone_native().expect("a second handle");
    let t0 = Instant::now();
    let sender = std::thread::spawn(move || {
        for k in 0..LINES {
            let deadline = t0 + Duration::from_micros(1000 * k as u64);
            if let Some(left) = deadline.checked_duration_since(Instant::now()) {
                std::thread::sleep(left);
            }
            // -100 / +100: 0.03 V, the slider stays put; 13 bytes either way.
            let line: &[u8] = if k % 2 == 0 {
                b"SMO 1 -00100\n"
            } else {
                b"SMO 1 +00100\n"
            };
            writer.write_all(line).expect("SMO write");
        }
    });
    let mut backlog = Vec::new();
    let mut next_sample = t0 + Duration::from_millis(250);
    let done = loop {
        let s = m.stats();
        if s.command_count("SMO") >= LINES as u64 {
            break t0.elapsed().as_secs_f64();
        }
        if Instant::now() >= next_sample {
            backlog.push(s.serial_backlog_s);
            next_sample += Duration::from_millis(250);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the box never caught up"
        );
        std::thread::sleep(Duration::from_millis(1));
    };
    sender.join().unwrap();
    assert_eq!(g.err(), 0, "every SMO was accepted");
    (done, backlog)
}

#[test]
fn rs232_at_115200_falls_behind_a_1_khz_smo_stream() {
    let m = mock(MockConfig {
        link: Link::Rs232 { baud: 115_200 },
        ..MockConfig::default()
    });
    let (done, backlog) = smo_stream(&m);
    let line_time = (LINES * 13) as f64 * BYTE_S;
    assert!(
        done >= line_time - 1e-3,
        "{LINES} lines executed after {done:.3} s, but they need {line_time:.3} s of line"
    );
    let s = m.stats();
    println!(
        "rs232:115200, 1 kHz × 13 B: all executed after {done:.3} s (line time {line_time:.3} s); \
         backlog every 250 ms: {:?} s; max {:.3} s",
        backlog
            .iter()
            .map(|b| (b * 1e3).round() / 1e3)
            .collect::<Vec<_>>(),
        s.serial_max_backlog_s
    );
    // Beyond the physics bound: the mock reports a backlog that is there.
    assert!(s.serial_max_backlog_s > 0.0);
}

#[test]
fn usb_keeps_up_with_a_1_khz_smo_stream() {
    let m = mock(MockConfig::default());
    let (done, _) = smo_stream(&m);
    let s = m.stats();
    println!("usb, 1 kHz × 13 B: all executed after {done:.3} s of writing for 2.0 s");
    assert_eq!(s.serial_max_backlog_s, 0.0, "USB paces nothing");
}

#[test]
fn answers_leave_at_the_uart_rate() {
    let m = mock(MockConfig {
        link: Link::Rs232 { baud: 115_200 },
        ..MockConfig::default()
    });
    let mut g = Gcs::open(&m);
    let t0 = Instant::now();
    let hlp = g.query("HLP?");
    let took = t0.elapsed().as_secs_f64();
    // "HLP?\n" in, the answer out, byte after byte.
    let bound = (5 + hlp.len()) as f64 * BYTE_S;
    assert!(
        took >= bound - 1e-4,
        "{} bytes in {took:.4} s < {bound:.4} s",
        hlp.len()
    );
    println!(
        "HLP? ({} bytes) took {:.1} ms at 115200 (line time {:.1} ms)",
        hlp.len(),
        took * 1e3,
        bound * 1e3
    );
}

#[test]
fn usb_frames_keep_up_with_a_1_khz_smo_stream_each_line_waiting_for_its_frame() {
    let m = mock(MockConfig {
        link: Link::UsbFramed,
        ..MockConfig::default()
    });
    let (done, backlog) = smo_stream(&m);
    let s = m.stats();
    println!(
        "usb:frame, 1 kHz × 13 B: all executed after {done:.3} s of writing for 2.0 s; \
         wait for the frame, sampled every 250 ms: {:?} ms; max {:.3} ms",
        backlog
            .iter()
            .map(|b| (b * 1e6).round() / 1e3)
            .collect::<Vec<_>>(),
        s.serial_max_backlog_s * 1e3
    );
    // A line waits for the next frame: some wait, and 13 bytes a millisecond fill a fifth of
    // the frames' 64 kB/s, so the wait does not grow (a bound with room for a stalled writer
    // bunching a few lines into one frame).
    assert!(s.serial_max_backlog_s > 0.0, "the frames pace the line");
    assert!(
        done < 2.0 + 1.0,
        "{LINES} lines executed only after {done:.3} s"
    );
}

#[test]
fn a_long_answer_over_usb_frames_takes_a_frame_per_64_bytes() {
    let m = mock(MockConfig {
        link: Link::UsbFramed,
        ..MockConfig::default()
    });
    let mut g = Gcs::open(&m);
    let t0 = Instant::now();
    let hlp = g.query("HLP?");
    let took = t0.elapsed().as_secs_f64();
    // Its last 64 bytes cross at least one frame per 64 bytes before them after its first.
    let frames = (hlp.len() + 1).div_ceil(64) - 1;
    assert!(frames >= 10, "HLP? is long ({} bytes)", hlp.len());
    let bound = frames as f64 * 1e-3;
    assert!(
        took >= bound - 1e-4,
        "{} bytes in {took:.4} s < {bound:.4} s",
        hlp.len()
    );
    println!(
        "HLP? ({} bytes) took {:.1} ms over USB frames ({frames} frames at least)",
        hlp.len(),
        took * 1e3
    );
}
