//! What a run hands over when it saves image sequences: which images ([`FrameKinds`]), where
//! they go ([`FrameSink`]) and what each frame shows ([`FrameMeta`]).

use skytrack_render::Frame;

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
    /// Colour frames, 16-bit id images and depth images: metres along the optical axis as
    /// 32-bit floats (+∞ where nothing was hit), in uncompressed TIFF.
    Depth,
}

impl FrameKinds {
    /// Whether the id images are saved.
    pub fn ids(self) -> bool {
        self != Self::Colour
    }

    /// Whether the depth images are saved.
    pub fn depth(self) -> bool {
        self == Self::Depth
    }

    /// Files saved per camera image.
    pub fn files_per_image(self) -> usize {
        1 + usize::from(self.ids()) + usize::from(self.depth())
    }
}

impl std::str::FromStr for FrameKinds {
    type Err = String;
    /// `colour`, `ids` or `depth`.
    fn from_str(s: &str) -> Result<Self, String> {
        crate::config::parse_name(s)
    }
}

/// An error of a frame sink, kept with its type for the caller to report.
pub type SinkError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Where saved frames go.
pub trait FrameSink {
    /// Takes frame number `index` of UAV `uav`: its colour image, its id image too with
    /// [`FrameKinds::Ids`], and its depth image too with [`FrameKinds::Depth`], with what the
    /// frame shows (`meta`).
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
    /// Every distractor (`target` is the distractor's index).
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
    pub yaw_ccw_from_east_rad: f64,
    /// Share of its sample points the ray-traced line of sight sees past the buildings and
    /// the other vehicles (`None`: the vehicle is not in the world).
    pub los_fraction: Option<f64>,
}

/// Image sequences to save while running.
#[derive(Clone)]
pub struct FrameRequest {
    /// Colour only, or colour and ids.
    pub kinds: FrameKinds,
    /// Frames per second of simulated time; `None`: one per control period.
    pub rate_hz: Option<f64>,
    /// Where they go.
    pub sink: std::sync::Arc<dyn FrameSink + Send + Sync>,
}
