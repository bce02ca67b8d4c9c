//! The study file (TOML) and the plan it becomes: a base run — a scenario file or the analytic
//! loop's options — a seed set, and axes whose values are written into the base by key path.
//! Every point is built and validated before anything runs, and a bad key, a value of the wrong
//! type or a point the scenario checks refuse is located in the study file.
//!
//! ```toml
//! scenario = "../scenarios/occlusion-study.toml"   # or an [analytic] table
//! seeds = 50                                       # 1..=50, or a list [3, 7, 11]
//! [[axes]]
//! key = "uavs[0].altitude_m"
//! values = [30.0, 60.0, 90.0, 120.0]
//! [[axes]]
//! key = "targets[0].motion.route"
//! values = ["inner-loop", "outer-loop"]
//! ```

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::run::{Budget, Cost};
use crate::scenario::analytic::{AnalyticConfig, AnalyticSetup};
use crate::scenario::source::clip;
use crate::scenario::{self, Scenario, ScenarioError};

/// Most runs (points × seeds) one study may plan.
pub const MAX_STUDY_RUNS: usize = 1_000_000;

/// A study file, as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    #[serde(default)]
    description: String,
    scenario: Option<String>,
    analytic: Option<toml::Table>,
    seeds: SeedsSpec,
    #[serde(default)]
    axes: Vec<AxisSpec>,
}

/// `seeds = 100` (1..=100), `seeds = [3, 7]` or `seeds = { first = 1001, count = 100 }`
/// (1001..=1100: a block of seeds kept apart, e.g. for tuning).
#[derive(Debug)]
struct SeedsSpec(Vec<u64>);

