//! `skytrack.Scenario`: a scenario file, the embedded default, TOML text or the analytic loop,
//! with overrides by key path — the same documents, key paths and messages as the CLI's
//! `--set` and the studies' axes. Every edit is checked at once: a scenario that exists is valid.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use skytrack::config::{self, ConfigError, Document, KeyPath, Origin, Override};
use skytrack::scenario::analytic::{self, ANALYTIC_DEFAULTS_NAME};
use skytrack::scenario::{self, TrackerKind};

use crate::errors::{Kind, no_panic, raise, scenario_error};
use crate::values::{from_json, to_toml};

/// A validated input of either loop.
pub use skytrack::run::RunInput as Input;

/// What a record of an input is a run of.
pub fn run_of(input: &Input) -> skytrack::output::RunOf<'_> {
    match input {
        Input::Scenario(s) => skytrack::output::RunOf::Scenario(s),
        Input::Analytic(a) => skytrack::output::RunOf::Analytic(a),
    }
}

/// Where a scenario's document comes from.
#[derive(Clone)]
enum Base {
    /// A scenario document; `dir` resolves its relative scene path.
    Scenario { doc: Document, dir: PathBuf },
    /// An analytic spec document.
    Analytic { doc: Document },
}

/// A scenario (or the analytic loop) with its overrides, validated.
#[pyclass(name = "Scenario", module = "skytrack._native")]
#[derive(Clone)]
pub struct PyScenario {
    base: Base,
    overrides: Vec<Override>,
    /// The validated input.
    pub input: Input,
}

impl PyScenario {
    fn resolve(base: &Base, overrides: &[Override]) -> Result<Input, ConfigError> {
        Ok(match base {
            Base::Scenario { doc, dir } => Input::Scenario(Arc::new(scenario::from_document(
                doc.clone(),
                dir,
                overrides,
            )?)),
            Base::Analytic { doc } => {
                Input::Analytic(Arc::new(analytic::from_document(doc.clone(), overrides)?))
            }
        })
    }

    fn new(py: Python<'_>, base: Base, overrides: Vec<Override>) -> PyResult<Self> {
        let input = no_panic(py, || {
            Self::resolve(&base, &overrides).map_err(|e| scenario_error(py, &e))
        })?;
        Ok(Self {
            base,
            overrides,
            input,
        })
    }

    fn build(
        py: Python<'_>,
        base: Base,
        overrides: Option<&Bound<'_, PyDict>>,
        origin: &str,
    ) -> PyResult<Self> {
        let list = match overrides {
            Some(d) => overrides_of(py, d, origin)?,
            None => Vec::new(),
        };
        Self::new(py, base, list)
    }

    /// Whether this is the analytic loop.
    pub fn is_analytic(&self) -> bool {
        matches!(self.input, Input::Analytic(_))
    }

    /// The built-in trackers it flies.
    pub fn builtin_trackers(&self) -> &[TrackerKind] {
        match &self.input {
            Input::Scenario(s) => s.trackers(),
            Input::Analytic(a) => &a.trackers,
        }
    }

    /// The same scenario flying the built-in `trackers` (as `--trackers` would set them).
    pub fn with_trackers(&self, py: Python<'_>, trackers: &[TrackerKind]) -> PyResult<Self> {
        if trackers == self.builtin_trackers() {
            return Ok(self.clone());
        }
        let mut list = self.overrides.clone();
        list.push(Override {
            key: KeyPath::root().key("trackers"),
            value: toml::Value::Array(
                trackers
                    .iter()
                    .map(|k| toml::Value::String(k.spelling().into()))
                    .collect(),
            ),
            origin: Origin::Argument("run(trackers=…)".into()),
        });
        Self::new(py, self.base.clone(), list)
    }

    /// The run folder's name before `-seed{k}`, as the CLI names it.
    pub fn stem(&self) -> String {
        match (&self.input, &self.base) {
            (Input::Analytic(a), _) => format!("analytic-{}", a.spec.class.name()),
            (Input::Scenario(_), Base::Scenario { doc, .. }) => {
                let name = doc.name();
                if name == scenario::DEFAULT_SCENARIO_NAME {
                    "default".into()
                } else if name.starts_with('<') {
                    "scenario".into()
                } else {
                    Path::new(name)
                        .file_stem()
                        .map_or_else(|| "scenario".into(), |s| config::clip(&s.to_string_lossy()))
                }
            }
            (Input::Scenario(_), Base::Analytic { .. }) => "scenario".into(),
        }
    }
}

