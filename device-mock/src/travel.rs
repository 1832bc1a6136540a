//! The ends of the M-663.465's travel, in stage coordinates.
//!
//! - **Soft limits** `TMN`/`TMX` = 0 / 18 mm (parameters 0x30/0x15): `MOV` refuses targets
//!   outside them (error 7).
//! - **Limit switches** 0.5 mm outside the travel, at −0.5 and 18.5 mm (9.5 mm from the
//!   reference switch at 9.0 mm, parameters 0x17/0x2F): `#4` bits 0/2. A real C-867 stops the
//!   motor on a limit switch: the box cuts any output that drives further into an active switch
//!   (open loop: `SMO?` then reads 0; closed loop: the move is stopped) and refuses commands
//!   that would (error 216). Driving back out is allowed.
//! - **Hard stops** another 0.5 mm out (parameter 0x63), at −1.0 and 19.0 mm. The plant has no
//!   end stop of its own, so the mock puts the slider back onto the stop (at rest) whenever it
//!   has passed one: a runaway never produces an absurd position.

use crate::controller::servo::Switches;

/// Stage-coordinate positions of the switches and stops, mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Travel {
    /// Reference switch edge (high above it).
    pub reference_mm: f64,
    /// Negative limit switch (active at or below it).
    pub negative_limit_mm: f64,
    /// Positive limit switch (active at or above it).
    pub positive_limit_mm: f64,
    /// Negative hard stop.
    pub negative_stop_mm: f64,
    /// Positive hard stop.
    pub positive_stop_mm: f64,
}

impl Travel {
    /// The M-663.465.
    pub(crate) const M663_465: Travel = Travel {
        reference_mm: 9.0,
        negative_limit_mm: -0.5,
        positive_limit_mm: 18.5,
        negative_stop_mm: -1.0,
        positive_stop_mm: 19.0,
    };

    /// What the box's digital inputs read with the slider at `stage_mm`.
    pub(crate) fn switches(&self, stage_mm: f64) -> Switches {
        Switches {
            negative_limit: stage_mm <= self.negative_limit_mm,
            reference: stage_mm > self.reference_mm,
            positive_limit: stage_mm >= self.positive_limit_mm,
        }
    }

    /// The hard stop the slider has passed, if any: where it must be put back.
    pub(crate) fn stop_passed(&self, stage_mm: f64) -> Option<f64> {
        if stage_mm < self.negative_stop_mm {
            Some(self.negative_stop_mm)
        } else if stage_mm > self.positive_stop_mm {
            Some(self.positive_stop_mm)
        } else {
            None
        }
    }

    /// True if `volts` drives into an active limit switch.
    pub(crate) fn drives_into(&self, switches: Switches, volts: f64) -> bool {
        (switches.negative_limit && volts < 0.0) || (switches.positive_limit && volts > 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn switches_and_stops() {
        let t = Travel::M663_465;
        assert_eq!(t.switches(9.0), Switches::default());
        assert!(t.switches(9.0001).reference);
        assert!(t.switches(-0.5).negative_limit);
        assert!(t.switches(18.6).positive_limit);
        assert_eq!(t.stop_passed(-1.2), Some(-1.0));
        assert_eq!(t.stop_passed(18.9), None);
        assert!(t.drives_into(t.switches(18.7), 0.1));
        assert!(!t.drives_into(t.switches(18.7), -0.1));
    }
}