impl<'de> Deserialize<'de> for SeedsSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{self, MapAccess, SeqAccess, Visitor};
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = SeedsSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a seed count ≥ 1 (seeds 1..=n), a list of seeds ≥ 0, or { first, count }",
                )
            }
            fn visit_i64<E: de::Error>(self, n: i64) -> Result<SeedsSpec, E> {
                if n < 1 || n as u128 > MAX_STUDY_RUNS as u128 {
                    return Err(E::custom(format!(
                        "expected a seed count in 1..={MAX_STUDY_RUNS}, got {n}"
                    )));
                }
                Ok(SeedsSpec((1..=n as u64).collect()))
            }
            fn visit_u64<E: de::Error>(self, n: u64) -> Result<SeedsSpec, E> {
                self.visit_i64(i64::try_from(n).unwrap_or(i64::MAX))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<SeedsSpec, A::Error> {
                let (mut first, mut count) = (None, None);
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "first" => first = Some(map.next_value::<u64>()?),
                        "count" => count = Some(map.next_value::<u64>()?),
                        other => {
                            return Err(de::Error::unknown_field(other, &["first", "count"]));
                        }
                    }
                }
                let first = first.ok_or_else(|| de::Error::missing_field("first"))?;
                let count = count.ok_or_else(|| de::Error::missing_field("count"))?;
                if count < 1 || count > MAX_STUDY_RUNS as u64 || first.checked_add(count).is_none()
                {
                    return Err(de::Error::custom(format!(
                        "expected a seed count in 1..={MAX_STUDY_RUNS} from a first seed that does not overflow, got {count} from {first}"
                    )));
                }
                Ok(SeedsSpec((first..first + count).collect()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<SeedsSpec, A::Error> {
                let mut seeds = Vec::new();
                while let Some(s) = seq.next_element::<i64>()? {
                    let s = u64::try_from(s)
                        .map_err(|_| de::Error::custom(format!("expected seeds ≥ 0, got {s}")))?;
                    if seeds.len() >= MAX_STUDY_RUNS {
                        return Err(de::Error::custom(format!(
                            "more than {MAX_STUDY_RUNS} seeds"
                        )));
                    }
                    seeds.push(s);
                }
                Ok(SeedsSpec(seeds))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisSpec {
    key: String,
    values: Vec<toml::Value>,
    #[serde(default)]
    zip: bool,
}

/// A study file that cannot be used, located in it (or in the scenario it names).
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    /// The study file: unreadable, or a value, a syntax error or a point refused at a position.
    #[error(transparent)]
    Study(ScenarioError),
    /// The base scenario is refused as it stands (before any axis is applied).
    #[error("the study's base scenario")]
    Scenario(#[source] ScenarioError),
}

/// One axis of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Axis {
    /// Key path into the base (`uavs[0].altitude_m`, `class`, …).
    pub key: String,
    /// The values it takes, as JSON (converted from the TOML written).
    pub values: Vec<serde_json::Value>,
    /// Paired with the previous axis (varies with it) rather than crossed with it.
    pub zip: bool,
}

/// What a study is, without anything host-specific: written to `plan.json`, compared on
/// `--resume` and `merge`, and all that the study's statistics, plots and report need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanEcho {
    /// What the study shows.
    pub description: String,
    /// `scenario` or `analytic`.
    pub kind: String,
    /// The base, with every default filled in: the scenario file or the analytic options.
    pub base: serde_json::Value,
    /// The seeds every point runs.
    pub seeds: Vec<u64>,
    /// The axes.
    pub axes: Vec<Axis>,
    /// Each point's value index per axis, in run order.
    pub points: Vec<Vec<usize>>,
}

impl PlanEcho {
    /// Runs in the whole study: points × seeds.
    pub fn runs(&self) -> usize {
        self.points.len() * self.seeds.len()
    }

    /// The (point, seed) of run `j` (point-major).
    pub fn run(&self, j: usize) -> (usize, u64) {
        (j / self.seeds.len(), self.seeds[j % self.seeds.len()])
    }

    /// Index of `seed` in the seed list.
    pub fn seed_index(&self, seed: u64) -> Option<usize> {
        self.seeds.iter().position(|&s| s == seed)
    }

    /// Value of axis `a` at `point`, as text (strings unquoted).
    pub fn value_text(&self, point: usize, a: usize) -> String {
        value_text(&self.axes[a].values[self.points[point][a]])
    }

    /// The axes grouped into dimensions: an axis with `zip` joins the group before it.
    pub fn dimensions(&self) -> Vec<Vec<usize>> {
        let mut dims: Vec<Vec<usize>> = Vec::new();
        for (i, a) in self.axes.iter().enumerate() {
            match dims.last_mut() {
                Some(last) if a.zip => last.push(i),
                _ => dims.push(vec![i]),
            }
        }
        dims
    }
}

/// A JSON value as a person reads it in a table: strings without quotes.
pub fn value_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// One point's runnable input.
#[derive(Debug, Clone)]
pub enum PointInput {
    /// A validated scenario (its seed replaced per run).
    Scenario(Box<Scenario>),
    /// A validated analytic setup (its seed replaced per run).
    Analytic(Box<AnalyticSetup>),
}

impl PointInput {
    /// The same input with another seed (the seed is the only thing that differs between the
    /// runs of a point, and nothing validates it).
    pub fn with_seed(&self, seed: u64) -> PointInput {
        match self {
            PointInput::Scenario(s) => {
                PointInput::Scenario(Box::new((**s).clone().with_seed(seed)))
            }
            PointInput::Analytic(a) => {
                let mut a = (**a).clone();
                a.config.seed = seed;
                PointInput::Analytic(Box::new(a))
            }
        }
    }
}

/// A study ready to run: its echo and one validated input per point.
#[derive(Debug, Clone)]
pub struct Plan {
    /// What it is.
    pub echo: PlanEcho,
    /// Point inputs, in the echo's point order.
    pub inputs: Vec<PointInput>,
}

/// Reads and plans the study file at `path`; `budget` is checked for every point's run.
pub fn load_file(path: &Path, budget: &Budget) -> Result<Plan, SpecError> {
    let text = scenario::read_input(path).map_err(SpecError::Study)?;
    let name = clip(&path.display().to_string());
    load(
        &name,
        &text,
        path.parent().unwrap_or(Path::new(".")),
        budget,
    )
}

/// Plans a study from its text; `dir` resolves the scenario path.
pub fn load(name: &str, text: &str, dir: &Path, budget: &Budget) -> Result<Plan, SpecError> {
    let at = |key: &str, message: String| {
        SpecError::Study(ScenarioError::at_key(name, text, key, message))
    };
    let spec: StudyFile = scenario::parse_toml(name, text).map_err(SpecError::Study)?;
    let base = match (&spec.scenario, &spec.analytic) {
        (Some(path), None) => {
            let path = dir.join(path);
            let s = scenario::load_file(&path).map_err(SpecError::Scenario)?;
            Base::Scenario {
                value: to_toml(&s.file).map_err(|m| at("scenario", m))?,
                name: s.source_name.clone(),
                dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            }
        }
        (None, Some(table)) => {
            let mut value = to_toml(&AnalyticConfig::default()).map_err(|m| at("analytic", m))?;
            for (key, v) in table {
                if key == "seed" {
                    return Err(at(
                        &format!("analytic.{key}"),
                        "analytic.seed: a study's seeds come from `seeds`".into(),
                    ));
                }
                set_path(
                    &mut value,
                    &parse_key(key).map_err(|m| at("analytic", m))?,
                    v,
                )
                .map_err(|m| at(&format!("analytic.{key}"), format!("analytic.{key}: {m}")))?;
            }
            Base::Analytic { value }
        }
        _ => {
            return Err(at(
                "",
                "name the base: either `scenario = \"file.toml\"` or an `[analytic]` table, not both"
                    .into(),
            ));
        }
    };
    if spec.seeds.0.is_empty() {
        return Err(at("seeds", "seeds: expected at least one seed".into()));
    }
    let mut unique = spec.seeds.0.clone();
    unique.sort_unstable();
    unique.dedup();
    if unique.len() != spec.seeds.0.len() {
        return Err(at("seeds", "seeds: a seed is listed twice".into()));
    }

    // Axes: keys parse and exist, values have the base's type, zipped axes have equal lengths.
    let mut axes = Vec::new();
    let mut keys = Vec::new();
    for (i, a) in spec.axes.iter().enumerate() {
        let here = |m: String| at(&format!("axes[{i}].key"), format!("axes[{i}].key: {m}"));
        let path = parse_key(&a.key).map_err(here)?;
        if matches!(path.first(), Some(Seg::Key(k)) if k == "seed") {
            return Err(here(
                "the seed is not an axis: a study's seeds come from `seeds`".into(),
            ));
        }
        if a.values.is_empty() {
            return Err(at(
                &format!("axes[{i}].values"),
                format!("axes[{i}].values: expected at least one value"),
            ));
        }
        if a.zip {
            match spec.axes.get(i.wrapping_sub(1)) {
                None => {
                    return Err(here(
                        "`zip = true` pairs an axis with the one before; axes[0] has none".into(),
                    ));
                }
                Some(prev) if prev.values.len() != a.values.len() => {
                    return Err(at(
                        &format!("axes[{i}].values"),
                        format!(
                            "axes[{i}].values: a zipped axis needs as many values as the axis before ({}), got {}",
                            prev.values.len(),
                            a.values.len()
                        ),
                    ));
                }
                Some(_) => {}
            }
        }
        let mut probe = base.value().clone();
        walk(&mut probe, &path).map_err(here)?;
        if keys.contains(&a.key) {
            return Err(here(format!("`{}` is already an axis", clip(&a.key))));
        }
        for (j, v) in a.values.iter().enumerate() {
            // Each value replaces the last in the same slot; all must have the base's type.
            set_path(&mut probe, &path, v).map_err(|m| {
                at(
                    &format!("axes[{i}].values[{j}]"),
                    format!("axes[{i}].values[{j}] for `{}`: {m}", clip(&a.key)),
                )
            })?;
        }
        keys.push(a.key.clone());
        axes.push((path, a));
    }

    let echo_axes: Vec<Axis> = axes
        .iter()
        .map(|(_, a)| Axis {
            key: a.key.clone(),
            values: a.values.iter().map(toml_to_json).collect(),
            zip: a.zip,
        })
        .collect();
    let mut echo = PlanEcho {
        description: spec.description.clone(),
        kind: base.kind().into(),
        base: toml_to_json(base.value()),
        seeds: spec.seeds.0.clone(),
        axes: echo_axes,
        points: Vec::new(),
    };
    echo.points = product(&echo);
    if echo.points.len().saturating_mul(echo.seeds.len()) > MAX_STUDY_RUNS {
        return Err(at(
            "seeds",
            format!(
                "{} points × {} seeds is more than {MAX_STUDY_RUNS} runs",
                echo.points.len(),
                echo.seeds.len()
            ),
        ));
    }

    // Every point is built and validated now, so nothing fails for its input later.
    let mut inputs = Vec::with_capacity(echo.points.len());
    for (p, idx) in echo.points.iter().enumerate() {
        let mut value = base.value().clone();
        for ((path, a), &j) in axes.iter().zip(idx) {
            // Checked above for every value.
            set_path(&mut value, path, &a.values[j]).map_err(|m| at("axes", m))?;
        }
        let refuse = |message: String| {
            // Blame the axis whose key the message names, else the point's first axis.
            let i = axes
                .iter()
                .position(|(_, a)| message.contains(&a.key))
                .unwrap_or(0);
            let values: Vec<String> = axes
                .iter()
                .zip(idx)
                .map(|((_, a), &j)| format!("{} = {}", a.key, a.values[j]))
                .collect();
            at(
                &format!("axes[{i}].values[{}]", idx.get(i).copied().unwrap_or(0)),
                // The reason is never cut; only the list of values is.
                format!(
                    "point {p} ({}) is refused: {message}",
                    clip(&values.join(", "))
                ),
            )
        };
        let input = base.point(value).map_err(refuse)?;
        let cost = match &input {
            PointInput::Scenario(s) => {
                Cost::of_scenario(s, None).map_err(|e| refuse(e.to_string()))?
            }
            PointInput::Analytic(a) => Cost::of_analytic(a),
        };
        budget.check(&cost).map_err(|e| refuse(e.to_string()))?;
        inputs.push(input);
    }
    Ok(Plan { echo, inputs })
}

/// The base of a study as a TOML value with every default filled in.
enum Base {
    Scenario {
        value: toml::Value,
        name: String,
        dir: PathBuf,
    },
    Analytic {
        value: toml::Value,
    },
}

impl Base {
    fn value(&self) -> &toml::Value {
        match self {
            Base::Scenario { value, .. } | Base::Analytic { value } => value,
        }
    }

    fn kind(&self) -> &'static str {
        match self {
            Base::Scenario { .. } => "scenario",
            Base::Analytic { .. } => "analytic",
        }
    }

    /// The validated input for a point whose values were written into `value`; the message
    /// says what the scenario or analytic checks refused.
    fn point(&self, value: toml::Value) -> Result<PointInput, String> {
        match self {
            Base::Scenario { name, dir, .. } => {
                let text = toml::to_string(&value).map_err(|e| e.to_string())?;
                scenario::load(name, &text, dir)
                    .map(|s| PointInput::Scenario(Box::new(s)))
                    .map_err(|e| unlocated(&e))
            }
            Base::Analytic { .. } => {
                let config: AnalyticConfig = value
                    .try_into()
                    .map_err(|e: toml::de::Error| e.message().to_string())?;
                config
                    .setup()
                    .map(|a| PointInput::Analytic(Box::new(a)))
                    .map_err(|e| e.to_string())
            }
        }
    }
}

