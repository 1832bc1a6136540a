//! Reference moves: `FRF` (to the reference switch), `FNL`/`FPL` (to a limit switch).
//!
//! The M-663's reference switch is direction-sensing: its signal is high on the positive side
//! of mid travel (stage 9.0 mm), so the box knows which way to search. Every reference move is
//! a search and a fine approach, as PI's boxes do it:
//! 1. **search** towards the edge at the reference velocity (parameter 0x50, default 5 mm/s)
//!    until the switch signal changes;
//! 2. **reverse**: brake at DEC (the slider overshoots the edge by v²/2·DEC, 0.06 mm);
//! 3. **approach** back across the edge at a tenth of that velocity; where the signal changes
//!    again the edge is found and the box's position becomes the stage position (the edge *is*
//!    9.0 mm for `FRF`, −0.5 / 18.5 mm, the limit switches, for `FNL`/`FPL`);
//! 4. **finish**: brake and stop; the axis is referenced.
//!
//! Throughout, `#7` answers busy (0xB0) and `#4` has bit 14 set. From the default start (9.0 mm)
//! an `FRF` takes about 0.2 s of stage time; from a travel end about 2 s.

use super::motion_profile::MotionProfile;
use super::servo::Switches;

/// Which reference move.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ReferenceKind {
    /// `FRF`: the reference switch.
    ReferenceSwitch,
    /// `FNL`: the negative limit switch.
    NegativeLimit,
    /// `FPL`: the positive limit switch.
    PositiveLimit,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Search,
    Reverse,
    Approach,
    Finish,
}

/// What a tick of the reference move did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ReferencingStep {
    /// Still moving.
    Running,
    /// The switch edge was found on the fine approach this tick.
    EdgeFound,
    /// The move is over.
    Done,
}

/// A reference move in progress.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Referencing {
    kind: ReferenceKind,
    phase: Phase,
    /// Search direction, ±1.
    dir: f64,
    /// The watched signal at the start of the search.
    initial: bool,
    velocity_mm_s: f64,
}

/// Fine-approach velocity as a fraction of the search velocity.
const APPROACH_FRACTION: f64 = 0.1;

impl Referencing {
    /// Starts the search from where the switches say the slider is.
    pub(crate) fn start(
        kind: ReferenceKind,
        s: Switches,
        velocity_mm_s: f64,
        profile: &mut MotionProfile,
    ) -> Self {
        let (dir, initial) = match kind {
            ReferenceKind::ReferenceSwitch => (if s.reference { -1.0 } else { 1.0 }, s.reference),
            ReferenceKind::NegativeLimit => (-1.0, s.negative_limit),
            ReferenceKind::PositiveLimit => (1.0, s.positive_limit),
        };
        let mut r = Referencing {
            kind,
            phase: Phase::Search,
            dir,
            initial,
            velocity_mm_s,
        };
        if r.kind != ReferenceKind::ReferenceSwitch && initial {
            // Already on the limit switch: skip the search, approach off it at once.
            r.phase = Phase::Approach;
            profile.jog(-dir * velocity_mm_s * APPROACH_FRACTION);
        } else {
            profile.jog(dir * velocity_mm_s);
        }
        r
    }

    /// The watched signal now.
    fn signal(&self, s: Switches) -> bool {
        match self.kind {
            ReferenceKind::ReferenceSwitch => s.reference,
            ReferenceKind::NegativeLimit => s.negative_limit,
            ReferenceKind::PositiveLimit => s.positive_limit,
        }
    }

    /// True once the search has crossed the edge.
    fn edge_crossed(&self, s: Switches) -> bool {
        match self.kind {
            ReferenceKind::ReferenceSwitch => self.signal(s) != self.initial,
            _ => self.signal(s),
        }
    }

    /// One servo tick.
    pub(crate) fn step(&mut self, s: Switches, profile: &mut MotionProfile) -> ReferencingStep {
        match self.phase {
            Phase::Search => {
                if self.edge_crossed(s) {
                    profile.jog(0.0);
                    self.phase = Phase::Reverse;
                }
                ReferencingStep::Running
            }
            Phase::Reverse => {
                if !profile.is_moving() {
                    profile.jog(-self.dir * self.velocity_mm_s * APPROACH_FRACTION);
                    self.phase = Phase::Approach;
                }
                ReferencingStep::Running
            }
            Phase::Approach => {
                if !self.edge_crossed(s) {
                    profile.jog(0.0);
                    self.phase = Phase::Finish;
                    ReferencingStep::EdgeFound
                } else {
                    ReferencingStep::Running
                }
            }
            Phase::Finish => {
                if profile.is_moving() {
                    ReferencingStep::Running
                } else {
                    ReferencingStep::Done
                }
            }
        }
    }
}
