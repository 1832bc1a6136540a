//! Bits on the wire and the load they make on a 1 Mbit/s bus.
//!
//! A classic base-format data frame is SOF 1, id 11, RTR 1, IDE 1, r0 1, DLC 4, 8·n data bits
//! and CRC 15 (34 + 8n bits, all subject to bit stuffing), then CRC delimiter 1, ACK 2, EOF 7
//! and the 3-bit intermission (13 bits, never stuffed). Worst-case stuffing adds one bit after
//! every four of the stuffed region after the first: ⌊(34 + 8n − 1) / 4⌋. So SYNC (n = 1) is
//! 65 bits and a sample (n = 8) 135; one 1 kHz cycle (SYNC + two samples) is 335 bits, a third
//! of 1 Mbit/s — can-slcan.md's "roughly 330 bits with stuffing". The extended format adds
//! SRR, IDE and 18 id bits to the stuffed region (54 + 8n).

/// The catalogue's bit rate.
pub const BITRATE_BPS: f64 = 1_000_000.0;

/// Bits of one data frame with `dlc` bytes, worst-case stuffing, intermission included.
pub fn frame_bits_worst_case(dlc: usize, extended: bool) -> u32 {
    let n = dlc.min(8) as u32;
    let stuffed = if extended { 54 } else { 34 } + 8 * n;
    stuffed + 13 + (stuffed - 1) / 4
}

/// Bits of the frames of one cycle: SYNC (DLC 1) and one 8-byte sample per node.
pub fn cycle_bits() -> u32 {
    frame_bits_worst_case(1, false) + 2 * frame_bits_worst_case(8, false)
}

/// A bus load estimate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BusLoad {
    /// Frames per second seen.
    pub frames_per_s: f64,
    /// Bits per second with worst-case stuffing.
    pub bits_per_s: f64,
    /// Share of 1 Mbit/s, percent.
    pub percent_of_1_mbit: f64,
}

/// The load of `frames` — (DLC, count) pairs of standard data frames — over `window_s`.
pub fn estimate(frames: impl IntoIterator<Item = (usize, u64)>, window_s: f64) -> BusLoad {
    let (count, bits) = frames.into_iter().fold((0u64, 0u64), |(c, b), (dlc, n)| {
        (c + n, b + n * u64::from(frame_bits_worst_case(dlc, false)))
    });
    let window_s = if window_s > 0.0 { window_s } else { f64::NAN };
    let bits_per_s = bits as f64 / window_s;
    BusLoad {
        frames_per_s: count as f64 / window_s,
        bits_per_s,
        percent_of_1_mbit: bits_per_s / BITRATE_BPS * 100.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_bits_match_the_reference_figures() {
        assert_eq!(frame_bits_worst_case(0, false), 55);
        assert_eq!(frame_bits_worst_case(1, false), 65);
        assert_eq!(frame_bits_worst_case(8, false), 135);
        assert_eq!(frame_bits_worst_case(8, true), 160);
        assert_eq!(cycle_bits(), 335);
        // One cycle at 1 kHz with 10 Hz heartbeats from both nodes: about a third of 1 Mbit/s.
        let load = estimate([(1, 1000), (8, 2000), (1, 20)], 1.0);
        assert_eq!(load.bits_per_s, 335_000.0 + 20.0 * 65.0);
        assert!((load.percent_of_1_mbit - 33.63).abs() < 0.01);
        assert_eq!(load.frames_per_s, 3020.0);
    }
}
