//! A configuration [`Document`]: TOML as the user wrote it, edited by [`Override`]s (`--set`,
//! study axes, Python keywords), parsed into its spec type with every error located where the
//! value came from — a line and column of the file, or the argument that set it.
//!
//! An override may name a key the file leaves at its default (`render.msaa` with no `[render]`
//! table, `uavs[0].camera.distortion`): the tables on its way are filled in from the resolved
//! document (the spec with every default), so the edit means exactly what writing it in the file
//! would. A key the spec does not have is refused by the spec's parser, with the valid names of
//! that table, nearest first.

use std::ops::Range;

use serde::Serialize;
use serde::de::DeserializeOwned;
use toml::de::{DeTable, DeValue};

use super::error::{ConfigError, Invalid, Origin};
use super::key_path::{KeyPath, Segment, nearest};
use super::source::{clip, line_column};

/// A value written at a key path, and who wrote it.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Where.
    pub key: KeyPath,
    /// What (a TOML value).
    pub value: toml::Value,
    /// Who: the argument or the place in a file, for messages.
    pub origin: Origin,
}

impl Override {
    /// `KEY=VALUE` as `--set` takes it. VALUE is a TOML value (`70`, `1e-3`, `[0.1, 0, 0, 0]`,
    /// `"inner-loop"`, `true`, `{ class = "cv", … }`); text that is not one and does not start
    /// like one (`[`, `{`, a quote) is taken as a bare string, so `route=crosstown` works.
    pub fn parse_assignment(text: &str) -> Result<Self, ConfigError> {
        let origin = Origin::Argument(format!("--set {}", clip(text)));
        let refuse = |problem: String| ConfigError::At {
            at: origin.clone(),
            key: KeyPath::root(),
            problem,
            cause: None,
        };
        let Some((key, value)) = text.split_once('=') else {
            return Err(refuse(
                "expected KEY=VALUE, e.g. `--set uavs[0].altitude_m=70`".into(),
            ));
        };
        let key: KeyPath = key.trim().parse().map_err(|e| refuse(format!("{e}")))?;
        let value = parse_value(value.trim()).map_err(|problem| ConfigError::At {
            at: origin.clone(),
            key: key.clone(),
            problem,
            cause: None,
        })?;
        Ok(Self { key, value, origin })
    }
}

/// A TOML value written on its own (the right-hand side of `KEY=VALUE`).
pub fn parse_value(text: &str) -> Result<toml::Value, String> {
    match toml::from_str::<toml::Table>(&format!("v = {text}")) {
        Ok(mut t) => t
            .remove("v")
            .ok_or_else(|| format!("`{}` is not a value", clip(text))),
        Err(_) if !text.starts_with(['[', '{', '"', '\'']) && !text.is_empty() => {
            Ok(toml::Value::String(text.to_string()))
        }
        Err(e) => Err(format!(
            "`{}` is not a TOML value: {}",
            clip(text),
            e.message().trim()
        )),
    }
}

