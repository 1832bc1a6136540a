//! Faults on demand: what `--fault KIND[:key=value,...]` describes, and its parser.
//!
//! # Times
//! - `at=S`: stage seconds after the first SYNC of the run. In lockstep that is cycles × period,
//!   so a fault fires at the same cycle in every run (deterministic). Before the first SYNC an
//!   `at=` fault never fires.
//! - `after=S`: wall seconds after the mock started: for setup-phase faults in driver tests that
//!   send no SYNC.
//!
//! Every fault but `membrane-tear` needs exactly one of them. A duration `for=S` is counted on
//! the same clock as its start; without one a fault lasts until the mock stops. `count=N` (only
//! `drop-frames`) drops the next N frames of each selected node instead.
//!
//! # Kinds and keys
//! | kind | keys | effect |
//! |---|---|---|
//! | `drop-frames` | `node`, time, `for` or `count` | the node's frames (TPDO, heartbeat, EMCY) are not sent |
//! | `delay-frames` | `node`, `by=MS`, time, `for` | the node's frames leave `by` ms (wall) late |
//! | `stuck-sensor` | `node`, time, `for` | the reading freezes at its value when the fault starts |
//! | `sensor-fault` | `node`, time, `for` | TPDO status bit 0 set; EMCY 0x7300 at the start, EMCY 0 at the end |
//! | `force-spike` | `newtons=N`, time, `for` | N added to the force reading (one SYNC without `for`) |
//! | `serial-garbage` | time, `bytes=N` (16) | N seeded random bytes go out in front of the next answer |
//! | `serial-cut` | time | the next answer stops halfway, without its LF |
//! | `box-silent` | time, `for` | the box neither executes nor answers anything |
//! | `pty-close` | time | the GCS pty closes (the host sees EIO/hang-up) and its symlink goes |
//! | `can-close` | time | the CAN side vanishes: the slcan pty closes (or the CAN socket) |
//! | `membrane-tear` | `force=N` | the membrane tears at N, overriding the scenario's tear force |
//!
//! `node` is `encoder`, `force` or `both` (default `both`).

use std::fmt;
use std::str::FromStr;

/// Which sensor node a fault hits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum NodeSelect {
    /// Node 1, the encoder.
    Encoder,
    /// Node 2, the force sensor.
    Force,
    /// Both nodes.
    #[default]
    Both,
}

impl NodeSelect {
    /// True if the fault hits the encoder node.
    pub fn encoder(self) -> bool {
        matches!(self, NodeSelect::Encoder | NodeSelect::Both)
    }

    /// True if the fault hits the force node.
    pub fn force(self) -> bool {
        matches!(self, NodeSelect::Force | NodeSelect::Both)
    }

    fn name(self) -> &'static str {
        match self {
            NodeSelect::Encoder => "encoder",
            NodeSelect::Force => "force",
            NodeSelect::Both => "both",
        }
    }
}

/// When a fault starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultTime {
    /// `at=S`: stage seconds after the first SYNC.
    AtStage {
        /// Seconds.
        s: f64,
    },
    /// `after=S`: wall seconds after the mock started.
    AfterWall {
        /// Seconds.
        s: f64,
    },
}

/// How long `drop-frames` lasts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DropSpan {
    /// Until the mock stops.
    Forever,
    /// `for=S`, on the clock of the start time.
    For {
        /// Seconds.
        s: f64,
    },
    /// `count=N`: the next N frames of each selected node.
    Count {
        /// Frames per node.
        n: u64,
    },
}

