//! `skytrack.study(...)`: a study file or dict run into its folder exactly as `skytrack study`
//! runs it (the same `runs.csv`, `study.json`, `--resume` semantics), on Rust threads with the
//! GIL released; Ctrl-C stops it cleanly, keeping every finished run for `resume=True`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use skytrack::run::{Budget, TrackerChoice, TrackerFactory};
use skytrack::study::{self, MAX_JOBS, Progress, Shard, StudyError, StudyOptions, StudyOutcome};

use crate::errors::{Kind, no_panic, raise, to_py};
use crate::run::{Interrupts, adapter_choice, flying};
use crate::values::{from_json, to_toml};

/// A finished study: its folder and what it found.
#[pyclass(name = "Study", module = "skytrack._native")]
pub struct PyStudy {
    dir: PathBuf,
    stats: serde_json::Value,
    files: Vec<PathBuf>,
}

#[pymethods]
impl PyStudy {
    /// `runs.csv`: one row per run and copy (a pandas DataFrame; a dict of numpy columns without
    /// pandas).
    #[getter]
    fn runs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let path = self.dir.join(study::folder::RUNS_CSV);
        let text = std::fs::read_to_string(&path)
            .map_err(|e| raise(py, Kind::Study, format!("{}: {e}", path.display()), None))?;
        py.import("skytrack._tables")?
            .call_method1("table_from_csv", (text,))
    }

    /// `study.json`: every point's statistics with 95 % intervals, as a dict.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.stats)
    }

    /// The study folder.
    #[getter]
    fn folder(&self) -> PathBuf {
        self.dir.clone()
    }

    /// The files the study wrote.
    #[getter]
    fn files(&self) -> Vec<PathBuf> {
        self.files.clone()
    }

    fn __repr__(&self) -> String {
        format!("Study({})", self.dir.display())
    }
}

/// The plan of a study file (a path) or a study spec (a dict, as the file's TOML would be).
fn plan_of(
    py: Python<'_>,
    spec: &Bound<'_, PyAny>,
    budget: &Budget,
) -> PyResult<(study::spec::Plan, String)> {
    let scenario_error = |e: StudyError| to_py(py, Kind::Scenario, &e);
    if let Ok(d) = spec.cast::<PyDict>() {
        let value = to_toml(d.as_any(), "spec").map_err(|e| {
            let message = format!("study spec: {}", e.value(py));
            raise(py, Kind::Scenario, message, None)
        })?;
        let text = toml::to_string(&value)
            .map_err(|e| raise(py, Kind::Scenario, format!("study spec: {e}"), None))?;
        let plan = study::spec::load("<study dict>", &text, Path::new("."), budget)
            .map_err(|e| scenario_error(e.into()))?;
        return Ok((plan, "study".into()));
    }
    let path: PathBuf = spec.extract().map_err(|_| {
        raise(
            py,
            Kind::Scenario,
            format!(
                "spec: expected a study file's path or a dict, got {}",
                crate::values::type_name(spec)
            ),
            None,
        )
    })?;
    let plan = study::spec::load_file(&path, budget).map_err(|e| scenario_error(e.into()))?;
    let stem = path
        .file_stem()
        .map_or_else(|| "study".into(), |s| s.to_string_lossy().to_string());
    Ok((plan, stem))
}

