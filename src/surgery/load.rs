//! The procedure schema: TOML text → [`Procedure`], then the model's own validation
//! ([`Procedure::plan`] at the declared start), each error mapped back to its file line.
//!
//! In every table the keys are first read as options and the table is checked for keys it does
//! not know, and only then are required keys demanded: `force_above = 0.03` must read "has no
//! unit; did you mean `force_above_n`?", not "`force_above_n` is missing".

use std::collections::HashMap;
use std::path::Path;

use toml::de::DeTable;

use super::error::{Problem, ProcedureError, Scope, ValidationError, scope_context};
use super::procedure::{
    AbortAction, Approach, Condition, Dwell, Limits, Move, MoveTarget, OnAbort, PositionTarget,
    Procedure, ProcedureStep, Retract, RetractPace, RetractTarget, StepKind, Then, Trigger,
};
use super::table_reader::{KeyOffsets, Source, TableReader};

const STEP_KINDS: &str = "\"approach\", \"move\", \"dwell\" or \"retract\"";
const TRIGGER_KINDS: &str = "\"force_above\", \"force_below\", \"force_drop\", \"position_reached\", \"timeout\" or \"sensor_loss\"";
const THEN_VALUES: &str = "\"next\", \"abort\", \"complete\" or \"record\"";
const ABORT_ACTIONS: &str = "\"output_zero\", \"stop_all\", \"hold\" or \"retract\"";

/// Where things are in the file, to place the model's validation errors.
struct SourceMap {
    keys: KeyOffsets,
    headers: HashMap<Scope, usize>,
}

impl SourceMap {
    fn offset(&self, scope: Scope, key: &str) -> usize {
        self.keys
            .get(&(scope, key.to_owned()))
            .or_else(|| self.headers.get(&scope))
            .copied()
            .unwrap_or(0)
    }
}

/// Parses `text` (named `file` in messages) and validates it.
pub(crate) fn load(text: &str, file: &Path) -> Result<Procedure, ProcedureError> {
    let source = Source { text, file };
    let doc = DeTable::parse(text).map_err(|e| {
        let at = e.span().map_or(0, |s| s.start);
        source.error(
            at,
            "",
            "",
            Problem::Syntax {
                message: e.message().to_owned(),
            },
        )
    })?;
    let mut map = SourceMap {
        keys: KeyOffsets::new(),
        headers: HashMap::new(),
    };
    let procedure = read_document(source, doc.get_ref(), &mut map)?;
    match procedure.plan(procedure.start_mm) {
        Ok(_) => Ok(procedure),
        Err(e) => Err(place(source, &map, e)),
    }
}

/// A model validation error at the line of its key.
fn place(source: Source<'_>, map: &SourceMap, e: ValidationError) -> ProcedureError {
    let at = map.offset(e.scope, e.key);
    let related_line = e
        .related
        .as_ref()
        .map(|(scope, key)| source.line_column(map.offset(*scope, key)).0);
    match source.error(at, e.key, &e.context, *e.problem) {
        ProcedureError::Invalid {
            file,
            line,
            column,
            key,
            context,
            problem,
            ..
        } => ProcedureError::Invalid {
            file,
            line,
            column,
            key,
            context,
            problem,
            related_line,
        },
        other => other,
    }
}

fn read_document(
    source: Source<'_>,
    doc: &DeTable<'_>,
    map: &mut SourceMap,
) -> Result<Procedure, ProcedureError> {
    let offsets = &mut map.keys;
    let mut top = TableReader::new(source, doc, 0, Scope::Document, "the top level".into());
    let procedure = top.table(
        "procedure",
        Scope::Procedure,
        scope_context(Scope::Procedure, None),
        offsets,
    )?;
    let limits = top.table(
        "limits",
        Scope::Limits,
        scope_context(Scope::Limits, None),
        offsets,
    )?;
    let steps = top.array_of_tables("steps", offsets)?;
    let on_abort = top.array_of_tables("on_abort", offsets)?;
    top.finish()?;

    let mut procedure = procedure.ok_or_else(|| top_missing(source, "procedure"))?;
    map.headers.insert(Scope::Procedure, procedure.header_at());
    let name = procedure.string("name", offsets)?;
    let description = procedure.string("description", offsets)?;
    let start_mm = procedure.number("start_mm", offsets)?;
    let procedure_header = procedure.header_at();
    procedure.finish()?;
    let missing = |key: &str| {
        source.error(
            procedure_header,
            key,
            "[procedure]",
            Problem::Missing {
                context: "[procedure]".into(),
            },
        )
    };
    let name = name.ok_or_else(|| missing("name"))?.1;
    let start_mm = start_mm.ok_or_else(|| missing("start_mm"))?;

    let limits = limits.ok_or_else(|| top_missing(source, "limits"))?;
    map.headers.insert(Scope::Limits, limits.header_at());
    let limits = read_limits(limits, offsets)?;

    let Some((steps_at, step_tables)) = steps else {
        return Err(source.error(0, "steps", "the top level", Problem::NoSteps));
    };
    if step_tables.is_empty() {
        return Err(source.error(steps_at, "steps", "the top level", Problem::NoSteps));
    }
    let mut steps = Vec::with_capacity(step_tables.len());
    for (i, (header_at, table)) in step_tables.into_iter().enumerate() {
        steps.push(read_step(source, i, header_at, table, map)?);
    }

    let on_abort = match on_abort {
        None => OnAbort::default(),
        Some((_, tables)) => {
            let mut actions = Vec::with_capacity(tables.len());
            for (j, (header_at, table)) in tables.into_iter().enumerate() {
                map.headers.insert(Scope::OnAbort(j), header_at);
                let reader = TableReader::new(
                    source,
                    table,
                    header_at,
                    Scope::OnAbort(j),
                    scope_context(Scope::OnAbort(j), None),
                );
                actions.push(read_abort_action(reader, &mut map.keys)?);
            }
            OnAbort { actions }
        }
    };

    Ok(Procedure {
        name,
        description: description.map(|(_, d)| d),
        start_mm,
        limits,
        steps,
        on_abort,
    })
}