/// The TOML kind of a value, as a person says it.
pub fn kind_of(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a datetime",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

/// A configuration document and what was done to it.
#[derive(Debug, Clone)]
pub struct Document {
    /// The file as given, or a name in angle brackets for an embedded or default document.
    name: String,
    /// The text as written ("" when nothing was).
    text: String,
    /// Where this document's table sits inside `text` (`analytic` for a study's base table).
    prefix: KeyPath,
    /// The table: the text's, with the overrides applied and the moved keys moved.
    table: toml::Table,
    /// Keys set by overrides, with where each came from, in the order applied.
    overridden: Vec<(KeyPath, Origin)>,
    /// Keys moved from where they were written: (where they are now, where they were written).
    moved: Vec<(KeyPath, KeyPath)>,
}

impl Document {
    /// Parses `text`, the file `name`; a syntax error is located.
    pub fn parse(name: &str, text: &str) -> Result<Self, ConfigError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            let (line, column) = line_column(text, e.span().map_or(0, |s| s.start));
            ConfigError::At {
                at: Origin::File {
                    file: name.to_string(),
                    line,
                    column,
                },
                key: KeyPath::root(),
                problem: clip_message(e.message().trim()),
                cause: None,
            }
        })?;
        Ok(Self::within(name, text, KeyPath::root(), table))
    }

    /// The table at `prefix` of the file `name` whose text is `text`.
    pub fn within(name: &str, text: &str, prefix: KeyPath, table: toml::Table) -> Self {
        Self {
            name: name.to_string(),
            text: text.to_string(),
            prefix,
            table,
            overridden: Vec::new(),
            moved: Vec::new(),
        }
    }

    /// A document nobody wrote: every value its default, named `name` in messages.
    pub fn defaults(name: &str) -> Self {
        Self::within(name, "", KeyPath::root(), toml::Table::new())
    }

    /// The name messages give it.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The text as written.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// The table, overrides applied.
    pub fn table(&self) -> &toml::Table {
        &self.table
    }

    /// Whether the table is still exactly the text's.
    fn pristine(&self) -> bool {
        self.overridden.is_empty() && self.moved.is_empty() && self.prefix.is_root()
    }

    /// Where the value at `key` came from: the last override that set it or a table above it,
    /// else where the file writes it (or the deepest table above it that the file writes).
    pub fn locate(&self, key: &KeyPath) -> Origin {
        self.origin(key, false)
    }

    fn origin(&self, key: &KeyPath, name_not_value: bool) -> Origin {
        if let Some((_, origin)) = self
            .overridden
            .iter()
            .rev()
            .find(|(k, _)| key.starts_with(k))
        {
            return origin.clone();
        }
        if self.text.is_empty() {
            return Origin::Default(self.name.clone());
        }
        let written = self
            .moved
            .iter()
            .find_map(|(now, was)| key.strip_prefix(now).map(|rest| was.join(&rest)))
            .unwrap_or_else(|| key.clone());
        let spans = spans_of(&self.text, &self.prefix.join(&written));
        let offset = if name_not_value {
            spans.name.start
        } else {
            spans.value.start
        };
        let (line, column) = line_column(&self.text, offset);
        Origin::File {
            file: self.name.clone(),
            line,
            column,
        }
    }

    /// A refusal of the value at its key, located.
    pub fn invalid(&self, e: Invalid) -> ConfigError {
        ConfigError::at(self.locate(&e.key), e)
    }

    /// The table parsed into its spec `T`. A type error, an unknown key or a missing one is
    /// located where the offending value came from; an unknown key or variant lists the valid
    /// names, nearest first.
    pub fn typed<T: DeserializeOwned>(&self) -> Result<T, ConfigError> {
        if self.pristine() {
            // The parser's own span is the place; the key path is only for the message.
            return toml::from_str(&self.text).map_err(|e| {
                let (key, _) = key_at(&self.text, e.span());
                let (line, column) = line_column(&self.text, e.span().map_or(0, |s| s.start));
                ConfigError::At {
                    at: Origin::File {
                        file: self.name.clone(),
                        line,
                        column,
                    },
                    key,
                    problem: explain(e.message().trim()),
                    cause: None,
                }
            });
        }
        // Straight from the table; only a refusal pays for writing it out to locate the error.
        if let Ok(spec) = toml::Value::Table(self.table.clone()).try_into() {
            return Ok(spec);
        }
        let text = toml::to_string(&self.table).map_err(|e| {
            self.invalid(Invalid::new(
                KeyPath::root(),
                format!("cannot be written as TOML: {e}"),
            ))
        })?;
        toml::from_str(&text).map_err(|e| {
            let (key, in_name) = key_at(&text, e.span());
            self.parse_error(&key, in_name, e.message())
        })
    }

    fn parse_error(&self, key: &KeyPath, in_name: bool, message: &str) -> ConfigError {
        ConfigError::At {
            at: self.origin(key, in_name),
            key: key.clone(),
            problem: explain(message.trim()),
            cause: None,
        }
    }

    /// Writes `o.value` at `o.key`. Tables on the way that the text does not write are taken
    /// from `resolved` (the spec with every default, as TOML) or made empty; an index must be
    /// inside its array; a scalar must keep the kind of the value it replaces (an integer may
    /// replace a number). Unknown keys are left for [`Document::typed`] to refuse.
    pub fn set(&mut self, o: &Override, resolved: &toml::Value) -> Result<(), SetError> {
        let refuse = |problem: SetProblem| {
            let (problem, wrong_kind) = match problem {
                SetProblem::Path(p) => (p, false),
                SetProblem::Kind(p) => (p, true),
            };
            let e = ConfigError::At {
                at: o.origin.clone(),
                key: o.key.clone(),
                problem,
                cause: None,
            };
            if wrong_kind {
                SetError::Value(e)
            } else {
                SetError::Key(e)
            }
        };
        let Some((last, path)) = o.key.segments().split_last() else {
            return Err(refuse(SetProblem::Path("name a key to set".into())));
        };
        let mut root = toml::Value::Table(std::mem::take(&mut self.table));
        let written = write_at(&mut root, Some(resolved), path, last, &o.value);
        if let toml::Value::Table(t) = root {
            self.table = t;
        }
        written.map_err(refuse)?;
        self.overridden.push((o.key.clone(), o.origin.clone()));
        Ok(())
    }

    /// Moves the top-level keys among `keys` into the table `into` (made if missing), where the
    /// spec expects them: the older, flat spelling of a nested table. A key written both ways
    /// is refused.
    pub fn move_into(&mut self, into: &str, keys: &[&str]) -> Result<(), ConfigError> {
        for &k in keys {
            let Some(v) = self.table.remove(k) else {
                continue;
            };
            let nested = KeyPath::root().key(into).key(k);
            let target = self
                .table
                .entry(into)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            let toml::Value::Table(t) = target else {
                return Err(self.invalid(Invalid::at(into, "expected a table")));
            };
            if t.contains_key(k) {
                return Err(self.invalid(Invalid::new(
                    nested,
                    format!("written twice: as `{k}` and as `{into}.{k}`; keep one"),
                )));
            }
            t.insert(k.to_string(), v);
            self.moved.push((nested, KeyPath::root().key(k)));
        }
        Ok(())
    }

    /// Applies `overrides` in order, each against the resolved form of the document before
    /// any of them (the spec `T` with every default), and parses the result into `T`.
    pub fn apply<T: DeserializeOwned + Serialize>(
        &mut self,
        overrides: &[Override],
    ) -> Result<T, ConfigError> {
        if overrides.is_empty() {
            return self.typed();
        }
        let resolved = resolved_table(&self.typed::<T>()?).map_err(|e| self.invalid(e))?;
        self.apply_resolved(&toml::Value::Table(resolved), overrides)
    }

    /// Applies `overrides` in order against `resolved` (the spec `T` of this document with
    /// every default, as a TOML table, computed once by the caller) and parses the result into
    /// `T`.
    pub fn apply_resolved<T: DeserializeOwned>(
        &mut self,
        resolved: &toml::Value,
        overrides: &[Override],
    ) -> Result<T, ConfigError> {
        for o in overrides {
            self.set(o, resolved).map_err(SetError::into_inner)?;
        }
        self.typed()
    }
}

