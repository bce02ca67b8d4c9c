//! [`RunError`]: why a run stopped without a record.

use skytrack_control::ControlError;
use skytrack_render::RenderError;
use skytrack_sim::scene::SceneError;

use super::budget::{BudgetError, FrameRateError};
use super::copy::Diverged;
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
