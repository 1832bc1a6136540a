//! The messages of the run's channels ([`super::channels`]), as `serde::Serialize` structs, and
//! their encoding into a reused buffer: the recorder encodes each item once, and the same bytes
//! go to run.mcap and to the live view.
//!
//! `/cycle` is built from the [`CycleRecord`] (not from the CSV text), so it carries exactly the
//! values of the trace row of the same cycle: serde_json writes floats shortest round-trip
//! exact, as trace.csv does, and both read back to the same `f64`. JSON has no NaN or infinity:
//! serde_json writes them as `null` (trace.csv writes `NaN`).

use serde::Serialize;

use super::{CycleRecord, SampleStatus};
use crate::can::{CanDirection, CanLogEntry};
use crate::gcs::{Direction, write_escaped};

/// `/cycle`: one cycle, the trace row's values by the trace's column names, and the phase's
/// index for plotting.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CycleMessage<'a> {
    /// k.
    pub cycle: u64,
    /// t_k = k·Ts (s).
    pub t_s: f64,
    /// The SYNC's time, µs since the Unix epoch.
    pub sync_unix_us: Option<u64>,
    /// The SYNC counter of the cycle.
    pub sync_counter: u8,
    /// x_d(t_k) (mm).
    pub reference_mm: f64,
    /// y_k (mm).
    pub position_mm: f64,
    /// The force (N).
    pub force_n: f64,
    /// e_k (mm).
    pub error_mm: f64,
    /// The drive (V).
    pub u_volts: f64,
    /// The SMO value.
    pub smo: i32,
    /// The phase's name.
    pub phase: &'a str,
    /// The phase's index.
    pub phase_index: u16,
    /// The encoder sample: `ok`, `held`, `lost`.
    pub encoder_status: &'static str,
    /// The force sample.
    pub force_status: &'static str,
    /// µs since the motion's start.
    pub sync_sent_us: u64,
    /// µs since the motion's start.
    pub samples_in_us: Option<u64>,
    /// µs since the motion's start.
    pub drive_queued_us: Option<u64>,
    /// µs since the motion's start.
    pub drive_written_us: Option<u64>,
    /// SYNC → drive written (µs).
    pub latency_us: Option<u64>,
}

impl<'a> CycleMessage<'a> {
    /// The message of `r`, whose phase is called `phase` and whose SYNC was at `sync_unix_us`.
    pub fn new(r: &CycleRecord, phase: &'a str, sync_unix_us: Option<u64>) -> Self {
        CycleMessage {
            cycle: r.cycle,
            t_s: r.t_s,
            sync_unix_us,
            sync_counter: r.sync_counter,
            reference_mm: r.reference_mm,
            position_mm: r.position_mm,
            force_n: r.force_n,
            error_mm: r.error_mm,
            u_volts: r.u_volts,
            smo: r.smo,
            phase,
            phase_index: r.phase,
            encoder_status: SampleStatus::name(r.encoder),
            force_status: SampleStatus::name(r.force),
            sync_sent_us: r.sync_sent_us,
            samples_in_us: r.samples_in_us,
            drive_queued_us: r.drive_queued_us,
            drive_written_us: r.drive_written_us,
            latency_us: r.latency_us(),
        }
    }
}

/// `/can`: one frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct CanFrameMessage<'a> {
    /// 11 or 29 bits.
    pub id: u32,
    /// A 29-bit id.
    pub extended: bool,
    /// A remote frame.
    pub remote: bool,
    pub dlc: u8,
    /// The data bytes.
    pub data: &'a [u8],
    /// `rx` or `tx`.
    pub direction: &'static str,
    /// As in can.log.
    pub iface: &'a str,
}

