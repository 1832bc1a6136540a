//! The paper's published figures: Tables 2 (sinusoidal waves) and 3 (triangular waves), e_rms and
//! e_max in mm at 1, 5 and 10 Hz, "amplitude 2 mm", measured on the real rig (M-663 with the tool
//! set, C-867, dSPACE at 1 kHz). Copied from the paper's Tables 2 and 3 and its text; the figures
//! of Figs. 7, 12, 16 and 17 as the text states them (issue 15 quotes them), each constant naming
//! the figure it comes from.
//!
//! What the paper gives without a number, and so has no constant here: Fig. 5 (open-loop friction)
//! shows the breakaway voltage per direction growing with the drive amplitude and differing
//! between the directions; Fig. 7 says the adaptive switching gain tracks better and chatters
//! less than a fixed gain of 20.

use crate::control::LawKind;

use super::PaperWave;

/// The frequencies of both tables (Hz), in column order.
pub const FREQUENCIES_HZ: [f64; 3] = [1.0, 5.0, 10.0];

/// The amplitude the paper states for every run (mm); whether it means ±2 mm or ±1 mm is open.
pub const PAPER_AMPLITUDE_MM: f64 = 2.0;

/// Fig. 7: the fixed switching gain the adaptive law (45) is compared with (Υ, mm/s² in our units:
/// it enters u as Υ/T volts).
pub const PAPER_FIXED_SWITCHING_GAIN: f64 = 20.0;

/// A published range of e_rms over an amplitude sweep (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SweepRange {
    pub figure: &'static str,
    /// Lowest e_rms of ITSMAIBC over the sweep (mm).
    pub e_rms_min_mm: f64,
    /// Highest (mm).
    pub e_rms_max_mm: f64,
}

/// Figs. 12 (5 Hz sine, 0.5–4 mm) and 16 (5 Hz triangle, 0.5–2.5 mm): the range of ITSMAIBC's
/// e_rms over the amplitudes, in [`PaperWave::ALL`] order. Their 2 mm points agree with Tables 2 and 3
/// (0.0033 and 0.0072 mm lie inside).
pub const SWEEP_RANGES: [SweepRange; 2] = [
    SweepRange {
        figure: "Fig. 12",
        e_rms_min_mm: 0.0027,
        e_rms_max_mm: 0.0041,
    },
    SweepRange {
        figure: "Fig. 16",
        e_rms_min_mm: 0.0055,
        e_rms_max_mm: 0.0109,
    },
];

/// The published ITSMAIBC e_rms range of the sweep of `wave`.
pub fn sweep_range(wave: PaperWave) -> SweepRange {
    match wave {
        PaperWave::Sine => SWEEP_RANGES[0],
        PaperWave::Triangle => SWEEP_RANGES[1],
    }
}

/// Fig. 17: the whole ventilation-tube operation, e_max (mm).
pub const PAPER_SURGERY_E_MAX_MM: f64 = 0.1273;

/// Fig. 17: the whole operation, e_rms (mm).
pub const PAPER_SURGERY_E_RMS_MM: f64 = 0.0290;

/// One published cell pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PublishedErrors {
    /// e_rms (mm).
    pub e_rms_mm: f64,
    /// e_max (mm).
    pub e_max_mm: f64,
}

const fn cells(e_rms_mm: [f64; 3], e_max_mm: [f64; 3]) -> [PublishedErrors; 3] {
    [
        PublishedErrors {
            e_rms_mm: e_rms_mm[0],
            e_max_mm: e_max_mm[0],
        },
        PublishedErrors {
            e_rms_mm: e_rms_mm[1],
            e_max_mm: e_max_mm[1],
        },
        PublishedErrors {
            e_rms_mm: e_rms_mm[2],
            e_max_mm: e_max_mm[2],
        },
    ]
}

