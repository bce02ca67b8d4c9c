//! The closed loops, as library calls without side effects: [`scenario`] and [`analytic`] take a
//! validated input and [`RunOptions`] and return a [`RunRecord`]. They write no files; saved
//! frames go to the [`FrameSink`] the caller passes, progress to its callback, and a raised
//! cancel flag stops a run between steps.
//!
//! - [`copy`]: [`UavCopy`], one UAV flown by one tracker, advanced one step at a time;
//! - [`scenario`]: the physics-backed loop as a sequence of named stages;
//! - [`analytic`]: the loop without a world;
//! - [`record`], [`summary`]: what a run records and what that says;
//! - [`budget`]: the resource budget checked before a run starts;
//! - [`scene_render`], [`contact_sheet`]: the world as render input, and frames for a person.

pub mod analytic;
pub mod budget;
pub mod contact_sheet;
pub mod copy;
pub mod record;
pub mod scenario;
pub mod scene_render;
pub mod summary;

use std::sync::atomic::{AtomicBool, Ordering};

use skytrack_control::ControlError;
use skytrack_render::{AdapterChoice, Frame, RenderError};
use skytrack_sim::scene::SceneError;

pub use analytic::analytic;
pub use budget::{Budget, BudgetError, Cost};
pub use copy::{CopyOf, Diverged, UavCopy};
pub use record::{CopyRecord, GapReason, RunRecord, StepRecord};
pub use scenario::scenario;

/// A draw of N(0, σ²): σ times a standard normal draw (the same numbers rand_distr's `Normal`
/// gives, without its constructor's error for a σ that validation already checked).
pub(crate) fn gaussian(rng: &mut impl rand::Rng, sigma: f64) -> f64 {
    use rand_distr::Distribution;
    let z: f64 = rand_distr::StandardNormal.sample(rng);
    sigma * z
}

/// Largest `--frame-rate` (frames per simulated second).
pub const MAX_FRAME_RATE_HZ: f64 = 1000.0;

/// Which images a run saves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameKinds {
    /// Colour frames only.
    Colour,
    /// Colour frames and 16-bit id images.
    Ids,
}

impl std::str::FromStr for FrameKinds {
    type Err = String;
    /// `colour` or `ids`.
    fn from_str(s: &str) -> Result<Self, String> {
        crate::config::parse_name(s)
    }
}

/// An error of a frame sink, kept with its type for the caller to report.
pub type SinkError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Where saved frames go.
pub trait FrameSink {
    /// Takes frame number `index` of UAV `uav`: its colour image, and with
    /// [`FrameKinds::Ids`] its id image too, with what the frame shows (`meta`).
    fn frame(
        &self,
        uav: usize,
        index: usize,
        frame: &Frame,
        kinds: FrameKinds,
        meta: &FrameMeta,
    ) -> Result<(), SinkError>;
}

/// What a saved frame shows: when, from where, and the truth of every target.
#[derive(Debug, Clone)]
pub struct FrameMeta {
    /// Simulated time of the frame (s).
    pub t_s: f64,
    /// The camera: optical centre (ENU, m), gimbal attitude and intrinsics.
    pub camera: skytrack_sim::visibility::Camera,
    /// The UAV's planar velocity (m/s).
    pub uav_velocity_mps: [f64; 2],
    /// Every target.
    pub targets: Vec<TargetInFrame>,
    /// Every distractor (`target` is the distractor's index; no line of sight is traced).
    pub distractors: Vec<TargetInFrame>,
}

/// One target's truth at a frame.
#[derive(Debug, Clone)]
pub struct TargetInFrame {
    /// Its index.
    pub target: usize,
    /// Its id in the id image.
    pub id: u32,
    /// Centre of its box (ENU, m).
    pub centre_m: nalgebra::Vector3<f64>,
    /// Length, width, height (m).
    pub size_m: [f64; 3],
    /// Heading of its length axis, counter-clockwise from east (rad).
    pub yaw_rad: f64,
    /// Share of its sample points the ray-traced line of sight sees (`None`: outside the
    /// camera's frustum entirely).
    pub los_fraction: Option<f64>,
}

/// Image sequences to save while running.
#[derive(Clone, Copy)]
pub struct FrameRequest<'a> {
    /// Colour only, or colour and ids.
    pub kinds: FrameKinds,
    /// Frames per second of simulated time; `None`: one per control period.
    pub rate_hz: Option<f64>,
    /// Where they go.
    pub sink: &'a dyn FrameSink,
}

/// How to run: the adapter, frames to save, the budget, progress and cancellation.
#[derive(Clone)]
pub struct RunOptions<'a> {
    /// The graphics adapter (used only when something is rendered).
    pub adapter: AdapterChoice,
    /// Frames to save (scenario runs).
    pub frames: Option<FrameRequest<'a>>,
    /// Limits checked before the run starts.
    pub budget: Budget,
    /// Called after each control step with (steps done, steps in all).
    pub progress: Option<&'a dyn Fn(usize, usize)>,
    /// When raised, the run stops before its next step with [`RunError::Interrupted`].
    pub cancel: Option<&'a AtomicBool>,
}

impl Default for RunOptions<'_> {
    fn default() -> Self {
        Self {
            adapter: AdapterChoice::Auto,
            frames: None,
            budget: Budget::default(),
            progress: None,
            cancel: None,
        }
    }
}

impl RunOptions<'_> {
    fn check_cancel(&self, step: usize, steps: usize) -> Result<(), RunError> {
        match self.cancel {
            Some(c) if c.load(Ordering::Relaxed) => Err(RunError::Interrupted { step, steps }),
            _ => Ok(()),
        }
    }

    fn report(&self, step: usize, steps: usize) {
        if let Some(p) = self.progress {
            p(step, steps);
        }
    }
}

/// Why a run stopped without a record.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The run would exceed its budget.
    #[error(transparent)]
    Budget(#[from] BudgetError),
    /// `--frame-rate` out of range.
    #[error("--frame-rate: expected frames per second in (0, {MAX_FRAME_RATE_HZ}], got {0}")]
    FrameRate(f64),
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

/// This step's message drops for a team of `n`: one draw per ordered pair (from · n + to), or
/// with `symmetric_drops` one per pair shared by both directions.
pub(crate) fn draw_drops(
    rng: &mut impl rand::Rng,
    n: usize,
    spec: &crate::scenario::Consensus,
) -> Vec<bool> {
    use rand::RngExt;
    let mut dropped: Vec<bool> = (0..n * n)
        .map(|_| rng.random::<f64>() < spec.drop_probability)
        .collect();
    if spec.symmetric_drops {
        for a in 0..n {
            for b in 0..a {
                dropped[a * n + b] = dropped[b * n + a];
            }
        }
    }
    dropped
}
