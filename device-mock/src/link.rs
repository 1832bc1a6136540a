//! The serial link between host and box, as time: when a byte the host wrote "arrives" at the
//! box, and when a byte of an answer has left it.
//!
//! - **`usb`**: no pacing. A byte arrives when the mock reads it from the pty, an answer is
//!   written at once: the link of a pty, about 0.1 ms from write to effect.
//! - **`usb:frame`**: USB full speed as the bridge's link budget counts it
//!   (`src/gcs/link_budget.rs`): the bus runs in 1 ms frames and a bulk transfer of up to 64
//!   bytes goes in each, either way. Bytes written by the host cross at the start of the first
//!   frame at or after the mock read them, 64 to a frame, so a drive takes effect 0–1 ms after
//!   it was written (0.5 ms on average, the budget's expected delay); answers leave the same
//!   way. The frames run from the instant the link opened, exactly 1 ms apart: their phase
//!   against the host's cycle is whatever it happens to be, as on a real bus (whose frame clock
//!   is the host controller's, not the host's timer; the two drift apart slowly).
//! - **`rs232:BAUD`** (8N1): every byte takes 10 bit times in either direction (86.8 µs at
//!   115200). A byte written by the host at w crosses the line at
//!   `a_i = max(r_i, a_{i−1}) + byte_time`, with r_i the instant the mock read it from the pty
//!   (≈ w) and a_{i−1} the arrival of the byte before it: the first byte of an idle line also
//!   takes its byte time, so `SMO 1 -32766` + LF (13 bytes) arrives complete 1.13 ms after it
//!   was written (gcs-c867.md, "Byte budget"). A command is executed when its last byte has
//!   arrived; answers leave at the same rate. An over-full line therefore shows up as a growing
//!   delay between writing and taking effect — exactly as on hardware, where a 1 kHz write-only
//!   loop at 115200 does not fit (13 bytes per ms needs 130 kbit/s).

use std::time::{Duration, Instant};

use crate::config::Link;

/// Bits per byte on an 8N1 line: start + 8 data + stop.
pub const BITS_PER_BYTE_8N1: u32 = 10;

/// The time of one byte on `link` (None for USB, which has no byte time).
pub fn byte_time(link: Link) -> Option<Duration> {
    match link {
        Link::Usb | Link::UsbFramed => None,
        Link::Rs232 { baud } => Some(Duration::from_secs_f64(
            f64::from(BITS_PER_BYTE_8N1) / f64::from(baud),
        )),
    }
}

/// The USB full-speed frame.
pub const USB_FRAME: Duration = Duration::from_millis(1);

/// Bytes of one bulk transfer per frame and direction (full speed's largest bulk packet).
pub const USB_BYTES_PER_FRAME: usize = 64;

/// How bytes cross one direction of the line.
#[derive(Clone, Debug)]
enum Pacing {
    /// At once (`usb`).
    Unpaced,
    /// One after the other, each taking the byte time (`rs232:BAUD`); `busy_until`: when the
    /// last byte handed over is through.
    Bytes {
        byte_time: Duration,
        busy_until: Option<Instant>,
    },
    /// In 1 ms frames from `epoch`, [`USB_BYTES_PER_FRAME`] to a frame (`usb:frame`);
    /// `frame`: the last frame given bytes and `used`: how many it holds.
    Frames {
        epoch: Instant,
        frame: u64,
        used: usize,
    },
}

/// One direction of the line: the instant its last byte is through.
#[derive(Clone, Debug)]
pub(crate) struct LinePacer {
    pacing: Pacing,
}

impl LinePacer {
    /// The line of `link`; a framed link's frames count from now.
    pub(crate) fn new(link: Link) -> Self {
        let pacing = match link {
            Link::Usb => Pacing::Unpaced,
            Link::UsbFramed => Pacing::Frames {
                epoch: Instant::now(),
                frame: 0,
                used: 0,
            },
            Link::Rs232 { .. } => Pacing::Bytes {
                byte_time: byte_time(link).expect("an RS-232 link has a byte time"),
                busy_until: None,
            },
        };
        LinePacer { pacing }
    }

    /// `n` bytes available from `ready_at` on (read from the pty, or an answer composed) cross
    /// the line; returns the instant the last of them is through. Zero bytes take no time (but
    /// wait behind a backlog).
    pub(crate) fn pass(&mut self, ready_at: Instant, n: usize) -> Instant {
        match &mut self.pacing {
            Pacing::Unpaced => ready_at,
            Pacing::Bytes {
                byte_time,
                busy_until,
            } => {
                let start = busy_until.map_or(ready_at, |b| b.max(ready_at));
                if n == 0 {
                    return start;
                }
                let done = start + *byte_time * n as u32;
                *busy_until = Some(done);
                done
            }
            Pacing::Frames { epoch, frame, used } => {
                // The first frame that starts at or after ready_at.
                let since = ready_at.saturating_duration_since(*epoch).as_nanos();
                let period = USB_FRAME.as_nanos();
                let first = u64::try_from(since.div_ceil(period)).unwrap_or(u64::MAX);
                if first > *frame {
                    *frame = first;
                    *used = 0;
                }
                let mut left = n;
                while left > 0 {
                    if *used == USB_BYTES_PER_FRAME {
                        *frame += 1;
                        *used = 0;
                    }
                    let take = left.min(USB_BYTES_PER_FRAME - *used);
                    *used += take;
                    left -= take;
                }
                *epoch + USB_FRAME * u32::try_from(*frame).unwrap_or(u32::MAX)
            }
        }
    }

