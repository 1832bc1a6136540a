//! Which of the configured faults act right now, on which clock (see [`crate::fault`] for the
//! syntax and the meaning of each kind).
//!
//! A fault is asked about where it acts: the SYNC path asks about the sensor faults, the serial
//! executor about the serial ones, the background tick about `pty-close`/`can-close`. An `at=`
//! fault is measured in stage seconds since the first SYNC, so in lockstep it hits the same
//! cycle in every run; an `after=` fault in wall seconds since start.

use std::time::Duration;

use pum_protocols::can::Node;

use crate::fault::{DropSpan, Fault, FaultTime, NodeSelect};

/// The two clocks a fault can run on, read at one instant, in whole nanoseconds: stage time
/// in a lockstep stream is t_0 + n·period, and (t_0 + n·period) − t_first rounds either side of
/// a threshold depending on t_0 in floating point; rounded to nanoseconds it is n·period in
/// every run, so an `at=` fault hits the same cycle every time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FaultClocks {
    /// Stage time since the first SYNC, ns (None before it).
    pub stage_ns: Option<i64>,
    /// Wall time since the mock started, ns.
    pub wall_ns: i64,
}

impl FaultClocks {
    /// From seconds (stage since the first SYNC, wall since start).
    pub(crate) fn from_seconds(stage_s: Option<f64>, wall_s: f64) -> Self {
        FaultClocks {
            stage_ns: stage_s.map(ns),
            wall_ns: ns(wall_s),
        }
    }
}

/// Seconds to whole nanoseconds.
fn ns(s: f64) -> i64 {
    (s * 1e9).round() as i64
}

/// What happens to one frame of a node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Fate {
    /// Sent now.
    Send,
    /// Not sent.
    Drop,
    /// Sent this much later.
    Delay(Duration),
}

#[derive(Clone, Debug)]
struct Entry {
    fault: Fault,
    /// The fault has started (it was announced in the stats).
    fired: bool,
    /// A one-shot fault has done its thing, or a one-SYNC spike was applied.
    spent: bool,
    /// `count=N` frames left per node (encoder, force).
    frames_left: [u64; 2],
}

/// The faults of one run.
#[derive(Clone, Debug, Default)]
pub(crate) struct FaultSchedule {
    entries: Vec<Entry>,
}

fn node_index(node: Node) -> usize {
    match node {
        Node::Encoder => 0,
        Node::ForceSensor => 1,
    }
}

fn hits(select: NodeSelect, node: Node) -> bool {
    match node {
        Node::Encoder => select.encoder(),
        Node::ForceSensor => select.force(),
    }
}

impl FaultSchedule {
    /// The schedule of `faults` (a `membrane-tear` is a property of the plant and has no
    /// schedule).
    pub(crate) fn new(faults: &[Fault]) -> Self {
        FaultSchedule {
            entries: faults
                .iter()
                .filter(|f| f.time().is_some())
                .map(|&fault| {
                    let n = match fault {
                        Fault::DropFrames {
                            span: DropSpan::Count { n },
                            ..
                        } => n,
                        _ => 0,
                    };
                    Entry {
                        fault,
                        fired: false,
                        spent: false,
                        frames_left: [n, n],
                    }
                })
                .collect(),
        }
    }

    /// Nanoseconds since the fault started, if it has.
    fn since_start(time: FaultTime, c: FaultClocks) -> Option<i64> {
        let (now, start) = match time {
            FaultTime::AtStage { s } => (c.stage_ns?, ns(s)),
            FaultTime::AfterWall { s } => (c.wall_ns, ns(s)),
        };
        (now >= start).then_some(now - start)
    }

    fn within(time: FaultTime, duration_s: Option<f64>, c: FaultClocks) -> bool {
        Self::since_start(time, c).is_some_and(|d| duration_s.is_none_or(|len| d < ns(len)))
    }

