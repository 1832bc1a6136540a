//! One cycle as the recorder gets it: a fixed-size `Copy` value, so handing it over never
//! allocates (the cycle thread `try_send`s it; a full channel is counted, never waited on).

/// What became of one node's sample in a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SampleStatus {
    /// It came in time.
    #[default]
    Ok,
    /// It did not come: the cycle ran on the held value, the last reading moved on by its
    /// slope (`runtime::sample_guard`).
    Held,
    /// It did not come again: the run stops on this cycle.
    Lost,
}

impl SampleStatus {
    /// `ok`, `held` or `lost` (the trace column).
    pub fn name(self) -> &'static str {
        match self {
            SampleStatus::Ok => "ok",
            SampleStatus::Held => "held",
            SampleStatus::Lost => "lost",
        }
    }

    /// Parses [`name`](Self::name).
    pub fn from_name(text: &str) -> Option<SampleStatus> {
        match text {
            "ok" => Some(SampleStatus::Ok),
            "held" => Some(SampleStatus::Held),
            "lost" => Some(SampleStatus::Lost),
            _ => None,
        }
    }
}

/// One control cycle. Timing stamps are µs since the run's start (deadline 0); `None` when the
/// event did not happen (no sample, no write seen yet).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CycleRecord {
    /// k.
    pub cycle: u64,
    /// t_k = k·Ts (s).
    pub t_s: f64,
    /// The SYNC counter of the cycle (1…240).
    pub sync_counter: u8,
    /// x_d(t_k), absolute (mm).
    pub reference_mm: f64,
    /// y_k as the law got it (held if the sample was missing), absolute (mm).
    pub position_mm: f64,
    /// The force as the cycle got it (N).
    pub force_n: f64,
    /// e_k = y_k − x_d(t_k) (mm).
    pub error_mm: f64,
    /// The drive the box applies for this cycle (the SMO value in volts; 0 when stopping) (V).
    pub u_volts: f64,
    /// The SMO value handed to the writer.
    pub smo: i32,
    /// Index into the recorder's phase names.
    pub phase: u16,
    /// The encoder sample.
    pub encoder: SampleStatus,
    /// The force sample.
    pub force: SampleStatus,
    /// SYNC handed to the transport.
    pub sync_sent_us: u64,
    /// Both samples in (or the sample deadline passed).
    pub samples_in_us: Option<u64>,
    /// The drive value handed to the writer.
    pub drive_queued_us: Option<u64>,
    /// The writer reported the `SMO` line written.
    pub drive_written_us: Option<u64>,
}

impl CycleRecord {
    /// SYNC → drive written (µs), where the write was seen (trace.csv's `latency_us`).
    pub fn latency_us(&self) -> Option<u64> {
        self.drive_written_us
            .map(|w| w.saturating_sub(self.sync_sent_us))
    }
}
