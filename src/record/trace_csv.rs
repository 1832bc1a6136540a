//! `trace.csv`: one row per cycle, each value at the precision its quantity has (the encoder's
//! count, the force sensor's count, µs, volts to well under an SMO count), so a reader sees
//! `9.0001`, not `9.000100000000001`. The columns, their units and meanings are [`COLUMNS`]:
//! the header, docs/trace.md and the run folder's `trace.md` are written from it.

use std::fmt::Write as _;
use std::io::{self, Write};
use std::path::Path;

use super::{CycleRecord, RecordError, SampleStatus};
use crate::can::{SensorNode, SensorProfile};

/// One column of the trace: its name in the header, its unit, what it holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// The header's name.
    pub name: &'static str,
    /// The unit (`-` for none).
    pub unit: &'static str,
    /// What it holds, and when it is empty.
    pub meaning: &'static str,
}

const fn col(name: &'static str, unit: &'static str, meaning: &'static str) -> Column {
    Column {
        name,
        unit,
        meaning,
    }
}

/// The columns, in order.
pub const COLUMNS: [Column; 18] = [
    col("cycle", "-", "k, the cycle's number from 0."),
    col(
        "t_s",
        "s",
        "t_k = k·Ts, the reference's time of the cycle (6 decimals).",
    ),
    col(
        "sync_unix_us",
        "µs",
        "The cycle's SYNC, µs since the Unix epoch: the time can.log gives the SYNC frame \
         (to ±1 µs). Empty only if the motion's start was not recorded.",
    ),
    col(
        "sync_counter",
        "-",
        "The SYNC counter of the cycle (1…240).",
    ),
    col(
        "reference_mm",
        "mm",
        "x_d(t_k), absolute stage coordinates (to 1/100 of an encoder count).",
    ),
    col(
        "position_mm",
        "mm",
        "y_k as the law got it, absolute (to the encoder's count, 0.1 µm by default); the \
         last value when encoder_status is `held`.",
    ),
    col(
        "force_n",
        "N",
        "The force as the cycle got it (to the force sensor's count, 1 µN by default); the \
         last value when force_status is `held`.",
    ),
    col(
        "error_mm",
        "mm",
        "e_k = y_k − x_d(t_k), from the unrounded values (reference_mm's precision).",
    ),
    col(
        "u_volts",
        "V",
        "The drive the box applies for the cycle: smo in volts (±32766 = ±10 V, 6 decimals; \
         one count is 0.305 mV); 0 when stopping.",
    ),
    col(
        "smo",
        "count",
        "The SMO value written for the cycle (exact).",
    ),
    col(
        "phase",
        "-",
        "The phase of the run (`track`, `end`, a procedure's step, …).",
    ),
    col(
        "encoder_status",
        "-",
        "`ok`: the encoder's sample came in time; `held`: it did not, the last value was held \
         (once); `lost`: it did not again, the run stops on this cycle.",
    ),
    col(
        "force_status",
        "-",
        "The same for the force sensor's sample.",
    ),
    col(
        "sync_sent_us",
        "µs",
        "The SYNC handed to the CAN transport, µs since cycle 0 (report.json time_base.cycle0).",
    ),
    col(
        "samples_in_us",
        "µs",
        "Both samples in, µs since cycle 0. Empty when one did not come before the sample \
         deadline (a status column says which).",
    ),
    col(
        "drive_queued_us",
        "µs",
        "Just before the SMO value was handed to the serial link, µs since cycle 0 (the \
         cycle thread writes it itself when the line is free, else the writer thread's queue \
         takes it). Empty when the queue refused it (full, or the writer gone).",
    ),
    col(
        "drive_written_us",
        "µs",
        "The `write` of the `SMO` line returned (in the cycle thread or the writer thread), \
         µs since cycle 0 \
         (≥ drive_queued_us). Empty when the write was not reported by the time the row \
         was recorded (one cycle later): the value was refused, the line was stuck or \
         closed, or the write came later than the next cycle.",
    ),
    col(
        "latency_us",
        "µs",
        "drive_written_us − sync_sent_us: SYNC to drive on the line. Empty when \
         drive_written_us is.",
    ),
];

/// The header, in column order.
pub const TRACE_COLUMNS: [&str; 18] = {
    let mut names = [""; 18];
    let mut i = 0;
    while i < COLUMNS.len() {
        names[i] = COLUMNS[i].name;
        i += 1;
    }
    names
};

/// The column table in Markdown (docs/trace.md's and the run folder's trace.md).
pub fn column_table() -> String {
    let mut s = String::from("| column | unit | meaning |\n|---|---|---|\n");
    for c in COLUMNS {
        let _ = writeln!(s, "| `{}` | {} | {} |", c.name, c.unit, c.meaning);
    }
    s
}

