//! skytrack's errors as the Python exceptions of `skytrack.errors`: the message is the CLI's
//! (the error and its causes on one line), and a Python exception that caused it (raised in a
//! tracker or detector) becomes the new exception's `__cause__`, traceback and all. A panic is
//! caught at every entry point and raised as `RunError`, never as `PanicException`.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::prelude::*;
use skytrack::study::error::error_chain;

/// The exception classes of `skytrack.errors`.
#[derive(Clone, Copy)]
pub enum Kind {
    /// A bad scenario, spec, key path or value (a `ValueError`).
    Scenario,
    /// A run that could not go on (a `RuntimeError`).
    Run,
    /// A study that could not go on (a `RuntimeError`).
    Study,
    /// An action of the wrong shape or type (a `ValueError`).
    Action,
    /// A Python tracker or detector that returned what it may not (a `RunError`).
    Tracker,
}

impl Kind {
    fn class(self) -> &'static str {
        match self {
            Kind::Scenario => "ScenarioError",
            Kind::Run => "RunError",
            Kind::Study => "StudyError",
            Kind::Action => "ActionError",
            Kind::Tracker => "TrackerError",
        }
    }
}

/// A new exception of `kind` with `message`, and `cause` as its `__cause__`.
pub fn raise(py: Python<'_>, kind: Kind, message: String, cause: Option<PyErr>) -> PyErr {
    let made = py
        .import("skytrack.errors")
        .and_then(|m| m.getattr(kind.class()))
        .and_then(|class| class.call1((message.clone(),)));
    let err = match made {
        Ok(exc) => PyErr::from_value(exc),
        // The package is broken if its errors module is missing: say so, with the message.
        Err(e) => pyo3::exceptions::PyImportError::new_err(format!(
            "skytrack.errors could not be imported ({e}); the error was: {message}"
        )),
    };
    if cause.is_some() {
        err.set_cause(py, cause);
    }
    err
}

/// The first Python exception among `e`'s causes, as a new reference to it.
pub fn python_cause(py: Python<'_>, e: &(dyn std::error::Error + 'static)) -> Option<PyErr> {
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(s) = source {
        if let Some(py_err) = s.downcast_ref::<PyErr>() {
            return Some(py_err.clone_ref(py));
        }
        source = s.source();
    }
    None
}

/// `e` as an exception of `kind`, with the CLI's message and any Python cause.
pub fn to_py(py: Python<'_>, kind: Kind, e: &(dyn std::error::Error + 'static)) -> PyErr {
    raise(py, kind, error_chain(e), python_cause(py, e))
}

/// A configuration error (file, key path, value) as `ScenarioError`.
pub fn scenario_error(py: Python<'_>, e: &skytrack::config::ConfigError) -> PyErr {
    to_py(py, Kind::Scenario, e)
}

/// Runs `f`, turning a panic into `RunError` (a bug of skytrack's, said so).
pub fn no_panic<T>(py: Python<'_>, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".into());
            Err(raise(
                py,
                Kind::Run,
                format!("internal error in skytrack (please report it): {what}"),
                None,
            ))
        }
    }
}