/// One fault, as `--fault` describes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// `drop-frames`: the node's frames are not sent.
    DropFrames {
        /// Which node.
        node: NodeSelect,
        /// Start.
        time: FaultTime,
        /// Duration or count.
        span: DropSpan,
    },
    /// `delay-frames`: the node's frames leave late.
    DelayFrames {
        /// Which node.
        node: NodeSelect,
        /// Extra delay, ms (wall).
        by_ms: f64,
        /// Start.
        time: FaultTime,
        /// Duration, s (None: to the end).
        duration_s: Option<f64>,
    },
    /// `stuck-sensor`: the reading freezes.
    StuckSensor {
        /// Which node.
        node: NodeSelect,
        /// Start.
        time: FaultTime,
        /// Duration, s (None: to the end).
        duration_s: Option<f64>,
    },
    /// `sensor-fault`: status bit 0 and an EMCY.
    SensorFault {
        /// Which node.
        node: NodeSelect,
        /// Start.
        time: FaultTime,
        /// Duration, s (None: to the end).
        duration_s: Option<f64>,
    },
    /// `force-spike`: a force added to the reading.
    ForceSpike {
        /// Added force, N.
        newtons: f64,
        /// Start.
        time: FaultTime,
        /// Duration, s (None: one SYNC).
        duration_s: Option<f64>,
    },
    /// `serial-garbage`: random bytes in front of the next answer.
    SerialGarbage {
        /// Start.
        time: FaultTime,
        /// How many bytes.
        bytes: usize,
    },
    /// `serial-cut`: the next answer is cut mid-line.
    SerialCut {
        /// Start.
        time: FaultTime,
    },
    /// `box-silent`: the box ignores everything.
    BoxSilent {
        /// Start.
        time: FaultTime,
        /// Duration, s (None: to the end).
        duration_s: Option<f64>,
    },
    /// `pty-close`: the GCS pty closes.
    PtyClose {
        /// Start.
        time: FaultTime,
    },
    /// `can-close`: the CAN side vanishes.
    CanClose {
        /// Start.
        time: FaultTime,
    },
    /// `membrane-tear`: the membrane tears at this force.
    MembraneTear {
        /// Tear force, N.
        force_n: f64,
    },
}

/// One line per kind for `--help`: the kind, its keys, what it does.
pub const FAULT_HELP: &[(&str, &str, &str)] = &[
    (
        "drop-frames",
        "node=encoder|force|both, at=S|after=S, [for=S|count=N]",
        "the node's CAN frames (TPDO, heartbeat, EMCY) are not sent",
    ),
    (
        "delay-frames",
        "node, by=MS, at=S|after=S, [for=S]",
        "the node's CAN frames leave MS milliseconds (wall) late",
    ),
    (
        "stuck-sensor",
        "node, at=S|after=S, [for=S]",
        "the reading freezes at its value when the fault starts",
    ),
    (
        "sensor-fault",
        "node, at=S|after=S, [for=S]",
        "TPDO status bit 0 set, EMCY 0x7300 at the start and EMCY 0 at the end",
    ),
    (
        "force-spike",
        "newtons=N, at=S|after=S, [for=S]",
        "N newtons added to the force reading (one SYNC without for=)",
    ),
    (
        "serial-garbage",
        "at=S|after=S, [bytes=N (16)]",
        "N seeded random bytes go out in front of the next answer",
    ),
    (
        "serial-cut",
        "at=S|after=S",
        "the next answer stops halfway, without its LF",
    ),
    (
        "box-silent",
        "at=S|after=S, [for=S]",
        "the box neither executes nor answers any command",
    ),
    (
        "pty-close",
        "at=S|after=S",
        "the GCS pty closes (the host sees EIO / hang-up) and its symlink is removed",
    ),
    (
        "can-close",
        "at=S|after=S",
        "the CAN side vanishes: the slcan pty closes (or the CAN socket) and its symlink goes",
    ),
    (
        "membrane-tear",
        "force=N",
        "the membrane tears at N newtons, overriding the scenario (needs --scenario membrane)",
    ),
];

