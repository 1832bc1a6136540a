//! Every malformed procedure in `tests/data/procedures/` is refused before any motion, and the
//! message names the file, the exact line and the key. Each file is `valid_minimal.toml` with one
//! defect (its first line says which, and the line is marked `# <- refused here`).

use std::path::PathBuf;

use pum_bridge::surgery::{Problem, Procedure, ProcedureError};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/procedures")
        .join(format!("{name}.toml"))
}

/// Loads `name`, expects a refusal at `line` naming `key`, checks the message, returns the problem.
fn refused(name: &str, line: usize, key: &str) -> Problem {
    let path = fixture(name);
    let error = match Procedure::from_path(&path) {
        Ok(_) => panic!("{name} was accepted"),
        Err(e) => e,
    };
    let message = error.to_string();
    assert_eq!(error.line(), Some(line), "{name}: {message}");
    assert_eq!(error.key(), Some(key), "{name}: {message}");
    assert!(
        message.starts_with(&format!("{}: line {line}: ", path.display())),
        "{name}: {message}"
    );
    if !key.is_empty() {
        assert!(
            message.contains(&format!("key `{key}`")),
            "{name}: {message}"
        );
    }
    // The fixture marks the refused line (when the key is there to mark).
    let text = std::fs::read_to_string(&path).unwrap();
    let marked: Vec<usize> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| l.contains("<- refused here"))
        .map(|(i, _)| i + 1)
        .collect();
    if !marked.is_empty() {
        assert_eq!(
            marked,
            [line],
            "{name}: the marker and the expected line differ"
        );
    }
    error.problem().unwrap().clone()
}

#[test]
fn the_base_fixture_is_valid() {
    Procedure::from_path(fixture("valid_minimal")).unwrap();
}

#[test]
fn not_toml() {
    let p = refused("syntax_error", 24, "");
    assert!(matches!(p, Problem::Syntax { .. }), "{p:?}");
}

#[test]
fn unknown_keys_are_refused_also_nested() {
    let p = refused("unknown_key", 14, "colour");
    let Problem::UnknownKey { allowed, .. } = p else {
        panic!("{p:?}");
    };
    assert!(allowed.contains("`force_max_n`"), "{allowed}");
    let p = refused("unknown_nested_key", 26, "hysteresis_n");
    let Problem::UnknownKey { context, .. } = p else {
        panic!("{p:?}");
    };
    assert!(context.contains("until"), "{context}");
}

#[test]
fn a_key_without_its_unit_gets_the_unit() {
    let p = refused("key_without_unit", 24, "force_above");
    assert_eq!(
        p,
        Problem::KeyWithoutUnit {
            suggestion: "force_above_n".into()
        }
    );
    let message = Procedure::from_path(fixture("key_without_unit"))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("line 24: key `force_above`")
            && message.contains("has no unit; did you mean `force_above_n`?"),
        "{message}"
    );
    let p = refused("wrong_unit", 20, "timeout_ms");
    assert_eq!(
        p,
        Problem::WrongUnit {
            suggestion: "timeout_s".into()
        }
    );
}

#[test]
fn a_missing_key_is_placed_at_its_table() {
    let p = refused("missing_key", 15, "timeout_s");
    assert!(matches!(p, Problem::Missing { .. }), "{p:?}");
    let p = refused("abort_without_reason", 27, "reason");
    assert_eq!(p, Problem::AbortWithoutReason);
}

#[test]
fn nan_and_inf_are_refused() {
    let p = refused("nan_value", 9, "force_max_n");
    assert!(
        matches!(p, Problem::NotFinite { value } if value.is_nan()),
        "{p:?}"
    );
    let p = refused("inf_value", 18, "velocity_mm_s");
    assert_eq!(
        p,
        Problem::NotFinite {
            value: f64::INFINITY
        }
    );
}

#[test]
fn wrong_types_are_refused() {
    let p = refused("wrong_type", 39, "duration_s");
    assert_eq!(
        p,
        Problem::WrongType {
            expected: "a number",
            found: "string"
        }
    );
    let p = refused("fractional_count", 25, "debounce_samples");
    assert!(
        matches!(p, Problem::WrongType { found: "float", .. }),
        "{p:?}"
    );
}

#[test]
fn durations_timeouts_and_velocities_must_be_positive() {
    assert_eq!(
        refused("negative_duration", 39, "duration_s"),
        Problem::NotPositive { value: -0.35 }
    );
    assert_eq!(
        refused("zero_timeout", 20, "timeout_s"),
        Problem::NotPositive { value: 0.0 }
    );
    assert_eq!(
        refused("zero_velocity", 50, "velocity_mm_s"),
        Problem::NotPositive { value: 0.0 }
    );
}

#[test]
fn contradicting_limits_are_refused() {
    assert_eq!(
        refused("travel_inverted", 8, "travel_max_mm"),
        Problem::TravelWindowInverted {
            min_mm: 11.5,
            max_mm: 8.5
        }
    );
    let message = Procedure::from_path(fixture("travel_inverted"))
        .unwrap_err()
        .to_string();
    assert!(message.ends_with("see line 7"), "{message}");
    assert_eq!(
        refused("step_window_outside", 40, "travel_max_mm"),
        Problem::StepLimitOutsideWindow {
            value_mm: 12.0,
            min_mm: 8.5,
            max_mm: 11.5
        }
    );
    assert_eq!(
        refused("step_velocity_above_max", 18, "velocity_mm_s"),
        Problem::VelocityAboveLimit {
            velocity_mm_s: 12.0,
            limit_mm_s: 10.0
        }
    );
    assert_eq!(
        refused("trigger_force_at_limit", 24, "force_above_n"),
        Problem::TriggerForceAtLimit {
            force_n: 0.3,
            limit_n: 0.3
        }
    );
    let p = refused("travel_beyond_window", 19, "max_distance_mm");
    let Problem::OutsideWindow { hi_mm, max_mm, .. } = p else {
        panic!("{p:?}");
    };
    assert!((hi_mm - 12.0).abs() < 1e-12 && max_mm == 11.5, "{hi_mm}");
}