/// Python trackers flown in every run after the built-in ones.
fn external(
    py: Python<'_>,
    trackers: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<Arc<dyn TrackerFactory>>> {
    let Some(t) = trackers else {
        return Ok(Vec::new());
    };
    let f = flying(py, t, false)?;
    if !f.builtin.is_empty() {
        return Err(raise(
            py,
            Kind::Scenario,
            "trackers: a study's built-in trackers are set in its spec (`trackers` of the base or \
             an axis); pass only Python tracker objects here"
                .into(),
            None,
        ));
    }
    Ok(f.choices
        .into_iter()
        .filter_map(|c| match c {
            TrackerChoice::External(f) => Some(f),
            TrackerChoice::Builtin(_) => None,
        })
        .collect())
}

/// Runs a study (see the package docs for every argument).
#[pyfunction]
#[pyo3(name = "study", signature = (spec, out=None, jobs=None, resume=false, shard=None, trackers=None, adapter=None, progress=true, retry_failed=false))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of the Python function
pub fn run_study(
    py: Python<'_>,
    spec: &Bound<'_, PyAny>,
    out: Option<PathBuf>,
    jobs: Option<usize>,
    resume: bool,
    shard: Option<&str>,
    trackers: Option<&Bound<'_, PyAny>>,
    adapter: Option<&str>,
    progress: bool,
    retry_failed: bool,
) -> PyResult<PyStudy> {
    no_panic(py, || {
        let budget = Budget::default();
        let (plan, stem) = plan_of(py, spec, &budget)?;
        let shard: Option<Shard> = shard
            .map(|s| {
                s.parse()
                    .map_err(|e: String| raise(py, Kind::Scenario, format!("shard: {e}"), None))
            })
            .transpose()?;
        let jobs = match jobs {
            Some(0) => return Err(raise(py, Kind::Scenario, "jobs: at least 1".into(), None)),
            Some(j) if j > MAX_JOBS => {
                let message = format!("jobs={j}: at most {MAX_JOBS} threads");
                return Err(raise(py, Kind::Scenario, message, None));
            }
            Some(j) => j,
            None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        };
        let dir = out.unwrap_or_else(|| Path::new("out").join(stem));
        let interrupts = Interrupts::default();
        let last_bucket = AtomicUsize::new(0);
        let options = StudyOptions {
            jobs,
            shard,
            resume,
            retry_failed,
            adapter: adapter_choice(py, adapter)?,
            budget,
            cancel: Arc::clone(&interrupts.cancel),
            progress: &|p| {
                if progress {
                    report(&last_bucket, p);
                }
            },
            external: external(py, trackers)?,
        };
        let outcome = py.detach(|| watch(&interrupts, || study::run_study(&plan, &dir, &options)));
        match outcome {
            Some(Ok(outcome)) => finished(py, outcome),
            Some(Err(StudyError::Interrupted { .. }))
                if interrupts.caught.lock().is_ok_and(|c| c.is_some()) =>
            {
                Err(interrupts
                    .take()
                    .unwrap_or_else(|| raise(py, Kind::Study, "interrupted".into(), None)))
            }
            Some(Err(e)) => {
                let kind = match e {
                    StudyError::Spec(_)
                    | StudyError::NotEmpty(_)
                    | StudyError::DifferentStudy { .. } => Kind::Scenario,
                    _ => Kind::Study,
                };
                Err(to_py(py, kind, &e))
            }
            None => Err(raise(
                py,
                Kind::Study,
                "internal error in skytrack: the study's thread panicked (please report it)".into(),
                None,
            )),
        }
    })
}

/// A line on stderr per 5 % of the study's runs.
fn report(last_bucket: &AtomicUsize, p: Progress) {
    let bucket = p.done * 20 / p.total.max(1);
    if last_bucket.swap(bucket, Ordering::Relaxed) != bucket {
        let failed = if p.failed > 0 {
            format!(", {} failed", p.failed)
        } else {
            String::new()
        };
        eprintln!(
            "  runs {}/{} ({}%){failed}",
            p.done,
            p.total,
            p.done * 100 / p.total.max(1)
        );
    }
}

/// Runs `work` on a thread of its own while this one polls for Ctrl-C; `None` if it panicked.
fn watch<T: Send>(interrupts: &Interrupts, work: impl FnOnce() -> T + Send) -> Option<T> {
    std::thread::scope(|scope| {
        let handle = scope.spawn(work);
        while !handle.is_finished() {
            std::thread::sleep(Duration::from_millis(20));
            interrupts.poll();
        }
        handle.join().ok()
    })
}

fn finished(py: Python<'_>, outcome: StudyOutcome) -> PyResult<PyStudy> {
    let stats = serde_json::to_value(&outcome.stats)
        .map_err(|e| raise(py, Kind::Study, format!("study.json: {e}"), None))?;
    Ok(PyStudy {
        dir: outcome.dir,
        stats,
        files: outcome.files,
    })
}