/// Why an override could not be written.
#[derive(Debug)]
pub enum SetError {
    /// Its key cannot be reached: an index out of range, a scalar on the way.
    Key(ConfigError),
    /// Its value is of another kind than the value it replaces.
    Value(ConfigError),
}

impl SetError {
    /// The located error, whichever it is.
    pub fn into_inner(self) -> ConfigError {
        match self {
            SetError::Key(e) | SetError::Value(e) => e,
        }
    }
}

enum SetProblem {
    Path(String),
    Kind(String),
}

/// A spec with every default, as a TOML table.
pub fn resolved_table(spec: &impl Serialize) -> Result<toml::Table, Invalid> {
    toml::Table::try_from(spec).map_err(|e| {
        Invalid::new(
            KeyPath::root(),
            format!("cannot be represented as TOML: {e}"),
        )
    })
}

/// Descends `path` from `here` (with its resolved counterpart `there`), filling in missing
/// tables, then writes `value` at `last`.
fn write_at(
    here: &mut toml::Value,
    there: Option<&toml::Value>,
    path: &[Segment],
    last: &Segment,
    value: &toml::Value,
) -> Result<(), SetProblem> {
    let Some((seg, rest)) = path.split_first() else {
        return write_last(here, there, last, value);
    };
    let there_next = there.and_then(|t| child(t, seg));
    let next = match (seg, here) {
        (Segment::Key(k), toml::Value::Table(t)) => t.entry(k.clone()).or_insert_with(|| {
            there_next
                .cloned()
                .unwrap_or_else(|| toml::Value::Table(toml::Table::new()))
        }),
        (Segment::Index(i), toml::Value::Array(a)) => {
            let len = a.len();
            a.get_mut(*i)
                .ok_or_else(|| SetProblem::Path(out_of_range(*i, len)))?
        }
        (Segment::Key(k), other) => {
            return Err(SetProblem::Path(format!(
                "a value on the way is {}, it has no key `{}`",
                kind_of(other),
                clip(k)
            )));
        }
        (Segment::Index(i), other) => {
            return Err(SetProblem::Path(format!(
                "a value on the way is {}, not an array to index with [{i}]",
                kind_of(other)
            )));
        }
    };
    write_at(next, there_next, rest, last, value)
}

