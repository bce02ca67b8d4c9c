//! A Python detector in the loop: `f(image, camera)` on every rendered copy's frame, returning
//! a centroid `(x, y)`, a box `(x_min, y_min, x_max, y_max)` (pixels, x right, y down; pixel
//! (i, j) spans [i, i + 1) × [j, j + 1)) or `None`.

use nalgebra::Vector2;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use skytrack::output::coco::camera_json;
use skytrack::run::{ExternalDetection, ExternalDetector, ExternalFault};
use skytrack_render::Frame;
use skytrack_sim::visibility::Camera;

use crate::values::{from_json, type_name};

/// What a detector returned that is none of the three.
#[derive(Debug, thiserror::Error)]
#[error(
    "the detector returned {what}; expected None, a centroid (x, y) or a box (x_min, y_min, x_max, y_max) in pixels"
)]
pub struct BadDetection {
    /// What came back.
    pub what: String,
}

/// A Python callable as the run's detector.
pub struct PyDetector {
    name: String,
    detect: Py<PyAny>,
}

impl PyDetector {
    /// The detector `f` (a callable; its `name` attribute, else its `__name__`, names it).
    pub fn new(f: &Bound<'_, PyAny>) -> PyResult<Self> {
        if !f.is_callable() {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "a detector is a callable f(image, camera); got {}",
                type_name(f)
            )));
        }
        let name = ["name", "__name__"]
            .iter()
            .find_map(|a| f.getattr(*a).ok()?.extract::<String>().ok())
            .unwrap_or_else(|| type_name(f));
        Ok(Self {
            name,
            detect: f.clone().unbind(),
        })
    }
}

/// The colour image (RGB, H×W×3 uint8) of `frame`.
pub fn rgb_image<'py>(py: Python<'py>, frame: &Frame) -> PyResult<Bound<'py, PyAny>> {
    let rgb: Vec<u8> = frame
        .colour
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let (h, w) = (frame.height as usize, frame.width as usize);
    Ok(PyArray1::from_vec(py, rgb).reshape([h, w, 3])?.into_any())
}

/// The id image (H×W uint16) of `frame`: 0 ground, 2+ targets, 500+ distractors, 1000+
/// buildings.
pub fn id_image<'py>(py: Python<'py>, frame: &Frame) -> PyResult<Bound<'py, PyAny>> {
    let ids: Vec<u16> = frame
        .ids
        .iter()
        .map(|&i| u16::try_from(i).unwrap_or(u16::MAX))
        .collect();
    let (h, w) = (frame.height as usize, frame.width as usize);
    Ok(PyArray1::from_vec(py, ids).reshape([h, w])?.into_any())
}

/// A frame's depth image (H×W float32, metres along the optical axis).
pub fn depth_image<'py>(py: Python<'py>, frame: &Frame) -> PyResult<Bound<'py, PyAny>> {
    let (h, w) = (frame.height as usize, frame.width as usize);
    Ok(PyArray1::from_slice(py, &frame.depth_m)
        .reshape([h, w])?
        .into_any())
}

/// A camera as Python sees it: `K`, `distortion`, `world_from_camera` and the gimbal angles
/// (numpy arrays made by the package's Python side).
pub fn camera_dict<'py>(py: Python<'py>, camera: &Camera) -> PyResult<Bound<'py, PyAny>> {
    let plain = from_json(py, &camera_json(camera))?;
    py.import("skytrack._tables")?
        .call_method1("camera_arrays", (plain,))
}

fn detection(value: &Bound<'_, PyAny>) -> Result<Option<ExternalDetection>, BadDetection> {
    if value.is_none() {
        return Ok(None);
    }
    let numbers = value
        .call_method0("tolist")
        .unwrap_or_else(|_| value.clone())
        .extract::<Vec<f64>>();
    match numbers.as_deref() {
        Ok([x, y]) => Ok(Some(ExternalDetection::Centroid(Vector2::new(*x, *y)))),
        Ok([x0, y0, x1, y1]) if x1 >= x0 && y1 >= y0 => Ok(Some(ExternalDetection::Box {
            min: Vector2::new(*x0, *y0),
            max: Vector2::new(*x1, *y1),
        })),
        Ok([_, _, _, _]) => Err(BadDetection {
            what: "a box whose maximum is below its minimum".into(),
        }),
        Ok(v) => Err(BadDetection {
            what: format!("{} numbers", v.len()),
        }),
        Err(_) => Err(BadDetection {
            what: type_name(value),
        }),
    }
}

impl ExternalDetector for PyDetector {
    fn name(&self) -> &str {
        &self.name
    }

    fn detect(
        &self,
        frame: &Frame,
        camera: &Camera,
    ) -> Result<Option<ExternalDetection>, ExternalFault> {
        Python::attach(|py| -> Result<Option<ExternalDetection>, ExternalFault> {
            let image = rgb_image(py, frame)?;
            let cam = camera_dict(py, camera)?;
            let found = self.detect.bind(py).call1((image, cam))?;
            Ok(detection(&found)?)
        })
    }
}
