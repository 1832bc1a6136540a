//! The soak's memory figures: the process's VmRSS read from `/proc/self/status` every interval
//! on a thread of its own (never in the cycle), which of those readings were taken while a
//! motion ran, the step `mlockall` makes at the start of one, and the slopes.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::Serialize;

/// One reading of the process's memory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MemorySample {
    /// Seconds since the soak began.
    pub t_s: f64,
    /// VmRSS, kB.
    pub rss_kb: u64,
    /// VmHWM (peak RSS so far), kB.
    pub hwm_kb: u64,
    /// The segment running then (its index), if any.
    pub segment: Option<usize>,
    /// Size of that segment's trace.csv then: it grows while the motion runs.
    pub trace_bytes: u64,
}

/// `VmRSS` and `VmHWM` of this process, kB.
pub fn read_rss_kb() -> Option<(u64, u64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|rest| rest.trim().trim_end_matches("kB").trim().parse().ok())
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// The segment whose trace the sampler watches.
type CurrentSegment = Arc<Mutex<Option<(usize, PathBuf)>>>;

/// The sampler thread: reads the RSS every `every` until told to stop.
pub struct MemorySampler {
    stop: Arc<AtomicBool>,
    current: CurrentSegment,
    thread: JoinHandle<Vec<MemorySample>>,
}

impl MemorySampler {
    pub fn start(every: Duration) -> std::io::Result<MemorySampler> {
        let stop = Arc::new(AtomicBool::new(false));
        let current: CurrentSegment = Arc::new(Mutex::new(None));
        let (flag, watched) = (stop.clone(), current.clone());
        let started = Instant::now();
        let thread = std::thread::Builder::new()
            .name("soak-rss".into())
            .spawn(move || {
                // Allocated once, here: an hour at 1 s is 3600 samples.
                let mut samples = Vec::with_capacity(4096);
                let mut next = Instant::now();
                while !flag.load(Ordering::Relaxed) {
                    if Instant::now() >= next {
                        let segment = watched.lock().map_or(None, |c| c.clone());
                        if let Some((rss_kb, hwm_kb)) = read_rss_kb() {
                            samples.push(MemorySample {
                                t_s: started.elapsed().as_secs_f64(),
                                rss_kb,
                                hwm_kb,
                                segment: segment.as_ref().map(|(i, _)| *i),
                                trace_bytes: segment
                                    .and_then(|(_, trace)| std::fs::metadata(trace).ok())
                                    .map_or(0, |m| m.len()),
                            });
                        }
                        next += every;
                    }
                    std::thread::sleep(Duration::from_millis(50));
                }
                samples
            })?;
        Ok(MemorySampler {
            stop,
            current,
            thread,
        })
    }

    /// From now on the samples belong to segment `index`, whose trace is `trace`.
    pub fn watch(&self, index: usize, trace: PathBuf) {
        if let Ok(mut c) = self.current.lock() {
            *c = Some((index, trace));
        }
    }

    pub fn finish(self) -> Vec<MemorySample> {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap_or_default()
    }
}

/// The samples taken while a motion ran: its segment's trace.csv grew over the interval before
/// the sample and over the one before that (the recorder flushes every 200 ms, so it grows
/// between any two samples of a motion; the setup, the reports and the trace read back after it
/// are left out). The first sample of a motion is left out too: its interval holds the start of
/// the motion, where the realtime settings are applied, and `mlockall` makes every page the
/// process has mapped resident at once (measured: 19.4 → 57.9 MB in that one interval, thread
/// stacks and allocator arenas; flat after). That step is [`lock_step_kb`], not growth. So is
/// the last: its interval holds the end (the settle, the reports, the plots of the whole trace:
/// 59 → 127 MB in the last second of a 600 s soak).
pub fn motion_samples(samples: &[MemorySample]) -> Vec<MemorySample> {
    samples
        .windows(4)
        .filter(|w| {
            trace_grew(&w[0], &w[1]) && trace_grew(&w[1], &w[2]) && trace_grew(&w[2], &w[3])
        })
        .map(|w| w[2])
        .collect()
}

/// Between samples `a` and `b` the same segment's trace, already written (its header at
/// least), grew: a motion ran over that interval.
fn trace_grew(a: &MemorySample, b: &MemorySample) -> bool {
    b.segment.is_some()
        && b.segment == a.segment
        && a.trace_bytes > 0
        && b.trace_bytes > a.trace_bytes
}

/// The largest rise of the RSS over an interval in which a motion started (its trace grew
/// there and had not over the interval before), kB: under `--lock-memory` the whole mapped set
/// becomes resident there. `None` when no motion started between two samples.
pub fn lock_step_kb(samples: &[MemorySample]) -> Option<u64> {
    samples
        .windows(3)
        .filter(|w| {
            w[2].segment.is_some()
                && w[2].segment == w[1].segment
                && w[2].trace_bytes > w[1].trace_bytes
                && !trace_grew(&w[0], &w[1])
        })
        .map(|w| w[2].rss_kb.saturating_sub(w[1].rss_kb))
        .max()
}

