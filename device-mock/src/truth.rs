//! Ground truth, one sample per SYNC: what the stage really did, for tests and reports.

/// The plant at one SYNC, taken when the nodes sampled it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TruthSample {
    /// The SYNC's counter (1..=240; 0 for a SYNC without one).
    pub sync_counter: u8,
    /// Stage time, s (lockstep: t_0 + n·period within a stream).
    pub t_s: f64,
    /// Wall seconds since the mock started.
    pub wall_s: f64,
    /// True slider position, stage coordinates, mm.
    pub x_mm: f64,
    /// What the encoder read (quantised, before sensor faults), mm.
    pub encoder_mm: f64,
    /// True contact force, N (before noise, spikes and faults).
    pub force_n: f64,
    /// The drive applied at that instant, V.
    pub applied_volts: f64,
    /// The membrane has torn.
    pub membrane_torn: bool,
}

impl TruthSample {
    /// The CSV header [`csv_row`](Self::csv_row) matches.
    pub const CSV_HEADER: &'static str =
        "sync_counter,t_s,wall_s,x_mm,encoder_mm,force_n,applied_volts,membrane_torn";

    /// One CSV row (floats round-trip exact), no line end.
    pub fn csv_row(&self) -> String {
        format!(
            "{},{:?},{:?},{:?},{:?},{:?},{:?},{}",
            self.sync_counter,
            self.t_s,
            self.wall_s,
            self.x_mm,
            self.encoder_mm,
            self.force_n,
            self.applied_volts,
            u8::from(self.membrane_torn)
        )
    }
}
