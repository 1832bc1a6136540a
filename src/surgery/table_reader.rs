//! Reading one TOML table of a procedure with the line of every key, refusing keys it does not
//! know — with a hint when the key is a known quantity whose unit was left off or changed.
//!
//! Why not serde derive: with `#[serde(tag = "kind")]` (the step kinds) serde buffers the table
//! before it picks the variant, which loses toml's spans — `toml::Spanned` fields then fail
//! ("expected a spanned value") and an unknown key is reported at the `[[steps]]` header instead
//! of its own line (toml 1.2, checked). So the loader walks toml's spanned document
//! ([`toml::de::DeTable`]) itself: every key it asks for is recorded as known, and
//! [`TableReader::finish`] refuses whatever else the table holds, in file order.

use std::path::Path;

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use super::error::{Problem, ProcedureError, Scope};

/// Unit suffixes of the schema's keys, longest first (so `_mm_s2` wins over `_mm_s` and `_mm`).
const UNIT_SUFFIXES: [&str; 8] = [
    "_mm_s2", "_mm_s", "_percent", "_samples", "_mm", "_ms", "_n", "_s",
];

/// The text of the file, to turn byte offsets into lines and columns.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Source<'a> {
    pub(crate) text: &'a str,
    pub(crate) file: &'a Path,
}

impl Source<'_> {
    /// 1-based (line, column) of a byte offset.
    pub(crate) fn line_column(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let column = before.rfind('\n').map_or(offset, |nl| offset - nl - 1) + 1;
        (line, column)
    }

    /// The error for `key` at byte offset `at`.
    pub(crate) fn error(
        &self,
        at: usize,
        key: &str,
        context: &str,
        problem: Problem,
    ) -> ProcedureError {
        let (line, column) = self.line_column(at);
        ProcedureError::Invalid {
            file: self.file.to_path_buf(),
            line,
            column,
            key: key.to_owned(),
            context: context.to_owned(),
            problem: Box::new(problem),
            related_line: None,
        }
    }
}

/// Where each key was read: (scope, key) → byte offset of the key.
pub(crate) type KeyOffsets = std::collections::HashMap<(Scope, String), usize>;

/// The elements of an array of tables, each with the offset of its header.
pub(crate) type TableList<'a, 'i> = Vec<(usize, &'a DeTable<'i>)>;

/// One table being read.
pub(crate) struct TableReader<'a, 'i> {
    source: Source<'a>,
    table: &'a DeTable<'i>,
    /// Offset of the table's header (`[limits]`, `[[steps]]`, `{` of an inline table).
    header_at: usize,
    scope: Scope,
    context: String,
    known: Vec<&'static str>,
}

impl<'a, 'i> TableReader<'a, 'i> {
    /// A reader of `table`, whose header starts at `header_at`.
    pub(crate) fn new(
        source: Source<'a>,
        table: &'a DeTable<'i>,
        header_at: usize,
        scope: Scope,
        context: String,
    ) -> Self {
        Self {
            source,
            table,
            header_at,
            scope,
            context,
            known: Vec::new(),
        }
    }

    /// The table's scope.
    pub(crate) fn scope(&self) -> Scope {
        self.scope
    }

    /// The table, in words.
    pub(crate) fn context(&self) -> &str {
        &self.context
    }

    /// Offset of the table's header.
    pub(crate) fn header_at(&self) -> usize {
        self.header_at
    }

    /// An error about `key` of this table at `at`.
    pub(crate) fn error_at(&self, at: usize, key: &str, problem: Problem) -> ProcedureError {
        self.source.error(at, key, &self.context, problem)
    }

    /// The error for a required key that is absent: at the table's header.
    pub(crate) fn missing(&self, key: &str) -> ProcedureError {
        self.error_at(
            self.header_at,
            key,
            Problem::Missing {
                context: self.context.clone(),
            },
        )
    }

    fn entry(&mut self, key: &'static str) -> Option<(usize, &'a Spanned<DeValue<'i>>)> {
        if !self.known.contains(&key) {
            self.known.push(key);
        }
        self.table
            .get_key_value(key)
            .map(|(k, v)| (k.span().start, v))
    }

    fn wrong_type(
        &self,
        at: usize,
        key: &str,
        expected: &'static str,
        found: &DeValue<'_>,
    ) -> ProcedureError {
        self.error_at(
            at,
            key,
            Problem::WrongType {
                expected,
                found: found.type_str(),
            },
        )
    }

