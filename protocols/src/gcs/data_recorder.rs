//! The data recorder's answer to `DRR?`: a GCS array (kept minimal; the bridge records on the
//! host and uses the box's recorder only for diagnosis).
//!
//! Layout: header lines `# KEY = VALUE`, then `# END_HEADER`, then one line per sample with the
//! values separated by spaces; every line but the last ends in SPACE LF like any multi-line
//! answer.

/// A parsed `DRR?` answer.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GcsArray {
    /// Header entries in order, e.g. `("SAMPLE_TIME", "0.000050")`.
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
}

/// The header line that ends the header of a GCS array.
pub const END_HEADER: &str = "# END_HEADER";