impl<'a> CanFrameMessage<'a> {
    /// The message of `entry` on `iface`.
    pub fn new(entry: &'a CanLogEntry, iface: &'a str) -> Self {
        use embedded_can::Frame;
        let frame = &entry.frame;
        CanFrameMessage {
            id: frame.raw_id(),
            extended: frame.is_extended(),
            remote: frame.is_remote_frame(),
            dlc: frame.dlc() as u8,
            data: frame.data(),
            direction: match entry.direction {
                CanDirection::Rx => "rx",
                CanDirection::Tx => "tx",
            },
            iface,
        }
    }
}

/// `/gcs`: a chunk of the transcript.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct GcsChunkMessage<'a> {
    /// `to_box` or `from_box`.
    pub direction: &'static str,
    /// As serial.log writes the bytes.
    pub text: &'a str,
    pub bytes: &'a [u8],
}

impl<'a> GcsChunkMessage<'a> {
    /// The message of one whole command or answer (a serial.log line); `text` is a buffer for
    /// its escaped text.
    pub fn new(direction: Direction, bytes: &'a [u8], text: &'a mut String) -> Self {
        text.clear();
        write_escaped(text, bytes);
        GcsChunkMessage {
            direction: match direction {
                Direction::ToBox => "to_box",
                Direction::FromBox => "from_box",
            },
            text,
            bytes,
        }
    }
}

/// How much an event line matters (`foxglove.LogLevel`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum EventLevel {
    /// Phase changes, triggers, the end of a completed run.
    Info = 2,
    /// A trigger that aborts, a fault a surgery retracts from.
    Warning = 3,
    /// A fault that stops the motor, the abort line.
    Error = 4,
}

impl Serialize for EventLevel {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(*self as u8)
    }
}

/// A time as `foxglove.Log` has it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct LogTime {
    /// Seconds since the Unix epoch.
    pub sec: u64,
    /// Nanoseconds within the second.
    pub nsec: u32,
}