/// A scenario error's message without its `file:line:column` (which would point into the text
/// generated for the point, not into anything the user wrote).
fn unlocated(e: &ScenarioError) -> String {
    use std::error::Error as _;
    let message = match e {
        ScenarioError::At { message, .. } => message.clone(),
        other => {
            let s = other.to_string();
            match s.splitn(4, ':').collect::<Vec<_>>().as_slice() {
                [_, _, _, rest] => rest.trim().to_string(),
                _ => s,
            }
        }
    };
    match e.source() {
        Some(cause) => format!("{message}: {}", super::error_chain(cause)),
        None => message,
    }
}

fn to_toml(v: &impl Serialize) -> Result<toml::Value, String> {
    toml::Value::try_from(v).map_err(|e| format!("cannot represent the base: {e}"))
}

/// A TOML value as JSON (datetimes as their text).
pub fn toml_to_json(v: &toml::Value) -> serde_json::Value {
    use serde_json::Value as J;
    match v {
        toml::Value::String(s) => J::String(s.clone()),
        toml::Value::Integer(i) => J::from(*i),
        toml::Value::Float(f) => serde_json::Number::from_f64(*f).map_or(J::Null, J::Number),
        toml::Value::Boolean(b) => J::Bool(*b),
        toml::Value::Datetime(d) => J::String(d.to_string()),
        toml::Value::Array(a) => J::Array(a.iter().map(toml_to_json).collect()),
        toml::Value::Table(t) => J::Object(
            t.iter()
                .map(|(k, v)| (k.clone(), toml_to_json(v)))
                .collect(),
        ),
    }
}

