//! Why an identification could not be done.

/// Why an identification could not be done (each variant carries the numbers that explain it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// A plan parameter that is not a positive finite number (or out of its range).
    #[error("identification plan: `{name}` = {value} is out of range")]
    BadPlan {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// Too little usable data for a fit.
    #[error("{what}: {samples} usable samples, at least {needed} needed")]
    TooFewSamples {
        /// Which fit.
        what: &'static str,
        /// Samples found.
        samples: usize,
        /// Samples needed.
        needed: usize,
    },
    /// The regression has no unique solution (the data do not excite every term).
    #[error("{what}: the regression is singular (the data do not excite every term)")]
    Singular {
        /// Which fit.
        what: &'static str,
    },
    /// The identified linear part is not a plant the laws can use.
    #[error(
        "the identified model x'' + {damping_per_s} x' + {stiffness_per_s2} x = {force_constant} u is not physical (b and T must be positive, k not negative)"
    )]
    NotPhysical {
        /// b.
        damping_per_s: f64,
        /// k.
        stiffness_per_s2: f64,
        /// T.
        force_constant: f64,
    },
    /// No sweep in a direction broke the slider away.
    #[error(
        "no sweep moved the slider {direction}: its breakaway is above the largest sweep amplitude {max_v} V"
    )]
    NoBreakaway {
        /// "towards +x" or "towards −x".
        direction: &'static str,
        /// The largest amplitude tried (V).
        max_v: f64,
    },
    /// The recording lacks a phase the estimator needs.
    #[error("the recording has no {phase} samples (the run stopped before them?)")]
    MissingPhase {
        /// The phase's name.
        phase: &'static str,
    },
    /// The recording's columns differ in length.
    #[error(
        "the recording's columns differ in length: {u} drive values, {y} positions, {phase} phases"
    )]
    Ragged {
        /// Drive values.
        u: usize,
        /// Positions.
        y: usize,
        phase: usize,
    },
}