#[test]
fn moves_too_fast_or_too_hard_are_refused() {
    let p = refused("peak_velocity", 39, "duration_s");
    let Problem::PeakVelocityAboveLimit {
        peak_mm_s,
        limit_mm_s,
        ..
    } = p
    else {
        panic!("{p:?}");
    };
    // Entered at rest (the approach's trigger may fire during its ramp): 1.875 · 0.35 / 0.05.
    assert!(
        (peak_mm_s - 1.875 * 0.35 / 0.05).abs() < 1e-6,
        "{peak_mm_s}"
    );
    assert_eq!(limit_mm_s, 10.0);
    let p = refused("peak_acceleration", 39, "duration_s");
    let Problem::PeakAccelerationAboveLimit {
        peak_mm_s2,
        limit_mm_s2,
        ..
    } = p
    else {
        panic!("{p:?}");
    };
    assert!(
        (peak_mm_s2 - 10.0 / 3f64.sqrt() * 0.35 / 0.04).abs() < 1e-3,
        "{peak_mm_s2}"
    );
    assert_eq!(limit_mm_s2, 40.0);
}

#[test]
fn steps_longer_than_the_total_time_are_refused() {
    let p = refused("total_time", 12, "total_time_s");
    let Problem::TotalTimeExceeded {
        limit_s, worst_s, ..
    } = p
    else {
        panic!("{p:?}");
    };
    assert_eq!(limit_s, 3.0);
    // Approach timeout + incision + dwell + the retract from the farthest end (9.0 + 1.8 + 0.35).
    let expected = 2.5 + 0.35 + 0.2 + 1.875 * (1.8 + 0.35) / 2.0;
    assert!((worst_s - expected).abs() < 1e-9, "{worst_s} vs {expected}");
}

#[test]
fn step_lists_must_be_there_and_names_unique() {
    assert_eq!(refused("empty_steps", 2, "steps"), Problem::NoSteps);
    assert_eq!(refused("no_steps", 1, "steps"), Problem::NoSteps);
    assert_eq!(
        refused("duplicate_step_names", 42, "name"),
        Problem::DuplicateStepName {
            name: "myringotomy".into(),
            first: 2
        }
    );
    let message = Procedure::from_path(fixture("duplicate_step_names"))
        .unwrap_err()
        .to_string();
    assert!(message.ends_with("see line 36"), "{message}");
}

#[test]
fn unknown_kinds_and_words_are_refused() {
    let p = refused("unknown_step_kind", 37, "kind");
    assert!(
        matches!(&p, Problem::UnknownStepKind { kind, .. } if kind == "cut"),
        "{p:?}"
    );
    let p = refused("unknown_trigger_kind", 28, "kind");
    assert!(
        matches!(&p, Problem::UnknownTriggerKind { kind, .. } if kind == "force_spike"),
        "{p:?}"
    );
    let p = refused("unknown_then", 32, "then");
    assert!(
        matches!(&p, Problem::UnknownValue { value, .. } if value == "panic"),
        "{p:?}"
    );
    let p = refused("unknown_abort_action", 53, "action");
    assert!(
        matches!(&p, Problem::UnknownAbortAction { action, .. } if action == "pray"),
        "{p:?}"
    );
}

#[test]
fn exclusive_keys_and_on_abort_order() {
    let p = refused("exclusive_keys", 40, "to_mm");
    assert!(matches!(p, Problem::ExclusiveKeys { .. }), "{p:?}");
    let p = refused("on_abort_order", 53, "action");
    assert!(
        matches!(&p, Problem::OnAbortMustStartWithOutputZero { action } if action == "retract"),
        "{p:?}"
    );
}

#[test]
fn an_unreadable_file_names_the_file() {
    let path = fixture("does_not_exist");
    let e = Procedure::from_path(&path).unwrap_err();
    assert!(matches!(e, ProcedureError::Io { .. }));
    assert!(e.to_string().contains("does_not_exist.toml"), "{e}");
}

#[test]
fn every_fixture_is_covered() {
    // A new fixture must get its expectation above.
    let covered = [
        "valid_minimal",
        "syntax_error",
        "unknown_key",
        "unknown_nested_key",
        "key_without_unit",
        "wrong_unit",
        "missing_key",
        "abort_without_reason",
        "nan_value",
        "inf_value",
        "wrong_type",
        "fractional_count",
        "negative_duration",
        "zero_timeout",
        "zero_velocity",
        "travel_inverted",
        "step_window_outside",
        "step_velocity_above_max",
        "trigger_force_at_limit",
        "travel_beyond_window",
        "peak_velocity",
        "peak_acceleration",
        "total_time",
        "empty_steps",
        "no_steps",
        "duplicate_step_names",
        "unknown_step_kind",
        "unknown_trigger_kind",
        "unknown_then",
        "unknown_abort_action",
        "exclusive_keys",
        "on_abort_order",
    ];
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/procedures");
    let mut found: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    found.sort();
    let mut expected: Vec<String> = covered.iter().map(|s| s.to_string()).collect();
    expected.sort();
    assert_eq!(found, expected);
}