    /// Marks every fault that has started and returns their descriptions (each once), for the
    /// `faults_fired` counter.
    pub(crate) fn poll(&mut self, c: FaultClocks) -> Vec<String> {
        let mut fired = Vec::new();
        for e in &mut self.entries {
            if !e.fired
                && let Some(time) = e.fault.time()
                && Self::since_start(time, c).is_some()
            {
                e.fired = true;
                let wall_s = c.wall_ns as f64 * 1e-9;
                let when = match c.stage_ns {
                    Some(t) => format!(
                        "stage {:.6} s after the first SYNC, wall {wall_s:.3} s",
                        t as f64 * 1e-9
                    ),
                    None => format!("wall {wall_s:.3} s"),
                };
                fired.push(format!("{} ({when})", e.fault));
            }
        }
        fired
    }

    /// `box-silent` is on.
    pub(crate) fn box_silent(&self, c: FaultClocks) -> bool {
        self.entries.iter().any(|e| match e.fault {
            Fault::BoxSilent { time, duration_s } => Self::within(time, duration_s, c),
            _ => false,
        })
    }

    /// A due one-shot fault matching `pick`, marked spent.
    fn take_one_shot(&mut self, c: FaultClocks, pick: impl Fn(&Fault) -> bool) -> Option<Fault> {
        let e = self.entries.iter_mut().find(|e| {
            !e.spent
                && pick(&e.fault)
                && e.fault
                    .time()
                    .is_some_and(|t| Self::since_start(t, c).is_some())
        })?;
        e.spent = true;
        Some(e.fault)
    }

    /// A due `serial-garbage`: how many bytes to put in front of the next answer.
    pub(crate) fn take_serial_garbage(&mut self, c: FaultClocks) -> Option<usize> {
        match self.take_one_shot(c, |f| matches!(f, Fault::SerialGarbage { .. }))? {
            Fault::SerialGarbage { bytes, .. } => Some(bytes),
            _ => None,
        }
    }

    /// A due `serial-cut`: cut the next answer.
    pub(crate) fn take_serial_cut(&mut self, c: FaultClocks) -> bool {
        self.take_one_shot(c, |f| matches!(f, Fault::SerialCut { .. }))
            .is_some()
    }

    /// A due `pty-close`.
    pub(crate) fn take_pty_close(&mut self, c: FaultClocks) -> bool {
        self.take_one_shot(c, |f| matches!(f, Fault::PtyClose { .. }))
            .is_some()
    }

    /// A due `can-close`.
    pub(crate) fn take_can_close(&mut self, c: FaultClocks) -> bool {
        self.take_one_shot(c, |f| matches!(f, Fault::CanClose { .. }))
            .is_some()
    }

    /// What happens to the next frame of `node` (a `count=` drop uses one up).
    pub(crate) fn frame_fate(&mut self, node: Node, c: FaultClocks) -> Fate {
        let i = node_index(node);
        let mut fate = Fate::Send;
        for e in &mut self.entries {
            match e.fault {
                Fault::DropFrames {
                    node: sel,
                    time,
                    span,
                } if hits(sel, node) => {
                    let drop = match span {
                        DropSpan::Forever => Self::within(time, None, c),
                        DropSpan::For { s } => Self::within(time, Some(s), c),
                        DropSpan::Count { .. } => {
                            if e.frames_left[i] > 0 && Self::within(time, None, c) {
                                e.frames_left[i] -= 1;
                                true
                            } else {
                                false
                            }
                        }
                    };
                    if drop {
                        return Fate::Drop;
                    }
                }
                Fault::DelayFrames {
                    node: sel,
                    by_ms,
                    time,
                    duration_s,
                } if hits(sel, node) && Self::within(time, duration_s, c) => {
                    fate = Fate::Delay(Duration::from_secs_f64(by_ms * 1e-3));
                }
                _ => {}
            }
        }
        fate
    }