/// Every point of the product of the dimensions, first dimension outermost.
fn product(echo: &PlanEcho) -> Vec<Vec<usize>> {
    let dims = echo.dimensions();
    let mut points = vec![vec![0; echo.axes.len()]];
    for dim in &dims {
        let n = echo.axes[dim[0]].values.len();
        points = points
            .into_iter()
            .flat_map(|p| {
                (0..n).map(move |j| {
                    let mut q = p.clone();
                    for &a in dim {
                        q[a] = j;
                    }
                    q
                })
            })
            .collect();
    }
    points
}

/// One step of a key path.
#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

/// `uavs[0].camera.width_px` → segments; anything else is refused with what was expected.
fn parse_key(key: &str) -> Result<Vec<Seg>, String> {
    let bad = || {
        format!(
            "`{}`: expected a key path like `uavs[0].altitude_m` (keys joined by `.`, array \
             indices in brackets)",
            clip(key)
        )
    };
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty()
            || !name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(bad());
        }
        out.push(Seg::Key(name.to_string()));
        while !rest.is_empty() {
            let end = rest.find(']').ok_or_else(bad)?;
            let index = rest[1..end].parse().map_err(|_| bad())?;
            out.push(Seg::Index(index));
            rest = &rest[end + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(bad());
            }
        }
    }
    Ok(out)
}