/// One override from Python: key path `key` (parsed as `--set` parses it) set to `value`.
fn override_of(
    py: Python<'_>,
    key: &str,
    value: &Bound<'_, PyAny>,
    origin: &str,
) -> PyResult<Override> {
    let at = Origin::Argument(format!("{origin}[{key:?}]"));
    let key_path: KeyPath = key.parse().map_err(|e| {
        raise(
            py,
            Kind::Scenario,
            format!("{at}: `{}` is not a key path: {e}", config::clip(key)),
            None,
        )
    })?;
    let value = to_toml(value, key).map_err(|e| {
        let message = format!("{at}: {}", e.value(py));
        raise(py, Kind::Scenario, message, None)
    })?;
    Ok(Override {
        key: key_path,
        value,
        origin: at,
    })
}

/// Every item of a dict as an override, in the dict's order.
fn overrides_of(
    py: Python<'_>,
    overrides: &Bound<'_, PyDict>,
    origin: &str,
) -> PyResult<Vec<Override>> {
    overrides
        .iter()
        .map(|(k, v)| {
            let key: String = k.extract().map_err(|_| {
                raise(
                    py,
                    Kind::Scenario,
                    format!("{origin}: keys are key paths (strings)"),
                    None,
                )
            })?;
            override_of(py, &key, &v, origin)
        })
        .collect()
}

fn read(py: Python<'_>, path: &Path) -> PyResult<Document> {
    config::read_document(path).map_err(|e| scenario_error(py, &e))
}

#[pymethods]
impl PyScenario {
    /// A scenario file (TOML); its scene path is relative to the file.
    #[staticmethod]
    #[pyo3(signature = (path, overrides=None))]
    fn load(
        py: Python<'_>,
        path: PathBuf,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let doc = read(py, &path)?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Self::build(py, Base::Scenario { doc, dir }, overrides, "overrides")
    }

    /// The embedded default scenario (the one `skytrack run` runs without a file).
    #[staticmethod]
    #[pyo3(signature = (overrides=None))]
    fn default(py: Python<'_>, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let doc = scenario::default_document().map_err(|e| scenario_error(py, &e))?;
        let dir = PathBuf::from(".");
        Self::build(py, Base::Scenario { doc, dir }, overrides, "overrides")
    }

    /// A scenario from TOML text; `base_dir` resolves a relative scene path.
    #[staticmethod]
    #[pyo3(signature = (text, overrides=None, base_dir=None, name=None))]
    fn from_toml(
        py: Python<'_>,
        text: &str,
        overrides: Option<&Bound<'_, PyDict>>,
        base_dir: Option<PathBuf>,
        name: Option<String>,
    ) -> PyResult<Self> {
        let name = name.unwrap_or_else(|| "<scenario text>".into());
        let doc = Document::parse(&name, text).map_err(|e| scenario_error(py, &e))?;
        let dir = base_dir.unwrap_or_else(|| PathBuf::from("."));
        Self::build(py, Base::Scenario { doc, dir }, overrides, "overrides")
    }

    /// The analytic loop: its Table 3.1 defaults (or the spec file `path`), with every keyword
    /// an override (`noise_var_m2=4`, `tracking={"rho": 0.9}`; `class` as `**{"class": "cv"}`
    /// or in `overrides`).
    #[staticmethod]
    #[pyo3(signature = (path=None, overrides=None, **options))]
    fn analytic(
        py: Python<'_>,
        path: Option<PathBuf>,
        overrides: Option<&Bound<'_, PyDict>>,
        options: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let doc = match &path {
            Some(p) => read(py, p)?,
            None => Document::defaults(ANALYTIC_DEFAULTS_NAME),
        };
        let mut list = match options {
            Some(o) => overrides_of(py, o, "Scenario.analytic")?,
            None => Vec::new(),
        };
        if let Some(o) = overrides {
            list.extend(overrides_of(py, o, "overrides")?);
        }
        Self::new(py, Base::Analytic { doc }, list)
    }