impl Fault {
    /// The kind as spelt on the command line.
    pub fn kind(&self) -> &'static str {
        match self {
            Fault::DropFrames { .. } => "drop-frames",
            Fault::DelayFrames { .. } => "delay-frames",
            Fault::StuckSensor { .. } => "stuck-sensor",
            Fault::SensorFault { .. } => "sensor-fault",
            Fault::ForceSpike { .. } => "force-spike",
            Fault::SerialGarbage { .. } => "serial-garbage",
            Fault::SerialCut { .. } => "serial-cut",
            Fault::BoxSilent { .. } => "box-silent",
            Fault::PtyClose { .. } => "pty-close",
            Fault::CanClose { .. } => "can-close",
            Fault::MembraneTear { .. } => "membrane-tear",
        }
    }

    /// When it starts (None for `membrane-tear`, which is a property of the membrane).
    pub fn time(&self) -> Option<FaultTime> {
        match *self {
            Fault::DropFrames { time, .. }
            | Fault::DelayFrames { time, .. }
            | Fault::StuckSensor { time, .. }
            | Fault::SensorFault { time, .. }
            | Fault::ForceSpike { time, .. }
            | Fault::SerialGarbage { time, .. }
            | Fault::SerialCut { time }
            | Fault::BoxSilent { time, .. }
            | Fault::PtyClose { time }
            | Fault::CanClose { time } => Some(time),
            Fault::MembraneTear { .. } => None,
        }
    }
}

/// A `--fault` value could not be read. Every variant names the kind and the offending key or
/// value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FaultError {
    /// Nothing given.
    #[error("empty fault: expected KIND[:key=value,...]")]
    Empty,
    /// The kind is not one of [`FAULT_HELP`].
    #[error("unknown fault kind `{kind}` (known: {known})")]
    UnknownKind {
        /// What was given.
        kind: String,
        /// The known kinds.
        known: String,
    },
    /// An item without `=`.
    #[error("fault {kind}: `{item}` is not key=value")]
    NotKeyValue {
        /// The fault kind.
        kind: &'static str,
        item: String,
    },
    /// A key this kind does not take.
    #[error("fault {kind}: unknown key `{key}` (it takes {allowed})")]
    UnknownKey {
        /// The fault kind.
        kind: &'static str,
        key: String,
        /// The keys it takes.
        allowed: &'static str,
    },
    /// The same key twice.
    #[error("fault {kind}: key `{key}` given twice")]
    DuplicateKey {
        /// The fault kind.
        kind: &'static str,
        key: String,
    },
    /// A required key is missing.
    #[error("fault {kind}: missing {what}")]
    Missing {
        /// The fault kind.
        kind: &'static str,
        /// What is missing, in words.
        what: &'static str,
    },
    /// Two keys that exclude each other.
    #[error("fault {kind}: `{a}` and `{b}` exclude each other")]
    Conflict {
        /// The fault kind.
        kind: &'static str,
        /// One key.
        a: &'static str,
        /// The other.
        b: &'static str,
    },
    /// A value that does not fit its key.
    #[error("fault {kind}: {key}={value} must be {expected}")]
    BadValue {
        /// The fault kind.
        kind: &'static str,
        key: &'static str,
        /// The value given.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
}

/// The `key=value` items of one fault, each to be taken once.
struct Items<'a> {
    kind: &'static str,
    allowed: &'static str,
    items: Vec<(&'a str, &'a str, bool)>,
}

impl<'a> Items<'a> {
    fn parse(kind: &'static str, allowed: &'static str, text: &'a str) -> Result<Self, FaultError> {
        let mut items: Vec<(&str, &str, bool)> = Vec::new();
        for item in text.split(',').filter(|i| !i.is_empty()) {
            let (key, value) = item
                .split_once('=')
                .ok_or_else(|| FaultError::NotKeyValue {
                    kind,
                    item: item.to_owned(),
                })?;
            if !allowed.split(' ').any(|k| k == key) {
                return Err(FaultError::UnknownKey {
                    kind,
                    key: key.to_owned(),
                    allowed,
                });
            }
            if items.iter().any(|(k, _, _)| *k == key) {
                return Err(FaultError::DuplicateKey {
                    kind,
                    key: key.to_owned(),
                });
            }
            items.push((key, value, false));
        }
        Ok(Items {
            kind,
            allowed,
            items,
        })
    }