/// The run folder's `trace.md`: what the columns are, how to read them, how the times line up.
pub fn trace_md() -> String {
    format!(
        "# trace.csv\n\n\
         One row per control cycle, comma-separated, a header line first. Empty cells are \
         values that did not happen (see the column). `NaN` only where a computed value was \
         not a number.\n\n{}\n\
         ## Lining up the files\n\n\
         - `can.log` (candump): `(seconds.micros)` since the Unix epoch; the SYNC of cycle k is \
         at `sync_unix_us` of row k.\n\
         - `serial.log`: seconds since report.json's `time_base.serial_log_origin`; add its \
         `unix_ns`.\n\
         - the `*_us` columns: µs since `time_base.cycle0`.\n\n\
         Reading it: `pandas.read_csv(\"trace.csv\")`, MATLAB `readtable(\"trace.csv\")`.\n",
        column_table()
    )
}

/// The decimals each quantity of a row is written with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TracePrecision {
    /// position_mm: the encoder's count.
    pub position_decimals: usize,
    /// force_n: the force sensor's count.
    pub force_decimals: usize,
}

/// t_s: µs.
const TIME_DECIMALS: usize = 6;
/// u_volts: µV (an SMO count is 305 µV).
const VOLTS_DECIMALS: usize = 6;
/// reference_mm, error_mm: two more than the encoder's.
const REFERENCE_EXTRA_DECIMALS: usize = 2;

impl Default for TracePrecision {
    fn default() -> Self {
        TracePrecision::of(&SensorProfile::catalogue())
    }
}

impl TracePrecision {
    /// The precision of the sensors of `profile` (their PDO's scale and offset).
    pub fn of(profile: &SensorProfile) -> TracePrecision {
        let node =
            |n: &SensorNode| decimals_of(n.pdo.value.scale).max(decimals_of(n.pdo.value.offset));
        TracePrecision {
            position_decimals: node(&profile.encoder),
            force_decimals: node(&profile.force),
        }
    }

    fn reference_decimals(&self) -> usize {
        self.position_decimals + REFERENCE_EXTRA_DECIMALS
    }

    /// `r` with every float rounded to its column's decimals: what trace.csv writes and
    /// run.mcap's `/cycle` carries (the same `f64`s).
    pub fn apply(&self, r: &CycleRecord) -> CycleRecord {
        CycleRecord {
            t_s: round_to(r.t_s, TIME_DECIMALS),
            reference_mm: round_to(r.reference_mm, self.reference_decimals()),
            position_mm: round_to(r.position_mm, self.position_decimals),
            force_n: round_to(r.force_n, self.force_decimals),
            error_mm: round_to(r.error_mm, self.reference_decimals()),
            u_volts: round_to(r.u_volts, VOLTS_DECIMALS),
            ..*r
        }
    }
}

/// The decimals a count of `scale` needs (0.0001 → 4, 0.00005 → 5; at most 9).
fn decimals_of(scale: f64) -> usize {
    let scale = scale.abs();
    (0..9)
        .find(|&d| {
            let x = scale * 10f64.powi(d as i32);
            (x - x.round()).abs() <= 1e-9 * x.max(1.0)
        })
        .unwrap_or(9)
}

/// `x` rounded to `decimals` (the nearest `f64` to the decimal, which `{:.decimals$}` prints
/// back exactly); -0 becomes 0; NaN and infinities stay.
fn round_to(x: f64, decimals: usize) -> f64 {
    if !x.is_finite() {
        return x;
    }
    let p = 10f64.powi(decimals as i32);
    let r = (x * p).round() / p;
    if r == 0.0 { 0.0 } else { r }
}

/// Writes the header line.
pub fn write_header(out: &mut impl Write) -> io::Result<()> {
    writeln!(out, "{}", TRACE_COLUMNS.join(","))
}

struct OptU64(Option<u64>);

impl std::fmt::Display for OptU64 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(v) => write!(f, "{v}"),
            None => Ok(()),
        }
    }
}

