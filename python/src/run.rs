//! `skytrack.run(...)` and the `Run` it returns: the closed loop of a scenario (or the analytic
//! loop) exactly as `skytrack run` runs it — the same numbers, bit for bit — with Python
//! trackers beside the built-in ones and a Python detector in place of the scenario's. The GIL
//! is released while Rust works; Ctrl-C stops the run between steps.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use skytrack::output::frames::FrameWriter;
use skytrack::output::steps_csv::steps_csv;
use skytrack::output::{RunFolder, RunOf};
use skytrack::run::summary::summaries;
use skytrack::run::{
    FrameKinds, FrameRequest, RunError, RunOptions, RunRecord, TrackerChoice, TrackerFactory,
};
use skytrack::scenario::TrackerKind;
use skytrack_render::AdapterChoice;

use crate::detector::PyDetector;
use crate::errors::{Kind, no_panic, raise, to_py};
use crate::frames::{KeepFrames, Kept};
use crate::scenario::{Input, PyScenario};
use crate::tracker::PyTrackerFactory;
use crate::values::{from_json, type_name};
use skytrack::run::{Actions, COMMANDED, CommandedFactory};

/// The trackers a Python list asks for.
pub struct Flying {
    /// The built-in ones, in order (the scenario's `trackers`).
    pub builtin: Vec<TrackerKind>,
    /// All of them, in order.
    pub choices: Vec<TrackerChoice>,
    /// The actions of the commanded copies, if `"commanded"` is among them.
    pub commanded: Option<Actions>,
}

/// Parses `trackers`: built-in names, Python tracker objects, and (in a `Sim`) `"commanded"`.
pub fn flying(
    py: Python<'_>,
    trackers: &Bound<'_, PyAny>,
    allow_commanded: bool,
) -> PyResult<Flying> {
    let mut out = Flying {
        builtin: Vec::new(),
        choices: Vec::new(),
        commanded: None,
    };
    let items: Vec<Bound<'_, PyAny>> = match trackers.cast::<PyList>() {
        Ok(list) => list.iter().collect(),
        Err(_) => trackers
            .try_iter()
            .map_err(|_| {
                raise(
                    py,
                    Kind::Scenario,
                    format!("trackers: expected a list, got {}", type_name(trackers)),
                    None,
                )
            })?
            .collect::<PyResult<_>>()?,
    };
    for (i, item) in items.iter().enumerate() {
        if let Ok(name) = item.extract::<String>() {
            if name == COMMANDED && allow_commanded {
                let actions: Actions = Arc::new(Mutex::new(Vec::new()));
                out.choices
                    .push(TrackerChoice::External(Arc::new(CommandedFactory {
                        actions: Arc::clone(&actions),
                    })));
                out.commanded = Some(actions);
                continue;
            }
            let kind: TrackerKind = name.parse().map_err(|e: String| {
                let hint = if name == COMMANDED {
                    " (`commanded` copies are flown by a Sim's actions)"
                } else {
                    ""
                };
                raise(
                    py,
                    Kind::Scenario,
                    format!("trackers[{i}]: {e}{hint}"),
                    None,
                )
            })?;
            out.builtin.push(kind);
            out.choices.push(TrackerChoice::Builtin(kind));
        } else {
            let factory = PyTrackerFactory::new(item).map_err(|e| {
                let message = format!("trackers[{i}]: {}", e.value(py));
                raise(py, Kind::Scenario, message, None)
            })?;
            out.choices.push(TrackerChoice::External(
                Arc::new(factory) as Arc<dyn TrackerFactory>
            ));
        }
    }
    Ok(out)
}

/// The scenario flying `trackers` (its own built-in ones when the list names none) with `seed`,
/// and the run options' tracker list.
pub fn input_for(
    py: Python<'_>,
    scenario: &PyScenario,
    trackers: Option<&Flying>,
    seed: Option<u64>,
) -> PyResult<(PyScenario, Option<Vec<TrackerChoice>>)> {
    let mut scenario = match trackers {
        Some(f) if !f.builtin.is_empty() => scenario.with_trackers(py, &f.builtin)?,
        _ => scenario.clone(),
    };
    if let Some(seed) = seed {
        scenario.input = scenario.input.with_seed(seed);
    }
    Ok((scenario, trackers.map(|f| f.choices.clone())))
}

/// The graphics adapter: `adapter`, else `SKYTRACK_ADAPTER`, else auto (as the CLI).
pub fn adapter_choice(py: Python<'_>, adapter: Option<&str>) -> PyResult<AdapterChoice> {
    let text = adapter
        .map(str::to_string)
        .or_else(|| std::env::var("SKYTRACK_ADAPTER").ok())
        .unwrap_or_default();
    text.parse()
        .map_err(|e: String| raise(py, Kind::Scenario, format!("adapter: {e}"), None))
}