    fn take(&mut self, key: &'static str) -> Option<&'a str> {
        self.items
            .iter_mut()
            .find(|(k, _, _)| *k == key)
            .map(|(_, v, used)| {
                *used = true;
                *v
            })
    }

    fn seconds(&mut self, key: &'static str) -> Result<Option<f64>, FaultError> {
        self.take(key)
            .map(|v| match v.parse::<f64>() {
                Ok(s) if s.is_finite() && s >= 0.0 => Ok(s),
                _ => Err(self.bad(key, v, "a number of seconds, 0 or more")),
            })
            .transpose()
    }

    fn positive_seconds(&mut self, key: &'static str) -> Result<Option<f64>, FaultError> {
        self.take(key)
            .map(|v| match v.parse::<f64>() {
                Ok(s) if s.is_finite() && s > 0.0 => Ok(s),
                _ => Err(self.bad(key, v, "a positive number of seconds")),
            })
            .transpose()
    }

    fn bad(&self, key: &'static str, value: &str, expected: &'static str) -> FaultError {
        FaultError::BadValue {
            kind: self.kind,
            key,
            value: value.to_owned(),
            expected,
        }
    }

    fn time(&mut self) -> Result<FaultTime, FaultError> {
        match (self.seconds("at")?, self.seconds("after")?) {
            (Some(s), None) => Ok(FaultTime::AtStage { s }),
            (None, Some(s)) => Ok(FaultTime::AfterWall { s }),
            (Some(_), Some(_)) => Err(FaultError::Conflict {
                kind: self.kind,
                a: "at",
                b: "after",
            }),
            (None, None) => Err(FaultError::Missing {
                kind: self.kind,
                what: "a start: at=S (stage s after the first SYNC) or after=S (wall s after start)",
            }),
        }
    }

    fn node(&mut self) -> Result<NodeSelect, FaultError> {
        match self.take("node") {
            None | Some("both") => Ok(NodeSelect::Both),
            Some("encoder") => Ok(NodeSelect::Encoder),
            Some("force") => Ok(NodeSelect::Force),
            Some(other) => Err(self.bad("node", other, "encoder, force or both")),
        }
    }

    fn number(&mut self, key: &'static str, what: &'static str) -> Result<f64, FaultError> {
        let value = self.take(key).ok_or(FaultError::Missing {
            kind: self.kind,
            what,
        })?;
        value
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.bad(key, value, "a finite number"))
    }

    fn done(self) -> Result<(), FaultError> {
        // Every key was checked against `allowed` on parse; one a kind takes but this parser did
        // not consume would be a bug here, so name it.
        match self.items.iter().find(|(_, _, used)| !used) {
            Some((key, _, _)) => Err(FaultError::UnknownKey {
                kind: self.kind,
                key: (*key).to_owned(),
                allowed: self.allowed,
            }),
            None => Ok(()),
        }
    }
}

impl FromStr for Fault {
    type Err = FaultError;

