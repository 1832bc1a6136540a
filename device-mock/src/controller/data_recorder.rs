//! The box's data recorder: `DRC`, `DRT`, `RTR` configure it, a trigger starts it, every
//! `RTR`-th servo cycle (50 µs) it stores what the box knows into its tables, `DRL?` counts and
//! `DRR?` reads the points back as a GCS array.
//!
//! What is known about a C-867 and what is the general behaviour of PI's GCS 2.0 motor
//! controllers (docs/virtual-c867.md has the sources):
//! - servo cycle 50 µs and 8192 points per table: PIPython's `gcs2datarectools` tables
//!   `SERVOTIMES`/`MAXNUMVALUES` for the C-867.160 (both marked "verified" there);
//! - 4 tables recording, after power-on or `RBT`, the commanded position, the actual position,
//!   the position error and the motor output, and a record table rate of 10: the C-863.12
//!   manual (MS249E), a sibling of the same controller generation; the C-867's own numbers were
//!   not found;
//! - trigger options 0 (default: only `STE`), 1 (any command that changes the target), 2 (the
//!   next command, then back to 0), 6 (as 1, then back to 0), 7 (`SMO`, then back to 0); `STE`
//!   always triggers: the E-871 and C-863.12 manuals. One trigger serves every table (MS249E: the
//!   trigger option applies to all tables whose record option is not 0);
//! - `DRC` resets the table's point count; `DRL?` is the count since the last trigger; `DRR?`
//!   may read while recording runs, and points beyond the count read the table's old content
//!   (zeros after power-on), as PIPython's `qDRL` documentation describes it.
//!
//! A trigger restarts the recording of every configured table at point 1; it stops when the
//! tables are full. Nothing here allocates after [`DataRecorder::new`]: the tables are fixed
//! arrays, and recording is one store per table per sample.

use pum_protocols::gcs::{Axis, DataRecorderConfig, GcsArray, RecorderHelp, error_code};

use super::servo::SERVO_PERIOD_S;

/// Number of tables (`TNR?`).
pub(crate) const TABLES: usize = 4;
/// Points per table.
pub(crate) const POINTS: usize = 8192;
/// Record table rate after power-on, servo cycles.
pub(crate) const DEFAULT_RATE: u32 = 10;

/// What a table records (`DRC`'s record option), with PI's option numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RecordOption {
    /// 0: nothing, the table is off.
    Nothing,
    /// 1: commanded position of the axis (the trajectory's reference), mm.
    CommandedPosition,
    /// 2: actual position of the axis (the box's encoder counter), mm.
    ActualPosition,
    /// 3: position error (commanded − actual), mm.
    PositionError,
    /// 70: commanded velocity, mm/s.
    CommandedVelocity,
    /// 71: commanded acceleration, mm/s².
    CommandedAcceleration,
    /// 73: motor output, the dimensionless control value in SMO counts (±32766 ≈ ±10 V).
    MotorOutput,
    /// 74: Kp of the axis (parameter 0x1).
    Kp,
    /// 75: Ki of the axis (parameter 0x2).
    Ki,
    /// 76: Kd of the axis (parameter 0x3).
    Kd,
    /// 80: signal status register of the axis (the `#4` word).
    SignalStatus,
}

impl RecordOption {
    /// Every option, in `HDR?` order.
    pub(crate) const ALL: [RecordOption; 11] = [
        RecordOption::Nothing,
        RecordOption::CommandedPosition,
        RecordOption::ActualPosition,
        RecordOption::PositionError,
        RecordOption::CommandedVelocity,
        RecordOption::CommandedAcceleration,
        RecordOption::MotorOutput,
        RecordOption::Kp,
        RecordOption::Ki,
        RecordOption::Kd,
        RecordOption::SignalStatus,
    ];

    /// PI's number for it.
    pub(crate) const fn id(self) -> u32 {
        match self {
            RecordOption::Nothing => 0,
            RecordOption::CommandedPosition => 1,
            RecordOption::ActualPosition => 2,
            RecordOption::PositionError => 3,
            RecordOption::CommandedVelocity => 70,
            RecordOption::CommandedAcceleration => 71,
            RecordOption::MotorOutput => 73,
            RecordOption::Kp => 74,
            RecordOption::Ki => 75,
            RecordOption::Kd => 76,
            RecordOption::SignalStatus => 80,
        }
    }

