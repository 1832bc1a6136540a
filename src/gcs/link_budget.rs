//! What the serial line to the box can carry at a cycle rate, and the delay it adds.
//!
//! Facts (gcs-c867.md "Byte budget"): the longest drive write is `SMO 1 -32766` + LF = 13
//! bytes; at 8N1 a byte is 10 bit times, so RS-232 at 115200 carries 11 520 B/s and one full
//! write takes 1.13 ms: a 1 kHz write-only loop does not fit (the ceiling is about 880 Hz).
//! The low-rate `ERR?` poll adds 5 bytes (`ERR?` + LF) per poll interval in the host → box
//! direction; its answer (`0` + LF) goes the other way on a full-duplex line and does not
//! compete with the drive writes.
//!
//! USB lifts the byte limit but not the 1 ms full-speed frame: a write leaves in the next
//! frame, so it waits 0…1 ms (0.5 ms on average) before it reaches the box. The USB capacity
//! is taken as one 64-byte bulk packet per frame (64 kB/s), a conservative figure for a
//! USB-serial bridge; the C-867's USB chip is not documented where we looked.

use std::fmt;
use std::time::Duration;

use super::{DriverError, SerialLink};

/// Bytes of the longest drive write, `SMO 1 -32766` + LF.
pub const SMO_WORST_CASE_BYTES: f64 = 13.0;
/// Bytes of one `ERR?` poll, `ERR?` + LF.
pub const ERR_POLL_BYTES: f64 = 5.0;
/// Bit times per byte at 8N1 (start, 8 data, stop).
pub const BITS_PER_BYTE_8N1: f64 = 10.0;
/// One USB full-speed frame, s.
pub const USB_FRAME_S: f64 = 1e-3;
/// Bytes per USB frame assumed for the box's USB link (one 64-byte bulk packet).
pub const USB_BYTES_PER_FRAME: f64 = 64.0;
/// The USB full-speed signalling rate, bit/s.
pub const USB_FULL_SPEED_BPS: f64 = 12e6;
/// A rate whose host → box load stays at or below this share of the capacity fits; above
/// it and up to 1.0 it is marginal (allowed, with a warning); above 1.0 it is refused. The
/// margin absorbs jitter: a queue at 100 % load grows without bound.
pub const FITS_UTILISATION: f64 = 0.95;
/// The default interval of the run phase's `ERR?` poll.
pub const DEFAULT_ERROR_POLL: Duration = Duration::from_millis(100);

/// Round rates offered when a rate is refused, highest first.
const CANDIDATE_RATES_HZ: [u32; 10] = [1000, 800, 500, 400, 250, 200, 100, 50, 20, 10];

/// Whether the link carries the rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// At or below [`FITS_UTILISATION`].
    Fits,
    /// Above [`FITS_UTILISATION`], at or below the capacity: allowed, with a warning.
    Marginal,
    /// Above the capacity: the delay would grow without bound.
    Refused,
}

impl fmt::Display for Verdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Verdict::Fits => "fits",
            Verdict::Marginal => "marginal",
            Verdict::Refused => "refused",
        })
    }
}

/// The byte budget of a link at a cycle rate.
#[derive(Debug, Clone, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct LinkBudget {
    pub link: SerialLink,
    /// The cycle rate, Hz.
    pub rate_hz: f64,
    /// The `ERR?` poll interval, s (0 = no poll).
    pub error_poll_interval_s: f64,
    /// Bytes per cycle host → box: the drive write plus the poll's share.
    pub bytes_per_cycle: f64,
    /// Bytes per second host → box at the rate.
    pub bytes_per_s: f64,
    /// What the line carries host → box, bytes per second.
    pub capacity_bytes_per_s: f64,
    /// `bytes_per_s / capacity_bytes_per_s`.
    pub utilisation: f64,
    /// The highest rate the line carries with the poll (at 100 % load), Hz.
    pub ceiling_hz: f64,
    /// Wire time of one worst-case drive write, s.
    pub drive_wire_time_s: f64,
    /// Expected delay from the write to its effect at the box: wire time, plus half a USB
    /// frame on USB, s.
    pub expected_delay_s: f64,
    /// Worst-case delay: wire time, plus a whole USB frame on USB, s.
    pub worst_delay_s: f64,
    /// `expected_delay_s` in samples of the cycle.
    pub expected_delay_samples: f64,
    /// Whether the rate fits.
    pub verdict: Verdict,
    /// A round rate that fits, offered when this one does not.
    pub suggested_rate_hz: Option<u32>,
}