    /// `KIND[:key=value,...]`, see the module doc.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        if s.is_empty() {
            return Err(FaultError::Empty);
        }
        let (kind_text, rest) = s.split_once(':').unwrap_or((s, ""));
        let Some(&(kind, _, _)) = FAULT_HELP.iter().find(|(k, _, _)| *k == kind_text) else {
            return Err(FaultError::UnknownKind {
                kind: kind_text.to_owned(),
                known: FAULT_HELP
                    .iter()
                    .map(|(k, _, _)| *k)
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        };
        let allowed = match kind {
            "drop-frames" => "node at after for count",
            "delay-frames" => "node by at after for",
            "stuck-sensor" | "sensor-fault" => "node at after for",
            "force-spike" => "newtons at after for",
            "serial-garbage" => "at after bytes",
            "serial-cut" | "pty-close" | "can-close" => "at after",
            "box-silent" => "at after for",
            _ => "force",
        };
        let mut it = Items::parse(kind, allowed, rest)?;
        let fault = match kind {
            "drop-frames" => {
                let node = it.node()?;
                let time = it.time()?;
                let span = match (it.positive_seconds("for")?, it.take("count")) {
                    (Some(_), Some(_)) => {
                        return Err(FaultError::Conflict {
                            kind,
                            a: "for",
                            b: "count",
                        });
                    }
                    (Some(s), None) => DropSpan::For { s },
                    (None, Some(n)) => match n.parse::<u64>() {
                        Ok(n) if n > 0 => DropSpan::Count { n },
                        _ => return Err(it.bad("count", n, "a positive integer")),
                    },
                    (None, None) => DropSpan::Forever,
                };
                Fault::DropFrames { node, time, span }
            }
            "delay-frames" => {
                let node = it.node()?;
                let by_ms = it.number("by", "by=MS, the delay in milliseconds")?;
                if by_ms <= 0.0 {
                    return Err(it.bad("by", &by_ms.to_string(), "a positive number of ms"));
                }
                Fault::DelayFrames {
                    node,
                    by_ms,
                    time: it.time()?,
                    duration_s: it.positive_seconds("for")?,
                }
            }
            "stuck-sensor" => Fault::StuckSensor {
                node: it.node()?,
                time: it.time()?,
                duration_s: it.positive_seconds("for")?,
            },
            "sensor-fault" => Fault::SensorFault {
                node: it.node()?,
                time: it.time()?,
                duration_s: it.positive_seconds("for")?,
            },
            "force-spike" => Fault::ForceSpike {
                newtons: it.number("newtons", "newtons=N, the force added")?,
                time: it.time()?,
                duration_s: it.positive_seconds("for")?,
            },
            "serial-garbage" => {
                let time = it.time()?;
                let bytes = match it.take("bytes") {
                    None => 16,
                    Some(v) => match v.parse::<usize>() {
                        Ok(n) if (1..=4096).contains(&n) => n,
                        _ => return Err(it.bad("bytes", v, "an integer from 1 to 4096")),
                    },
                };
                Fault::SerialGarbage { time, bytes }
            }
            "serial-cut" => Fault::SerialCut { time: it.time()? },
            "box-silent" => Fault::BoxSilent {
                time: it.time()?,
                duration_s: it.positive_seconds("for")?,
            },
            "pty-close" => Fault::PtyClose { time: it.time()? },
            "can-close" => Fault::CanClose { time: it.time()? },
            _ => {
                let force_n = it.number("force", "force=N, the tear force in newtons")?;
                if force_n <= 0.0 {
                    return Err(it.bad("force", &force_n.to_string(), "a positive force in N"));
                }
                Fault::MembraneTear { force_n }
            }
        };
        it.done()?;
        Ok(fault)
    }
}

impl fmt::Display for FaultTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FaultTime::AtStage { s } => write!(f, "at={s}"),
            FaultTime::AfterWall { s } => write!(f, "after={s}"),
        }
    }
}

