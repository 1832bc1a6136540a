//! Why a procedure was refused: where (file, line, key) and what is wrong (with the numbers).
//!
//! Two levels. [`ValidationError`] is what the procedure model itself finds wrong (a limit
//! contradicting another, a move too fast for the velocity limit); it names the key and the table
//! it sits in, but knows no file. [`ProcedureError`] is what loading a file reports: the file, the
//! line and the key, with the same [`Problem`] — the loader maps a [`ValidationError`] back to the
//! line of its key.

use std::fmt;
use std::path::PathBuf;

/// The table a key sits in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Scope {
    /// The top level of the file.
    Document,
    /// `[procedure]`.
    Procedure,
    /// `[limits]`.
    Limits,
    /// The `i`-th `[[steps]]` table (0-based).
    Step(usize),
    /// The `until` trigger of approach step `i`.
    Until(usize),
    /// Trigger `j` of step `i` (`[[steps.triggers]]`, 0-based).
    Trigger(usize, usize),
    /// The `j`-th `[[on_abort]]` action (0-based).
    OnAbort(usize),
}

impl Scope {
    /// The step this scope belongs to, if any.
    pub fn step(self) -> Option<usize> {
        match self {
            Scope::Step(i) | Scope::Until(i) | Scope::Trigger(i, _) => Some(i),
            _ => None,
        }
    }
}