impl LinkBudget {
    /// The budget of `link` at `rate_hz` with an `ERR?` poll every `error_poll` (`None`: no
    /// poll).
    pub fn compute(link: SerialLink, rate_hz: f64, error_poll: Option<Duration>) -> LinkBudget {
        let poll_s = error_poll.map_or(0.0, |d| d.as_secs_f64());
        let poll_bytes_per_s = if poll_s > 0.0 {
            ERR_POLL_BYTES / poll_s
        } else {
            0.0
        };
        let capacity = capacity_bytes_per_s(link);
        let bytes_per_s = SMO_WORST_CASE_BYTES * rate_hz + poll_bytes_per_s;
        let utilisation = bytes_per_s / capacity;
        let ceiling_hz = ((capacity - poll_bytes_per_s) / SMO_WORST_CASE_BYTES).max(0.0);
        let (wire_s, expected_s, worst_s) = match link {
            SerialLink::Rs232 { baud } => {
                let wire = SMO_WORST_CASE_BYTES * BITS_PER_BYTE_8N1 / f64::from(baud);
                (wire, wire, wire)
            }
            SerialLink::Usb => {
                let wire = SMO_WORST_CASE_BYTES * 8.0 / USB_FULL_SPEED_BPS;
                (wire, wire + USB_FRAME_S / 2.0, wire + USB_FRAME_S)
            }
        };
        let verdict = verdict(utilisation);
        let suggested_rate_hz = if verdict == Verdict::Fits {
            None
        } else {
            CANDIDATE_RATES_HZ.into_iter().find(|&r| {
                (SMO_WORST_CASE_BYTES * f64::from(r) + poll_bytes_per_s) / capacity
                    <= FITS_UTILISATION
            })
        };
        LinkBudget {
            link,
            rate_hz,
            error_poll_interval_s: poll_s,
            bytes_per_cycle: bytes_per_s / rate_hz,
            bytes_per_s,
            capacity_bytes_per_s: capacity,
            utilisation,
            ceiling_hz,
            drive_wire_time_s: wire_s,
            expected_delay_s: expected_s,
            worst_delay_s: worst_s,
            expected_delay_samples: expected_s * rate_hz,
            verdict,
            suggested_rate_hz,
        }
    }

    /// Refuses a rate the link cannot carry unless `force`; warns about a marginal one.
    pub fn check(&self, force: bool) -> Result<(), DriverError> {
        match self.verdict {
            Verdict::Fits => Ok(()),
            Verdict::Marginal => {
                log::warn!("{}", self.summary());
                Ok(())
            }
            Verdict::Refused if force => {
                log::warn!("{} (forced)", self.refusal_message());
                Ok(())
            }
            Verdict::Refused => Err(DriverError::RateTooHigh {
                rate_hz: self.rate_hz,
                ceiling_hz: self.ceiling_hz,
                message: self.refusal_message(),
            }),
        }
    }

    /// Why a rate is refused, with the numbers and what to do instead.
    pub fn refusal_message(&self) -> String {
        let carries = match self.link {
            SerialLink::Rs232 { baud } => format!("RS-232 at {baud}"),
            SerialLink::Usb => "USB".to_owned(),
        };
        let mut options = Vec::new();
        if let Some(rate) = self.suggested_rate_hz {
            options.push(format!("--rate {rate}"));
        }
        if self.link != SerialLink::Usb {
            options.push("--link usb".to_owned());
        }
        options.push("--force-rate".to_owned());
        let options = match options.len() {
            1 => options.remove(0),
            n => format!("{}, or {}", options[..n - 1].join(", "), options[n - 1]),
        };
        format!(
            "{} Hz needs {:.2} B/cycle = {:.2} kB/s; {carries} carries {:.2} kB/s; the ceiling is {:.0} Hz; use {options}",
            self.rate_hz,
            self.bytes_per_cycle,
            self.bytes_per_s / 1000.0,
            self.capacity_bytes_per_s / 1000.0,
            self.ceiling_hz.floor(),
        )
    }

    /// One line with every figure.
    pub fn summary(&self) -> String {
        format!(
            "{} at {} Hz: {:.2} B/cycle = {:.2} kB/s of {:.2} kB/s ({:.0} %), ceiling {:.0} Hz; \
             one drive write {:.3} ms on the wire, expected delay {:.3} ms = {:.2} samples \
             (worst {:.3} ms): {}",
            self.link,
            self.rate_hz,
            self.bytes_per_cycle,
            self.bytes_per_s / 1000.0,
            self.capacity_bytes_per_s / 1000.0,
            self.utilisation * 100.0,
            self.ceiling_hz.floor(),
            self.drive_wire_time_s * 1e3,
            self.expected_delay_s * 1e3,
            self.expected_delay_samples,
            self.worst_delay_s * 1e3,
            self.verdict,
        )
    }
}