/// Ctrl-C while Rust works: polled every 50 ms from the run's progress, it raises the cancel
/// flag and keeps the `KeyboardInterrupt` to raise once the run has stopped.
#[derive(Clone, Default)]
pub struct Interrupts {
    /// Raised on Ctrl-C.
    pub cancel: Arc<AtomicBool>,
    /// The interrupt to raise.
    pub caught: Arc<Mutex<Option<PyErr>>>,
    last: Arc<Mutex<Option<Instant>>>,
}

impl Interrupts {
    /// Checks for a signal if 50 ms passed since the last check (attaching to Python to ask).
    pub fn poll(&self) {
        let Ok(mut last) = self.last.lock() else {
            return;
        };
        if last.is_some_and(|t| t.elapsed() < Duration::from_millis(50)) {
            return;
        }
        *last = Some(Instant::now());
        if let Some(e) = Python::attach(|py| py.check_signals().err()) {
            if let Ok(mut caught) = self.caught.lock() {
                *caught = Some(e);
            }
            self.cancel.store(true, Ordering::Relaxed);
        }
    }

    /// The interrupt, if one was caught.
    pub fn take(&self) -> Option<PyErr> {
        self.caught.lock().ok().and_then(|mut c| c.take())
    }
}

/// A run error as its Python exception (a caught Ctrl-C as `KeyboardInterrupt`).
pub fn run_error(py: Python<'_>, e: &RunError, interrupts: &Interrupts) -> PyErr {
    if let (RunError::Interrupted { .. }, Some(interrupt)) = (e, interrupts.take()) {
        return interrupt;
    }
    let kind = match e {
        RunError::External { .. } | RunError::Diverged(_) | RunError::Detector { .. } => {
            Kind::Tracker
        }
        RunError::NotInInput { .. } | RunError::NameTaken { .. } | RunError::Budget(_) => {
            Kind::Scenario
        }
        RunError::FrameRate(_) => Kind::Scenario,
        _ => Kind::Run,
    };
    to_py(py, kind, e)
}

/// The closed loop of either input with `options`.
fn run_input(input: &Input, options: &RunOptions) -> Result<RunRecord, RunError> {
    match input {
        Input::Scenario(s) => skytrack::run::scenario(s, options),
        Input::Analytic(a) => skytrack::run::analytic(a, options),
    }
}

/// A finished run: its record and the input it ran.
#[pyclass(name = "Run", module = "skytrack._native")]
pub struct PyRun {
    input: Input,
    record: RunRecord,
    frames: Vec<Kept>,
    folder: Option<PathBuf>,
}

impl PyRun {
    /// The run of `input` that left `record` (and `frames`, in `folder`).
    pub fn new(
        input: Input,
        record: RunRecord,
        frames: Vec<Kept>,
        folder: Option<PathBuf>,
    ) -> Self {
        Self {
            input,
            record,
            frames,
            folder,
        }
    }

    fn of(&self) -> RunOf<'_> {
        crate::scenario::run_of(&self.input)
    }
}