/// What is wrong with one key. Each message reads after "key `name` ".
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Problem {
    /// The file is not valid TOML (toml's own message).
    #[error("cannot be read as TOML: {message}")]
    Syntax {
        /// The TOML parser's message.
        message: String,
    },
    /// A key the schema does not know at this place.
    #[error("is not a key of {context}{}; allowed: {allowed}", suggestion.as_ref().map(|s| format!(" (did you mean `{s}`?)")).unwrap_or_default())]
    UnknownKey {
        /// Where the key was found, in words.
        context: String,
        /// The keys allowed there, comma-separated.
        allowed: String,
        /// A known key a small typo away.
        suggestion: Option<String>,
    },
    /// A known key with its unit suffix left off.
    #[error("has no unit; did you mean `{suggestion}`?")]
    KeyWithoutUnit {
        /// The key with its unit.
        suggestion: String,
    },
    /// A known quantity given in another unit than the schema's.
    #[error("has the wrong unit; this quantity is `{suggestion}`")]
    WrongUnit {
        /// The key in the schema's unit.
        suggestion: String,
    },
    /// A required key is absent.
    #[error("is missing from {context}")]
    Missing {
        /// The table that lacks it, in words.
        context: String,
    },
    /// Exactly one of several keys must be given.
    #[error("and {others} exclude each other: give exactly one of them")]
    ExclusiveKeys {
        /// The other keys, in backticks.
        others: String,
    },
    /// None of the keys of which exactly one is required was given.
    #[error("(or {others}) is missing from {context}: give exactly one of them")]
    OneOfMissing {
        /// The alternatives, in backticks.
        others: String,
        /// The table, in words.
        context: String,
    },
    /// The value has the wrong TOML type.
    #[error("must be {expected}, got {found}")]
    WrongType {
        /// What the schema wants (`a number`, `a string`, ...).
        expected: &'static str,
        /// The TOML type found.
        found: &'static str,
    },
    /// NaN or infinite (TOML allows `nan` and `inf` literals).
    #[error("must be a finite number, got {value}")]
    NotFinite {
        /// The value found.
        value: f64,
    },
    /// A duration, timeout, velocity, distance or force that must be above zero.
    #[error("must be positive, got {value}")]
    NotPositive {
        /// The value found.
        value: f64,
    },
    /// A number outside the range the schema allows.
    #[error("= {value} must be {requirement}")]
    OutOfRange {
        /// The value found.
        value: f64,
        /// The allowed range, in words.
        requirement: String,
    },
    /// A string value that is not one of the allowed words.
    #[error("= \"{value}\" is not one of {expected}")]
    UnknownValue {
        /// The value found.
        value: String,
        /// The allowed values.
        expected: &'static str,
    },
    /// A step `kind` the schema does not know.
    #[error("= \"{kind}\" is not a step kind; expected {expected}")]
    UnknownStepKind {
        /// The kind found.
        kind: String,
        /// The step kinds.
        expected: &'static str,
    },
    /// A trigger `kind` the schema does not know.
    #[error("= \"{kind}\" is not a trigger kind; expected {expected}")]
    UnknownTriggerKind {
        /// The kind found.
        kind: String,
        /// The trigger kinds.
        expected: &'static str,
    },
    /// An `[[on_abort]]` `action` the schema does not know.
    #[error("= \"{action}\" is not an abort action; expected {expected}")]
    UnknownAbortAction {
        /// The action found.
        action: String,
        /// The actions.
        expected: &'static str,
    },
    /// `travel_min_mm` at or above `travel_max_mm`.
    #[error("= {max_mm} mm must be above travel_min_mm = {min_mm} mm")]
    TravelWindowInverted {
        /// The lower limit (mm).
        min_mm: f64,
        /// The upper limit (mm).
        max_mm: f64,
    },
    /// A step's travel limit outside the global travel window.
    #[error("= {value_mm} mm lies outside the global travel window {min_mm}…{max_mm} mm")]
    StepLimitOutsideWindow {
        /// The step's limit (mm).
        value_mm: f64,
        /// Global travel_min_mm.
        min_mm: f64,
        /// Global travel_max_mm.
        max_mm: f64,
    },
    /// A position the procedure can reach (in the worst case) lies outside a travel window.
    #[error(
        "takes the tool to {what} {lo_mm:.4}…{hi_mm:.4} mm, outside the travel window {min_mm}…{max_mm} mm"
    )]
    OutsideWindow {
        /// Which position (`the end of step \`x\``, ...).
        what: String,
        /// Lowest position reachable (mm).
        lo_mm: f64,
        /// Highest position reachable (mm).
        hi_mm: f64,
        /// The window's lower limit (mm).
        min_mm: f64,
        /// The window's upper limit (mm).
        max_mm: f64,
    },
    /// The procedure's travel window reaches beyond the stage's own travel (`TMN?`/`TMX?`).
    #[error("= {value_mm} mm lies outside the stage's travel TMN {tmn_mm} … TMX {tmx_mm} mm")]
    OutsideStageTravel {
        /// The procedure's limit (mm).
        value_mm: f64,
        /// The stage's lower travel limit (mm).
        tmn_mm: f64,
        /// The stage's upper travel limit (mm).
        tmx_mm: f64,
    },
    /// A step's velocity above the global velocity limit.
    #[error("= {velocity_mm_s} mm/s exceeds velocity_max_mm_s = {limit_mm_s} mm/s")]
    VelocityAboveLimit {
        /// The step's velocity (mm/s).
        velocity_mm_s: f64,
        /// The limit (mm/s).
        limit_mm_s: f64,
    },
    /// A smooth move whose peak reference velocity exceeds the velocity limit.
    #[error(
        "makes step `{step}` peak at {peak_mm_s:.3} mm/s (minimum jerk: 1.875·{distance_mm:.4} mm / {duration_s} s{}), above velocity_max_mm_s = {limit_mm_s} mm/s",
        if *entry_mm_s != 0.0 { format!(", entered at {entry_mm_s} mm/s") } else { String::new() }
    )]
    PeakVelocityAboveLimit {
        /// The step's name.
        step: String,
        /// The peak |x_d'| (mm/s).
        peak_mm_s: f64,
        /// The largest |distance| of the move (mm).
        distance_mm: f64,
        /// The move's duration (s).
        duration_s: f64,
        /// The entry velocity of the worst case (mm/s).
        entry_mm_s: f64,
        /// The limit (mm/s).
        limit_mm_s: f64,
    },
    /// A smooth move whose peak reference acceleration exceeds the acceleration limit.
    #[error(
        "makes step `{step}` peak at {peak_mm_s2:.1} mm/s², above acceleration_max_mm_s2 = {limit_mm_s2} mm/s²"
    )]
    PeakAccelerationAboveLimit {
        /// The step's name.
        step: String,
        /// The peak |x_d''| (mm/s²).
        peak_mm_s2: f64,
        /// The limit (mm/s²).
        limit_mm_s2: f64,
    },
    /// A trigger force at or above the force limit: the limit would abort first.
    #[error(
        "= {force_n} N is not below force_max_n = {limit_n} N (the force limit would abort first)"
    )]
    TriggerForceAtLimit {
        /// The trigger's force (N).
        force_n: f64,
        /// The limit (N).
        limit_n: f64,
    },
    /// A per-step sensor-loss tolerance looser than the global one.
    #[error("= {samples} samples is looser than the global sensor_loss_samples = {global}")]
    ToleranceAboveGlobal {
        /// The step's tolerance.
        samples: u32,
        /// The global tolerance.
        global: u32,
    },
    /// The worst-case durations of the steps add up to more than the total time.
    #[error(
        "= {limit_s} s is shorter than the steps take in the worst case: {worst_s:.3} s ({breakdown})"
    )]
    TotalTimeExceeded {
        /// The total time limit (s).
        limit_s: f64,
        /// The sum of the steps' timeouts and durations (s).
        worst_s: f64,
        /// Per step, `name duration`.
        breakdown: String,
    },
    /// The step list is empty or absent.
    #[error("lists no steps: a procedure needs at least one [[steps]] table")]
    NoSteps,
    /// More steps than the sequencer holds.
    #[error("lists {count} steps; at most {max} are allowed")]
    TooManySteps {
        /// Steps given.
        count: usize,
        /// The most allowed.
        max: usize,
    },
    /// More triggers on one step than the sequencer evaluates.
    #[error("lists {count} triggers (with `until`); at most {max} per step are allowed")]
    TooManyTriggers {
        /// Triggers given.
        count: usize,
        /// The most allowed.
        max: usize,
    },
    /// Two steps with the same name.
    #[error("= \"{name}\" repeats the name of step {first}")]
    DuplicateStepName {
        name: String,
        /// 1-based number of the first step with it.
        first: usize,
    },
    /// A text that must say something is empty.
    #[error("must not be empty")]
    Empty,
    /// A trigger that aborts must say why.
    #[error("is missing: a trigger with then = \"abort\" must give the reason it aborts")]
    AbortWithoutReason,
    /// The `until` of an approach can only end the approach (next) or the procedure (complete).
    #[error(
        "= \"{then}\" is not allowed for an approach's `until`; expected \"next\" or \"complete\""
    )]
    UntilMustAdvance {
        /// The value found.
        then: String,
    },
    /// The on_abort sequence must cut the drive first.
    #[error("= \"{action}\" cannot come first: on_abort must begin with \"output_zero\"")]
    OnAbortMustStartWithOutputZero {
        /// The first action found.
        action: String,
    },
    /// A retract in on_abort must be its last action.
    #[error("= \"retract\" must be the last on_abort action")]
    RetractNotLast,
}

