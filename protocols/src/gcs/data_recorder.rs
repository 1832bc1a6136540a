//! The data recorder on the wire: the arguments of `DRC`/`DRT`/`DRR?` and the GCS array that
//! `DRR?` answers.
//!
//! The GCS array (PI's SM146E layout, as C-863/E-861/C-867 boxes print it and PIPython's
//! `GCSMessages` reads it): header lines `# KEY = VALUE` (and free `# REM text` remarks), then
//! `# END_HEADER`, then one line per sample with the values separated by spaces (`SEPARATOR = 32`);
//! every line but the last ends in SPACE LF like any multi-line answer. PIPython finds the end of
//! the header by the text `# END_HEADER \n`, counts the columns of the first data line and reads
//! until the line that ends in a bare LF.

use super::axis::{Axis, MAX_AXES};
use arrayvec::ArrayVec;

/// One `table source option` item of `DRC`: what a data recorder table records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DataRecorderConfig {
    /// Record table id (1-based).
    pub table: u32,
    /// The record source: an axis (or, for other record options, a channel).
    pub source: Axis,
    /// The record option: what of the source is recorded (1 commanded position, 2 actual
    /// position, 73 motor output, … as `HDR?` lists them).
    pub option: u32,
}

/// One `table source value` item of `DRT`: what starts the recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecorderTrigger {
    /// Record table id (0 = all tables).
    pub table: u32,
    /// Trigger source id (0 = default, 1 = any command changing the target, 2 = the next
    /// command, …, as `HDR?` lists them).
    pub source: u32,
    /// Value whose meaning depends on the trigger source (a dummy 0 for most).
    pub value: i64,
}

/// `DRR? [start count [table…]]`: read recorded data.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecorderRead {
    /// First point to read (1-based); `None` reads everything.
    pub start: Option<u32>,
    /// Number of points; only sent with `start`.
    pub count: Option<u32>,
    /// Tables to read; empty = every table with a record option other than 0. Only sent with
    /// `count`.
    pub tables: ArrayVec<u32, MAX_AXES>,
}

/// A parsed `DRR?` answer.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GcsArray {
    /// `# REM text` lines, in order, before the `KEY = VALUE` lines.
    pub remarks: Vec<String>,
    /// Header entries in order, e.g. `("SAMPLE_TIME", "0.00005")`.
    pub header: Vec<(String, String)>,
    /// One row per sample, one value per recorded table.
    pub rows: Vec<Vec<f64>>,
}

impl GcsArray {
    /// The value of header key `key`, if present.
    pub fn header_value(&self, key: &str) -> Option<&str> {
        self.header
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// Column `index` (one recorded table) of every row; rows too short for it give NaN.
    pub fn column(&self, index: usize) -> Vec<f64> {
        self.rows
            .iter()
            .map(|row| row.get(index).copied().unwrap_or(f64::NAN))
            .collect()
    }
}

/// The header line that ends the header of a GCS array.
pub const END_HEADER: &str = "# END_HEADER";

/// The header key of a remark line (`# REM text`).
pub const REMARK: &str = "REM";

/// The `HDR?` answer: what the recorder can record and what can trigger it.
///
/// Layout (PI's sibling manuals; the sections are what PIPython's
/// `gcs2datarectools.get_hdr_options` reads): a `#RecordOptions` heading and `id=description`
/// lines, a `#TriggerOptions` heading and its lines, a `#Parameters to be set with SPA` heading
/// and `0xID=description` lines, an `#Additional information` heading and free lines (PIPython
/// takes the points per table from a line `N datapoints per table`), then `end of help`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecorderHelp {
    /// Record options (`DRC`'s third argument) and what each records.
    pub record_options: Vec<(u32, String)>,
    /// Trigger options (`DRT`'s second argument) and what each does.
    pub trigger_options: Vec<(u32, String)>,
    /// Parameters that concern the recorder.
    pub parameters: Vec<(u32, String)>,
    /// Free lines (number of tables, points per table, commands).
    pub additional: Vec<String>,
}

/// Heading of the record options in `HDR?`.
pub const HDR_RECORD_OPTIONS: &str = "#RecordOptions";
/// Heading of the trigger options in `HDR?`.
pub const HDR_TRIGGER_OPTIONS: &str = "#TriggerOptions";
/// Heading of the recorder's parameters in `HDR?`.
pub const HDR_PARAMETERS: &str = "#Parameters to be set with SPA";
/// Heading of the free lines in `HDR?`.
pub const HDR_ADDITIONAL: &str = "#Additional information";