#[pymethods]
impl PyRun {
    /// Every copy's every step, with exactly the columns of `steps.csv` (a pandas DataFrame;
    /// a dict of numpy columns without pandas).
    #[getter]
    fn steps<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = steps_csv(&self.record);
        py.import("skytrack._tables")?
            .call_method1("table_from_csv", (text,))
    }

    /// `steps.csv` as text.
    fn steps_csv(&self) -> String {
        steps_csv(&self.record)
    }

    /// What `summary.json` holds, as a dict.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let trackers = summaries(&self.record);
        let value = self
            .of()
            .summary(&self.record, &trackers)
            .map_err(|e| raise(py, Kind::Run, format!("summary: {e}"), None))?;
        from_json(py, &value)
    }

    /// The saved frames (with `frames=`): dicts of `uav`, `index`, `t_s`, `colour`, `ids` and
    /// `camera` (`K`, `distortion`, `world_from_camera`, `gimbal_rad`).
    #[getter]
    fn frames<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, pyo3::types::PyDict>>> {
        self.frames.iter().map(|k| k.to_dict(py)).collect()
    }

    /// The copies, in record order: dicts of `index`, `uav`, `target`, `tracker`,
    /// `measurement_model`.
    #[getter]
    fn copies<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, pyo3::types::PyDict>>> {
        self.record
            .copies
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let d = pyo3::types::PyDict::new(py);
                d.set_item("index", i)?;
                d.set_item("uav", c.uav)?;
                d.set_item("target", c.target)?;
                d.set_item("tracker", c.tracker.name())?;
                d.set_item("measurement_model", c.gating.map(|g| g.name()))?;
                Ok(d)
            })
            .collect()
    }

    /// Copy `copy`'s steps at full precision (`steps.csv` rounds to µm): `uav_state` (k × 4),
    /// `commanded` and `applied` (k × 2, m/s²), `measurement` (k × 2, NaN in gaps),
    /// `estimate` (k × 2, NaN without one), `error_m` (k), and the `truth` of its target
    /// (k × 4: position, velocity).
    fn arrays<'py>(
        &self,
        py: Python<'py>,
        copy: usize,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let c = self.record.copies.get(copy).ok_or_else(|| {
            let n = self.record.copies.len();
            raise(
                py,
                Kind::Action,
                format!("copy {copy}: the run has {n} copies"),
                None,
            )
        })?;
        let truth = self
            .record
            .truth
            .get(c.target)
            .map(Vec::as_slice)
            .unwrap_or_default();
        let nan2 = [f64::NAN; 2];
        let rows = |f: &dyn Fn(&skytrack::run::StepRecord) -> Vec<f64>| -> Vec<Vec<f64>> {
            c.steps.iter().map(f).collect()
        };
        let d = pyo3::types::PyDict::new(py);
        let put = |name: &str, rows: Vec<Vec<f64>>| -> PyResult<()> {
            let a = numpy::PyArray2::from_vec2(py, &rows)
                .map_err(|e| raise(py, Kind::Run, e.to_string(), None))?;
            d.set_item(name, a)
        };
        put("uav_state", rows(&|s| s.uav.as_slice().to_vec()))?;
        put("commanded", rows(&|s| s.commanded.as_slice().to_vec()))?;
        put("applied", rows(&|s| s.applied.as_slice().to_vec()))?;
        put(
            "measurement",
            rows(&|s| s.measurement.map_or(nan2, |m| [m[0], m[1]]).to_vec()),
        )?;
        put(
            "estimate",
            rows(&|s| s.estimate.map_or(nan2, |m| [m[0], m[1]]).to_vec()),
        )?;
        put(
            "truth",
            truth
                .iter()
                .take(c.steps.len())
                .map(|t| vec![t.position[0], t.position[1], t.velocity[0], t.velocity[1]])
                .collect(),
        )?;
        let errors: Vec<f64> = c.steps.iter().map(|s| s.error_m).collect();
        d.set_item("error_m", numpy::PyArray1::from_vec(py, errors))?;
        Ok(d)
    }

    /// The run folder written (with `out=`), else `None`.
    #[getter]
    fn folder(&self) -> Option<PathBuf> {
        self.folder.clone()
    }

    /// The scene's buildings as boxes: `centre_m` (N, 3; east, north, half the height),
    /// `half_size_m` (N, 3; along the footprint's x, y, and up) and `yaw_rad` (N,, counter-
    /// clockwise from east); none for the analytic loop.
    #[getter]
    fn buildings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let all = match &self.input {
            Input::Scenario(s) => s.scene.all_buildings(),
            Input::Analytic(_) => Vec::new(),
        };
        let n = all.len();
        let centre: Vec<f64> = all
            .iter()
            .flat_map(|b| [b.centre_m[0], b.centre_m[1], b.height_m / 2.0])
            .collect();
        let half: Vec<f64> = all
            .iter()
            .flat_map(|b| [b.size_m[0] / 2.0, b.size_m[1] / 2.0, b.height_m / 2.0])
            .collect();
        let yaw: Vec<f64> = all
            .iter()
            .map(|b| b.yaw_ccw_from_east_deg.to_radians())
            .collect();
        let d = PyDict::new(py);
        d.set_item("centre_m", PyArray1::from_vec(py, centre).reshape([n, 3])?)?;
        d.set_item("half_size_m", PyArray1::from_vec(py, half).reshape([n, 3])?)?;
        d.set_item("yaw_rad", PyArray1::from_vec(py, yaw))?;
        Ok(d)
    }

    /// The seed it ran with.
    #[getter]
    fn seed(&self) -> u64 {
        self.input.seed()
    }

    /// Writes `steps.csv`, `summary.json`, the plots and `report.html` into `dir` (made if
    /// missing); returns the files written.
    fn write(&self, py: Python<'_>, dir: PathBuf) -> PyResult<Vec<PathBuf>> {
        no_panic(py, || {
            std::fs::create_dir_all(&dir)
                .map_err(|e| raise(py, Kind::Run, format!("{}: {e}", dir.display()), None))?;
            let (_, files) = py
                .detach(|| self.of().write(&dir, &self.record))
                .map_err(|e| to_py(py, Kind::Run, &e))?;
            Ok(files)
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Run({} copies × {} steps, seed {})",
            self.record.copies.len(),
            self.record.steps(),
            self.seed()
        )
    }
}