fn top_missing(source: Source<'_>, key: &str) -> ProcedureError {
    source.error(
        0,
        key,
        "the top level",
        Problem::Missing {
            context: format!("the file (a [{key}] table is required)"),
        },
    )
}

/// `value.ok_or(missing key)` for a reader.
fn require<T>(
    reader: &TableReader<'_, '_>,
    key: &str,
    value: Option<T>,
) -> Result<T, ProcedureError> {
    value.ok_or_else(|| reader.missing(key))
}

fn read_limits(
    mut r: TableReader<'_, '_>,
    offsets: &mut KeyOffsets,
) -> Result<Limits, ProcedureError> {
    let travel_min_mm = r.number("travel_min_mm", offsets)?;
    let travel_max_mm = r.number("travel_max_mm", offsets)?;
    let force_max_n = r.number("force_max_n", offsets)?;
    let velocity_max_mm_s = r.number("velocity_max_mm_s", offsets)?;
    let acceleration_max_mm_s2 = r.number("acceleration_max_mm_s2", offsets)?;
    let total_time_s = r.number("total_time_s", offsets)?;
    let sensor_loss_samples = r.count("sensor_loss_samples", offsets)?;
    r.finish()?;
    Ok(Limits {
        travel_min_mm: require(&r, "travel_min_mm", travel_min_mm)?,
        travel_max_mm: require(&r, "travel_max_mm", travel_max_mm)?,
        force_max_n: require(&r, "force_max_n", force_max_n)?,
        velocity_max_mm_s: require(&r, "velocity_max_mm_s", velocity_max_mm_s)?,
        acceleration_max_mm_s2: require(&r, "acceleration_max_mm_s2", acceleration_max_mm_s2)?,
        total_time_s: require(&r, "total_time_s", total_time_s)?,
        sensor_loss_samples: require(&r, "sensor_loss_samples", sensor_loss_samples)?,
    })
}