fn child<'v>(v: &'v toml::Value, seg: &Segment) -> Option<&'v toml::Value> {
    match (seg, v) {
        (Segment::Key(k), toml::Value::Table(t)) => t.get(k),
        (Segment::Index(i), toml::Value::Array(a)) => a.get(*i),
        _ => None,
    }
}

fn out_of_range(i: usize, len: usize) -> String {
    if len == 0 {
        format!("the array is empty; index {i} is out of range")
    } else {
        format!(
            "the array has {len} entries ([0]–[{}]); index {i} is out of range",
            len - 1
        )
    }
}

fn write_last(
    here: &mut toml::Value,
    there: Option<&toml::Value>,
    last: &Segment,
    value: &toml::Value,
) -> Result<(), SetProblem> {
    let slot = match (last, here) {
        (Segment::Key(k), toml::Value::Table(t)) => {
            let old = t.get(k).or(there.and_then(|t| child(t, last)));
            let new = same_kind(old, value).map_err(SetProblem::Kind)?;
            t.insert(k.clone(), new);
            return Ok(());
        }
        (Segment::Index(i), toml::Value::Array(a)) => {
            let len = a.len();
            a.get_mut(*i)
                .ok_or_else(|| SetProblem::Path(out_of_range(*i, len)))?
        }
        (_, other) => {
            return Err(SetProblem::Path(format!(
                "the value above it is {}, not a table or an array",
                kind_of(other)
            )));
        }
    };
    *slot = same_kind(Some(slot), value).map_err(SetProblem::Kind)?;
    Ok(())
}

/// `new` in place of `old`: a scalar keeps its kind (an integer becomes a number where a number
/// was); tables and arrays are left to the spec's parser.
fn same_kind(old: Option<&toml::Value>, new: &toml::Value) -> Result<toml::Value, String> {
    use toml::Value as V;
    let scalar = |v: &V| !matches!(v, V::Array(_) | V::Table(_));
    match (old, new) {
        (Some(V::Float(_)), V::Integer(i)) => Ok(V::Float(*i as f64)),
        (Some(old), new)
            if scalar(old)
                && scalar(new)
                && std::mem::discriminant(old) != std::mem::discriminant(new) =>
        {
            Err(format!(
                "expected {} (as the value it replaces is), got {}",
                kind_of(old),
                kind_of(new)
            ))
        }
        _ => Ok(new.clone()),
    }
}

/// A parser message, kept to a bounded length (it may quote the input).
pub fn clip_message(message: &str) -> String {
    const MAX: usize = 400;
    let mut out: String = message.chars().take(MAX).collect();
    if message.chars().nth(MAX).is_some() {
        out.push('…');
    }
    out
}

/// The parser's message, with the valid names of an unknown key or variant listed nearest
/// first ("unknown field `altitude`; did you mean `altitude_m`? The fields here: …").
pub(crate) fn explain(message: &str) -> String {
    for (lead, what) in [
        ("unknown field `", "fields"),
        ("unknown variant `", "values"),
    ] {
        let Some(rest) = message.strip_prefix(lead) else {
            continue;
        };
        let Some((name, expected)) = rest.split_once("`, expected ") else {
            continue;
        };
        let names: Vec<&str> = expected
            .trim_start_matches("one of ")
            .split(", ")
            .flat_map(|s| s.split(" or "))
            .map(|s| s.trim_matches('`'))
            .collect();
        let guess = nearest(name, &names);
        let mean = match guess.as_slice() {
            [] => String::new(),
            g => format!(
                "; did you mean {}?",
                g.iter()
                    .map(|n| format!("`{n}`"))
                    .collect::<Vec<_>>()
                    .join(" or ")
            ),
        };
        return clip_message(&format!(
            "{lead}{}`{mean} The {what} here: {}",
            clip(name),
            names.join(", ")
        ));
    }
    clip_message(message)
}