/// The first stretch of the soak whose RSS growth is the bounded channels being touched the
/// first time round (their rings are allocated up front, paged in as they fill: 16 384 cycle
/// records in 16 s, 65 536 serial transcript entries in ≈ 65 s at one per cycle), s.
pub const WARM_UP_S: f64 = 120.0;

/// Least-squares slope of RSS over time, kB per minute.
pub fn slope_kb_per_min(samples: &[MemorySample]) -> Option<f64> {
    if samples.len() < 2 {
        return None;
    }
    let n = samples.len() as f64;
    let mean_t = samples.iter().map(|s| s.t_s).sum::<f64>() / n;
    let mean_r = samples.iter().map(|s| s.rss_kb as f64).sum::<f64>() / n;
    let (mut num, mut den) = (0.0, 0.0);
    for s in samples {
        num += (s.t_s - mean_t) * (s.rss_kb as f64 - mean_r);
        den += (s.t_s - mean_t).powi(2);
    }
    (den > 0.0).then(|| num / den * 60.0)
}

/// The median of the least-squares RSS slopes of the segments with at least three motion
/// samples, kB per minute: growth while running, without what a segment's setup and teardown
/// leave behind (the allocator keeps freed rings for the next run) and without the odd segment
/// in which the allocator hands memory back (measured: one segment of eight fell by 9 MB).
pub fn slope_within_segments_kb_per_min(samples: &[MemorySample]) -> Option<f64> {
    let mut groups: std::collections::BTreeMap<usize, Vec<MemorySample>> = Default::default();
    for s in samples {
        if let Some(seg) = s.segment {
            groups.entry(seg).or_default().push(*s);
        }
    }
    let mut slopes: Vec<f64> = groups
        .values()
        .filter(|g| g.len() >= 3)
        .filter_map(|g| slope_kb_per_min(g))
        .collect();
    slopes.sort_by(f64::total_cmp);
    let n = slopes.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(slopes[n / 2]),
        _ => Some(0.5 * (slopes[n / 2 - 1] + slopes[n / 2])),
    }
}

/// soak.json's `memory`.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct MemoryFigures {
    /// What the figures cover.
    pub note: &'static str,
    /// Seconds between readings.
    pub interval_s: f64,
    /// Readings taken while a motion ran ([`motion_samples`]).
    pub samples_in_motion: usize,
    /// VmRSS at the first of them, kB.
    pub start_kb: Option<u64>,
    /// At the last, kB.
    pub end_kb: Option<u64>,
    /// The largest, kB.
    pub max_kb: Option<u64>,
    /// VmHWM at the end of the soak, kB.
    pub hwm_kb_at_end: Option<u64>,
    /// Least-squares slope over the motion, kB/min.
    pub slope_kb_per_min: Option<f64>,
    /// [`WARM_UP_S`].
    pub warm_up_s: f64,
    /// The slope after the warm-up, kB/min.
    pub slope_after_warm_up_kb_per_min: Option<f64>,
    /// [`slope_within_segments_kb_per_min`].
    pub slope_within_segments_kb_per_min: Option<f64>,
    /// How that one is taken.
    pub slope_within_segments_note: &'static str,
    /// VmRSS at the first reading after the warm-up, kB.
    pub start_after_warm_up_kb: Option<u64>,
    /// Every reading: `[t_s, rss_kb, segment, trace_bytes]`.
    pub samples: Vec<(f64, u64, Option<usize>, u64)>,
    /// [`lock_step_kb`].
    pub step_at_motion_start_kb: Option<u64>,
}