/// Exactly one of two optional values: `Ok(a)` or `Err(b)`.
fn one_of<A, B>(
    r: &TableReader<'_, '_>,
    offsets: &KeyOffsets,
    (a_key, a): (&'static str, Option<A>),
    (b_key, b): (&'static str, Option<B>),
) -> Result<Result<A, B>, ProcedureError> {
    match (a, b) {
        (Some(a), None) => Ok(Ok(a)),
        (None, Some(b)) => Ok(Err(b)),
        (Some(_), Some(_)) => {
            let at = offsets
                .get(&(r.scope(), b_key.to_owned()))
                .copied()
                .unwrap_or(r.header_at());
            Err(r.error_at(
                at,
                b_key,
                Problem::ExclusiveKeys {
                    others: format!("`{a_key}`"),
                },
            ))
        }
        (None, None) => Err(r.error_at(
            r.header_at(),
            a_key,
            Problem::OneOfMissing {
                others: format!("`{b_key}`"),
                context: r.context().to_owned(),
            },
        )),
    }
}

fn read_step(
    source: Source<'_>,
    i: usize,
    header_at: usize,
    table: &DeTable<'_>,
    map: &mut SourceMap,
) -> Result<ProcedureStep, ProcedureError> {
    map.headers.insert(Scope::Step(i), header_at);
    let offsets = &mut map.keys;
    // The name first, so that every message about this step can name it.
    let peeked_name = table.get("name").and_then(|v| v.get_ref().as_str());
    let mut r = TableReader::new(
        source,
        table,
        header_at,
        Scope::Step(i),
        scope_context(Scope::Step(i), peeked_name),
    );
    let step_name = r.string("name", offsets)?.map(|(_, n)| n);
    let kind = r.string("kind", offsets)?;
    let travel_min_mm = r.number("travel_min_mm", offsets)?;
    let travel_max_mm = r.number("travel_max_mm", offsets)?;
    let trigger_tables = r.array_of_tables("triggers", offsets)?;
    let kind_at = kind.as_ref().map(|(at, _)| *at);
    let kind_word = kind.map(|(_, k)| k);

    let kind = match kind_word.as_deref() {
        Some("approach") => {
            let velocity_mm_s = r.number("velocity_mm_s", offsets)?;
            let ramp_s = r.number("ramp_s", offsets)?;
            let max_distance_mm = r.number("max_distance_mm", offsets)?;
            let timeout_s = r.number("timeout_s", offsets)?;
            let until = r.table(
                "until",
                Scope::Until(i),
                scope_context(Scope::Until(i), step_name.as_deref()),
                offsets,
            )?;
            r.finish()?;
            let until = require(&r, "until", until)?;
            map.headers.insert(Scope::Until(i), until.header_at());
            let until = read_trigger(until, true, offsets)?;
            StepKind::Approach(Approach {
                velocity_mm_s: require(&r, "velocity_mm_s", velocity_mm_s)?,
                ramp_s: ramp_s.unwrap_or(Approach::DEFAULT_RAMP_S),
                max_distance_mm: require(&r, "max_distance_mm", max_distance_mm)?,
                timeout_s: require(&r, "timeout_s", timeout_s)?,
                until,
            })
        }
        Some("move") => {
            let distance_mm = r.number("distance_mm", offsets)?;
            let to_mm = r.number("to_mm", offsets)?;
            let duration_s = r.number("duration_s", offsets)?;
            r.finish()?;
            let target = match one_of(&r, offsets, ("distance_mm", distance_mm), ("to_mm", to_mm))?
            {
                Ok(distance_mm) => MoveTarget::By { distance_mm },
                Err(position_mm) => MoveTarget::To { position_mm },
            };
            StepKind::Move(Move {
                target,
                duration_s: require(&r, "duration_s", duration_s)?,
            })
        }
        Some("dwell") => {
            let duration_s = r.number("duration_s", offsets)?;
            r.finish()?;
            StepKind::Dwell(Dwell {
                duration_s: require(&r, "duration_s", duration_s)?,
            })
        }
        Some("retract") => {
            let to = r.string("to", offsets)?;
            let distance_mm = r.number("distance_mm", offsets)?;
            let velocity_mm_s = r.number("velocity_mm_s", offsets)?;
            let duration_s = r.number("duration_s", offsets)?;
            r.finish()?;
            let target = match one_of(&r, offsets, ("to", to), ("distance_mm", distance_mm))? {
                Ok((_, word)) if word == "start" => RetractTarget::Start,
                Ok((at, word)) => {
                    return Err(r.error_at(
                        at,
                        "to",
                        Problem::UnknownValue {
                            value: word,
                            expected: "\"start\" (or give `distance_mm` instead)",
                        },
                    ));
                }
                Err(distance_mm) => RetractTarget::By { distance_mm },
            };
            let pace = match one_of(
                &r,
                offsets,
                ("velocity_mm_s", velocity_mm_s),
                ("duration_s", duration_s),
            )? {
                Ok(velocity_mm_s) => RetractPace::Velocity { velocity_mm_s },
                Err(duration_s) => RetractPace::Duration { duration_s },
            };
            StepKind::Retract(Retract { target, pace })
        }
        Some(other) => {
            return Err(r.error_at(
                kind_at.unwrap_or(header_at),
                "kind",
                Problem::UnknownStepKind {
                    kind: other.to_owned(),
                    expected: STEP_KINDS,
                },
            ));
        }
        None => {
            r.finish()?;
            return Err(r.missing("kind"));
        }
    };
    r.finish()?;
    let name = require(&r, "name", step_name)?;

    let mut triggers = Vec::new();
    if let Some((_, tables)) = trigger_tables {
        for (j, (trigger_at, table)) in tables.into_iter().enumerate() {
            let scope = Scope::Trigger(i, j);
            map.headers.insert(scope, trigger_at);
            let reader = TableReader::new(
                source,
                table,
                trigger_at,
                scope,
                scope_context(scope, Some(&name)),
            );
            triggers.push(read_trigger(reader, false, &mut map.keys)?);
        }
    }
    Ok(ProcedureStep {
        name,
        kind,
        travel_min_mm,
        travel_max_mm,
        triggers,
    })
}

/// A trigger table; `until` makes `then` optional (default "next").
fn read_trigger(
    mut r: TableReader<'_, '_>,
    until: bool,
    offsets: &mut KeyOffsets,
) -> Result<Trigger, ProcedureError> {
    let kind = r.string("kind", offsets)?;
    let then = r.string("then", offsets)?;
    let reason = r.string("reason", offsets)?;
    let Some((kind_at, kind)) = kind else {
        r.finish()?;
        return Err(r.missing("kind"));
    };
    let condition = match kind.as_str() {
        "force_above" | "force_below" => {
            let key = if kind == "force_above" {
                "force_above_n"
            } else {
                "force_below_n"
            };
            let force_n = r.number(key, offsets)?;
            let debounce_samples = r.count("debounce_samples", offsets)?;
            r.finish()?;
            let force_n = require(&r, key, force_n)?;
            let debounce_samples = debounce_samples.unwrap_or(1);
            if kind == "force_above" {
                Condition::ForceAbove {
                    force_above_n: force_n,
                    debounce_samples,
                }
            } else {
                Condition::ForceBelow {
                    force_below_n: force_n,
                    debounce_samples,
                }
            }
        }
        "force_drop" => {
            let drop_percent = r.number("drop_percent", offsets)?;
            let within_ms = r.number("within_ms", offsets)?;
            let from_at_least_n = r.number("from_at_least_n", offsets)?;
            r.finish()?;
            Condition::ForceDrop {
                drop_percent: require(&r, "drop_percent", drop_percent)?,
                within_ms: require(&r, "within_ms", within_ms)?,
                from_at_least_n: require(&r, "from_at_least_n", from_at_least_n)?,
            }
        }
        "position_reached" => {
            let position_mm = r.number("position_mm", offsets)?;
            let distance_mm = r.number("distance_mm", offsets)?;
            r.finish()?;
            let target = match one_of(
                &r,
                offsets,
                ("position_mm", position_mm),
                ("distance_mm", distance_mm),
            )? {
                Ok(position_mm) => PositionTarget::Absolute { position_mm },
                Err(distance_mm) => PositionTarget::Relative { distance_mm },
            };
            Condition::PositionReached { target }
        }
        "timeout" => {
            let after_s = r.number("after_s", offsets)?;
            r.finish()?;
            Condition::Timeout {
                after_s: require(&r, "after_s", after_s)?,
            }
        }
        "sensor_loss" => {
            let tolerance_samples = r.count("tolerance_samples", offsets)?;
            r.finish()?;
            Condition::SensorLoss {
                tolerance_samples: tolerance_samples.unwrap_or(0),
            }
        }
        other => {
            return Err(r.error_at(
                kind_at,
                "kind",
                Problem::UnknownTriggerKind {
                    kind: other.to_owned(),
                    expected: TRIGGER_KINDS,
                },
            ));
        }
    };
    r.finish()?;
    let then = match then {
        None if until => Then::Next,
        None => return Err(r.missing("then")),
        Some((at, word)) => match word.as_str() {
            "next" => Then::Next,
            "abort" => Then::Abort,
            "complete" => Then::Complete,
            "record" => Then::Record,
            _ => {
                return Err(r.error_at(
                    at,
                    "then",
                    Problem::UnknownValue {
                        value: word,
                        expected: THEN_VALUES,
                    },
                ));
            }
        },
    };
    r.finish()?;
    Ok(Trigger {
        condition,
        then,
        reason: reason.map(|(_, text)| text),
    })
}

fn read_abort_action(
    mut r: TableReader<'_, '_>,
    offsets: &mut KeyOffsets,
) -> Result<AbortAction, ProcedureError> {
    let action = r.string("action", offsets)?;
    let Some((at, action)) = action else {
        r.finish()?;
        return Err(r.missing("action"));
    };
    let parsed = match action.as_str() {
        "output_zero" => AbortAction::OutputZero,
        "stop_all" => AbortAction::StopAll,
        "hold" => {
            let duration_s = r.number("duration_s", offsets)?;
            r.finish()?;
            AbortAction::Hold {
                duration_s: require(&r, "duration_s", duration_s)?,
            }
        }
        "retract" => {
            let velocity_mm_s = r.number("velocity_mm_s", offsets)?;
            let if_sensors_healthy = r.boolean("if_sensors_healthy", offsets)?;
            r.finish()?;
            AbortAction::Retract {
                velocity_mm_s: require(&r, "velocity_mm_s", velocity_mm_s)?,
                if_sensors_healthy: if_sensors_healthy.unwrap_or(true),
            }
        }
        _ => {
            return Err(r.error_at(
                at,
                "action",
                Problem::UnknownAbortAction {
                    action,
                    expected: ABORT_ACTIONS,
                },
            ));
        }
    };
    r.finish()?;
    Ok(parsed)
}