/// Runs `scenario` once (see the package docs for every argument).
#[pyfunction]
#[pyo3(signature = (scenario, seed=None, trackers=None, frames=None, frame_rate_hz=None, out=None, detector=None, adapter=None))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of the Python function
pub fn run(
    py: Python<'_>,
    scenario: &PyScenario,
    seed: Option<u64>,
    trackers: Option<&Bound<'_, PyAny>>,
    frames: Option<&str>,
    frame_rate_hz: Option<f64>,
    out: Option<PathBuf>,
    detector: Option<&Bound<'_, PyAny>>,
    adapter: Option<&str>,
) -> PyResult<PyRun> {
    no_panic(py, || {
        let flying = trackers.map(|t| flying(py, t, false)).transpose()?;
        let (scenario, choices) = input_for(py, scenario, flying.as_ref(), seed)?;
        let kinds = frames
            .map(|f| {
                f.parse::<FrameKinds>()
                    .map_err(|e| raise(py, Kind::Scenario, format!("frames: {e}"), None))
            })
            .transpose()?;
        if scenario.is_analytic() && (kinds.is_some() || detector.is_some()) {
            return Err(raise(
                py,
                Kind::Scenario,
                "frames and detector need a rendered scenario; the analytic loop renders nothing"
                    .into(),
                None,
            ));
        }
        let detector = detector
            .map(|d| {
                PyDetector::new(d).map_err(|e| {
                    let message = format!("detector: {}", e.value(py));
                    raise(py, Kind::Scenario, message, None)
                })
            })
            .transpose()?;
        let folder = match &out {
            Some(out) => {
                let stem = format!("{}-seed{}", scenario.stem(), scenario.input.seed());
                Some(RunFolder::create(out, &stem).map_err(|e| to_py(py, Kind::Run, &e))?)
            }
            None => None,
        };
        let sink = kinds.map(|_| {
            Arc::new(KeepFrames {
                kept: Mutex::new(Vec::new()),
                writer: folder
                    .as_ref()
                    .map(|f| FrameWriter::new(&f.path().join("frames"))),
            })
        });
        let interrupts = Interrupts::default();
        let poll = interrupts.clone();
        let options = RunOptions {
            adapter: adapter_choice(py, adapter)?,
            frames: sink.clone().zip(kinds).map(|(sink, kinds)| FrameRequest {
                kinds,
                rate_hz: frame_rate_hz,
                sink,
            }),
            progress: Some(Arc::new(move |_, _| poll.poll())),
            cancel: Some(Arc::clone(&interrupts.cancel)),
            trackers: choices,
            detector: detector.map(|d| Arc::new(d) as Arc<dyn skytrack::run::ExternalDetector>),
            ..RunOptions::default()
        };
        let input = scenario.input.clone();
        let ran = py.detach(|| run_input(&input, &options));
        drop(options);
        finish(py, input, ran, sink, folder, &interrupts)
    })
}

/// After the loop: the frames written and the folder made final (or marked incomplete).
fn finish(
    py: Python<'_>,
    input: Input,
    ran: Result<RunRecord, RunError>,
    sink: Option<Arc<KeepFrames>>,
    folder: Option<RunFolder>,
    interrupts: &Interrupts,
) -> PyResult<PyRun> {
    let written = sink
        .as_ref()
        .and_then(|s| s.writer.as_ref())
        .map(FrameWriter::finish);
    let record = match ran {
        Ok(record) => record,
        Err(e) => {
            let err = run_error(py, &e, interrupts);
            if let Some(f) = folder {
                f.abandon(&skytrack::study::error::error_chain(&e));
            }
            return Err(err);
        }
    };
    let kept =
        match &sink {
            Some(s) => std::mem::take(&mut *s.kept.lock().map_err(|_| {
                raise(py, Kind::Run, "saving frames: the store broke".into(), None)
            })?),
            None => Vec::new(),
        };
    let path = match folder {
        None => None,
        Some(f) => {
            let wrote = match written {
                Some(Err(e)) => Err(to_py(py, Kind::Run, &e)),
                Some(Ok(n)) if n != record.frame_images => Err(raise(
                    py,
                    Kind::Run,
                    format!(
                        "saving frames: {n} file(s) written of {} handed over",
                        record.frame_images
                    ),
                    None,
                )),
                _ => py
                    .detach(|| crate::scenario::run_of(&input).write(f.path(), &record))
                    .map_err(|e| to_py(py, Kind::Run, &e)),
            };
            match wrote {
                Ok(_) => Some(f.complete().map_err(|e| to_py(py, Kind::Run, &e))?),
                Err(err) => {
                    f.abandon(&err.to_string());
                    return Err(err);
                }
            }
        }
    };
    Ok(PyRun::new(input, record, kept, path))
}