    /// Sets `key` (a key path, as `--set` and study axes write it) to `value`, checked at once;
    /// returns the scenario, edited in place.
    fn set<'py>(
        mut slf: PyRefMut<'py, Self>,
        key: &str,
        value: &Bound<'py, PyAny>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        let py = slf.py();
        let o = override_of(py, key, value, "Scenario.set")?;
        let mut overrides = slf.overrides.clone();
        overrides.push(o);
        slf.input = no_panic(py, || {
            Self::resolve(&slf.base, &overrides).map_err(|e| scenario_error(py, &e))
        })?;
        slf.overrides = overrides;
        Ok(slf)
    }

    /// A copy with `overrides` (a dict of key path → value) applied.
    #[pyo3(name = "with_overrides")]
    fn copy_with(&self, py: Python<'_>, overrides: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut list = self.overrides.clone();
        list.extend(overrides_of(py, overrides, "overrides")?);
        Self::new(py, self.base.clone(), list)
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    /// Pickles as its document (name, text, scene directory) and its overrides, rebuilt and
    /// checked again on unpickling.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let rebuild = py
            .import("skytrack._native")?
            .getattr("_scenario_from_state")?;
        let (kind, doc, dir) = match &self.base {
            Base::Scenario { doc, dir } => ("scenario", doc, Some(dir.clone())),
            Base::Analytic { doc } => ("analytic", doc, None),
        };
        let overrides: Vec<(String, String, String)> = self
            .overrides
            .iter()
            .map(|o| {
                let origin = match &o.origin {
                    Origin::Argument(a) => a.clone(),
                    other => other.to_string(),
                };
                (o.key.to_string(), o.value.to_string(), origin)
            })
            .collect();
        let state = (kind, doc.name(), doc.text(), dir, overrides).into_pyobject(py)?;
        Ok((rebuild, state.into_any()))
    }

    /// The overrides applied, in order, as (key path, TOML value text).
    #[getter]
    fn overrides(&self) -> Vec<(String, String)> {
        self.overrides
            .iter()
            .map(|o| (o.key.to_string(), o.value.to_string()))
            .collect()
    }

    /// "scenario" or "analytic".
    #[getter]
    fn kind(&self) -> &'static str {
        if self.is_analytic() {
            "analytic"
        } else {
            "scenario"
        }
    }

    /// The seed a run uses without `seed=`.
    #[getter]
    fn seed(&self) -> u64 {
        self.input.seed()
    }

    /// The control period T_s (s).
    #[getter]
    fn ts_s(&self) -> f64 {
        match &self.input {
            Input::Scenario(s) => s.ts_s(),
            Input::Analytic(a) => a.ts_s,
        }
    }

    /// Control steps of a run.
    #[getter]
    fn steps(&self) -> usize {
        match &self.input {
            Input::Scenario(s) => s.steps(),
            Input::Analytic(a) => a.steps,
        }
    }

    /// The built-in trackers it flies, spelled as `trackers=` takes them.
    #[getter]
    fn trackers(&self) -> Vec<&'static str> {
        self.builtin_trackers()
            .iter()
            .map(|k| k.spelling())
            .collect()
    }

    /// The number of UAVs.
    #[getter]
    fn uavs(&self) -> usize {
        match &self.input {
            Input::Scenario(s) => s.uavs.len(),
            Input::Analytic(a) => a.uavs.len(),
        }
    }

    /// The measurement models compared (scenarios; empty for the analytic loop).
    #[getter]
    fn measurement_models(&self) -> Vec<&'static str> {
        match &self.input {
            Input::Scenario(s) => s.models().iter().map(|m| m.name()).collect(),
            Input::Analytic(_) => Vec::new(),
        }
    }

    /// The scene's buildings from its GeoJSON file, in file order, in the scene's frame: dicts
    /// of `outer` (N, 2; east, north m, counter-clockwise, not closed), `holes` (a list of
    /// (M, 2), clockwise) and `height_m`. Empty for the analytic loop and box-only scenes.
    fn footprints<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let Input::Scenario(s) = &self.input else {
            return Ok(Vec::new());
        };
        let ring = |r: &[nalgebra::Vector2<f64>]| -> PyResult<Bound<'py, PyAny>> {
            let flat: Vec<f64> = r.iter().flat_map(|p| [p[0], p[1]]).collect();
            Ok(PyArray1::from_vec(py, flat)
                .reshape([r.len(), 2])?
                .into_any())
        };
        s.scene
            .prisms
            .iter()
            .map(|p| {
                let d = PyDict::new(py);
                d.set_item("outer", ring(p.footprint.outer())?)?;
                let holes: Vec<_> = p
                    .footprint
                    .holes()
                    .iter()
                    .map(|h| ring(h))
                    .collect::<PyResult<_>>()?;
                d.set_item("holes", holes)?;
                d.set_item("height_m", p.height_m)?;
                Ok(d)
            })
            .collect()
    }

    /// Whether a building (the ground, a box or a prism) blocks each segment from `starts[i]`
    /// to `ends[i]` ((N, 3) arrays, ENU m), by the line-of-sight test runs use (which stops
    /// 1 mm short of the end): a bool array (N,).
    fn segments_blocked<'py>(
        &self,
        py: Python<'py>,
        starts: PyReadonlyArray2<'py, f64>,
        ends: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let Input::Scenario(s) = &self.input else {
            return Err(raise(
                py,
                Kind::Scenario,
                "the analytic loop has no buildings".into(),
                None,
            ));
        };
        let (a, b) = (starts.as_array(), ends.as_array());
        if a.ncols() != 3 || a.shape() != b.shape() {
            return Err(raise(
                py,
                Kind::Scenario,
                format!(
                    "starts and ends must both be (N, 3); got {:?} and {:?}",
                    a.shape(),
                    b.shape()
                ),
                None,
            ));
        }
        let blocked = no_panic(py, || {
            let world = skytrack_sim::world::World::new(&s.scene, &[], 0.01)
                .map_err(|e| raise(py, Kind::Scenario, e.to_string(), None))?;
            let v = |m: &numpy::ndarray::ArrayView2<'_, f64>, i: usize| {
                nalgebra::Vector3::new(m[[i, 0]], m[[i, 1]], m[[i, 2]])
            };
            Ok((0..a.nrows())
                .map(|i| world.segment_blocked(&v(&a, i), &v(&b, i)))
                .collect::<Vec<bool>>())
        })?;
        Ok(PyArray1::from_vec(py, blocked))
    }

    /// The resolved input, every default filled in, as a dict (what `summary.json` echoes).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let value = match &self.input {
            Input::Scenario(s) => serde_json::to_value(s.echo()),
            Input::Analytic(a) => serde_json::to_value(&a.spec),
        }
        .map_err(|e| raise(py, Kind::Scenario, e.to_string(), None))?;
        from_json(py, &value)
    }

    fn __repr__(&self) -> String {
        let name = match &self.base {
            Base::Scenario { doc, .. } | Base::Analytic { doc } => doc.name().to_string(),
        };
        format!(
            "Scenario({}, {} override(s), seed {})",
            name,
            self.overrides.len(),
            self.seed()
        )
    }
}