impl LogTime {
    /// `ns` nanoseconds since the Unix epoch.
    pub fn from_unix_ns(ns: u64) -> Self {
        LogTime {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `/events`: one line, Foxglove's `foxglove.Log`. `name` says what kind of event it is
/// (`phase`, `trigger`, `fault`, `abort`, `end`), so a Log panel can filter by it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct EventMessage<'a> {
    /// When.
    pub timestamp: LogTime,
    /// How much it matters.
    pub level: EventLevel,
    /// The line.
    pub message: &'a str,
    /// The kind of event.
    pub name: &'a str,
    /// Unused (the schema requires it): empty.
    pub file: &'static str,
    /// Unused (the schema requires it): 0.
    pub line: u32,
}

/// Encodes `message` into `buf` (cleared first).
pub fn encode(buf: &mut Vec<u8>, message: &impl Serialize) -> Result<(), serde_json::Error> {
    buf.clear();
    serde_json::to_writer(&mut *buf, message)
}

#[cfg(test)]
mod tests {
    use std::time::Instant;

    use super::super::channels::{Topic, check_conforms};
    use super::super::trace_csv::{TRACE_COLUMNS, TracePrecision, write_row};
    use super::*;
    use crate::gcs::SerialLogEntry;
    use pum_protocols::can::CanFrame;

    fn record() -> CycleRecord {
        CycleRecord {
            cycle: 7,
            t_s: 0.007,
            sync_counter: 8,
            reference_mm: 9.000_123_456_789_1,
            position_mm: 9.0001,
            force_n: 1e-21,
            error_mm: -2.345_678_9e-5,
            u_volts: 0.1 + 0.2,
            smo: -120,
            phase: 2,
            encoder: SampleStatus::Held,
            force: SampleStatus::Ok,
            sync_sent_us: 7_010,
            samples_in_us: Some(7_100),
            drive_queued_us: None,
            drive_written_us: Some(7_180),
        }
    }

    #[test]
    fn a_cycle_message_carries_the_trace_row_value_for_value() {
        let precision = TracePrecision::default();
        let r = precision.apply(&record());
        let mut buf = Vec::new();
        let unix = Some(1_797_465_301_007_010);
        encode(&mut buf, &CycleMessage::new(&r, "end", unix)).unwrap();
        let json: serde_json::Value = serde_json::from_slice(&buf).unwrap();
        check_conforms(Topic::Cycle, &json).unwrap();
        let mut row = Vec::new();
        write_row(&mut row, &r, "end", unix, &precision).unwrap();
        let row = String::from_utf8(row).unwrap();
        let fields: Vec<&str> = row.trim_end().split(',').collect();
        for (column, field) in TRACE_COLUMNS.iter().zip(fields) {
            let value = &json[*column];
            match value {
                serde_json::Value::Null => assert_eq!(field, "", "{column}"),
                serde_json::Value::String(s) => assert_eq!(s, field, "{column}"),
                serde_json::Value::Number(n) if n.is_f64() => assert_eq!(
                    n.as_f64().unwrap().to_bits(),
                    field.parse::<f64>().unwrap().to_bits(),
                    "{column}"
                ),
                serde_json::Value::Number(n) => assert_eq!(n.to_string(), field, "{column}"),
                other => panic!("{column}: {other}"),
            }
        }
        assert_eq!(json["phase_index"], 2);
        assert_eq!(json["latency_us"], 170);
        // NaN has no JSON form: null, and the schema allows it.
        let nan = CycleRecord {
            force_n: f64::NAN,
            ..r
        };
        encode(&mut buf, &CycleMessage::new(&nan, "end", None)).unwrap();
        let json: serde_json::Value = serde_json::from_slice(&buf).unwrap();
        assert!(json["force_n"].is_null());
        check_conforms(Topic::Cycle, &json).unwrap();
    }

    #[test]
    fn frames_chunks_and_events_conform_to_their_schemas() {
        let entry = CanLogEntry {
            at: Instant::now(),
            frame: CanFrame::standard(0x181, &[0xc8, 0, 0, 0, 0, 0x0a]).unwrap(),
            direction: CanDirection::Rx,
        };
        let mut buf = Vec::new();
        encode(&mut buf, &CanFrameMessage::new(&entry, "slcan0")).unwrap();
        let json: serde_json::Value = serde_json::from_slice(&buf).unwrap();
        check_conforms(Topic::Can, &json).unwrap();
        assert_eq!(json["id"], 0x181);
        assert_eq!(json["data"], serde_json::json!([200, 0, 0, 0, 0, 10]));
        assert_eq!(json["dlc"], 6);

        let chunk = SerialLogEntry::new(Instant::now(), Direction::FromBox, b"0\n<\xb1");
        let mut text = String::new();
        encode(
            &mut buf,
            &GcsChunkMessage::new(chunk.direction, chunk.bytes(), &mut text),
        )
        .unwrap();
        let json: serde_json::Value = serde_json::from_slice(&buf).unwrap();
        check_conforms(Topic::Gcs, &json).unwrap();
        assert_eq!(json["text"], "0<0x0A><0x3C><0xB1>");
        assert_eq!(json["direction"], "from_box");

        let event = EventMessage {
            timestamp: LogTime::from_unix_ns(1_700_000_000_123_456_789),
            level: EventLevel::Warning,
            message: "step `approach` trigger 1 fired",
            name: "trigger",
            file: "",
            line: 0,
        };
        encode(&mut buf, &event).unwrap();
        let json: serde_json::Value = serde_json::from_slice(&buf).unwrap();
        check_conforms(Topic::Events, &json).unwrap();
        assert_eq!(
            json["timestamp"],
            serde_json::json!({"sec": 1_700_000_000u64, "nsec": 123_456_789})
        );
        assert_eq!(json["level"], 3);
        let wrong = serde_json::json!({"timestamp": {"sec": 0, "nsec": 0}, "level": 9,
            "message": "", "name": "", "file": "", "line": 0});
        assert!(check_conforms(Topic::Events, &wrong).is_err());
    }
}