impl MemoryFigures {
    /// The figures of the readings `memory`, taken every `interval_s`.
    pub fn of(memory: &[MemorySample], interval_s: f64) -> MemoryFigures {
        let motion = motion_samples(memory);
        let settled: Vec<MemorySample> = motion
            .iter()
            .filter(|m| m.t_s >= WARM_UP_S)
            .copied()
            .collect();
        let rss = |s: Option<&MemorySample>| s.map(|s| s.rss_kb);
        MemoryFigures {
            note: "VmRSS of the whole process (bridge and in-process mock), sampled on its own \
                   thread; the figures cover the samples taken while a segment's trace.csv grew \
                   (the motion) after its first interval, across segments; the rise over that \
                   first interval (under --lock-memory every mapped page made resident at \
                   once) is step_at_motion_start_kb",
            interval_s,
            samples_in_motion: motion.len(),
            start_kb: rss(motion.first()),
            end_kb: rss(motion.last()),
            max_kb: motion.iter().map(|s| s.rss_kb).max(),
            hwm_kb_at_end: memory.last().map(|s| s.hwm_kb),
            slope_kb_per_min: slope_kb_per_min(&motion),
            warm_up_s: WARM_UP_S,
            slope_after_warm_up_kb_per_min: slope_kb_per_min(&settled),
            slope_within_segments_kb_per_min: slope_within_segments_kb_per_min(&motion),
            slope_within_segments_note: "the median of the segments' own slopes (segments \
                   with at least three samples in motion)",
            start_after_warm_up_kb: rss(settled.first()),
            samples: memory
                .iter()
                .map(|s| (s.t_s, s.rss_kb, s.segment, s.trace_bytes))
                .collect(),
            step_at_motion_start_kb: lock_step_kb(memory),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t_s: f64, rss_kb: u64, trace_bytes: u64) -> MemorySample {
        MemorySample {
            t_s,
            rss_kb,
            hwm_kb: rss_kb,
            segment: Some(0),
            trace_bytes,
        }
    }

    #[test]
    fn the_slope_of_a_linear_growth_and_of_a_flat_line() {
        let growing: Vec<_> = (0..10)
            .map(|i| sample(i as f64 * 6.0, 1000 + 10 * i, 0))
            .collect();
        // 10 kB per 6 s = 100 kB/min.
        assert!((slope_kb_per_min(&growing).unwrap() - 100.0).abs() < 1e-9);
        let flat: Vec<_> = (0..10).map(|i| sample(i as f64, 5000, 0)).collect();
        assert_eq!(slope_kb_per_min(&flat), Some(0.0));
        assert_eq!(slope_kb_per_min(&flat[..1]), None);
    }

    #[test]
    fn only_samples_taken_while_the_trace_grew_are_the_motions() {
        // The header at 1 s, the motion from 1.5 s on: the sample at 2 s covers the start (the
        // memory lock: 200 → 800 kB) and is the step, not growth; 3 s and 4 s are the motion;
        // 4.5 s covers its end, 5 s is the trace read back.
        let s = [
            sample(0.0, 100, 0),
            sample(1.0, 200, 120),
            sample(2.0, 800, 5000),
            sample(3.0, 810, 9000),
            sample(4.0, 815, 13000),
            sample(4.5, 817, 15000),
            sample(5.0, 990, 13000),
        ];
        let m = motion_samples(&s);
        assert_eq!(m.iter().map(|s| s.rss_kb).collect::<Vec<_>>(), [810, 815]);
        assert_eq!(lock_step_kb(&s), Some(600));
        // A new segment's trace starts small again: its first samples compare with nothing of
        // its own, and samples between segments belong to none.
        let seg1 = |t_s, rss_kb, trace_bytes| MemorySample {
            segment: Some(1),
            ..sample(t_s, rss_kb, trace_bytes)
        };
        let idle = MemorySample {
            segment: None,
            ..sample(8.0, 990, 0)
        };
        let s = [
            s[3],
            s[4],
            seg1(6.0, 950, 100),
            seg1(6.5, 1300, 900),
            seg1(7.0, 1310, 1900),
            seg1(7.5, 1315, 2900),
            idle,
        ];
        let m = motion_samples(&s);
        assert_eq!(m.iter().map(|s| s.rss_kb).collect::<Vec<_>>(), [1310]);
        assert_eq!(lock_step_kb(&s), Some(350));
        // No motion started between two samples: no step to tell.
        assert_eq!(lock_step_kb(&s[..2]), None);
    }

    #[test]
    fn the_slope_within_segments_ignores_the_steps_between_them() {
        let at = |seg, t_s, rss_kb| MemorySample {
            segment: Some(seg),
            ..sample(t_s, rss_kb, 0)
        };
        // Flat within each segment, 500 kB more from one to the next, and one segment where
        // the allocator gave memory back: no growth while running.
        let steps = [
            at(0, 0.0, 1000),
            at(0, 5.0, 1000),
            at(0, 9.0, 1000),
            at(1, 10.0, 1500),
            at(1, 15.0, 1500),
            at(1, 19.0, 1500),
            at(2, 20.0, 1500),
            at(2, 25.0, 1500),
            at(2, 29.0, 1500),
            at(3, 30.0, 1500),
            at(3, 35.0, 900),
            at(3, 39.0, 900),
        ];
        assert_eq!(slope_within_segments_kb_per_min(&steps), Some(0.0));
        assert!(slope_kb_per_min(&steps[..9]).unwrap() > 0.0);
        // 10 kB per 6 s in every segment: 100 kB/min.
        let growing: Vec<_> = (0..3)
            .flat_map(|seg| {
                (0..3).map(move |i| at(seg, 20.0 * seg as f64 + 6.0 * i as f64, 1000 + 10 * i))
            })
            .collect();
        assert!((slope_within_segments_kb_per_min(&growing).unwrap() - 100.0).abs() < 1e-9);
        // Segments of fewer than three samples say nothing.
        assert_eq!(slope_within_segments_kb_per_min(&steps[..2]), None);
    }

    #[test]
    fn rss_is_read_from_proc() {
        let (rss, hwm) = read_rss_kb().expect("/proc/self/status");
        assert!(rss > 0 && hwm >= rss, "{rss} {hwm}");
    }
}