/// A pickled scenario rebuilt (see `Scenario.__reduce__`).
#[pyfunction]
pub fn _scenario_from_state(
    py: Python<'_>,
    kind: &str,
    name: &str,
    text: &str,
    dir: Option<PathBuf>,
    overrides: Vec<(String, String, String)>,
) -> PyResult<PyScenario> {
    no_panic(py, || {
        let doc = if text.is_empty() {
            Document::defaults(name)
        } else {
            Document::parse(name, text).map_err(|e| scenario_error(py, &e))?
        };
        let base = match kind {
            "analytic" => Base::Analytic { doc },
            _ => Base::Scenario {
                doc,
                dir: dir.unwrap_or_else(|| PathBuf::from(".")),
            },
        };
        let list = overrides
            .into_iter()
            .map(|(key, value, origin)| {
                let key: KeyPath = key
                    .parse()
                    .map_err(|e| raise(py, Kind::Scenario, format!("{origin}: {e}"), None))?;
                let table: toml::Table = format!("v = {value}")
                    .parse()
                    .map_err(|e| raise(py, Kind::Scenario, format!("{origin}: {e}"), None))?;
                let value = table
                    .get("v")
                    .cloned()
                    .unwrap_or(toml::Value::Boolean(false));
                Ok(Override {
                    key,
                    value,
                    origin: Origin::Argument(origin),
                })
            })
            .collect::<PyResult<Vec<_>>>()?;
        PyScenario::new(py, base, list)
    })
}