/// Table 2, rows in [`LawKind::ALL`] order (PID + ESO, AIBC + ESO, PIDSMC + ESO, ITSMAIBC).
const TABLE2: [[PublishedErrors; 3]; 4] = [
    cells([0.0051, 0.0266, 0.0591], [0.0236, 0.0571, 0.1248]),
    cells([0.0037, 0.0100, 0.0233], [0.0201, 0.0241, 0.0479]),
    cells([0.0041, 0.0165, 0.0267], [0.0138, 0.0511, 0.0596]),
    cells([0.0012, 0.0033, 0.0127], [0.0055, 0.0095, 0.0266]),
];

/// Table 3, same layout.
const TABLE3: [[PublishedErrors; 3]; 4] = [
    cells([0.0065, 0.0345, 0.1849], [0.0423, 0.1142, 0.3851]),
    cells([0.0070, 0.0273, 0.1382], [0.0378, 0.0919, 0.2891]),
    cells([0.0047, 0.0285, 0.1158], [0.0305, 0.0993, 0.2778]),
    cells([0.0011, 0.0072, 0.0495], [0.0103, 0.0370, 0.1406]),
];

/// The paper's figures for `law` on `wave` at `frequency_hz` (one of 1, 5, 10 Hz), if published.
pub fn published(wave: PaperWave, law: LawKind, frequency_hz: f64) -> Option<PublishedErrors> {
    let column = FREQUENCIES_HZ.iter().position(|&f| f == frequency_hz)?;
    let row = LawKind::ALL.iter().position(|&l| l == law)?;
    let table = match wave {
        PaperWave::Sine => &TABLE2,
        PaperWave::Triangle => &TABLE3,
    };
    Some(table[row][column])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spot_checks_against_the_text() {
        // Sec. 5.1: ITSMAIBC 1 Hz sine e_rms 0.0012, e_max 0.0055; 10 Hz 0.0127 / 0.0266.
        let p = published(PaperWave::Sine, LawKind::Itsmaibc, 1.0).unwrap();
        assert_eq!((p.e_rms_mm, p.e_max_mm), (0.0012, 0.0055));
        let p = published(PaperWave::Sine, LawKind::Itsmaibc, 10.0).unwrap();
        assert_eq!((p.e_rms_mm, p.e_max_mm), (0.0127, 0.0266));
        // Sec. 5.2: at 5 Hz e_rms 0.0273, 0.0285, 0.0072 and e_max 0.0919, 0.0993, 0.0370 for
        // AIBC + ESO, PIDSMC + ESO, ITSMAIBC; 1 Hz ITSMAIBC e_max 0.0103; 10 Hz 0.0495 / 0.1406.
        let five: Vec<_> = [LawKind::AibcEso, LawKind::PidsmcEso, LawKind::Itsmaibc]
            .map(|l| published(PaperWave::Triangle, l, 5.0).unwrap())
            .into_iter()
            .map(|p| (p.e_rms_mm, p.e_max_mm))
            .collect();
        assert_eq!(five, [(0.0273, 0.0919), (0.0285, 0.0993), (0.0072, 0.0370)]);
        assert_eq!(
            published(PaperWave::Triangle, LawKind::Itsmaibc, 1.0)
                .unwrap()
                .e_max_mm,
            0.0103
        );
        let p = published(PaperWave::Triangle, LawKind::Itsmaibc, 10.0).unwrap();
        assert_eq!((p.e_rms_mm, p.e_max_mm), (0.0495, 0.1406));
        assert!(published(PaperWave::Sine, LawKind::PidEso, 2.0).is_none());
    }

    #[test]
    fn the_sweep_ranges_hold_the_tables_2mm_points() {
        for wave in PaperWave::ALL {
            let range = sweep_range(wave);
            let at_2mm = published(wave, LawKind::Itsmaibc, 5.0).unwrap().e_rms_mm;
            assert!(range.e_rms_min_mm <= at_2mm && at_2mm <= range.e_rms_max_mm);
        }
        assert_eq!(sweep_range(PaperWave::Sine).e_rms_min_mm, 0.0027);
        assert_eq!(sweep_range(PaperWave::Triangle).e_rms_max_mm, 0.0109);
    }
}
