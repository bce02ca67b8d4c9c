//! Python trackers in the loop: any object with `step(t_s, uav_state, measurement)` (and
//! optionally `reset(info)`, `name`, `target_estimate()`) is deep-copied for every copy it flies.

use std::cell::RefCell;

use nalgebra::{Vector2, Vector4};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use skytrack::run::{CopyInfo, ExternalFault, ExternalTracker, TrackerFactory};
use skytrack_control::Measurement;

/// What a Python tracker returned that is not an acceleration.
#[derive(Debug, thiserror::Error)]
#[error(
    "{method} returned {what}; expected two accelerations (m/s²): a sequence or array of 2 numbers"
)]
pub struct BadReturn {
    /// The method.
    pub method: &'static str,
    /// What came back.
    pub what: String,
}

/// A measurement as a Python tracker sees it.
#[pyclass(name = "Measurement", module = "skytrack._native", frozen)]
pub struct PyMeasurement {
    position: [f64; 2],
    covariance: [[f64; 2]; 2],
}

impl PyMeasurement {
    /// The measurement `m`.
    pub fn of(m: &Measurement) -> Self {
        Self::at(m.position_m(), m.covariance_m2())
    }

    /// A measurement at `p` with covariance `r`.
    pub fn at(p: Vector2<f64>, r: nalgebra::Matrix2<f64>) -> Self {
        Self {
            position: [p[0], p[1]],
            covariance: [[r[(0, 0)], r[(0, 1)]], [r[(1, 0)], r[(1, 1)]]],
        }
    }
}

#[pymethods]
impl PyMeasurement {
    /// The measured planar position of the target (m, east and north).
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.position)
    }

    /// Its covariance (m², 2×2).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows = [self.covariance[0].to_vec(), self.covariance[1].to_vec()];
        PyArray2::from_vec2(py, &rows)
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Measurement(position=[{}, {}], covariance=[[{}, {}], [{}, {}]])",
            self.position[0],
            self.position[1],
            self.covariance[0][0],
            self.covariance[0][1],
            self.covariance[1][0],
            self.covariance[1][1]
        )
    }
}

/// Two numbers from what a Python method returned (an array, a list, a tuple).
pub fn two_numbers(
    value: &Bound<'_, PyAny>,
    method: &'static str,
) -> Result<Vector2<f64>, BadReturn> {
    let bad = |what: String| BadReturn { method, what };
    if let Ok(a) = value.extract::<PyReadonlyArray1<'_, f64>>() {
        let s = a
            .as_slice()
            .map_err(|_| bad("a non-contiguous array".into()))?;
        return match s {
            [x, y] => Ok(Vector2::new(*x, *y)),
            _ => Err(bad(format!("an array of shape ({},)", s.len()))),
        };
    }
    if let Ok(a) = value.cast::<numpy::PyUntypedArray>() {
        return Err(bad(format!(
            "an array of shape {:?} and dtype {}",
            a.shape(),
            a.dtype()
        )));
    }
    match value.extract::<Vec<f64>>() {
        Ok(v) if v.len() == 2 => Ok(Vector2::new(v[0], v[1])),
        Ok(v) => Err(bad(format!("{} numbers", v.len()))),
        Err(_) => Err(bad(crate::values::type_name(value))),
    }
}

/// A Python tracker object: `name` is its `name` attribute, else its class's name.
pub struct PyTrackerFactory {
    name: String,
    prototype: Py<PyAny>,
}

impl PyTrackerFactory {
    /// The factory of `object`, which must have a callable `step`.
    pub fn new(object: &Bound<'_, PyAny>) -> PyResult<Self> {
        let step = object.getattr("step").ok().filter(|s| s.is_callable());
        if step.is_none() {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "a tracker is a built-in name or an object with a step(t_s, uav_state, \
                 measurement) method; got {}",
                crate::values::type_name(object)
            )));
        }
        let name = match object
            .getattr("name")
            .ok()
            .and_then(|n| n.extract::<String>().ok())
        {
            Some(n) => n,
            None => object.get_type().name()?.to_string(),
        };
        Ok(Self {
            name,
            prototype: object.clone().unbind(),
        })
    }
}

/// What a tracker's `reset(info)` is told.
fn info_dict<'py>(py: Python<'py>, info: &CopyInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("uav", info.uav)?;
    d.set_item("target", info.target)?;
    d.set_item(
        "measurement_model",
        info.measurement_model.map(|m| m.name()),
    )?;
    d.set_item("ts_s", info.ts_s)?;
    d.set_item("start", PyArray1::from_slice(py, info.start.as_slice()))?;
    d.set_item("max_accel_mps2", info.max_accel_mps2)?;
    d.set_item("max_speed_mps", info.max_speed_mps)?;
    Ok(d)
}

impl TrackerFactory for PyTrackerFactory {
    fn name(&self) -> &str {
        &self.name
    }

    fn build(&self, info: &CopyInfo) -> Result<Box<dyn ExternalTracker>, ExternalFault> {
        Python::attach(|py| -> PyResult<Box<dyn ExternalTracker>> {
            let copy = py
                .import("copy")?
                .call_method1("deepcopy", (self.prototype.bind(py),))?;
            if copy.hasattr("reset")? {
                copy.call_method1("reset", (info_dict(py, info)?,))?;
            }
            let estimate = copy
                .getattr("target_estimate")
                .ok()
                .filter(|e| e.is_callable())
                .map(Bound::unbind);
            Ok(Box::new(PyTracker {
                step: copy.getattr("step")?.unbind(),
                estimate,
                pending: RefCell::new(None),
            }))
        })
        .map_err(|e| Box::new(e) as ExternalFault)
    }
}

/// One copy's Python tracker: its bound `step` (and `target_estimate`) methods.
struct PyTracker {
    step: Py<PyAny>,
    estimate: Option<Py<PyAny>>,
    /// A failure of `target_estimate`, raised at the next step.
    pending: RefCell<Option<ExternalFault>>,
}

impl ExternalTracker for PyTracker {
    fn step(
        &mut self,
        t_s: f64,
        uav: &Vector4<f64>,
        measurement: Option<&Measurement>,
    ) -> Result<Vector2<f64>, ExternalFault> {
        if let Some(fault) = self.pending.borrow_mut().take() {
            return Err(fault);
        }
        Python::attach(|py| -> Result<Vector2<f64>, ExternalFault> {
            let x = PyArray1::from_slice(py, uav.as_slice());
            let m = match measurement {
                Some(m) => Some(Py::new(py, PyMeasurement::of(m))?),
                None => None,
            };
            let u = self.step.bind(py).call1((t_s, x, m))?;
            Ok(two_numbers(&u, "step")?)
        })
    }

    fn target_estimate(&self) -> Option<Vector2<f64>> {
        let f = self.estimate.as_ref()?;
        Python::attach(|py| {
            let got = f.bind(py).call0().map_err(|e| Box::new(e) as ExternalFault);
            let got = got.and_then(|v| {
                if v.is_none() {
                    Ok(None)
                } else {
                    two_numbers(&v, "target_estimate")
                        .map(Some)
                        .map_err(|e| Box::new(e) as ExternalFault)
                }
            });
            match got {
                Ok(estimate) => estimate,
                Err(fault) => {
                    *self.pending.borrow_mut() = Some(fault);
                    None
                }
            }
        })
    }
}