/// Writes one row of `r` (already [`TracePrecision::apply`]'d); `phase` is the name of the
/// record's phase index, `sync_unix_us` the SYNC's Unix time.
pub fn write_row(
    out: &mut impl Write,
    r: &CycleRecord,
    phase: &str,
    sync_unix_us: Option<u64>,
    precision: &TracePrecision,
) -> io::Result<()> {
    let latency = r.latency_us();
    let pos = precision.position_decimals;
    let force = precision.force_decimals;
    let reference = precision.reference_decimals();
    writeln!(
        out,
        "{},{:.TIME_DECIMALS$},{},{},{:.reference$},{:.pos$},{:.force$},{:.reference$},\
         {:.VOLTS_DECIMALS$},{},{},{},{},{},{},{},{},{}",
        r.cycle,
        r.t_s,
        OptU64(sync_unix_us),
        r.sync_counter,
        r.reference_mm,
        r.position_mm,
        r.force_n,
        r.error_mm,
        r.u_volts,
        r.smo,
        phase,
        r.encoder.name(),
        r.force.name(),
        r.sync_sent_us,
        OptU64(r.samples_in_us),
        OptU64(r.drive_queued_us),
        OptU64(r.drive_written_us),
        OptU64(latency),
    )
}

/// The columns of a trace read back (the ones the reports use).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TraceColumns {
    /// `cycle`.
    pub cycle: Vec<u64>,
    /// `t_s`.
    pub t_s: Vec<f64>,
    /// `reference_mm`.
    pub reference_mm: Vec<f64>,
    /// `position_mm`.
    pub position_mm: Vec<f64>,
    /// `force_n`.
    pub force_n: Vec<f64>,
    /// `error_mm`.
    pub error_mm: Vec<f64>,
    /// `u_volts`.
    pub u_volts: Vec<f64>,
    /// `smo`.
    pub smo: Vec<i32>,
    /// `phase`.
    pub phase: Vec<String>,
    /// `sync_unix_us`, where recorded.
    pub sync_unix_us: Vec<Option<u64>>,
    /// `encoder_status`.
    pub encoder_status: Vec<SampleStatus>,
    /// `force_status`.
    pub force_status: Vec<SampleStatus>,
    /// `latency_us` (SYNC → drive written), where known.
    pub latency_us: Vec<Option<u64>>,
}

impl TraceColumns {
    /// Rows read.
    pub fn len(&self) -> usize {
        self.cycle.len()
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.cycle.is_empty()
    }
}

/// The index of the column `name` (a name of [`COLUMNS`]).
fn column_index(name: &str) -> usize {
    TRACE_COLUMNS
        .iter()
        .position(|&c| c == name)
        .unwrap_or_else(|| unreachable!("{name} is a trace column"))
}

