//! What the soak reads back from each segment's trace.csv, per cycle: each SYNC's lateness
//! against its absolute deadline k·Ts, the latencies, the bridge-added time and its two parts,
//! and the longest runs of missed samples; and exact percentiles of them.

use std::path::Path;

use serde::Serialize;

use crate::record::SampleStatus;

/// Exact percentiles of whole microseconds (`count` 0 and nothing else when empty).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, schemars::JsonSchema)]
pub struct Percentiles {
    /// Values.
    pub count: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p50_us: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p99_us: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p99_9_us: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p99_99_us: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_us: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_us: Option<f64>,
}

impl Percentiles {
    /// The exact ranks of `values` (sorts them).
    pub fn of(values: &mut [u64]) -> Percentiles {
        if values.is_empty() {
            return Percentiles::default();
        }
        values.sort_unstable();
        let n = values.len();
        let at = |q: f64| Some(values[((q * n as f64).ceil() as usize).clamp(1, n) - 1]);
        Percentiles {
            count: n,
            p50_us: at(0.5),
            p99_us: at(0.99),
            p99_9_us: at(0.999),
            p99_99_us: at(0.9999),
            max_us: Some(values[n - 1]),
            mean_us: Some(values.iter().sum::<u64>() as f64 / n as f64),
        }
    }

    /// `p50/p99/p99.9/max`, `-` for what is not there.
    pub fn four(&self) -> String {
        let f = |v: Option<u64>| v.map_or("-".to_owned(), |v| v.to_string());
        format!(
            "{}/{}/{}/{}",
            f(self.p50_us),
            f(self.p99_us),
            f(self.p99_9_us),
            f(self.max_us)
        )
    }
}

/// Per cycle, from trace.csv.
#[derive(Debug, Default)]
pub struct TraceTiming {
    /// SYNC sent − its deadline k·Ts, µs.
    pub sync_late_us: Vec<u64>,
    /// SYNC → drive written, µs.
    pub latency_us: Vec<u64>,
    /// SYNC → both samples in, µs.
    pub samples_in_us: Vec<u64>,
    /// Both samples in → drive written: what the bridge adds, µs.
    pub bridge_added_us: Vec<u64>,
    /// Its first part, both samples in → the value handed to the serial link (the safety
    /// rules, the reference, the law), µs.
    pub law_us: Vec<u64>,
    /// Its second part, handed over → the `write` returned (the write-through's `poll` and
    /// `write` syscalls, or the writer thread's wake-up and its write), µs.
    pub write_us: Vec<u64>,
    /// Longest run of consecutive cycles without the node's sample (encoder, force).
    pub longest_miss_run: [u64; 2],
}

impl TraceTiming {
    /// Reads `path` (a run's trace.csv at the period `period_us`).
    pub fn read(path: &Path, period_us: f64) -> Result<TraceTiming, String> {
        let mut reader =
            csv::Reader::from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let header = reader.headers().map_err(|e| e.to_string())?.clone();
        let col = |name: &str| {
            header
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| format!("{}: no column {name}", path.display()))
        };
        let (cycle, sync, samples, queued, written) = (
            col("cycle")?,
            col("sync_sent_us")?,
            col("samples_in_us")?,
            col("drive_queued_us")?,
            col("drive_written_us")?,
        );
        let nodes = [col("encoder_status")?, col("force_status")?];
        let mut t = TraceTiming::default();
        let mut runs = [0u64; 2];
        for row in reader.records() {
            let row = row.map_err(|e| e.to_string())?;
            let num = |c: usize| row.get(c).and_then(|v| v.parse::<u64>().ok());
            let (Some(k), Some(sync_us)) = (num(cycle), num(sync)) else {
                return Err(format!(
                    "{}: a row without cycle or sync_sent_us",
                    path.display()
                ));
            };
            let deadline_us = (k as f64 * period_us).round() as u64;
            t.sync_late_us.push(sync_us.saturating_sub(deadline_us));
            let written = num(written);
            if let Some(w) = written {
                t.latency_us.push(w.saturating_sub(sync_us));
            }
            if let Some(s) = num(samples) {
                t.samples_in_us.push(s.saturating_sub(sync_us));
                if let Some(w) = written {
                    t.bridge_added_us.push(w.saturating_sub(s));
                    if let Some(q) = num(queued) {
                        t.law_us.push(q.saturating_sub(s));
                        t.write_us.push(w.saturating_sub(q));
                    }
                }
            }
            for (i, &c) in nodes.iter().enumerate() {
                let ok = row.get(c).and_then(SampleStatus::from_name) == Some(SampleStatus::Ok);
                runs[i] = if ok { 0 } else { runs[i] + 1 };
                t.longest_miss_run[i] = t.longest_miss_run[i].max(runs[i]);
            }
        }
        Ok(t)
    }

    /// Appends `other`'s cycles (another segment).
    pub fn extend(&mut self, other: TraceTiming) {
        self.sync_late_us.extend(other.sync_late_us);
        self.latency_us.extend(other.latency_us);
        self.samples_in_us.extend(other.samples_in_us);
        self.bridge_added_us.extend(other.bridge_added_us);
        self.law_us.extend(other.law_us);
        self.write_us.extend(other.write_us);
        for i in 0..2 {
            self.longest_miss_run[i] = self.longest_miss_run[i].max(other.longest_miss_run[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_are_exact_ranks() {
        let mut v: Vec<u64> = (1..=10_000).rev().collect();
        let p = Percentiles::of(&mut v);
        assert_eq!(p.p50_us, Some(5000));
        assert_eq!(p.p99_us, Some(9900));
        assert_eq!(p.p99_9_us, Some(9990));
        assert_eq!(p.p99_99_us, Some(9999));
        assert_eq!(p.max_us, Some(10_000));
        assert_eq!(p.four(), "5000/9900/9990/10000");
        let empty = Percentiles::of(&mut []);
        assert_eq!(serde_json::to_string(&empty).unwrap(), r#"{"count":0}"#);
        assert_eq!(empty.four(), "-/-/-/-");
    }

    #[test]
    fn a_trace_reads_back_as_its_timing_and_miss_runs() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trace.csv");
        // Cycle 1's SYNC is 30 µs late; cycle 2 missed the encoder, cycle 3 both nodes.
        std::fs::write(
            &path,
            "cycle,sync_sent_us,samples_in_us,drive_queued_us,drive_written_us,encoder_status,force_status\n\
             0,5,90,92,101,ok,ok\n\
             1,1030,1100,1103,1120,ok,ok\n\
             2,2004,,2805,2815,held,ok\n\
             3,3006,,3806,,held,held\n",
        )
        .unwrap();
        let t = TraceTiming::read(&path, 1000.0).unwrap();
        assert_eq!(t.sync_late_us, [5, 30, 4, 6]);
        assert_eq!(t.latency_us, [96, 90, 811]);
        assert_eq!(t.samples_in_us, [85, 70]);
        assert_eq!(t.bridge_added_us, [11, 20]);
        assert_eq!(t.law_us, [2, 3]);
        assert_eq!(t.write_us, [9, 17]);
        assert_eq!(t.longest_miss_run, [2, 1]);
    }
}
