//! The mock membrane of the surgery scenario (paper Section 5.3: a soft PE film in front of the
//! tool, a force sensor between tool and slider).
//!
//! The tool approaches the membrane in +x. Intact, the film is a linear spring from the contact
//! position on: F = k_m·p with the penetration p = x − contact > 0, else 0 (compression positive,
//! as the force sensor reads it). If a tear force is set, the film tears the first time F reaches
//! it (checked at the end of every 50 µs substep, so the tear happens on a substep boundary and
//! every run is deterministic).
//!
//! After the tear the film no longer carries the load: the tear runs out through it within a few
//! milliseconds, and what is left are the cut flaps, bent forward around the tool, which press on
//! it with a small force that saturates at `residual_drag_n` (beyond it they slide along the
//! tool). With Δt the time since the tear and τ = `tear_decay_ms`:
//!
//! F = k_m·p·e^(−Δt/τ) + min(k_m·p, F_drag)·(1 − e^(−Δt/τ)),  p > 0
//!
//! a fast exponential fall from the tear force to the residual drag. F stays a continuous function
//! of position and time (no event handling in RK4), and it is zero again once the tool is pulled
//! back out of the hole.

use serde::Deserialize;

use super::profile::{ProfileError, finite, non_negative, positive};

/// A membrane in front of the tool. Plain numbers; check loaded values with
/// [`MembraneParams::validate`].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MembraneParams {
    /// Slider position at which the tool touches the membrane, mm.
    pub contact_mm: f64,
    /// Stiffness of the intact membrane, N/mm.
    pub stiffness_n_per_mm: f64,
    /// The membrane tears when the contact force first reaches this, N; `None`: never tears.
    #[serde(default)]
    pub tear_force_n: Option<f64>,
    /// The most the cut flaps push on the tool after a tear, N.
    #[serde(default = "default_residual_drag_n")]
    pub residual_drag_n: f64,
    /// Time constant of the force decay after a tear, ms.
    #[serde(default = "default_tear_decay_ms")]
    pub tear_decay_ms: f64,
}

fn default_residual_drag_n() -> f64 {
    MembraneParams::RESIDUAL_DRAG_N
}

fn default_tear_decay_ms() -> f64 {
    MembraneParams::TEAR_DECAY_MS
}

impl MembraneParams {
    /// Stiffness of the PE film, N/mm (control.md: "about 0.3 N/mm").
    pub const PE_FILM_STIFFNESS_N_PER_MM: f64 = 0.3;
    /// Default residual drag of the cut flaps, N: a tenth of a 0.05 N tear and well below the
    /// 0.03 N contact threshold of the paper's procedure, so a tear reads as a clear drop.
    pub const RESIDUAL_DRAG_N: f64 = 0.005;
    /// Default decay of the force after a tear, ms: a tear crosses a millimetre-sized contact in
    /// about a millisecond.
    pub const TEAR_DECAY_MS: f64 = 2.0;

    /// A PE-film membrane touching the tool at `contact_mm`, that never tears.
    pub fn pe_film(contact_mm: f64) -> Self {
        MembraneParams {
            contact_mm,
            stiffness_n_per_mm: Self::PE_FILM_STIFFNESS_N_PER_MM,
            tear_force_n: None,
            residual_drag_n: Self::RESIDUAL_DRAG_N,
            tear_decay_ms: Self::TEAR_DECAY_MS,
        }
    }

    /// The same membrane, tearing at `force_n`.
    pub fn tearing_at(mut self, force_n: f64) -> Self {
        self.tear_force_n = Some(force_n);
        self
    }

    /// Checks every value; errors name the key under `membrane.`.
    pub fn validate(&self) -> Result<(), ProfileError> {
        finite("membrane.contact_mm", self.contact_mm)?;
        positive("membrane.stiffness_n_per_mm", self.stiffness_n_per_mm)?;
        if let Some(f) = self.tear_force_n {
            positive("membrane.tear_force_n", f)?;
        }
        non_negative("membrane.residual_drag_n", self.residual_drag_n)?;
        positive("membrane.tear_decay_ms", self.tear_decay_ms)
    }
}

/// A membrane and whether it has torn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Membrane {
    pub(crate) params: MembraneParams,
    pub(crate) torn_at_s: Option<f64>,
    tear_decay_s: f64,
}

impl Membrane {
    pub(crate) fn new(params: MembraneParams) -> Self {
        if let Err(e) = params.validate() {
            panic!("invalid membrane: {e}");
        }
        Membrane {
            params,
            torn_at_s: None,
            tear_decay_s: params.tear_decay_ms * 1e-3,
        }
    }

    /// Contact force at slider position `x_mm` and time `t_s`, N (compression positive).
    #[inline]
    pub(crate) fn force_n(&self, x_mm: f64, t_s: f64) -> f64 {
        let penetration_mm = x_mm - self.params.contact_mm;
        if penetration_mm <= 0.0 {
            return 0.0;
        }
        let intact = self.params.stiffness_n_per_mm * penetration_mm;
        match self.torn_at_s {
            None => intact,
            Some(t_tear) => {
                let decay = (-(t_s - t_tear).max(0.0) / self.tear_decay_s).exp();
                let flaps = intact.min(self.params.residual_drag_n);
                intact * decay + flaps * (1.0 - decay)
            }
        }
    }

    /// Tears the membrane at `t_s` if the force has reached the tear force.
    #[inline]
    pub(crate) fn check_tear(&mut self, x_mm: f64, t_s: f64) {
        if let (None, Some(tear)) = (self.torn_at_s, self.params.tear_force_n)
            && self.force_n(x_mm, t_s) >= tear
        {
            self.torn_at_s = Some(t_s);
        }
    }
}
