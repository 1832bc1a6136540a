//! `surgery --check --simulate`'s membrane: where it is, how stiff, when it tears (the same
//! options as `pum-mock --membrane-at …`).

use clap::Args;
use pum_device_mock::plant::{MembraneParams, ProfileError};

/// `--membrane-at`, `--membrane-stiffness`, `--membrane-tear` (with `--simulate`).
#[derive(Debug, Args)]
pub struct MembraneArgs {
    /// With --simulate: where the membrane touches the tool (absolute mm), as `pum-mock
    /// --membrane-at`.
    #[arg(
        long = "membrane-at",
        alias = "membrane-contact-mm",
        default_value_t = 10.0,
        value_name = "MM",
        requires = "simulate"
    )]
    pub contact_mm: f64,
    /// With --simulate: the membrane's stiffness (N/mm).
    #[arg(long = "membrane-stiffness", alias = "membrane-stiffness-n-per-mm", default_value_t = MembraneParams::PE_FILM_STIFFNESS_N_PER_MM, value_name = "N_PER_MM", requires = "simulate")]
    pub stiffness_n_per_mm: f64,
    /// With --simulate: the force at which the membrane tears (N); `none`: it never tears.
    #[arg(long = "membrane-tear", alias = "tear-force-n", default_value = "0.12", value_name = "N|none", value_parser = parse_tear, requires = "simulate")]
    pub tear_force_n: TearForce,
}

impl MembraneArgs {
    /// The membrane in the offline rig's frame (its contact relative to the procedure's start),
    /// validated.
    pub fn relative_to(&self, start_mm: f64) -> Result<MembraneParams, ProfileError> {
        let membrane = MembraneParams {
            contact_mm: self.contact_mm - start_mm,
            stiffness_n_per_mm: self.stiffness_n_per_mm,
            tear_force_n: self.tear_force_n.0,
            ..MembraneParams::pe_film(0.0)
        };
        membrane.validate()?;
        Ok(membrane)
    }
}

/// `--membrane-tear`: a force, or no tear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TearForce(pub Option<f64>);

fn parse_tear(text: &str) -> Result<TearForce, String> {
    if text.trim().eq_ignore_ascii_case("none") {
        return Ok(TearForce(None));
    }
    match text.trim().parse::<f64>() {
        Ok(f) if f.is_finite() && f > 0.0 => Ok(TearForce(Some(f))),
        _ => Err(format!("`{text}` is not a positive force in N (or `none`)")),
    }
}
