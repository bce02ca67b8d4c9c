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

use super::pins::{self, PinnedFile};
use crate::config::document::{SetError, resolved_table};
use crate::config::{self, ConfigError, Document, Invalid, KeyPath, Origin, Override, clip};
use crate::run::{Budget, Cost};
use crate::scenario::analytic::{self, AnalyticEcho};
use crate::scenario::scene::{self, AssetDir, SceneSource};
use crate::scenario::{self, AnalyticSetup, AnalyticSpec, Scenario, ScenarioSpec};
use skytrack_sim::scene::Scene;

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
    Study(ConfigError),
    /// The base scenario is refused as it stands (before any axis is applied).
    #[error("the study's base scenario")]
    Scenario(#[source] ConfigError),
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
    /// External trackers flown beside the built-in ones (by name; from the Python package).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub external_trackers: Vec<String>,
    /// The files the runs read, pinned by content: the scenario, then each scene a point loads
    /// (none for an analytic study, whose base is all in `base`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<PinnedFile>,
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

    /// How plan `now` differs from this one (the plan a folder holds), in words; `None` when
    /// they are the same study. Changed input files come first, by name; then the first key
    /// that differs.
    pub fn difference(&self, now: &PlanEcho) -> Option<String> {
        pins::input_difference(&self.inputs, &now.inputs).or_else(|| {
            let (then, now) = (
                serde_json::to_value(self).ok()?,
                serde_json::to_value(now).ok()?,
            );
            pins::value_difference(&then, &now)
        })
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
                // The truth does not depend on the seed: sampled once per point, shared by
                // every seed's copy.
                a.truth();
                PointInput::Analytic(Box::new((**a).clone().with_seed(seed)))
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
    let text = config::read_file(path, config::MAX_CONFIG_BYTES).map_err(SpecError::Study)?;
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
    let study = Document::parse(name, text).map_err(SpecError::Study)?;
    let at =
        |key: &str, problem: String| SpecError::Study(study.invalid(Invalid::at(key, problem)));
    let spec: StudyFile = study.typed().map_err(SpecError::Study)?;
    let base = Base::new(&study, &spec, dir)?;
    if spec.seeds.0.is_empty() {
        return Err(at("seeds", "expected at least one seed".into()));
    }
    let mut unique = spec.seeds.0.clone();
    unique.sort_unstable();
    unique.dedup();
    if unique.len() != spec.seeds.0.len() {
        return Err(at("seeds", "a seed is listed twice".into()));
    }
    let axes = check_axes(&study, &spec.axes, &base)?;
    let echo_axes: Vec<Axis> = spec
        .axes
        .iter()
        .map(|a| Axis {
            key: a.key.clone(),
            values: a.values.iter().map(toml_to_json).collect(),
            zip: a.zip,
        })
        .collect();
    let mut echo = PlanEcho {
        description: spec.description.clone(),
        kind: base.kind_name().into(),
        base: base.echo.clone(),
        seeds: spec.seeds.0.clone(),
        axes: echo_axes,
        points: Vec::new(),
        external_trackers: Vec::new(),
        inputs: Vec::new(),
    };
    // Counted from the axes' lengths before a point is built, so that a huge plan costs nothing.
    let points = echo.dimensions().iter().fold(1usize, |n, dim| {
        n.saturating_mul(echo.axes[dim[0]].values.len())
    });
    if points.saturating_mul(echo.seeds.len()) > MAX_STUDY_RUNS {
        return Err(at(
            "seeds",
            format!(
                "{points} points × {} seeds is more than {MAX_STUDY_RUNS} runs",
                echo.seeds.len()
            ),
        ));
    }
    echo.points = product(&echo);
    // Each axis value as the override it is, located once.
    let values: Vec<Vec<Override>> = axes
        .iter()
        .zip(&spec.axes)
        .enumerate()
        .map(|(i, (key, a))| {
            (a.values.iter().enumerate())
                .map(|(j, v)| Override {
                    key: key.clone(),
                    value: v.clone(),
                    origin: study.locate(&value_key(i, j)),
                })
                .collect()
        })
        .collect();
    // Every point is built and validated now, so nothing fails for its input later.
    let mut inputs = Vec::with_capacity(echo.points.len());
    for (p, idx) in echo.points.iter().enumerate() {
        let overrides: Vec<Override> = (values.iter().zip(idx))
            .map(|(v, &j)| v[j].clone())
            .collect();
        let input = base
            .point(&overrides)
            .and_then(|input| check_budget(&input, budget).map(|()| input))
            .map_err(|e| point_refused(&study, &echo, &axes, p, e))?;
        inputs.push(input);
    }
    echo.inputs = pinned_inputs(&spec, &base, &inputs)?;
    Ok(Plan { echo, inputs })
}

/// The files the plan's runs read, each pinned by the hash of its bytes: the scenario file,
/// then every scene a point names, by the path relative to the study file's folder.
fn pinned_inputs(
    spec: &StudyFile,
    base: &Base,
    inputs: &[PointInput],
) -> Result<Vec<PinnedFile>, SpecError> {
    let (BaseKind::Scenario { dir }, Some(written)) = (&base.kind, &spec.scenario) else {
        return Ok(Vec::new());
    };
    let written = Path::new(written);
    let name = |p: &Path| pins::lexical(p).display().to_string();
    let mut pinned = vec![PinnedFile::new(name(written), base.doc.text().as_bytes())];
    let mut scenes: Vec<&str> = inputs
        .iter()
        .filter_map(|i| match i {
            PointInput::Scenario(s) => Some(s.echo().scene.as_str()),
            PointInput::Analytic(_) => None,
        })
        .collect();
    scenes.sort_unstable();
    scenes.dedup();
    let beside = written.parent().unwrap_or(Path::new(""));
    for scene in scenes {
        let (file, text, asset_dir) = match scene::scene_source(scene, dir) {
            SceneSource::Embedded { name, text } => (
                PinnedFile::new(name, text.as_bytes()),
                text.to_string(),
                AssetDir::Embedded,
            ),
            SceneSource::File(path) => {
                let text = config::read_file(&path, config::MAX_CONFIG_BYTES)
                    .map_err(SpecError::Scenario)?;
                let folder = path.parent().map(Path::to_path_buf).unwrap_or_default();
                let file = PinnedFile::new(name(&beside.join(scene)), text.as_bytes());
                (file, text, AssetDir::Folder(folder))
            }
        };
        pinned.push(file);
        pinned.extend(named_files(scene, &text, &asset_dir, &|p| {
            name(&beside.join(p))
        })?);
    }
    Ok(pinned)
}

/// The files scene `scene` (its text `text`) names — its GeoJSON file and its meshes — read
/// from `asset_dir` and pinned under `shown` of their path relative to the scenario's folder.
fn named_files(
    scene: &str,
    text: &str,
    asset_dir: &AssetDir,
    shown: &dyn Fn(&Path) -> String,
) -> Result<Vec<PinnedFile>, SpecError> {
    let Ok(named) = toml::from_str::<Scene>(text) else {
        return Ok(Vec::new());
    };
    let located = |e: Invalid| {
        SpecError::Scenario(ConfigError::at(
            Origin::Default(format!("scene {scene}")),
            e,
        ))
    };
    let scene_folder = Path::new(scene).parent().unwrap_or(Path::new(""));
    let files = named
        .geojson
        .iter()
        .map(|g| (g.file.as_str(), scene::MAX_GEOJSON_BYTES))
        .chain(
            named
                .meshes
                .iter()
                .map(|m| (m.file.as_str(), scene::MAX_MESH_BYTES)),
        );
    let mut out = Vec::new();
    for (file, limit) in files {
        let (embedded_name, bytes) = scene::asset_text(
            (KeyPath::root().key("file"), "named"),
            file,
            asset_dir,
            limit,
        )
        .map_err(located)?;
        let name = match asset_dir {
            AssetDir::Embedded => embedded_name,
            AssetDir::Folder(_) => shown(&scene_folder.join(file)),
        };
        out.push(PinnedFile::new(name, bytes.as_bytes()));
    }
    Ok(out)
}

/// `axes[i].values[j]`.
fn value_key(i: usize, j: usize) -> KeyPath {
    KeyPath::root().key("axes").index(i).key("values").index(j)
}

/// A point's input within the run budget.
fn check_budget(input: &PointInput, budget: &Budget) -> Result<(), ConfigError> {
    let refused = |cause: crate::config::Cause| {
        ConfigError::at(
            Origin::Default("the run budget".into()),
            Invalid::new(KeyPath::root(), "over the run budget").caused_by(cause),
        )
    };
    let cost = match input {
        PointInput::Scenario(s) => Cost::of_scenario(s, None).map_err(|e| refused(e.into()))?,
        PointInput::Analytic(a) => Cost::of_analytic(a),
    };
    budget.check(&cost).map_err(|e| refused(e.into()))
}

/// A point the checks refuse: blamed on the axis value that wrote the refused key, else on the
/// point's first axis value (the base alone was accepted), with the point's values.
fn point_refused(
    study: &Document,
    echo: &PlanEcho,
    axes: &[KeyPath],
    p: usize,
    e: ConfigError,
) -> SpecError {
    let idx = &echo.points[p];
    let key = e.key();
    // An axis value wrote the refused key: there. A value the study file writes itself (its
    // base table): there too. Else the point's first axis value.
    let at = match axes.iter().position(|a| key.starts_with(a)) {
        Some(_) => e.origin().cloned(),
        None => e
            .origin()
            .filter(|o| matches!(o, Origin::File { file, .. } if file == study.name()))
            .cloned(),
    }
    .unwrap_or_else(|| study.locate(&value_key(0, idx.first().copied().unwrap_or(0))));
    let values: Vec<String> = echo
        .axes
        .iter()
        .zip(idx)
        .map(|(a, &j)| format!("{} = {}", a.key, a.values[j]))
        .collect();
    let reason = e.into_invalid();
    SpecError::Study(ConfigError::At {
        at,
        key: KeyPath::root(),
        // The reason is never cut; only the list of values is.
        problem: format!(
            "point {p} ({}) is refused: {}",
            clip(&values.join(", ")),
            reason
        ),
        cause: reason.cause,
    })
}

/// The axes' keys (canonical), each checked: it parses, it is not the seed, it is not an axis
/// twice, its values are there (as many as the axis it is zipped to) and each one on its own
/// is a value of the key's type in the base.
/// Why an axis value could not come back exactly from `plan.json` and `runs.csv` (`None`: it
/// can): JSON has no infinity or NaN, and a journal line cannot hold a line break.
fn unwritable(v: &toml::Value) -> Option<String> {
    match v {
        toml::Value::Float(x) if !x.is_finite() => Some(format!(
            "{x} cannot be written to plan.json and runs.csv and read back; give a finite value \
             (a large one for \"no limit\")"
        )),
        toml::Value::String(t) if t.contains(['\n', '\r']) => Some(
            "a value with a line break cannot be written to runs.csv and read back; put it on \
             one line"
                .into(),
        ),
        toml::Value::Array(items) => items.iter().find_map(unwritable),
        toml::Value::Table(t) => t.values().find_map(unwritable),
        _ => None,
    }
}

fn check_axes(study: &Document, axes: &[AxisSpec], base: &Base) -> Result<Vec<KeyPath>, SpecError> {
    let located =
        |key: KeyPath, problem: String| SpecError::Study(study.invalid(Invalid::new(key, problem)));
    let mut keys: Vec<KeyPath> = Vec::new();
    for (i, a) in axes.iter().enumerate() {
        let key_at = KeyPath::root().key("axes").index(i).key("key");
        let here = |m: String| located(key_at.clone(), m);
        let path: KeyPath = a.key.parse().map_err(|e| here(format!("{e}")))?;
        let path = base.canonical(&path);
        if path.first_key() == Some("seed") {
            return Err(here(
                "the seed is not an axis: a study's seeds come from `seeds`".into(),
            ));
        }
        let values_at = KeyPath::root().key("axes").index(i).key("values");
        if a.values.is_empty() {
            return Err(located(values_at, "expected at least one value".into()));
        }
        for (j, v) in a.values.iter().enumerate() {
            if let Some(problem) = unwritable(v) {
                return Err(located(values_at.clone().index(j), problem));
            }
        }
        if a.zip {
            match axes.get(i.wrapping_sub(1)) {
                None => {
                    return Err(here(
                        "`zip = true` pairs an axis with the one before; axes[0] has none".into(),
                    ));
                }
                Some(prev) if prev.values.len() != a.values.len() => {
                    return Err(located(
                        values_at,
                        format!(
                            "a zipped axis needs as many values as the axis before ({}), got {}",
                            prev.values.len(),
                            a.values.len()
                        ),
                    ));
                }
                Some(_) => {}
            }
        }
        if keys.contains(&path) {
            return Err(here(format!("`{}` is already an axis", clip(&a.key))));
        }
        for (j, v) in a.values.iter().enumerate() {
            let o = Override {
                key: path.clone(),
                value: v.clone(),
                origin: study.locate(&value_key(i, j)),
            };
            base.check_value(&o).map_err(|e| match e {
                // The key itself does not fit the base: blame the key.
                KeyError::Key(e) => located(key_at.clone(), e.into_invalid().problem),
                KeyError::Value(e) => SpecError::Study(e),
            })?;
        }
        keys.push(path);
    }
    Ok(keys)
}

/// What a lone axis value is refused for.
enum KeyError {
    /// The key does not exist in the base (or cannot be reached).
    Key(ConfigError),
    /// The value does not fit the key.
    Value(ConfigError),
}

/// The base of a study: its document, that document resolved (every default written), and the
/// echo `plan.json` keeps.
struct Base {
    kind: BaseKind,
    doc: Document,
    resolved: toml::Value,
    echo: serde_json::Value,
}

enum BaseKind {
    /// A scenario file, whose relative scene path resolves against `dir`.
    Scenario { dir: PathBuf },
    /// A study's `[analytic]` table.
    Analytic,
}

impl Base {
    /// The base the study file names, refused as it stands if it does not load.
    fn new(study: &Document, spec: &StudyFile, dir: &Path) -> Result<Self, SpecError> {
        let located =
            |key: &str, problem: &str| SpecError::Study(study.invalid(Invalid::at(key, problem)));
        let represent = |e: Invalid| SpecError::Study(study.invalid(e));
        match (&spec.scenario, &spec.analytic) {
            (Some(path), None) => {
                let path = dir.join(path);
                let doc = config::read_document(&path).map_err(SpecError::Scenario)?;
                let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
                let s =
                    scenario::from_document(doc.clone(), &dir, &[]).map_err(SpecError::Scenario)?;
                let resolved = toml::Value::Table(resolved_table(s.echo()).map_err(represent)?);
                Ok(Self {
                    kind: BaseKind::Scenario { dir },
                    doc,
                    echo: toml_to_json(&resolved),
                    resolved,
                })
            }
            (None, Some(table)) => {
                if table.contains_key("seed") {
                    return Err(located(
                        "analytic.seed",
                        "a study's seeds come from `seeds`",
                    ));
                }
                let prefix = KeyPath::root().key("analytic");
                let mut doc = Document::within(study.name(), study.text(), prefix, table.clone());
                analytic::normalise(&mut doc).map_err(SpecError::Study)?;
                // Checked point by point: the base alone may lack what every axis supplies.
                let spec: AnalyticSpec = doc.typed().map_err(SpecError::Study)?;
                let echo = resolved_table(&AnalyticEcho(&spec)).map_err(represent)?;
                Ok(Self {
                    kind: BaseKind::Analytic,
                    resolved: toml::Value::Table(resolved_table(&spec).map_err(represent)?),
                    doc,
                    echo: toml_to_json(&toml::Value::Table(echo)),
                })
            }
            _ => Err(located(
                "",
                "name the base: either `scenario = \"file.toml\"` or an `[analytic]` table, not both",
            )),
        }
    }

    fn kind_name(&self) -> &'static str {
        match self.kind {
            BaseKind::Scenario { .. } => "scenario",
            BaseKind::Analytic => "analytic",
        }
    }

    /// The key path `key` stands for in this base.
    fn canonical(&self, key: &KeyPath) -> KeyPath {
        match self.kind {
            BaseKind::Scenario { .. } => key.clone(),
            BaseKind::Analytic => analytic::canonical_key(key),
        }
    }

    /// Whether `o` alone writes a value of the key's type into the base.
    fn check_value(&self, o: &Override) -> Result<(), KeyError> {
        let mut doc = self.doc.clone();
        doc.set(o, &self.resolved).map_err(|e| match e {
            SetError::Key(e) => KeyError::Key(e),
            SetError::Value(e) => KeyError::Value(e),
        })?;
        let parsed = match self.kind {
            BaseKind::Scenario { .. } => doc.typed::<ScenarioSpec>().map(drop),
            BaseKind::Analytic => doc.typed::<AnalyticSpec>().map(drop),
        };
        parsed.map_err(|e| {
            let unknown = e.key() == o.key && e.is_unknown_key();
            if unknown {
                KeyError::Key(e)
            } else {
                KeyError::Value(e)
            }
        })
    }

    /// The validated input for a point: the base with the point's axis values written in.
    fn point(&self, overrides: &[Override]) -> Result<PointInput, ConfigError> {
        let mut doc = self.doc.clone();
        match &self.kind {
            BaseKind::Scenario { dir } => {
                let spec: ScenarioSpec = doc.apply_resolved(&self.resolved, overrides)?;
                let s = scenario::from_spec(&doc, spec, dir)?;
                Ok(PointInput::Scenario(Box::new(s)))
            }
            BaseKind::Analytic => {
                let spec: AnalyticSpec = doc.apply_resolved(&self.resolved, overrides)?;
                let setup = AnalyticSetup::try_from(spec).map_err(|e| doc.invalid(e))?;
                Ok(PointInput::Analytic(Box::new(setup)))
            }
        }
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(text: &str) -> Result<Plan, SpecError> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/studies");
        load("s.toml", text, &dir, &Budget::default())
    }

    /// Values that plan.json or runs.csv cannot give back exactly are refused before any run,
    /// at the value.
    #[test]
    fn axis_values_that_cannot_round_trip_are_refused_at_the_value() {
        for (values, needle) in [
            ("[5.0, inf]", "inf cannot be written"),
            ("[nan]", "NaN cannot be written"),
            ("[[1.0, -inf]]", "-inf cannot be written"),
        ] {
            let text = format!(
                "seeds = 1\n[analytic]\n[[axes]]\nkey = \"max_accel_mps2\"\nvalues = {values}\n"
            );
            let Err(e) = plan(&text) else {
                panic!("{values} was planned")
            };
            let (line, _, message) = at(e);
            assert_eq!(line, 5, "{message}");
            assert!(
                message.contains("axes[0].values[") && message.contains(needle),
                "{message}"
            );
        }
        let text = "seeds = 1\nscenario = \"../scenarios/open-cv.toml\"\n[[axes]]\n\
                    key = \"description\"\nvalues = [\"one\", \"two\\nlines\"]\n";
        let Err(e) = plan(text) else {
            panic!("a value with a line break was planned")
        };
        let (_, _, message) = at(e);
        assert!(
            message.contains("axes[0].values[1]") && message.contains("line break"),
            "{message}"
        );
    }

    /// A value the base table writes, refused: located where it is written, with its key.
    #[test]
    fn a_refused_base_value_is_located_in_the_base() {
        let text =
            "description = \"x\"\nseeds = 1\n[analytic]\nduration_s = 10.0\nnoise_var_m2 = -4.0\n";
        let Err(e) = plan(text) else {
            panic!("a negative variance was planned")
        };
        let (line, column, message) = at(e);
        assert_eq!((line, column), (5, 16), "{message}");
        assert!(
            message.contains("noise_var_m2") && message.contains("-4"),
            "{message}"
        );
    }

    /// A plan of 10⁹ points is refused from the axes' lengths, before a point is built (building
    /// them would take gigabytes).
    #[test]
    fn a_huge_cross_product_is_refused_before_it_is_built() {
        let keys = [
            "noise_var_m2",
            "tracking.rho",
            "tracking.beta",
            "altitude_m",
            "ts_s",
            "duration_s",
            "max_accel_mps2",
            "max_speed_mps",
            "fov_half_angle_deg",
        ];
        let mut text = "seeds = 1\n[analytic]\n".to_string();
        for k in keys {
            text.push_str(&format!(
                "[[axes]]\nkey = \"{k}\"\nvalues = [1,2,3,4,5,6,7,8,9,10]\n"
            ));
        }
        let Err(e) = plan(&text) else {
            panic!("a 10⁹-point study was planned")
        };
        let (line, _, message) = at(e);
        assert_eq!(line, 1);
        assert!(
            message.contains("1000000000 points × 1 seeds is more than"),
            "{message}"
        );
    }

    /// Line, column and the whole message of an error located in the study file.
    fn at(e: SpecError) -> (usize, usize, String) {
        match e {
            SpecError::Study(e) => match e.origin() {
                Some(Origin::File { line, column, .. }) => (*line, *column, e.to_string()),
                _ => panic!("not located in a file: {e}"),
            },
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
                assert_eq!(a.spec.altitude_m, 60.0);
                assert_eq!(a.spec.noise_var_m2, 4.0);
                assert_eq!(a.spec.tracking.rho, 1.0);
                assert_eq!(a.spec.class, crate::scenario::TargetClass::Linear);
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
            PointInput::Scenario(s) => assert_eq!(s.echo().uavs[0].camera.width_px, 320),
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
            m.contains("unknown field `altitude`") && m.contains("did you mean `altitude_m`"),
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
        assert!(
            m.contains("point 1") && m.contains("altitude_m: expected"),
            "{m}"
        );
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
