//! [`RunError`]: why a run stopped without a record.

use skytrack_control::ControlError;
use skytrack_render::RenderError;
use skytrack_sim::scene::SceneError;

use super::budget::{BudgetError, FrameRateError};
use super::external::ExternalFault;
use super::frames::SinkError;

/// Why a run stopped without a record.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The run would exceed its budget.
    #[error(transparent)]
    Budget(#[from] BudgetError),
    /// `--frame-rate` out of range.
    #[error(transparent)]
    FrameRate(#[from] FrameRateError),
    /// The renderer could not start or render.
    #[error("renderer")]
    Render(#[source] RenderError),
    /// A UAV's camera size cannot be rendered on the adapter found.
    #[error("uavs[{uav}].camera: {width}×{height} px cannot be rendered on this adapter")]
    Camera {
        /// The UAV.
        uav: usize,
        /// Image width (px).
        width: u32,
        /// Image height (px).
        height: u32,
        /// Why.
        #[source]
        source: RenderError,
    },
    /// The physics world could not be built.
    #[error("building the physics world")]
    World(#[source] SceneError),
    /// A target left the world.
    #[error(
        "targets[{target}] drove off the ground at t = {t_s:.1} s (the scene's ground spans ±{half_x} \
         × ±{half_y} m); enlarge ground_size_m in the scene or shorten duration_s"
    )]
    OffGround {
        /// The target.
        target: usize,
        /// When (s).
        t_s: f64,
        /// Half the ground's east extent (m).
        half_x: f64,
        /// Half the ground's north extent (m).
        half_y: f64,
    },
    /// A tracker could not be built.
    #[error("building a tracker")]
    Tracker(#[source] ControlError),
    /// A tracker's command was not finite.
    #[error(transparent)]
    Diverged(#[from] Diverged),
    /// An external tracker failed (at `step`; `None`: while being built).
    #[error("{tracker} on UAV {uav} {}", match step {
        Some(k) => format!("at step {k}"),
        None => "while being built".to_string(),
    })]
    External {
        /// The tracker's name.
        tracker: String,
        /// The UAV.
        uav: usize,
        /// The step.
        step: Option<usize>,
        /// What it raised.
        #[source]
        source: ExternalFault,
    },
    /// An external detector failed.
    #[error("detector {detector} on UAV {uav} at step {step}")]
    Detector {
        /// The detector's name.
        detector: String,
        /// The UAV.
        uav: usize,
        /// The step.
        step: usize,
        /// What it raised.
        #[source]
        source: ExternalFault,
    },
    /// A built-in tracker asked for that the validated input does not fly.
    #[error("trackers: `{name}` is not among the input's trackers (set `trackers` in it first)")]
    NotInInput {
        /// The tracker.
        name: String,
    },
    /// Two trackers asked for share a name.
    #[error("trackers: `{name}` names two trackers (an external tracker needs a name of its own)")]
    NameTaken {
        /// The name.
        name: String,
    },
    /// There is no copy of that index.
    #[error("there is no copy {index}")]
    NoCopy {
        /// The index asked for.
        index: usize,
    },
    /// A finished run was stepped.
    #[error("the run is finished: all {steps} steps are done")]
    Finished {
        /// Steps in all.
        steps: usize,
    },
    /// The frame sink failed (disk full, …).
    #[error("saving frames")]
    Frames(#[source] SinkError),
    /// The cancel flag was raised.
    #[error("interrupted before step {step} of {steps}")]
    Interrupted {
        /// Steps done.
        step: usize,
        /// Steps in all.
        steps: usize,
    },
}

impl RunError {
    /// Whether the machine, not the run, failed: no graphics adapter, or none that would start.
    /// Such a failure says nothing about the run's input and would fail every run alike.
    pub fn is_environmental(&self) -> bool {
        matches!(
            self,
            RunError::Render(
                RenderError::NoAdapter { .. }
                    | RenderError::NoMatch { .. }
                    | RenderError::Device { .. }
            )
        )
    }
}

/// A tracker commanded something that is not a finite acceleration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{tracker} on UAV {uav} commanded a non-finite acceleration at step {step}")]
pub struct Diverged {
    /// The tracker.
    pub tracker: String,
    /// The UAV.
    pub uav: usize,
    /// The step.
    pub step: usize,
}