    /// The option with PI's number `id`, or error 58.
    pub(crate) fn from_id(id: u32) -> Result<RecordOption, i32> {
        Self::ALL
            .into_iter()
            .find(|o| o.id() == id)
            .ok_or(error_code::INVALID_RECORDER_SRC_OPT)
    }

    /// How `HDR?` and the GCS array's `NAMEn` describe it.
    pub(crate) const fn description(self) -> &'static str {
        match self {
            RecordOption::Nothing => "Nothing is recorded",
            RecordOption::CommandedPosition => "Commanded position of axis",
            RecordOption::ActualPosition => "Actual position of axis",
            RecordOption::PositionError => "Position error of axis",
            RecordOption::CommandedVelocity => "Commanded velocity of axis",
            RecordOption::CommandedAcceleration => "Commanded acceleration of axis",
            RecordOption::MotorOutput => "Motor output of axis (dimensionless control value)",
            RecordOption::Kp => "Kp of axis",
            RecordOption::Ki => "Ki of axis",
            RecordOption::Kd => "Kd of axis",
            RecordOption::SignalStatus => "Signal status register of axis",
        }
    }
}

/// What starts a recording (`DRT`'s trigger source), with PI's numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum TriggerSource {
    /// 0: the default: only `STE` triggers.
    Default,
    /// 1: any command that changes the target (`MOV`, `MVR`, `GOH`, `STE`); stays armed.
    TargetChange,
    /// 2: the next command of any kind; back to 0 after it.
    NextCommand,
    /// 6: as 1, once; back to 0 after it.
    TargetChangeOnce,
    /// 7: the next `SMO`; back to 0 after it.
    OpenLoopOutput,
}

impl TriggerSource {
    /// Every source, in `HDR?` order.
    pub(crate) const ALL: [TriggerSource; 5] = [
        TriggerSource::Default,
        TriggerSource::TargetChange,
        TriggerSource::NextCommand,
        TriggerSource::TargetChangeOnce,
        TriggerSource::OpenLoopOutput,
    ];

    pub(crate) const fn id(self) -> u32 {
        match self {
            TriggerSource::Default => 0,
            TriggerSource::TargetChange => 1,
            TriggerSource::NextCommand => 2,
            TriggerSource::TargetChangeOnce => 6,
            TriggerSource::OpenLoopOutput => 7,
        }
    }

    /// The source with PI's number `id`, or error 17 (no such trigger option).
    pub(crate) fn from_id(id: u32) -> Result<TriggerSource, i32> {
        Self::ALL
            .into_iter()
            .find(|s| s.id() == id)
            .ok_or(error_code::PARAM_OUT_OF_RANGE)
    }

    pub(crate) const fn description(self) -> &'static str {
        match self {
            TriggerSource::Default => "Default setting: recording is triggered with STE",
            TriggerSource::TargetChange => {
                "Any command changing the target position (MOV, MVR, GOH, STE)"
            }
            TriggerSource::NextCommand => "Next command, resets the trigger afterwards",
            TriggerSource::TargetChangeOnce => {
                "Any command changing the target position, resets the trigger afterwards"
            }
            TriggerSource::OpenLoopOutput => "SMO command, resets the trigger afterwards",
        }
    }
}

/// What a command is for the trigger.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CommandKind {
    /// `STE`: always triggers.
    StepResponse,
    /// An accepted `MOV`, `MVR`, `GOH`: the target changed.
    TargetChange,
    /// An accepted `SMO`.
    OpenLoopOutput,
    /// Anything else (successful or not).
    Other,
}

/// What the box knows at one servo cycle, in box coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct CycleValues {
    /// The trajectory's reference (with the servo off: the target `MOV?` reports), mm.
    pub commanded_mm: f64,
    /// The box's position counter, mm.
    pub actual_mm: f64,
    /// The reference's velocity, mm/s.
    pub commanded_velocity_mm_s: f64,
    /// The reference's acceleration, mm/s².
    pub commanded_acceleration_mm_s2: f64,
    /// The output stage's drive in SMO counts.
    pub motor_output: f64,
    /// Parameters 0x1, 0x2, 0x3.
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    /// The `#4` word.
    pub status: u32,
}

impl CycleValues {
    fn value(&self, option: RecordOption) -> f64 {
        match option {
            RecordOption::Nothing => 0.0,
            RecordOption::CommandedPosition => self.commanded_mm,
            RecordOption::ActualPosition => self.actual_mm,
            RecordOption::PositionError => self.commanded_mm - self.actual_mm,
            RecordOption::CommandedVelocity => self.commanded_velocity_mm_s,
            RecordOption::CommandedAcceleration => self.commanded_acceleration_mm_s2,
            RecordOption::MotorOutput => self.motor_output,
            RecordOption::Kp => self.kp,
            RecordOption::Ki => self.ki,
            RecordOption::Kd => self.kd,
            RecordOption::SignalStatus => f64::from(self.status),
        }
    }
}