/// Reads `trace.csv` back; a malformed row is an error naming its line and column.
pub fn read_trace(path: &Path) -> Result<TraceColumns, RecordError> {
    let fail = |reason: String| RecordError::Read {
        path: path.to_owned(),
        reason,
    };
    let mut reader = csv::Reader::from_path(path).map_err(|e| fail(e.to_string()))?;
    let header = reader.headers().map_err(|e| fail(e.to_string()))?.clone();
    if header.iter().ne(TRACE_COLUMNS.iter().copied()) {
        return Err(fail(format!(
            "header {:?} is not the trace header",
            header.iter().collect::<Vec<_>>()
        )));
    }
    let mut t = TraceColumns::default();
    for (i, row) in reader.records().enumerate() {
        let line = i + 2;
        let row = row.map_err(|e| fail(format!("line {line}: {e}")))?;
        let field = |c: usize| row.get(c).unwrap_or("");
        let float = |c: usize| {
            field(c).parse::<f64>().map_err(|_| {
                fail(format!(
                    "line {line}: column {} = {:?} is not a number",
                    TRACE_COLUMNS[c],
                    field(c)
                ))
            })
        };
        let int = |c: usize| {
            field(c).parse::<i64>().map_err(|_| {
                fail(format!(
                    "line {line}: column {} = {:?} is not an integer",
                    TRACE_COLUMNS[c],
                    field(c)
                ))
            })
        };
        let status = |c: usize| {
            SampleStatus::from_name(field(c)).ok_or_else(|| {
                fail(format!(
                    "line {line}: column {} = {:?} is not ok/held/lost",
                    TRACE_COLUMNS[c],
                    field(c)
                ))
            })
        };
        let at = |name: &str| column_index(name);
        let optional = |c: usize| match field(c) {
            "" => Ok(None),
            _ => int(c).map(|v| Some(v as u64)),
        };
        t.cycle.push(int(at("cycle"))? as u64);
        t.t_s.push(float(at("t_s"))?);
        t.sync_unix_us.push(optional(at("sync_unix_us"))?);
        t.reference_mm.push(float(at("reference_mm"))?);
        t.position_mm.push(float(at("position_mm"))?);
        t.force_n.push(float(at("force_n"))?);
        t.error_mm.push(float(at("error_mm"))?);
        t.u_volts.push(float(at("u_volts"))?);
        t.smo.push(int(at("smo"))? as i32);
        t.phase.push(field(at("phase")).to_owned());
        t.encoder_status.push(status(at("encoder_status"))?);
        t.force_status.push(status(at("force_status"))?);
        t.latency_us.push(optional(at("latency_us"))?);
    }
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record() -> CycleRecord {
        CycleRecord {
            cycle: 7,
            t_s: 0.007000000000000001,
            sync_counter: 8,
            reference_mm: 9.000_123_456_789_1,
            position_mm: 9.000_100_000_000_001,
            force_n: 0.031_234_000_000_000_2,
            error_mm: -2.345_678_9e-5,
            u_volts: 5.3420000000000005,
            smo: 17_503,
            phase: 0,
            encoder: SampleStatus::Held,
            force: SampleStatus::Ok,
            sync_sent_us: 7_010,
            samples_in_us: Some(7_100),
            drive_queued_us: Some(7_120),
            drive_written_us: Some(7_180),
        }
    }

    #[test]
    fn rows_are_written_at_their_quantities_precision_and_read_back() {
        let tmp = tempfile::tempdir().unwrap();
        let path = tmp.path().join("trace.csv");
        let precision = TracePrecision::default();
        assert_eq!(
            precision,
            TracePrecision {
                position_decimals: 4,
                force_decimals: 6
            }
        );
        let r = precision.apply(&record());
        let mut out = Vec::new();
        write_header(&mut out).unwrap();
        write_row(
            &mut out,
            &r,
            "track",
            Some(1_700_000_000_007_010),
            &precision,
        )
        .unwrap();
        let stopped = CycleRecord {
            drive_written_us: None,
            error_mm: -0.000_000_01,
            ..r
        };
        write_row(&mut out, &stopped, "stopped", None, &precision).unwrap();
        let text = String::from_utf8(out.clone()).unwrap();
        let row = text.lines().nth(1).unwrap();
        assert_eq!(
            row,
            "7,0.007000,1700000000007010,8,9.000123,9.0001,0.031234,-0.000023,5.342000,17503,\
             track,held,ok,7010,7100,7120,7180,170"
        );
        std::fs::write(&path, &out).unwrap();
        let t = read_trace(&path).unwrap();
        assert_eq!(t.len(), 2);
        // What was written reads back as the rounded record's values, bit for bit.
        assert_eq!(t.reference_mm[0].to_bits(), r.reference_mm.to_bits());
        assert_eq!(t.position_mm[0], 9.0001);
        assert_eq!(t.u_volts[0], 5.342);
        assert_eq!(t.error_mm[0], -0.000023);
        assert_eq!(t.encoder_status[0], SampleStatus::Held);
        assert_eq!(t.force_status[0], SampleStatus::Ok);
        assert_eq!(t.sync_unix_us, [Some(1_700_000_000_007_010), None]);
        assert_eq!(t.latency_us, [Some(170), None]);
        assert_eq!(t.phase, ["track", "stopped"]);
        std::fs::write(&path, "cycle,t_s\n1,2\n").unwrap();
        assert!(
            read_trace(&path)
                .unwrap_err()
                .to_string()
                .contains("header")
        );
    }

    #[test]
    fn rounding_makes_no_negative_zero_and_keeps_nan() {
        let precision = TracePrecision::default();
        let r = precision.apply(&CycleRecord {
            error_mm: -1e-12,
            u_volts: f64::NAN,
            ..record()
        });
        assert_eq!(r.error_mm.to_bits(), 0.0f64.to_bits());
        assert!(r.u_volts.is_nan());
        let mut out = Vec::new();
        write_row(&mut out, &r, "track", None, &precision).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains(",0.000000,NaN,"), "{text}");
    }

    #[test]
    fn a_finer_sensor_gets_more_decimals() {
        assert_eq!(decimals_of(1e-4), 4);
        assert_eq!(decimals_of(5e-5), 5);
        assert_eq!(decimals_of(0.001), 3);
        assert_eq!(decimals_of(1.0), 0);
        assert_eq!(decimals_of(1.0 / 3.0), 9);
    }

    #[test]
    fn the_column_table_names_every_column_once() {
        let table = column_table();
        for c in COLUMNS {
            assert_eq!(table.matches(&format!("| `{}` |", c.name)).count(), 1);
            assert!(!c.meaning.is_empty() && !c.unit.is_empty());
        }
        assert!(trace_md().contains(&table));
    }

    #[test]
    fn docs_trace_md_holds_the_column_table() {
        let doc =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/trace.md")).unwrap();
        assert!(
            doc.contains(&column_table()),
            "docs/trace.md's column table differs from record/trace_csv.rs COLUMNS; \
             paste this table:\n{}",
            column_table()
        );
    }
}
