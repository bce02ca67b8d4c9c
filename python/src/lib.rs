//! The Python package's native module, `skytrack._native`: scenarios and runs as values
//! ([`scenario`], [`run`]), studies ([`study`]), the steppable loop ([`sim`]), Python trackers
//! and detectors in the loop ([`tracker`], [`detector`]), learning tasks ([`learn`]), kept frames ([`frames`]), values and
//! errors across the border ([`values`], [`errors`]). The package's Python side
//! (`skytrack/__init__.py`) re-exports it with the error classes and the table helpers.

pub mod detector;
pub mod errors;
pub mod frames;
pub mod learn;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod study;
pub mod tracker;
pub mod values;

use pyo3::prelude::*;

/// Panics inside the guard every entry point uses (for the test that a panic surfaces as
/// `RunError`, never as pyo3's `PanicException`).
#[pyfunction]
#[allow(clippy::panic)] // the one deliberate panic: what the guard is tested with
fn _panic_inside_the_guard(py: Python<'_>, message: &str) -> PyResult<()> {
    errors::no_panic(py, || -> PyResult<()> {
        std::panic::panic_any(message.to_string())
    })
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<run::PyRun>()?;
    m.add_class::<sim::PySim>()?;
    m.add_class::<study::PyStudy>()?;
    m.add_class::<tracker::PyMeasurement>()?;
    m.add_class::<learn::PyTaskCore>()?;
    m.add_class::<learn::PyTaskBatch>()?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(study::run_study, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_inside_the_guard, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::_scenario_from_state, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