/// What the link carries host → box, bytes per second.
pub fn capacity_bytes_per_s(link: SerialLink) -> f64 {
    match link {
        SerialLink::Rs232 { baud } => f64::from(baud) / BITS_PER_BYTE_8N1,
        SerialLink::Usb => USB_BYTES_PER_FRAME / USB_FRAME_S,
    }
}

fn verdict(utilisation: f64) -> Verdict {
    if utilisation <= FITS_UTILISATION {
        Verdict::Fits
    } else if utilisation <= 1.0 {
        Verdict::Marginal
    } else {
        Verdict::Refused
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const POLL: Option<Duration> = Some(DEFAULT_ERROR_POLL);

    #[test]
    fn rs232_115200_refuses_1_khz_and_says_why() {
        let b = LinkBudget::compute(SerialLink::Rs232 { baud: 115_200 }, 1000.0, POLL);
        assert_eq!(b.capacity_bytes_per_s, 11_520.0);
        // 13 bytes per cycle plus 5 bytes every 100 cycles.
        assert!((b.bytes_per_cycle - 13.05).abs() < 1e-9);
        assert!((b.drive_wire_time_s - 1.128_472e-3).abs() < 1e-8);
        assert_eq!(b.verdict, Verdict::Refused);
        // (11 520 − 50) / 13 = 882.3 Hz.
        assert_eq!(b.ceiling_hz.floor(), 882.0);
        assert_eq!(b.suggested_rate_hz, Some(800));
        assert_eq!(
            b.refusal_message(),
            "1000 Hz needs 13.05 B/cycle = 13.05 kB/s; RS-232 at 115200 carries 11.52 kB/s; \
             the ceiling is 882 Hz; use --rate 800, --link usb, or --force-rate"
        );
        let err = b.check(false).unwrap_err();
        assert!(matches!(err, DriverError::RateTooHigh { ceiling_hz, .. } if ceiling_hz > 882.0));
        b.check(true).expect("forced");
        // Without the poll the ceiling is the reference's 886 Hz.
        let bare = LinkBudget::compute(SerialLink::Rs232 { baud: 115_200 }, 1000.0, None);
        assert_eq!(bare.ceiling_hz.floor(), 886.0);
    }

    #[test]
    fn rs232_115200_carries_800_hz() {
        let b = LinkBudget::compute(SerialLink::Rs232 { baud: 115_200 }, 800.0, POLL);
        assert_eq!(b.verdict, Verdict::Fits);
        assert!((b.utilisation - 10_450.0 / 11_520.0).abs() < 1e-12);
        assert_eq!(b.suggested_rate_hz, None);
        // The drive write's wire time is the delay: 1.13 ms = 0.90 samples at 800 Hz.
        assert!((b.expected_delay_samples - 0.902_777_8).abs() < 1e-6);
        b.check(false).unwrap();
    }

    #[test]
    fn rs232_230400_carries_1_khz_with_half_a_sample_of_delay() {
        let b = LinkBudget::compute(SerialLink::Rs232 { baud: 230_400 }, 1000.0, POLL);
        assert_eq!(b.verdict, Verdict::Fits);
        assert!((b.utilisation - 13_050.0 / 23_040.0).abs() < 1e-12);
        assert!((b.expected_delay_samples - 0.564_236_1).abs() < 1e-6);
        assert_eq!(b.ceiling_hz.floor(), 1768.0);
    }

    #[test]
    fn usb_carries_1_khz_but_keeps_the_frame_delay() {
        let b = LinkBudget::compute(SerialLink::Usb, 1000.0, POLL);
        assert_eq!(b.verdict, Verdict::Fits);
        assert!(b.utilisation < 0.25);
        assert!(b.drive_wire_time_s < 1e-5);
        assert!((b.expected_delay_s - (b.drive_wire_time_s + 0.5e-3)).abs() < 1e-12);
        assert!((b.worst_delay_s - (b.drive_wire_time_s + 1e-3)).abs() < 1e-12);
        assert!((b.expected_delay_samples - 0.508_666_7).abs() < 1e-6);
    }

    #[test]
    fn marginal_rates_are_allowed_and_slow_links_get_a_slow_suggestion() {
        // 870 Hz at 115200: 11 360 B/s of 11 520 = 98.6 %.
        let b = LinkBudget::compute(SerialLink::Rs232 { baud: 115_200 }, 870.0, POLL);
        assert_eq!(b.verdict, Verdict::Marginal);
        b.check(false).unwrap();
        let slow = LinkBudget::compute(SerialLink::Rs232 { baud: 9600 }, 1000.0, POLL);
        assert_eq!(slow.verdict, Verdict::Refused);
        assert_eq!(slow.suggested_rate_hz, Some(50));
        assert!(
            slow.refusal_message()
                .contains("use --rate 50, --link usb, or --force-rate")
        );
    }
}