    /// True if bytes take time to cross (RS-232, or USB in frames).
    pub(crate) fn paced(&self) -> bool {
        !matches!(self.pacing, Pacing::Unpaced)
    }

    /// An RS-232 line now runs with `byte_time` (`IFC RSBAUD`); the backlog stays. A USB line
    /// has no byte time and is left as it is.
    pub(crate) fn set_byte_time(&mut self, new: Duration) {
        if let Pacing::Bytes { byte_time, .. } = &mut self.pacing {
            *byte_time = new;
        }
    }

    /// Forgets the line's backlog (after a reboot the box's receive buffer is gone).
    pub(crate) fn reset(&mut self) {
        match &mut self.pacing {
            Pacing::Unpaced => {}
            Pacing::Bytes { busy_until, .. } => *busy_until = None,
            Pacing::Frames { used, .. } => *used = 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_smo_line_takes_1_13_ms_at_115200() {
        let mut p = LinePacer::new(Link::Rs232 { baud: 115_200 });
        let t0 = Instant::now();
        let done = p.pass(t0, 13);
        let us = (done - t0).as_secs_f64() * 1e6;
        assert!((us - 1128.5).abs() < 0.1, "{us} µs");
    }

    #[test]
    fn a_full_line_accumulates_backlog_and_usb_does_not() {
        let mut p = LinePacer::new(Link::Rs232 { baud: 115_200 });
        let t0 = Instant::now();
        let mut done = t0;
        for k in 0..1000u32 {
            done = p.pass(t0 + Duration::from_millis(u64::from(k)), 13);
        }
        // 13 000 bytes need 1.128 s of line; they were offered over 0.999 s.
        let backlog = (done - (t0 + Duration::from_millis(999))).as_secs_f64();
        assert!((backlog - (1.1285 - 0.999)).abs() < 1e-3, "{backlog}");
        let mut usb = LinePacer::new(Link::Usb);
        assert_eq!(usb.pass(t0, 13), t0);
        // An idle line does not bank time: a byte offered late still takes its byte time.
        let late = t0 + Duration::from_secs(5);
        let d = p.pass(late, 1) - late;
        assert!((d.as_secs_f64() - 10.0 / 115_200.0).abs() < 1e-9);
    }

    /// The pacer's epoch, read back: a byte ready at the epoch itself crosses at once.
    fn framed() -> (LinePacer, Instant) {
        let mut p = LinePacer::new(Link::UsbFramed);
        let Pacing::Frames { epoch, .. } = p.pacing else {
            unreachable!()
        };
        assert_eq!(p.pass(epoch, 1), epoch);
        (p, epoch)
    }

    #[test]
    fn usb_frames_deliver_at_the_next_frame_start_64_bytes_to_a_frame() {
        let ms = |x: f64| Duration::from_secs_f64(x * 1e-3);
        let (mut p, e) = framed();
        // A line written 0.3 ms into frame 2 crosses at the start of frame 3.
        assert_eq!(p.pass(e + ms(2.3), 13), e + ms(3.0));
        // Another in the same frame's wait shares frame 3: 26 of its 64 bytes.
        assert_eq!(p.pass(e + ms(2.9), 13), e + ms(3.0));
        // 40 more do not fit in frame 3 (26 + 40 > 64): their last bytes go in frame 4.
        assert_eq!(p.pass(e + ms(2.95), 40), e + ms(4.0));
        // An idle bus banks nothing: 13 bytes at 10.0001 ms wait for frame 11.
        assert_eq!(p.pass(e + ms(10.0001), 13), e + ms(11.0));
        // A 1 kHz stream of 13-byte lines keeps up: each waits less than one frame.
        let mut worst = Duration::ZERO;
        for k in 0..1000u32 {
            let w = e + ms(20.37 + f64::from(k));
            worst = worst.max(p.pass(w, 13) - w);
        }
        assert!(worst <= USB_FRAME, "{worst:?}");
        // A 1000-byte answer takes 16 frames: its last byte crosses 15 frames after the first.
        let at = e + ms(2000.0);
        assert_eq!(p.pass(at, 1000), e + ms(2015.0));
        assert!(p.paced());
        assert!(!LinePacer::new(Link::Usb).paced());
    }
}
