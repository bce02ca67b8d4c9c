//! Trackers and detectors written outside skytrack (in Python, say), flown and run exactly like
//! the built-in ones: a [`TrackerFactory`] builds one [`ExternalTracker`] per copy it flies, an
//! [`ExternalDetector`] replaces the scenario's detector on rendered copies. Their failures are
//! kept with their own type ([`ExternalFault`]) and stop the run at the step and copy they hit.

use std::sync::Arc;

use nalgebra::{Vector2, Vector4};
use skytrack_control::Measurement;
use skytrack_render::Frame;
use skytrack_sim::visibility::Camera;

use crate::scenario::{MeasurementModel, TrackerKind};

/// Why an external tracker or detector failed, with its own type (a Python exception, …).
pub type ExternalFault = Box<dyn std::error::Error + Send + Sync + 'static>;

/// What a new external tracker is told about the copy it flies.
#[derive(Debug, Clone, PartialEq)]
pub struct CopyInfo {
    /// The UAV's index.
    pub uav: usize,
    /// The target it tracks.
    pub target: usize,
    /// The measurement model (`None` in the analytic loop).
    pub measurement_model: Option<MeasurementModel>,
    /// The control period T_s (s).
    pub ts_s: f64,
    /// The UAV's state at the start, [p, v] (m, m/s).
    pub start: Vector4<f64>,
    /// The UAV model's acceleration limit (m/s²).
    pub max_accel_mps2: f64,
    /// The UAV model's speed limit (m/s).
    pub max_speed_mps: f64,
}

/// One copy's external tracker: maps (t_k, x_k, measurement) to the commanded u_k.
pub trait ExternalTracker: Send {
    /// One control step at time `t_s`; `uav` is x_k = [p, v], `measurement` the target's
    /// measured planar position with its covariance (`None` in a gap). Returns u_k (m/s²),
    /// before the UAV model's saturation.
    fn step(
        &mut self,
        t_s: f64,
        uav: &Vector4<f64>,
        measurement: Option<&Measurement>,
    ) -> Result<Vector2<f64>, ExternalFault>;
    /// Where it believes the target is (where the gimbal points); `None`: no idea of its own,
    /// and the gimbal points at the last measurement.
    fn target_estimate(&self) -> Option<Vector2<f64>> {
        None
    }
}

/// Builds an external tracker for every copy it flies.
pub trait TrackerFactory: Send + Sync {
    /// Its name in records, tables and studies (distinct from every built-in name).
    fn name(&self) -> &str;
    /// A new tracker for the copy `info` describes.
    fn build(&self, info: &CopyInfo) -> Result<Box<dyn ExternalTracker>, ExternalFault>;
}

/// A tracker to fly: built in, or built by a factory.
#[derive(Clone)]
pub enum TrackerChoice {
    /// A built-in kind.
    Builtin(TrackerKind),
    /// An external tracker.
    External(Arc<dyn TrackerFactory>),
}

impl TrackerChoice {
    /// Its name in records.
    pub fn id(&self) -> TrackerId {
        match self {
            TrackerChoice::Builtin(kind) => TrackerId::Builtin(*kind),
            TrackerChoice::External(f) => TrackerId::External(f.name().into()),
        }
    }
}

impl std::fmt::Debug for TrackerChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.id().name())
    }
}

/// Which tracker a copy flew, as its records name it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TrackerId {
    /// A built-in kind.
    Builtin(TrackerKind),
    /// An external tracker, by its name.
    External(Arc<str>),
}

impl TrackerId {
    /// The name in `steps.csv`, `summary.json` and studies.
    pub fn name(&self) -> &str {
        match self {
            TrackerId::Builtin(kind) => kind.name(),
            TrackerId::External(name) => name,
        }
    }

    /// Whether it is the built-in `kind`.
    pub fn is(&self, kind: TrackerKind) -> bool {
        *self == TrackerId::Builtin(kind)
    }
}

/// What an external detector found in a frame, in pixels (x right, y down).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ExternalDetection {
    /// The target's centroid.
    Centroid(Vector2<f64>),
    /// The target's box, from its top-left to its bottom-right corner.
    Box {
        /// Top-left corner (px).
        min: Vector2<f64>,
        /// Bottom-right corner (px).
        max: Vector2<f64>,
    },
}

/// A detector that replaces the scenario's on every rendered copy.
pub trait ExternalDetector: Send + Sync {
    /// Its name in the summary.
    fn name(&self) -> &str;
    /// The target in `frame` (taken by `camera`), or `None` when it finds none.
    fn detect(
        &self,
        frame: &Frame,
        camera: &Camera,
    ) -> Result<Option<ExternalDetection>, ExternalFault>;
}

/// The state an external tracker keeps around it: its clock, its last measurement (where the
/// gimbal points when it has no estimate of its own) and the fault that stopped it.
pub struct ExternalCopy {
    tracker: Box<dyn ExternalTracker>,
    ts_s: f64,
    step: usize,
    last_measured: Option<Vector2<f64>>,
    fault: Option<ExternalFault>,
}

impl std::fmt::Debug for ExternalCopy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExternalCopy")
            .field("step", &self.step)
            .finish_non_exhaustive()
    }
}

impl ExternalCopy {
    /// Builds the factory's tracker for the copy `info` describes.
    pub fn new(factory: &dyn TrackerFactory, info: &CopyInfo) -> Result<Self, ExternalFault> {
        Ok(Self {
            tracker: factory.build(info)?,
            ts_s: info.ts_s,
            step: 0,
            last_measured: None,
            fault: None,
        })
    }

    /// One step; a fault is kept (for [`ExternalCopy::take_fault`]) and commands NaN.
    pub fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64> {
        let t_s = self.step as f64 * self.ts_s;
        self.step += 1;
        if let Some(m) = &measurement {
            self.last_measured = Some(m.position_m());
        }
        match self.tracker.step(t_s, uav, measurement.as_ref()) {
            Ok(u) => u,
            Err(fault) => {
                self.fault = Some(fault);
                Vector2::repeat(f64::NAN)
            }
        }
    }

    /// Its estimate, else the last measurement.
    pub fn target_estimate(&self) -> Option<Vector2<f64>> {
        self.tracker.target_estimate().or(self.last_measured)
    }

    /// The fault of the last step, if it failed.
    pub fn take_fault(&mut self) -> Option<ExternalFault> {
        self.fault.take()
    }
}
