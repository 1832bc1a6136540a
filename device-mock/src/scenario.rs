//! What stands in front of the tool: nothing (`free`) or the surgery membrane (`membrane`).
//!
//! The membrane of [`Scenario::Membrane`] is given in **stage coordinates** (what `POS?` and the
//! CAN encoder report): `contact_mm` is where the tool touches it. The plant works in its own
//! coordinates (slider neutral at 0 = the start position), so the mock shifts the contact by
//! `start_position_mm` when it builds the plant ([`Scenario::plant_membrane`]).
//!
//! # Defaults (`--scenario membrane` without further flags)
//! Chosen so that the default ventilation-tube procedure is meaningful from the default start
//! position (9.0 mm, unreferenced power-on position = mid travel):
//! - contact at **10.0 mm**: 1 mm ahead of the start, a one-second approach at ~1 mm/s;
//! - stiffness **0.3 N/mm** (control.md: "about 0.3 N/mm" for the PE film of the paper's
//!   Section 5.3): the procedure's 0.03 N contact threshold is reached 0.1 mm after contact
//!   (10.1 mm);
//! - tear at **0.12 N**: 0.4 mm of penetration (10.4 mm), four times the contact threshold, so
//!   a contact is detected well before the incision move tears the film; after the tear the
//!   force falls within a few ms (2 ms decay) to the 0.005 N residual drag of the cut flaps
//!   ([`MembraneParams`]), far below the contact threshold — a tear reads as a clear drop.
//!
//! The force the membrane exerts also acts on the slider (through the assumed 0.2 N/V motor
//! force constant): 0.12 N is worth 0.6 V of drive.

use crate::plant::MembraneParams;

/// Free travel or a membrane.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Scenario {
    /// Nothing in front of the tool: the force sensor reads 0 (plus noise and faults).
    #[default]
    Free,
    /// A membrane; `contact_mm` in stage coordinates.
    Membrane(MembraneParams),
}

impl Scenario {
    /// Default membrane contact, stage coordinates, mm.
    pub const DEFAULT_MEMBRANE_AT_MM: f64 = 10.0;
    /// Default membrane stiffness, N/mm.
    pub const DEFAULT_STIFFNESS_N_PER_MM: f64 = MembraneParams::PE_FILM_STIFFNESS_N_PER_MM;
    /// Default tear force, N.
    pub const DEFAULT_TEAR_N: f64 = 0.12;

    /// The default membrane (see the module doc).
    pub fn default_membrane() -> Scenario {
        Scenario::Membrane(
            MembraneParams::pe_film(Self::DEFAULT_MEMBRANE_AT_MM).tearing_at(Self::DEFAULT_TEAR_N),
        )
    }

    /// `free` or `membrane`.
    pub fn name(&self) -> &'static str {
        match self {
            Scenario::Free => "free",
            Scenario::Membrane(_) => "membrane",
        }
    }

    /// The membrane in plant coordinates for a stage that starts at `start_position_mm`.
    pub fn plant_membrane(&self, start_position_mm: f64) -> Option<MembraneParams> {
        match self {
            Scenario::Free => None,
            Scenario::Membrane(m) => Some(MembraneParams {
                contact_mm: m.contact_mm - start_position_mm,
                ..*m
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_membrane_is_one_millimetre_ahead_of_the_start() {
        let m = Scenario::default_membrane()
            .plant_membrane(9.0)
            .expect("a membrane");
        assert_eq!(m.contact_mm, 1.0);
        assert_eq!(m.stiffness_n_per_mm, 0.3);
        assert_eq!(m.tear_force_n, Some(0.12));
        assert_eq!(Scenario::Free.plant_membrane(9.0), None);
    }
}