impl fmt::Display for Fault {
    /// The canonical `--fault` spelling; it parses back to the same fault.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = self.kind();
        let dur = |d: &Option<f64>| d.map(|s| format!(",for={s}")).unwrap_or_default();
        match self {
            Fault::DropFrames { node, time, span } => {
                write!(f, "{kind}:node={},{time}", node.name())?;
                match span {
                    DropSpan::Forever => Ok(()),
                    DropSpan::For { s } => write!(f, ",for={s}"),
                    DropSpan::Count { n } => write!(f, ",count={n}"),
                }
            }
            Fault::DelayFrames {
                node,
                by_ms,
                time,
                duration_s,
            } => write!(
                f,
                "{kind}:node={},by={by_ms},{time}{}",
                node.name(),
                dur(duration_s)
            ),
            Fault::StuckSensor {
                node,
                time,
                duration_s,
            }
            | Fault::SensorFault {
                node,
                time,
                duration_s,
            } => write!(f, "{kind}:node={},{time}{}", node.name(), dur(duration_s)),
            Fault::ForceSpike {
                newtons,
                time,
                duration_s,
            } => write!(f, "{kind}:newtons={newtons},{time}{}", dur(duration_s)),
            Fault::SerialGarbage { time, bytes } => write!(f, "{kind}:{time},bytes={bytes}"),
            Fault::SerialCut { time } | Fault::PtyClose { time } | Fault::CanClose { time } => {
                write!(f, "{kind}:{time}")
            }
            Fault::BoxSilent { time, duration_s } => {
                write!(f, "{kind}:{time}{}", dur(duration_s))
            }
            Fault::MembraneTear { force_n } => write!(f, "{kind}:force={force_n}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_parses_and_prints_back() {
        for text in [
            "drop-frames:node=encoder,at=0.5,count=3",
            "drop-frames:node=both,after=1,for=0.2",
            "drop-frames:node=force,at=0",
            "delay-frames:node=force,by=5,at=1,for=2",
            "stuck-sensor:node=encoder,at=0.25",
            "sensor-fault:node=force,after=0.1,for=0.3",
            "force-spike:newtons=0.5,at=2,for=0.01",
            "serial-garbage:after=0.2,bytes=7",
            "serial-cut:at=1",
            "box-silent:after=0.5,for=1",
            "pty-close:after=0.3",
            "can-close:at=4",
            "membrane-tear:force=0.08",
        ] {
            let fault: Fault = text.parse().unwrap_or_else(|e| panic!("{text}: {e}"));
            assert_eq!(fault.to_string(), text);
            assert_eq!(fault.to_string().parse::<Fault>(), Ok(fault));
        }
        assert_eq!(FAULT_HELP.len(), 11);
    }

    #[test]
    fn defaults() {
        assert_eq!(
            "serial-garbage:at=1".parse(),
            Ok(Fault::SerialGarbage {
                time: FaultTime::AtStage { s: 1.0 },
                bytes: 16
            })
        );
        assert_eq!(
            "stuck-sensor:after=2".parse(),
            Ok(Fault::StuckSensor {
                node: NodeSelect::Both,
                time: FaultTime::AfterWall { s: 2.0 },
                duration_s: None
            })
        );
    }

    #[test]
    fn bad_input_names_what_is_wrong() {
        let err = |t: &str| t.parse::<Fault>().unwrap_err().to_string();
        assert!(err("explode:at=1").contains("unknown fault kind `explode`"));
        assert!(err("drop-frames:nod=encoder,at=1").contains("unknown key `nod`"));
        assert!(err("drop-frames:node=left,at=1").contains("node=left must be"));
        assert!(err("drop-frames:node=encoder").contains("missing a start"));
        assert!(err("drop-frames:at=1,after=1").contains("`at` and `after`"));
        assert!(err("drop-frames:at=1,for=1,count=2").contains("`for` and `count`"));
        assert!(err("drop-frames:at=-1").contains("at=-1 must be"));
        assert!(err("drop-frames:at=1,count=0").contains("count=0 must be"));
        assert!(err("delay-frames:at=1").contains("missing by=MS"));
        assert!(err("force-spike:newtons=x,at=1").contains("newtons=x"));
        assert!(err("serial-garbage:at=1,bytes=0").contains("bytes=0"));
        assert!(err("membrane-tear").contains("missing force=N"));
        assert!(err("membrane-tear:force=0").contains("force=0"));
        assert!(err("box-silent:at=1,at=2").contains("given twice"));
        assert!(err("pty-close:at").contains("not key=value"));
        assert!(err("pty-close:at=1,for=2").contains("unknown key `for`"));
        assert!(err("").contains("empty fault"));
    }
}
