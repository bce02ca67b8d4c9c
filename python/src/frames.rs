//! Saved frames kept in memory for `Run.frames` (and written to the run folder as the CLI
//! writes them, when the run has one).

use std::sync::Mutex;

use pyo3::prelude::*;
use pyo3::types::PyDict;
use skytrack::output::frames::FrameWriter;
use skytrack::run::{FrameKinds, FrameMeta, FrameSink, SinkError};
use skytrack_render::Frame;
use skytrack_sim::visibility::Camera;

use crate::detector::{camera_dict, depth_image, id_image, rgb_image};

/// One saved frame.
pub struct Kept {
    uav: usize,
    index: usize,
    t_s: f64,
    frame: Frame,
    with_ids: bool,
    with_depth: bool,
    camera: Camera,
}

impl Kept {
    /// The frame as Python sees it: `uav`, `index`, `t_s`, `colour` (H×W×3 uint8), `ids`
    /// (H×W uint16, with `frames="ids"` or `"depth"`), `depth` (H×W float32 metres along the
    /// optical axis, +inf on the sky, with `frames="depth"`) and `camera`.
    pub fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("uav", self.uav)?;
        d.set_item("index", self.index)?;
        d.set_item("t_s", self.t_s)?;
        d.set_item("colour", rgb_image(py, &self.frame)?)?;
        if self.with_ids {
            d.set_item("ids", id_image(py, &self.frame)?)?;
        }
        if self.with_depth {
            d.set_item("depth", depth_image(py, &self.frame)?)?;
        }
        d.set_item("camera", camera_dict(py, &self.camera)?)?;
        Ok(d)
    }
}

/// Keeps every frame, and hands it on to the folder's writer if there is one.
pub struct KeepFrames {
    /// The frames so far.
    pub kept: Mutex<Vec<Kept>>,
    /// The run folder's writer.
    pub writer: Option<FrameWriter>,
}

/// The frame store was poisoned by a panic elsewhere.
#[derive(Debug, thiserror::Error)]
#[error("the frame store is unusable after an earlier failure")]
pub struct Poisoned;

impl FrameSink for KeepFrames {
    fn frame(
        &self,
        uav: usize,
        index: usize,
        frame: &Frame,
        kinds: FrameKinds,
        meta: &FrameMeta,
    ) -> Result<(), SinkError> {
        if let Some(w) = &self.writer {
            w.frame(uav, index, frame, kinds, meta)?;
        }
        self.kept.lock().map_err(|_| Poisoned)?.push(Kept {
            uav,
            index,
            t_s: meta.t_s,
            frame: frame.clone(),
            with_ids: kinds.ids(),
            with_depth: kinds.depth(),
            camera: meta.camera,
        });
        Ok(())
    }
}