/// A problem with one key of a procedure, found in the model (no file).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{context}: key `{key}` {problem}")]
pub struct ValidationError {
    /// The table the key belongs to.
    pub scope: Scope,
    /// The key (a key of the schema).
    pub key: &'static str,
    /// The table, in words (`step 2 "myringotomy"`).
    pub context: String,
    /// What is wrong.
    pub problem: Box<Problem>,
    /// Another key the problem involves (the other end of a contradiction).
    pub related: Option<(Scope, &'static str)>,
}

/// Why a procedure file was refused.
#[derive(Debug, thiserror::Error)]
pub enum ProcedureError {
    /// The file cannot be read.
    #[error("{}: cannot read the procedure: {source}", file.display())]
    Io {
        file: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file was read and refused; `line` and `key` say where.
    #[error("{}", Located(self))]
    Invalid {
        file: PathBuf,
        /// 1-based line of the key (of its table when the key is missing).
        line: usize,
        /// 1-based column.
        column: usize,
        /// The key (bare, as written).
        key: String,
        /// The table the key belongs to, in words.
        context: String,
        /// What is wrong.
        problem: Box<Problem>,
        /// The line of the other key the problem involves, if any.
        related_line: Option<usize>,
    },
}

impl ProcedureError {
    /// The line of the key the error names (None for I/O errors).
    pub fn line(&self) -> Option<usize> {
        match self {
            ProcedureError::Invalid { line, .. } => Some(*line),
            ProcedureError::Io { .. } => None,
        }
    }

    /// The key the error names (None for I/O errors).
    pub fn key(&self) -> Option<&str> {
        match self {
            ProcedureError::Invalid { key, .. } => Some(key),
            ProcedureError::Io { .. } => None,
        }
    }

    /// What is wrong (None for I/O errors).
    pub fn problem(&self) -> Option<&Problem> {
        match self {
            ProcedureError::Invalid { problem, .. } => Some(problem.as_ref()),
            ProcedureError::Io { .. } => None,
        }
    }
}

/// Formats `file: line N: key `k` (context) problem[; see line M]`.
struct Located<'a>(&'a ProcedureError);

impl fmt::Display for Located<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let ProcedureError::Invalid {
            file,
            line,
            key,
            context,
            problem,
            related_line,
            ..
        } = self.0
        else {
            return Ok(());
        };
        write!(f, "{}: line {line}: ", file.display())?;
        if let Problem::Syntax { message } = problem.as_ref() {
            return write!(f, "not valid TOML: {message}");
        }
        write!(f, "key `{key}` ")?;
        // These problems name their table themselves.
        let names_table = matches!(
            problem.as_ref(),
            Problem::UnknownKey { .. } | Problem::Missing { .. } | Problem::OneOfMissing { .. }
        );
        if !context.is_empty() && !names_table {
            write!(f, "({context}) ")?;
        }
        write!(f, "{problem}")?;
        if let Some(other) = related_line
            && other != line
        {
            write!(f, "; see line {other}")?;
        }
        Ok(())
    }
}

/// The table of `scope`, in words, for messages (`step 2 "myringotomy"`); steps are numbered
/// from 1 as a reader counts them in the file.
pub fn scope_context(scope: Scope, step_name: Option<&str>) -> String {
    let step = |i: usize| match step_name {
        Some(name) if !name.is_empty() => format!("step {} \"{name}\"", i + 1),
        _ => format!("step {}", i + 1),
    };
    match scope {
        Scope::Document => "the top level".to_owned(),
        Scope::Procedure => "[procedure]".to_owned(),
        Scope::Limits => "[limits]".to_owned(),
        Scope::Step(i) => step(i),
        Scope::Until(i) => format!("the `until` of {}", step(i)),
        Scope::Trigger(i, j) => format!("trigger {} of {}", j + 1, step(i)),
        Scope::OnAbort(j) => format!("on_abort action {}", j + 1),
    }
}