/// One table.
#[derive(Clone, Debug)]
struct Table {
    source: Axis,
    option: RecordOption,
    /// Points recorded since the last trigger (`DRL?`).
    recorded: usize,
    data: Box<[f64; POINTS]>,
}

/// The recorder.
#[derive(Clone, Debug)]
pub(crate) struct DataRecorder {
    tables: [Table; TABLES],
    trigger: TriggerSource,
    /// Record table rate, servo cycles per point.
    rate: u32,
    /// Recording: servo cycles until the next point (0: this cycle).
    countdown: Option<u32>,
}

impl DataRecorder {
    /// The recorder after power-on, recording nothing yet, on the axis `axis`.
    pub(crate) fn new(axis: Axis) -> Self {
        let table = |option| Table {
            source: axis,
            option,
            recorded: 0,
            data: Box::new([0.0; POINTS]),
        };
        DataRecorder {
            tables: [
                table(RecordOption::CommandedPosition),
                table(RecordOption::ActualPosition),
                table(RecordOption::PositionError),
                table(RecordOption::MotorOutput),
            ],
            trigger: TriggerSource::Default,
            rate: DEFAULT_RATE,
            countdown: None,
        }
    }

    fn index(table: u32) -> Result<usize, i32> {
        match table {
            1..=4 => Ok(table as usize - 1),
            _ => Err(error_code::INVALID_RECORDER_CHAN),
        }
    }

    /// Checks a `DRC` item for the box whose axis is `axis`: the table, the option, the source.
    pub(crate) fn check_config(
        c: &DataRecorderConfig,
        axis: Axis,
    ) -> Result<(usize, RecordOption), i32> {
        let i = Self::index(c.table)?;
        let option = RecordOption::from_id(c.option)?;
        if c.source != axis {
            return Err(error_code::INVALID_RECORDER_SRC_CHAN);
        }
        Ok((i, option))
    }

    /// `DRC`: configures a table (checked with [`check_config`](Self::check_config)); its point
    /// count goes to 0.
    pub(crate) fn configure(&mut self, index: usize, source: Axis, option: RecordOption) {
        let t = &mut self.tables[index];
        t.source = source;
        t.option = option;
        t.recorded = 0;
    }

    /// `SAI`: tables recording axis `old` now name it `new`.
    pub(crate) fn rename_source(&mut self, old: Axis, new: Axis) {
        for t in &mut self.tables {
            if t.source == old {
                t.source = new;
            }
        }
    }

    /// `DRC?` of table `table` (1-based): source and option.
    pub(crate) fn config(&self, table: u32) -> Result<(Axis, u32), i32> {
        let t = &self.tables[Self::index(table)?];
        Ok((t.source, t.option.id()))
    }

    /// Checks a `DRT` item: table 0 (all) or a table that exists, and a trigger option.
    pub(crate) fn check_trigger(table: u32, source: u32) -> Result<TriggerSource, i32> {
        if table != 0 {
            Self::index(table)?;
        }
        TriggerSource::from_id(source)
    }

    /// `DRT`: the trigger of every table.
    pub(crate) fn set_trigger(&mut self, source: TriggerSource) {
        self.trigger = source;
    }

    /// `DRT?` of table `table`: the trigger option (the value is always the dummy 0).
    pub(crate) fn trigger(&self, table: u32) -> Result<u32, i32> {
        Self::index(table)?;
        Ok(self.trigger.id())
    }

    /// `RTR`: at least 1.
    pub(crate) fn set_rate(&mut self, rate: u32) -> Result<(), i32> {
        if rate == 0 {
            return Err(error_code::PARAM_OUT_OF_RANGE);
        }
        self.rate = rate;
        Ok(())
    }

    /// `RTR?`.
    pub(crate) fn rate(&self) -> u32 {
        self.rate
    }

    /// Seconds between two points.
    pub(crate) fn sample_time_s(&self) -> f64 {
        f64::from(self.rate) * SERVO_PERIOD_S
    }

    /// `DRL?` of table `table`.
    pub(crate) fn recorded(&self, table: u32) -> Result<usize, i32> {
        Ok(self.tables[Self::index(table)?].recorded)
    }