fn type_name(v: &toml::Value) -> &'static str {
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

/// The element at `path` in `root`; the key must exist in the base (defaults included).
fn walk<'v>(
    root: &'v mut toml::Value,
    path: &[Seg],
) -> Result<(&'v mut toml::Value, String), String> {
    let mut here = root;
    let mut walked = String::new();
    for seg in path {
        here = match (seg, here) {
            (Seg::Key(k), toml::Value::Table(t)) => {
                let known: Vec<String> = t.keys().cloned().collect();
                let Some(next) = t.get_mut(k) else {
                    return Err(format!(
                        "`{}` is not a field{}; the fields here are: {}",
                        clip(k),
                        if walked.is_empty() {
                            String::new()
                        } else {
                            format!(" of {walked}")
                        },
                        known.join(", ")
                    ));
                };
                walked = if walked.is_empty() {
                    k.clone()
                } else {
                    format!("{walked}.{k}")
                };
                next
            }
            (Seg::Index(i), toml::Value::Array(a)) => {
                let len = a.len();
                let Some(next) = a.get_mut(*i) else {
                    return Err(format!(
                        "{walked} has {len} entries; index {i} is out of range"
                    ));
                };
                walked = format!("{walked}[{i}]");
                next
            }
            (Seg::Key(k), other) => {
                return Err(format!(
                    "{walked} is {}, it has no field `{}`",
                    type_name(other),
                    clip(k)
                ));
            }
            (Seg::Index(i), other) => {
                return Err(format!(
                    "{walked} is {}, not an array to index with [{i}]",
                    type_name(other)
                ));
            }
        };
    }
    Ok((here, walked))
}