    /// `stuck-sensor` on `node` is on.
    pub(crate) fn stuck(&self, node: Node, c: FaultClocks) -> bool {
        self.entries.iter().any(|e| match e.fault {
            Fault::StuckSensor {
                node: sel,
                time,
                duration_s,
            } => hits(sel, node) && Self::within(time, duration_s, c),
            _ => false,
        })
    }

    /// `sensor-fault` on `node` is on.
    pub(crate) fn sensor_fault(&self, node: Node, c: FaultClocks) -> bool {
        self.entries.iter().any(|e| match e.fault {
            Fault::SensorFault {
                node: sel,
                time,
                duration_s,
            } => hits(sel, node) && Self::within(time, duration_s, c),
            _ => false,
        })
    }

    /// The force added by active spikes, N. Call once per sample: a spike without `for=` acts
    /// on exactly one.
    pub(crate) fn spike_n(&mut self, c: FaultClocks) -> f64 {
        let mut total = 0.0;
        for e in &mut self.entries {
            if let Fault::ForceSpike {
                newtons,
                time,
                duration_s,
            } = e.fault
            {
                match duration_s {
                    Some(_) if Self::within(time, duration_s, c) => total += newtons,
                    None if !e.spent && Self::within(time, None, c) => {
                        e.spent = true;
                        total += newtons;
                    }
                    _ => {}
                }
            }
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(stage: f64) -> FaultClocks {
        FaultClocks::from_seconds(Some(stage), 100.0)
    }

    #[test]
    fn windows_counts_and_one_shots() {
        let faults: Vec<Fault> = [
            "drop-frames:node=encoder,at=1,count=2",
            "delay-frames:node=force,by=5,at=2,for=1",
            "force-spike:newtons=0.5,at=3",
            "serial-cut:at=4",
            "box-silent:after=50,for=10",
        ]
        .iter()
        .map(|t| t.parse().unwrap())
        .collect();
        let mut s = FaultSchedule::new(&faults);
        let none = FaultClocks::from_seconds(None, 0.0);
        assert_eq!(s.frame_fate(Node::Encoder, none), Fate::Send);
        assert_eq!(s.frame_fate(Node::Encoder, at(0.5)), Fate::Send);
        assert_eq!(s.frame_fate(Node::Encoder, at(1.0)), Fate::Drop);
        assert_eq!(s.frame_fate(Node::ForceSensor, at(1.0)), Fate::Send);
        assert_eq!(s.frame_fate(Node::Encoder, at(1.1)), Fate::Drop);
        assert_eq!(s.frame_fate(Node::Encoder, at(1.2)), Fate::Send);
        assert_eq!(
            s.frame_fate(Node::ForceSensor, at(2.5)),
            Fate::Delay(Duration::from_millis(5))
        );
        assert_eq!(s.frame_fate(Node::ForceSensor, at(3.0)), Fate::Send);
        assert_eq!(s.spike_n(at(2.9)), 0.0);
        assert_eq!(s.spike_n(at(3.0)), 0.5);
        assert_eq!(s.spike_n(at(3.001)), 0.0);
        assert!(!s.take_serial_cut(at(3.9)));
        assert!(s.take_serial_cut(at(4.0)));
        assert!(!s.take_serial_cut(at(4.1)));
        assert!(!s.box_silent(at(0.0)));
        assert!(s.box_silent(FaultClocks::from_seconds(None, 55.0)));
        assert!(!s.box_silent(FaultClocks::from_seconds(None, 60.0)));
        // In nanoseconds, t_0 + 50 ms − t_0 is 50 ms whatever t_0 is.
        let t0 = 1_234.567_891_234;
        let rel = (t0 + 50.0 * 1e-3) - t0;
        assert_eq!(
            FaultClocks::from_seconds(Some(rel), 0.0).stage_ns,
            Some(50_000_000)
        );
        let fired = s.poll(at(10.0));
        assert_eq!(fired.len(), 5, "{fired:?}");
        assert!(s.poll(at(11.0)).is_empty());
    }
}