    /// A number (TOML float or integer), with the offset of its key. NaN and inf are read as
    /// they are; the model's validation refuses them with the key's line.
    pub(crate) fn number(
        &mut self,
        key: &'static str,
        offsets: &mut KeyOffsets,
    ) -> Result<Option<f64>, ProcedureError> {
        let Some((at, value)) = self.entry(key) else {
            return Ok(None);
        };
        offsets.insert((self.scope, key.to_owned()), at);
        let number = match value.get_ref() {
            DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                .ok()
                .map(|n| n as f64),
            other => return Err(self.wrong_type(at, key, "a number", other)),
        };
        number
            .map(Some)
            .ok_or_else(|| self.wrong_type(at, key, "a number", value.get_ref()))
    }

    /// A non-negative integer count (samples).
    pub(crate) fn count(
        &mut self,
        key: &'static str,
        offsets: &mut KeyOffsets,
    ) -> Result<Option<u32>, ProcedureError> {
        let Some((at, value)) = self.entry(key) else {
            return Ok(None);
        };
        offsets.insert((self.scope, key.to_owned()), at);
        let DeValue::Integer(i) = value.get_ref() else {
            return Err(self.wrong_type(at, key, "a whole number of samples", value.get_ref()));
        };
        let n = i64::from_str_radix(i.as_str(), i.radix()).unwrap_or(i64::MAX);
        u32::try_from(n).map(Some).map_err(|_| {
            self.error_at(
                at,
                key,
                Problem::OutOfRange {
                    value: n as f64,
                    requirement: format!("a whole number in 0..={}", u32::MAX),
                },
            )
        })
    }

    /// A string.
    pub(crate) fn string(
        &mut self,
        key: &'static str,
        offsets: &mut KeyOffsets,
    ) -> Result<Option<(usize, String)>, ProcedureError> {
        let Some((at, value)) = self.entry(key) else {
            return Ok(None);
        };
        offsets.insert((self.scope, key.to_owned()), at);
        match value.get_ref() {
            DeValue::String(s) => Ok(Some((at, s.to_string()))),
            other => Err(self.wrong_type(at, key, "a string", other)),
        }
    }

    /// A boolean.
    pub(crate) fn boolean(
        &mut self,
        key: &'static str,
        offsets: &mut KeyOffsets,
    ) -> Result<Option<bool>, ProcedureError> {
        let Some((at, value)) = self.entry(key) else {
            return Ok(None);
        };
        offsets.insert((self.scope, key.to_owned()), at);
        match value.get_ref() {
            DeValue::Boolean(b) => Ok(Some(*b)),
            other => Err(self.wrong_type(at, key, "true or false", other)),
        }
    }

    /// A sub-table (`[a.b]` or `b = { ... }`), read with its own reader.
    pub(crate) fn table(
        &mut self,
        key: &'static str,
        scope: Scope,
        context: String,
        offsets: &mut KeyOffsets,
    ) -> Result<Option<TableReader<'a, 'i>>, ProcedureError> {
        let Some((at, value)) = self.entry(key) else {
            return Ok(None);
        };
        offsets.insert((self.scope, key.to_owned()), at);
        match value.get_ref() {
            DeValue::Table(t) => Ok(Some(TableReader::new(
                self.source,
                t,
                value.span().start.min(at),
                scope,
                context,
            ))),
            other => Err(self.wrong_type(at, key, "a table", other)),
        }
    }

    /// An array of tables (`[[steps]]`): each element with the offset of its header. `Ok(None)`
    /// when the key is absent; the offset of the key comes with the elements.
    pub(crate) fn array_of_tables(
        &mut self,
        key: &'static str,
        offsets: &mut KeyOffsets,
    ) -> Result<Option<(usize, TableList<'a, 'i>)>, ProcedureError> {
        let Some((at, value)) = self.entry(key) else {
            return Ok(None);
        };
        offsets.insert((self.scope, key.to_owned()), at);
        let DeValue::Array(items) = value.get_ref() else {
            return Err(self.wrong_type(at, key, "an array of tables", value.get_ref()));
        };
        let mut tables = Vec::new();
        for item in items.iter() {
            match item.get_ref() {
                DeValue::Table(t) => tables.push((item.span().start, t)),
                other => {
                    return Err(self.wrong_type(
                        item.span().start,
                        key,
                        "an array of tables",
                        other,
                    ));
                }
            }
        }
        Ok(Some((at, tables)))
    }

    /// Refuses the first key (in file order) that no read asked for.
    pub(crate) fn finish(&self) -> Result<(), ProcedureError> {
        let unknown = self
            .table
            .iter()
            .filter(|(k, _)| !self.known.contains(&&**k.get_ref()))
            .min_by_key(|(k, _)| k.span().start);
        let Some((key, _)) = unknown else {
            return Ok(());
        };
        let name: &str = key.get_ref();
        Err(self.error_at(key.span().start, name, self.hint(name)))
    }