/// The spans where the value at `path` is written in `text`: its key's and its value's; for a
/// key that is not written, those of the deepest table or array above it that is (the start of
/// the text if none).
struct Spans {
    name: Range<usize>,
    value: Range<usize>,
}

fn spans_of(text: &str, path: &KeyPath) -> Spans {
    let mut spans = Spans {
        name: 0..0,
        value: 0..0,
    };
    let Ok(root) = DeTable::parse(text) else {
        return spans;
    };
    let mut value: Option<&DeValue> = None;
    let mut table: Option<&DeTable> = Some(root.get_ref());
    for seg in path.segments() {
        let next = match (seg, table, value) {
            (Segment::Key(k), Some(t), _) => t
                .iter()
                .find(|(key, _)| key.get_ref().as_ref() as &str == k.as_str())
                .map(|(key, v)| (key.span(), v)),
            (Segment::Index(i), _, Some(DeValue::Array(a))) => a.get(*i).map(|v| (v.span(), v)),
            _ => None,
        };
        let Some((name, next)) = next else { break };
        spans = Spans {
            name,
            value: next.span(),
        };
        value = Some(next.get_ref());
        table = match next.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    spans
}

/// The key path written at byte `span.start` of `text`, and whether that is in the key (not
/// the value): of every key and value the text writes, the last to start at or before it
/// (arrays of tables have only their header's span, so spans cannot be searched by containment).
fn key_at(text: &str, span: Option<Range<usize>>) -> (KeyPath, bool) {
    let (Some(span), Ok(root)) = (span, DeTable::parse(text)) else {
        return (KeyPath::root(), false);
    };
    let mut best = (0, KeyPath::root(), false);
    visit_table(root.get_ref(), &KeyPath::root(), span.start, &mut best);
    (best.1, best.2)
}

/// The latest (start, path, in the key) at or before `at` among the keys and values of `t`.
fn visit_table(t: &DeTable, path: &KeyPath, at: usize, best: &mut (usize, KeyPath, bool)) {
    for (key, value) in t.iter() {
        let here = path.key(key.get_ref());
        let name = key.span().start;
        if name <= at && name >= best.0 {
            *best = (name, here.clone(), true);
        }
        visit_value(value, &here, at, best);
    }
}

fn visit_value(
    v: &toml::Spanned<DeValue>,
    path: &KeyPath,
    at: usize,
    best: &mut (usize, KeyPath, bool),
) {
    let start = v.span().start;
    if start <= at && start >= best.0 {
        *best = (start, path.clone(), false);
    }
    match v.get_ref() {
        DeValue::Table(t) => visit_table(t, path, at, best),
        DeValue::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                visit_value(e, &path.index(i), at, best);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
    #[serde(deny_unknown_fields, default)]
    struct Camera {
        width_px: u32,
        #[serde(skip_serializing_if = "Vec::is_empty")]
        distortion: Vec<f64>,
    }

    #[derive(Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
    #[serde(deny_unknown_fields)]
    struct Uav {
        altitude_m: f64,
        #[serde(default)]
        camera: Camera,
    }

    #[derive(Debug, Default, PartialEq, serde::Deserialize, serde::Serialize)]
    #[serde(deny_unknown_fields)]
    struct Spec {
        name: String,
        #[serde(default)]
        uavs: Vec<Uav>,
    }

    const TEXT: &str = "name = \"x\"\n[[uavs]]\naltitude_m = 5.0\n[[uavs]]\naltitude_m = 7\n";

    fn at(e: &ConfigError) -> String {
        e.origin().map(|o| o.to_string()).unwrap_or_default()
    }

    fn set(text: &str) -> Override {
        Override::parse_assignment(text).unwrap()
    }

    #[test]
    fn key_paths_find_where_values_are_written() {
        let d = Document::parse("f.toml", TEXT).unwrap();
        let at = |p: &str| d.locate(&p.parse().unwrap()).to_string();
        assert_eq!(at("name"), "f.toml:1:8");
        assert_eq!(at("uavs[1].altitude_m"), "f.toml:5:14");
        // A key that is not written: the deepest table that is.
        assert_eq!(at("uavs[1].camera.width_px"), "f.toml:4:1");
        assert_eq!(at("nowhere"), "f.toml:1:1");
        let (key, in_name) = key_at(TEXT, Some(40..41));
        assert_eq!((key.to_string(), in_name), ("uavs[1]".into(), false));
        let (key, in_name) = key_at(
            TEXT,
            Some(TEXT.rfind("altitude").map(|i| i..i + 1).unwrap()),
        );
        assert_eq!(
            (key.to_string(), in_name),
            ("uavs[1].altitude_m".into(), true)
        );
    }

    #[test]
    fn overrides_write_values_and_fill_in_defaults() {
        let mut d = Document::parse("f.toml", TEXT).unwrap();
        let spec: Spec = d
            .apply(&[
                set("uavs[1].altitude_m=70"),
                set("uavs[0].camera.distortion=[0.1, 0, 0, 0]"),
                set("name=bare"),
            ])
            .unwrap();
        assert_eq!(spec.uavs[1].altitude_m, 70.0);
        assert_eq!(spec.uavs[0].camera.distortion, [0.1, 0.0, 0.0, 0.0]);
        assert_eq!(spec.name, "bare");
        // Errors in the result are blamed on the override that wrote the value.
        let mut d = Document::parse("f.toml", TEXT).unwrap();
        let e = d
            .apply::<Spec>(&[set("uavs[0].camera.width_px=-3")])
            .unwrap_err();
        assert_eq!(at(&e), "--set uavs[0].camera.width_px=-3", "{e}");
        assert_eq!(e.key().to_string(), "uavs[0].camera.width_px");
    }

    #[test]
    fn bad_overrides_are_refused_with_the_key_and_what_exists() {
        let run = |a: &str| {
            let mut d = Document::parse("f.toml", TEXT).unwrap();
            d.apply::<Spec>(&[set(a)]).unwrap_err().to_string()
        };
        let e = run("uavs[5].altitude_m=1");
        assert!(
            e.contains("2 entries ([0]–[1]); index 5 is out of range"),
            "{e}"
        );
        let e = run("uavs[0].altitude=1");
        assert!(
            e.contains("uavs[0].altitude: unknown field `altitude`; did you mean `altitude_m`?")
                && e.contains("The fields here: altitude_m, camera"),
            "{e}"
        );
        let e = run("uavs[0].altitude_m=\"high\"");
        assert!(
            e.contains("expected a number (as the value it replaces is), got a string"),
            "{e}"
        );
        let e = run("name.x=1");
        assert!(
            e.contains("a string, it has no key `x`") || e.contains("not a table"),
            "{e}"
        );
        assert!(Override::parse_assignment("noequals").is_err());
        assert!(Override::parse_assignment("a..b=1").is_err());
        assert!(Override::parse_assignment("a=[1, 2").is_err());
    }

    #[test]
    fn values_parse_as_toml_or_as_a_bare_string() {
        use toml::Value as V;
        assert_eq!(parse_value("70"), Ok(V::Integer(70)));
        assert_eq!(parse_value("1e-3"), Ok(V::Float(1e-3)));
        assert_eq!(parse_value("true"), Ok(V::Boolean(true)));
        assert_eq!(parse_value("\"a b\""), Ok(V::String("a b".into())));
        assert_eq!(parse_value("crosstown"), Ok(V::String("crosstown".into())));
        assert_eq!(
            parse_value("[1, 2.5]"),
            Ok(V::Array(vec![V::Integer(1), V::Float(2.5)]))
        );
        assert!(matches!(parse_value("{ a = 1 }"), Ok(V::Table(_))));
        assert!(parse_value("[1,").is_err());
    }

    #[test]
    fn moved_keys_are_located_where_they_were_written() {
        let text = "rho = 2.0\nclass = \"cv\"\n";
        let mut d = Document::parse("a.toml", text).unwrap();
        d.move_into("tracking", &["rho", "beta"]).unwrap();
        assert_eq!(d.table()["tracking"]["rho"].as_float(), Some(2.0));
        assert_eq!(
            d.locate(&"tracking.rho".parse().unwrap()).to_string(),
            "a.toml:1:7"
        );
        let mut d = Document::parse("a.toml", "rho = 1.0\n[tracking]\nrho = 2.0\n").unwrap();
        let e = d.move_into("tracking", &["rho"]).unwrap_err();
        assert!(e.to_string().contains("written twice"), "{e}");
    }
}