    /// True while points are being taken.
    pub(crate) fn is_recording(&self) -> bool {
        self.countdown.is_some()
    }

    /// A command was executed: does it trigger? Returns true if a recording starts.
    pub(crate) fn command(&mut self, kind: CommandKind) -> bool {
        let fires = match (self.trigger, kind) {
            (_, CommandKind::StepResponse) => true,
            (TriggerSource::Default, _) => false,
            (TriggerSource::NextCommand, _) => true,
            (
                TriggerSource::TargetChange | TriggerSource::TargetChangeOnce,
                CommandKind::TargetChange,
            ) => true,
            (TriggerSource::OpenLoopOutput, CommandKind::OpenLoopOutput) => true,
            _ => false,
        };
        if !fires {
            return false;
        }
        if matches!(
            self.trigger,
            TriggerSource::NextCommand
                | TriggerSource::TargetChangeOnce
                | TriggerSource::OpenLoopOutput
        ) {
            self.trigger = TriggerSource::Default;
        }
        for t in &mut self.tables {
            t.recorded = 0;
        }
        self.countdown = Some(0);
        true
    }

    /// One servo cycle with the box's `values`: takes a point if one is due.
    /// Returns the point's index (0-based) when one was taken.
    pub(crate) fn cycle(&mut self, values: &CycleValues) -> Option<usize> {
        let countdown = self.countdown.as_mut()?;
        if *countdown > 0 {
            *countdown -= 1;
            return None;
        }
        *countdown = self.rate - 1;
        let mut index = None;
        let mut full = true;
        for t in &mut self.tables {
            if t.option == RecordOption::Nothing || t.recorded >= POINTS {
                continue;
            }
            t.data[t.recorded] = values.value(t.option);
            index = Some(t.recorded);
            t.recorded += 1;
            full &= t.recorded >= POINTS;
        }
        if index.is_none() || full {
            self.countdown = None;
        }
        index
    }

    /// `DRR? [start count [tables]]` as a GCS array, `model` in its remark. Without tables:
    /// every table with an option other than 0; without a start: from point 1, as many points
    /// as the last recording has so far.
    pub(crate) fn read(
        &self,
        start: Option<u32>,
        count: Option<u32>,
        tables: &[u32],
        model: &str,
    ) -> Result<GcsArray, i32> {
        let chosen: Vec<usize> = if tables.is_empty() {
            (0..TABLES)
                .filter(|&i| self.tables[i].option != RecordOption::Nothing)
                .collect()
        } else {
            let mut v = Vec::with_capacity(tables.len());
            for &t in tables {
                let i = Self::index(t)?;
                if self.tables[i].option == RecordOption::Nothing {
                    return Err(error_code::RECORDER_TABLE_NOT_CONFIGURED);
                }
                v.push(i);
            }
            v
        };
        let first = start.unwrap_or(1) as usize;
        let n = match count {
            Some(n) => n as usize,
            None => chosen
                .iter()
                .map(|&i| self.tables[i].recorded)
                .max()
                .unwrap_or(0),
        };
        if first == 0 || first > POINTS || first - 1 + n > POINTS {
            return Err(error_code::PARAM_OUT_OF_RANGE);
        }
        let mut header = vec![
            ("VERSION".to_owned(), "1".to_owned()),
            ("TYPE".to_owned(), "1".to_owned()),
            ("SEPARATOR".to_owned(), "32".to_owned()),
            ("DIM".to_owned(), chosen.len().to_string()),
            (
                "SAMPLE_TIME".to_owned(),
                format!("{:.6}", self.sample_time_s()),
            ),
            ("NDATA".to_owned(), n.to_string()),
        ];
        for (k, &i) in chosen.iter().enumerate() {
            let t = &self.tables[i];
            header.push((
                format!("NAME{k}"),
                format!("{} {}", t.option.description(), t.source),
            ));
        }
        let rows = (first - 1..first - 1 + n)
            .map(|p| chosen.iter().map(|&i| self.tables[i].data[p]).collect())
            .collect();
        Ok(GcsArray {
            remarks: vec![model.to_owned()],
            header,
            rows,
        })
    }