/// Writes `value` at `path` in `root`: the key must exist and the value must have its type
/// (an integer is accepted where a number is).
fn set_path(root: &mut toml::Value, path: &[Seg], value: &toml::Value) -> Result<(), String> {
    let (here, walked) = walk(root, path)?;
    let new = match (&*here, value) {
        (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
        (old, new) if std::mem::discriminant(old) == std::mem::discriminant(new) => new.clone(),
        (old, new) => {
            return Err(format!(
                "expected {} (as {walked} is), got {}",
                type_name(old),
                type_name(new)
            ));
        }
    };
    *here = new;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(text: &str) -> Result<Plan, SpecError> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/studies");
        load("s.toml", text, &dir, &Budget::default())
    }

    fn at(e: SpecError) -> (usize, usize, String) {
        match e {
            SpecError::Study(ScenarioError::At {
                line,
                column,
                message,
                ..
            }) => (line, column, message),
            other => panic!("not located: {other}"),
        }
    }

    #[test]
    fn axes_cross_and_zip() {
        let p = plan(
            "seeds = 3\n[analytic]\nclass = \"linear\"\n[[axes]]\nkey = \"altitude_m\"\nvalues = [40, 60.0]\n\
             [[axes]]\nkey = \"noise_var_m2\"\nvalues = [1.0, 4.0]\nzip = true\n\
             [[axes]]\nkey = \"rho\"\nvalues = [1.0, 0.9, 0.8]\n",
        )
        .unwrap();
        // (altitude, noise) zipped: 2 values; × 3 ρ = 6 points, each run 3 seeds.
        assert_eq!(p.echo.points.len(), 6);
        assert_eq!(p.echo.runs(), 18);
        assert_eq!(p.echo.points[0], [0, 0, 0]);
        assert_eq!(p.echo.points[3], [1, 1, 0]);
        assert_eq!(p.echo.run(4), (1, 2));
        match &p.inputs[3] {
            PointInput::Analytic(a) => {
                assert_eq!(a.config.altitude_m, 60.0);
                assert_eq!(a.config.noise_var_m2, 4.0);
                assert_eq!(a.config.rho, 1.0);
                assert_eq!(
                    a.config.class,
                    crate::scenario::analytic::TargetClass::Linear
                );
            }
            PointInput::Scenario(_) => panic!("analytic base"),
        }
        // The integer 40 went into a number.
        assert_eq!(p.echo.value_text(0, 0), "40");
    }

    #[test]
    fn scenario_axes_reach_nested_keys() {
        let p = plan(
            "scenario = \"../scenarios/open-cv.toml\"\nseeds = [5, 9]\n[[axes]]\nkey = \"uavs[0].camera.width_px\"\nvalues = [320, 640]\n",
        )
        .unwrap();
        assert_eq!(p.echo.runs(), 4);
        match &p.inputs[0] {
            PointInput::Scenario(s) => assert_eq!(s.file.uavs[0].camera.width_px, 320),
            PointInput::Analytic(_) => panic!("scenario base"),
        }
    }

    #[test]
    fn seeds_come_as_a_count_a_list_or_a_block() {
        let seeds = |s: &str| plan(&format!("seeds = {s}\n[analytic]\n")).map(|p| p.echo.seeds);
        assert_eq!(seeds("3").unwrap(), vec![1, 2, 3]);
        assert_eq!(seeds("[9, 4]").unwrap(), vec![9, 4]);
        assert_eq!(
            seeds("{ first = 1001, count = 3 }").unwrap(),
            vec![1001, 1002, 1003]
        );
        for bad in [
            "{ first = 5 }",
            "{ count = 5 }",
            "{ first = 1, count = 0 }",
            "{ first = 1, count = 2, step = 3 }",
            "{ first = 18446744073709551615, count = 2 }",
        ] {
            let (l, _, m) = at(seeds(bad).unwrap_err());
            assert_eq!(l, 1, "{bad}: {m}");
        }
    }

    #[test]
    fn bad_keys_types_and_points_are_located() {
        let base = "seeds = 2\n[analytic]\n[[axes]]\n";
        let (l, c, m) =
            at(plan(&format!("{base}key = \"altitude\"\nvalues = [1.0]\n")).unwrap_err());
        assert_eq!((l, c), (4, 7), "{m}");
        assert!(
            m.contains("`altitude` is not a field") && m.contains("altitude_m"),
            "{m}"
        );
        let (l, c, m) = at(plan(&format!(
            "{base}key = \"altitude_m\"\nvalues = [50.0, \"high\"]\n"
        ))
        .unwrap_err());
        assert_eq!((l, c), (5, 17), "{m}");
        assert!(
            m.contains("expected a number") && m.contains("got a string"),
            "{m}"
        );
        let (l, _, m) =
            at(plan(&format!("{base}key = \"q_diag[7]\"\nvalues = [1.0]\n")).unwrap_err());
        assert_eq!(l, 4, "{m}");
        assert!(m.contains("out of range"), "{m}");
        let (l, c, m) = at(plan(&format!(
            "{base}key = \"altitude_m\"\nvalues = [50.0, -3.0]\n"
        ))
        .unwrap_err());
        assert_eq!((l, c), (5, 17), "{m}");
        assert!(m.contains("point 1") && m.contains("--altitude"), "{m}");
        let (l, _, m) = at(plan(&format!("{base}key = \"uavs..x\"\nvalues = [1]\n")).unwrap_err());
        assert_eq!(l, 4, "{m}");
        let (l, _, m) = at(plan("seeds = 0\n[analytic]\n").unwrap_err());
        assert_eq!(l, 1, "{m}");
        let (_, _, m) = at(plan("seeds = 2\n").unwrap_err());
        assert!(m.contains("name the base"), "{m}");
        let (l, _, m) = at(plan("seeds = [1, 1]\n[analytic]\n").unwrap_err());
        assert!(l == 1 && m.contains("twice"), "{m}");
        let (l, _, m) = at(plan("seeds = 2\nsed = 3\n[analytic]\n").unwrap_err());
        assert!(l == 2 && m.contains("sed"), "{m}");
        let (l, _, m) = at(plan(&format!(
            "{base}key = \"rho\"\nvalues = [1.0]\nzip = true\n"
        ))
        .unwrap_err());
        assert!(l == 4 && m.contains("zip"), "{m}");
        let (l, _, m) = at(plan("seeds = 2\n[analytic]\nseed = 4\n").unwrap_err());
        assert!(l == 3 && m.contains("seeds"), "{m}");
        // A scenario point the scenario checks refuse: located at the axis value.
        let (l, c, m) = at(plan(
            "scenario = \"../scenarios/open-cv.toml\"\nseeds = 1\n[[axes]]\nkey = \"uavs[0].altitude_m\"\nvalues = [50.0, 1e6]\n",
        )
        .unwrap_err());
        assert_eq!((l, c), (5, 17), "{m}");
        assert!(
            m.contains("uavs[0].altitude_m") && m.contains("expected"),
            "{m}"
        );
    }

    #[test]
    fn shipped_studies_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/studies");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let p = load_file(&path, &Budget::default()).unwrap_or_else(|e| panic!("{e}"));
                assert!(p.echo.runs() > 0);
                n += 1;
            }
        }
        assert!(n >= 2);
        let occlusion = load_file(&dir.join("occlusion.toml"), &Budget::default()).unwrap();
        assert_eq!(
            (occlusion.echo.points.len(), occlusion.echo.seeds.len()),
            (8, 50)
        );
    }
}