    /// The problem of an unknown key `name`: unit left off, wrong unit, typo, or plain unknown.
    fn hint(&self, name: &str) -> Problem {
        if let Some(known) = self.known.iter().find(|k| {
            k.strip_prefix(name)
                .is_some_and(|unit| UNIT_SUFFIXES.contains(&unit))
        }) {
            return Problem::KeyWithoutUnit {
                suggestion: (*known).to_owned(),
            };
        }
        if let Some(base) = strip_unit(name)
            && let Some(known) = self.known.iter().find(|k| strip_unit(k) == Some(base))
        {
            return Problem::WrongUnit {
                suggestion: (*known).to_owned(),
            };
        }
        let suggestion = self
            .known
            .iter()
            .map(|k| (edit_distance(name, k), *k))
            .filter(|(d, _)| *d <= 2)
            .min()
            .map(|(_, k)| k.to_owned());
        Problem::UnknownKey {
            context: self.context.clone(),
            allowed: self
                .known
                .iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", "),
            suggestion,
        }
    }
}

/// The key without its unit suffix, if it has one.
fn strip_unit(key: &str) -> Option<&str> {
    UNIT_SUFFIXES
        .iter()
        .find_map(|unit| key.strip_suffix(unit))
        .filter(|base| !base.is_empty())
}

/// Levenshtein distance, for "did you mean" on typos.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = if ca == *cb {
                diagonal
            } else {
                1 + diagonal.min(above).min(row[j])
            };
            diagonal = above;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<(), ProcedureError> {
        let doc = DeTable::parse(text).unwrap();
        let source = Source {
            text,
            file: Path::new("t.toml"),
        };
        let mut offsets = KeyOffsets::new();
        let mut r = TableReader::new(source, doc.get_ref(), 0, Scope::Limits, "[limits]".into());
        r.number("force_max_n", &mut offsets)?;
        r.number("timeout_s", &mut offsets)?;
        r.number("velocity_max_mm_s", &mut offsets)?;
        r.count("debounce_samples", &mut offsets)?;
        r.finish()
    }

    fn problem(text: &str) -> (usize, String, Problem) {
        match read(text).unwrap_err() {
            ProcedureError::Invalid {
                line, key, problem, ..
            } => (line, key, *problem),
            other => panic!("{other}"),
        }
    }

    #[test]
    fn a_key_without_its_unit_gets_the_unit_hint() {
        let (line, key, p) = problem("force_max_n = 0.3\n\nforce_max = 0.3\n");
        assert_eq!((line, key.as_str()), (3, "force_max"));
        assert_eq!(
            p,
            Problem::KeyWithoutUnit {
                suggestion: "force_max_n".into()
            }
        );
        let (_, _, p) = problem("velocity_max = 3\n");
        assert_eq!(
            p,
            Problem::KeyWithoutUnit {
                suggestion: "velocity_max_mm_s".into()
            }
        );
    }

    #[test]
    fn a_key_in_another_unit_gets_the_schema_unit() {
        let (_, key, p) = problem("timeout_ms = 300\n");
        assert_eq!(key, "timeout_ms");
        assert_eq!(
            p,
            Problem::WrongUnit {
                suggestion: "timeout_s".into()
            }
        );
    }

    #[test]
    fn typos_and_strangers_are_refused_in_file_order() {
        let (line, key, p) = problem("b_unknown = 1\nforce_mx_n = 1\n");
        assert_eq!((line, key.as_str()), (1, "b_unknown"));
        assert!(
            matches!(
                p,
                Problem::UnknownKey {
                    suggestion: None,
                    ..
                }
            ),
            "{p:?}"
        );
        let (_, _, p) = problem("force_mx_n = 1\n");
        assert!(
            matches!(&p, Problem::UnknownKey { suggestion: Some(s), .. } if s == "force_max_n"),
            "{p:?}"
        );
        assert!(read("force_max_n = 0.3\ntimeout_s = 2\n").is_ok());
    }

    #[test]
    fn types_are_checked() {
        let (_, key, p) = problem("timeout_s = \"2 s\"\n");
        assert_eq!(key, "timeout_s");
        assert_eq!(
            p,
            Problem::WrongType {
                expected: "a number",
                found: "string"
            }
        );
        let (_, _, p) = problem("debounce_samples = 2.5\n");
        assert!(matches!(p, Problem::WrongType { .. }), "{p:?}");
        let (_, _, p) = problem("debounce_samples = -1\n");
        assert!(matches!(p, Problem::OutOfRange { .. }), "{p:?}");
    }

    #[test]
    fn lines_and_columns() {
        let s = Source {
            text: "ab\ncd\n",
            file: Path::new("x"),
        };
        assert_eq!(s.line_column(0), (1, 1));
        assert_eq!(s.line_column(4), (2, 2));
    }

    #[test]
    fn edit_distance_counts_edits() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "ab"), 2);
        assert_eq!(edit_distance("same", "same"), 0);
    }
}