    /// The `HDR?` answer.
    pub(crate) fn help() -> RecorderHelp {
        RecorderHelp {
            record_options: RecordOption::ALL
                .iter()
                .map(|o| (o.id(), o.description().to_owned()))
                .collect(),
            trigger_options: TriggerSource::ALL
                .iter()
                .map(|s| (s.id(), s.description().to_owned()))
                .collect(),
            parameters: Vec::new(),
            additional: vec![
                format!("{TABLES} datarecorder"),
                format!("{POINTS} datapoints per table"),
                format!(
                    "record table rate: RTR, servo cycle time {} us",
                    SERVO_PERIOD_S * 1e6
                ),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn values(x: f64) -> CycleValues {
        CycleValues {
            commanded_mm: x + 1.0,
            actual_mm: x,
            motor_output: -x,
            ..CycleValues::default()
        }
    }

    #[test]
    fn a_trigger_records_every_rate_th_cycle_until_the_tables_are_full() {
        let mut r = DataRecorder::new(Axis::ONE);
        r.set_rate(3).unwrap();
        assert!(!r.command(CommandKind::TargetChange), "default: only STE");
        r.set_trigger(TriggerSource::TargetChange);
        assert!(r.command(CommandKind::TargetChange));
        let taken: Vec<usize> = (0..10)
            .filter_map(|k| r.cycle(&values(k as f64)).map(|_| k))
            .collect();
        assert_eq!(taken, [0, 3, 6, 9]);
        assert_eq!(r.recorded(1).unwrap(), 4);
        let a = r.read(Some(1), Some(4), &[2, 1, 4], "C-867.160").unwrap();
        assert_eq!(a.rows[1], vec![3.0, 4.0, -3.0]);
        assert_eq!(a.header_value("DIM"), Some("3"));
        assert_eq!(a.header_value("SAMPLE_TIME"), Some("0.000150"));
        assert_eq!(a.remarks, ["C-867.160"]);
        // Trigger 1 stays armed: a second MOV restarts at point 1.
        assert!(r.command(CommandKind::TargetChange));
        assert_eq!(r.recorded(1).unwrap(), 0);
        r.set_rate(1).unwrap();
        for k in 0..POINTS + 5 {
            r.cycle(&values(k as f64));
        }
        assert_eq!(r.recorded(3).unwrap(), POINTS);
        assert!(!r.is_recording(), "stops when full");
    }

    #[test]
    fn reset_triggers_fire_once_and_ste_always() {
        let mut r = DataRecorder::new(Axis::ONE);
        r.set_trigger(TriggerSource::NextCommand);
        assert!(r.command(CommandKind::Other));
        assert_eq!(r.trigger(1).unwrap(), 0);
        assert!(!r.command(CommandKind::Other));
        r.set_trigger(TriggerSource::OpenLoopOutput);
        assert!(!r.command(CommandKind::TargetChange));
        assert!(r.command(CommandKind::OpenLoopOutput));
        assert!(!r.command(CommandKind::OpenLoopOutput));
        assert!(r.command(CommandKind::StepResponse));
    }

    #[test]
    fn wrong_use_has_pi_codes() {
        let mut r = DataRecorder::new(Axis::ONE);
        let c = |table, source, option| DataRecorderConfig {
            table,
            source,
            option,
        };
        let two = Axis::digit(2).unwrap();
        assert_eq!(
            DataRecorder::check_config(&c(5, Axis::ONE, 1), Axis::ONE),
            Err(error_code::INVALID_RECORDER_CHAN)
        );
        assert_eq!(
            DataRecorder::check_config(&c(1, Axis::ONE, 99), Axis::ONE),
            Err(error_code::INVALID_RECORDER_SRC_OPT)
        );
        assert_eq!(
            DataRecorder::check_config(&c(1, two, 2), Axis::ONE),
            Err(error_code::INVALID_RECORDER_SRC_CHAN)
        );
        assert_eq!(
            DataRecorder::check_trigger(0, 3),
            Err(error_code::PARAM_OUT_OF_RANGE)
        );
        assert_eq!(r.set_rate(0), Err(error_code::PARAM_OUT_OF_RANGE));
        r.configure(2, Axis::ONE, RecordOption::Nothing);
        assert_eq!(
            r.read(Some(1), Some(1), &[4], "x").unwrap().rows.len(),
            1,
            "old content of a configured table"
        );
        assert_eq!(
            r.read(Some(1), Some(1), &[4, 3], "x"),
            Err(error_code::RECORDER_TABLE_NOT_CONFIGURED)
        );
        assert_eq!(
            r.read(Some(POINTS as u32), Some(2), &[1], "x"),
            Err(error_code::PARAM_OUT_OF_RANGE)
        );
        assert_eq!(
            r.read(None, None, &[], "x").unwrap().header_value("DIM"),
            Some("3")
        );
    }
}
