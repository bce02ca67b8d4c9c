//! Scenario files (`assets/scenarios/*.toml`): which scene, which targets and how they move,
//! which UAVs with which cameras, which trackers, the periods and the seed, and which visibility
//! model gates the measurements.
//!
//! Every error names the file, the line and the column: syntax, unknown fields and wrong types
//! come from the TOML parser's spans; out-of-range values are located by their key path in the
//! parsed document.

use std::ops::Range;
use std::path::{Path, PathBuf};

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use skytrack_control::dmd::{DmdOptions, Observable};
use skytrack_control::tracker::KalmanConfig;
use skytrack_sim::motion::{MotionClass, TargetMotion};
use skytrack_sim::scene::Scene;

use crate::analytic::AnalyticConfig;
use crate::record::{TrackerKind, TrackerParams};

/// The scenario `skytrack run` uses when given none.
pub const DEFAULT_SCENARIO: &str = include_str!("../assets/scenarios/default.toml");
/// Name the embedded default scenario goes by in messages.
pub const DEFAULT_SCENARIO_NAME: &str = "<embedded default scenario>";
const EMBEDDED_SCENES: [(&str, &str); 2] = [
    ("open", include_str!("../assets/scenes/open.toml")),
    ("city", include_str!("../assets/scenes/city.toml")),
];

/// Where a step's measurement comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeasurementModel {
    /// Truth + noise when the dissertation's disc test d_k < c(h) passes.
    IdealFov,
    /// Truth + noise when the ray-traced line of sight through the camera frustum is clear.
    #[default]
    LineOfSight,
    /// Truth + noise at every step (no occlusion at all).
    Always,
    /// The camera frame is rendered, the target detected and geolocated (2.7).
    Rendered,
}

impl MeasurementModel {
    /// The name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            MeasurementModel::IdealFov => "ideal_fov",
            MeasurementModel::LineOfSight => "line_of_sight",
            MeasurementModel::Always => "always",
            MeasurementModel::Rendered => "rendered",
        }
    }
}

/// `measurement = "rendered"` or `measurement = ["ideal_fov", "rendered"]`: one model, or several
/// to compare on the same targets (each gets its own copies of every UAV and tracker).
fn one_or_many<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<MeasurementModel>, D::Error> {
    use serde::de::{self, IntoDeserializer, SeqAccess, Visitor};
    struct OneOrMany;
    impl<'de> Visitor<'de> for OneOrMany {
        type Value = Vec<MeasurementModel>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a measurement model (ideal_fov, line_of_sight, always, rendered) or a list of them")
        }
        fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
            MeasurementModel::deserialize(s.into_deserializer()).map(|m| vec![m])
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut models = Vec::new();
            while let Some(m) = seq.next_element()? {
                models.push(m);
            }
            Ok(models)
        }
    }
    d.deserialize_any(OneOrMany)
}

fn default_measurement() -> Vec<MeasurementModel> {
    vec![MeasurementModel::default()]
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// `open` or `city` (the shipped scenes), or a scene file path relative to this file.
    pub scene: String,
    /// Control period Ts (s).
    #[serde(default = "defaults::ts_s")]
    pub ts_s: f64,
    /// Simulated time (s).
    #[serde(default = "defaults::duration_s")]
    pub duration_s: f64,
    /// Fixed physics step (s); Ts must be a whole number of them.
    #[serde(default = "defaults::physics_dt_s")]
    pub physics_dt_s: f64,
    /// Seed of the measurement-noise streams.
    #[serde(default = "defaults::seed")]
    pub seed: u64,
    /// Where measurements come from; several models are compared side by side.
    #[serde(default = "default_measurement", deserialize_with = "one_or_many")]
    pub measurement: Vec<MeasurementModel>,
    /// Trackers compared; each flies its own copy of every UAV.
    #[serde(default = "defaults::trackers")]
    pub trackers: Vec<TrackerKind>,
    /// Tracker tuning.
    #[serde(default)]
    pub tracking: TrackingSpec,
    /// Target vehicles.
    pub targets: Vec<TargetSpec>,
    /// UAVs.
    pub uavs: Vec<UavSpec>,
}

mod defaults {
    use super::*;
    pub fn ts_s() -> f64 {
        2.0
    }
    pub fn duration_s() -> f64 {
        60.0
    }
    pub fn physics_dt_s() -> f64 {
        1.0 / 60.0
    }
    pub fn seed() -> u64 {
        1
    }
    pub fn trackers() -> Vec<TrackerKind> {
        AnalyticConfig::default().trackers
    }
    pub fn max_speed() -> f64 {
        8.0
    }
    pub fn fov_half_angle_deg() -> f64 {
        30.0
    }
    pub fn altitude_band_m() -> [f64; 2] {
        [10.0, 150.0]
    }
    pub fn gimbal_rate() -> f64 {
        60.0
    }
    pub fn noise_var() -> f64 {
        1.0
    }
    pub fn max_accel() -> f64 {
        5.0
    }
    pub fn uav_max_speed() -> f64 {
        10.0
    }
    pub fn los_fraction() -> f64 {
        0.2
    }
    pub fn pixel_noise() -> f64 {
        0.5
    }
    pub fn attitude_noise() -> f64 {
        0.1
    }
    pub fn min_pixels() -> usize {
        20
    }
    pub fn target_height() -> f64 {
        skytrack_sim::world::VEHICLE_SIZE_M[2] / 2.0
    }
}

/// Tracker tuning (defaults: the analytic loop's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingSpec {
    /// m, snapshots before the data-guided law.
    pub snapshots: usize,
    /// Forgetting factor ρ.
    pub rho: f64,
    /// Stability-constrained fit.
    pub stable: bool,
    /// Affine observable.
    pub affine: bool,
    /// Noise-bias correction (3.8) with each UAV's σ².
    pub noise_correction: bool,
    /// β of Algorithm 1.
    pub beta: f64,
    /// Diagonal of Q.
    pub q_diag: [f64; 4],
    /// Diagonal of R.
    pub r_diag: [f64; 2],
    /// Kalman filter's acceleration noise spectral density (m²/s³).
    pub kf_process_noise: f64,
}

impl Default for TrackingSpec {
    fn default() -> Self {
        let d = AnalyticConfig::default();
        Self {
            snapshots: d.snapshots,
            rho: d.rho,
            stable: d.stable,
            affine: d.affine,
            noise_correction: d.noise_correction,
            beta: d.beta,
            q_diag: d.q_diag,
            r_diag: d.r_diag,
            kf_process_noise: d.kf_process_noise,
        }
    }
}

/// A target vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Top speed v̄_t (m/s).
    #[serde(default = "defaults::max_speed")]
    pub max_speed_mps: f64,
    /// How it moves.
    pub motion: MotionSpec,
}

/// A motion class and its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "class", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MotionSpec {
    /// Constant velocity.
    Cv {
        /// Start [east, north] (m).
        start_m: [f64; 2],
        /// Velocity (m/s).
        velocity_mps: [f64; 2],
    },
    /// Spiral ṗ = (−λ I + ω J)(p − c).
    Linear {
        /// Start (m).
        start_m: [f64; 2],
        /// Centre c (m).
        centre_m: [f64; 2],
        /// λ (1/s).
        decay_per_s: f64,
        /// ω (rad/s).
        turn_rate_rad_s: f64,
    },
    /// Figure-eight.
    FigureEight {
        /// Start (m).
        start_m: [f64; 2],
        /// Half width (m).
        half_width_m: f64,
        /// Half height (m).
        half_height_m: f64,
        /// Period (s).
        period_s: f64,
    },
    /// Hard acceleration and braking along a heading.
    Aggressive {
        /// Start (m).
        start_m: [f64; 2],
        /// Heading, counter-clockwise from east (deg).
        heading_deg: f64,
        /// Speed at t = 0 (m/s).
        initial_speed_mps: f64,
        /// [duration s, acceleration m/s²] phases.
        phases: Vec<[f64; 2]>,
    },
    /// Follow a route of the scene.
    Route {
        /// Route name in the scene.
        route: String,
        /// Cruise speed (m/s).
        speed_mps: f64,
    },
}

/// Camera intrinsics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Full vertical field of view (deg).
    pub vertical_fov_deg: f64,
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self {
            width_px: 640,
            height_px: 480,
            vertical_fov_deg: 60.0,
        }
    }
}

/// A UAV with its camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavSpec {
    /// Fixed altitude h (m).
    pub altitude_m: f64,
    /// Start state [p_x, p_y, v_x, v_y].
    pub start: [f64; 4],
    /// Index of the target it tracks.
    #[serde(default)]
    pub target: usize,
    /// Ideal-FOV half-angle θ of (2.5) (deg).
    #[serde(default = "defaults::fov_half_angle_deg")]
    pub fov_half_angle_deg: f64,
    /// (h₀, h_max) of (2.5) (m).
    #[serde(default = "defaults::altitude_band_m")]
    pub altitude_band_m: [f64; 2],
    /// Camera intrinsics.
    #[serde(default)]
    pub camera: CameraSpec,
    /// Gimbal yaw/pitch rate limit (deg/s).
    #[serde(default = "defaults::gimbal_rate")]
    pub gimbal_max_rate_deg_s: f64,
    /// Point the gimbal at the true target instead of the tracker's estimate.
    #[serde(default)]
    pub perfect_pointing: bool,
    /// Where the gimbal looks before the tracker has an estimate (a hand-off cue) [east, north]
    /// (m); without it the camera looks straight down until it first sees the target.
    #[serde(default)]
    pub initial_aim_m: Option<[f64; 2]>,
    /// Measurement noise variance σ² per axis (m²).
    #[serde(default = "defaults::noise_var")]
    pub noise_var_m2: f64,
    /// Acceleration limit ū per axis (m/s²).
    #[serde(default = "defaults::max_accel")]
    pub max_accel_mps2: f64,
    /// Speed limit v̄_a (m/s).
    #[serde(default = "defaults::uav_max_speed")]
    pub max_speed_mps: f64,
    /// Share of the target's sample points that must be visible for line of sight.
    #[serde(default = "defaults::los_fraction")]
    pub los_min_visible_fraction: f64,
    /// Rendered mode: centroid noise per image axis (px).
    #[serde(default = "defaults::pixel_noise")]
    pub pixel_noise_std_px: f64,
    /// Rendered mode: gimbal-angle noise per angle (deg).
    #[serde(default = "defaults::attitude_noise")]
    pub attitude_noise_std_deg: f64,
    /// Rendered mode: which detector finds the target.
    #[serde(default)]
    pub detector: DetectorKind,
    /// Rendered mode: fewest target pixels that count as a detection.
    #[serde(default = "defaults::min_pixels")]
    pub min_target_pixels: usize,
    /// Rendered mode: h₀ of (2.7), the height of the target's reference point (m); default the
    /// vehicle's centre height, which makes the flat-Earth estimate unbiased on flat ground.
    #[serde(default = "defaults::target_height")]
    pub target_height_m: f64,
}

/// How rendered frames are searched for the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectorKind {
    /// The renderer's exact per-object id image.
    #[default]
    Ids,
    /// The colour image alone: colour segmentation and connected components.
    Colour,
}

/// A scenario or scene file that could not be used, located in its file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {message}")]
pub struct ScenarioError {
    /// The file as given (or the embedded default's name).
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What is wrong and what was expected.
    pub message: String,
}

/// A loaded, validated scenario with its scene.
#[derive(Debug, Clone)]
pub struct LoadedScenario {
    /// Where it came from.
    pub source_name: String,
    /// The scenario.
    pub scenario: Scenario,
    /// The scene it runs in.
    pub scene: Scene,
}

/// One step of a key path into a TOML document.
#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

/// `uavs[1].camera.width_px` → segments.
fn parse_path(path: &str) -> Vec<Seg> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let mut rest = part;
        if let Some(i) = rest.find('[') {
            out.push(Seg::Key(rest[..i].to_string()));
            rest = &rest[i..];
            while let Some(end) = rest.find(']') {
                if let Ok(n) = rest[1..end].parse() {
                    out.push(Seg::Index(n));
                }
                rest = &rest[end + 1..];
            }
        } else {
            out.push(Seg::Key(rest.to_string()));
        }
    }
    out
}

/// The byte span of the deepest existing element on `path` (the whole file if none).
fn locate(text: &str, path: &str) -> Range<usize> {
    use toml::de::{DeTable, DeValue};
    let Ok(root) = DeTable::parse(text) else {
        return 0..0;
    };
    let mut span = root.span();
    let mut value: Option<&DeValue> = None;
    let mut table: Option<&DeTable> = Some(root.get_ref());
    for seg in parse_path(path) {
        let next = match (&seg, table, value) {
            (Seg::Key(k), Some(t), _) => t
                .iter()
                .find(|(key, _)| key.get_ref().as_ref() as &str == k.as_str())
                .map(|(_, v)| v),
            (Seg::Index(i), _, Some(DeValue::Array(a))) => a.get(*i),
            _ => None,
        };
        let Some(next) = next else { break };
        span = next.span();
        value = Some(next.get_ref());
        table = match next.get_ref() {
            DeValue::Table(t) => Some(t),
            _ => None,
        };
    }
    span
}

fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

fn error_at(
    file: &str,
    text: &str,
    span: Range<usize>,
    message: impl Into<String>,
) -> ScenarioError {
    let (line, column) = line_column(text, span.start);
    ScenarioError {
        file: file.to_string(),
        line,
        column,
        message: message.into(),
    }
}

fn parse_toml<T: serde::de::DeserializeOwned>(file: &str, text: &str) -> Result<T, ScenarioError> {
    toml::from_str(text).map_err(|e| {
        error_at(
            file,
            text,
            e.span().unwrap_or(0..0),
            e.message().trim().to_string(),
        )
    })
}

/// Loads a scenario from its text; `dir` resolves relative scene paths.
pub fn load(source_name: &str, text: &str, dir: &Path) -> Result<LoadedScenario, ScenarioError> {
    let scenario: Scenario = parse_toml(source_name, text)?;
    let at = |path: &str, message: String| error_at(source_name, text, locate(text, path), message);
    let (scene_name, scene_text) = match EMBEDDED_SCENES.iter().find(|(n, _)| *n == scenario.scene)
    {
        Some((n, t)) => (format!("<embedded scene {n}>"), t.to_string()),
        None => {
            let path: PathBuf = dir.join(&scenario.scene);
            let t = std::fs::read_to_string(&path).map_err(|e| {
                at(
                    "scene",
                    format!(
                        "cannot read scene `{}`: {e} (or name `open` or `city`)",
                        path.display()
                    ),
                )
            })?;
            (path.display().to_string(), t)
        }
    };
    let scene: Scene = parse_toml(&scene_name, &scene_text)?;
    scene.validate().map_err(|e| {
        error_at(
            &scene_name,
            &scene_text,
            locate(&scene_text, &e.field),
            e.to_string(),
        )
    })?;
    validate(&scenario, &scene).map_err(|(path, msg)| at(&path, format!("{path}: {msg}")))?;
    Ok(LoadedScenario {
        source_name: source_name.to_string(),
        scenario,
        scene,
    })
}

/// Reads and loads a scenario file.
pub fn load_file(path: &Path) -> Result<LoadedScenario, ScenarioError> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
        file: name.clone(),
        line: 0,
        column: 0,
        message: format!("cannot read: {e}"),
    })?;
    load(&name, &text, path.parent().unwrap_or(Path::new(".")))
}

fn validate(s: &Scenario, scene: &Scene) -> Result<(), (String, String)> {
    fn need(
        ok: bool,
        path: impl Into<String>,
        msg: impl Into<String>,
    ) -> Result<(), (String, String)> {
        if ok {
            Ok(())
        } else {
            Err((path.into(), msg.into()))
        }
    }
    let pos = |v: f64| v.is_finite() && v > 0.0;
    let fin = |v: &[f64]| v.iter().all(|x| x.is_finite());
    need(pos(s.ts_s), "ts_s", "expected a positive period in seconds")?;
    need(
        pos(s.duration_s) && s.duration_s >= 2.0 * s.ts_s,
        "duration_s",
        "expected at least two periods",
    )?;
    need(
        s.physics_dt_s.is_finite() && s.physics_dt_s > 0.0 && s.physics_dt_s <= 0.1,
        "physics_dt_s",
        "expected a step in (0, 0.1] s",
    )?;
    let ratio = s.ts_s / s.physics_dt_s;
    need(
        (ratio - ratio.round()).abs() < 1e-6,
        "ts_s",
        format!(
            "must be a whole number of physics steps (physics_dt_s = {} s)",
            s.physics_dt_s
        ),
    )?;
    need(
        !s.trackers.is_empty(),
        "trackers",
        "name at least one tracker",
    )?;
    let t = &s.tracking;
    need(
        t.snapshots >= 3 + usize::from(t.affine),
        "tracking.snapshots",
        "m must be at least 3 (4 with the affine observable)",
    )?;
    need(
        t.rho > 0.0 && t.rho <= 1.0,
        "tracking.rho",
        "expected 0 < ρ ≤ 1",
    )?;
    need(
        t.beta.is_finite() && t.beta >= 0.0,
        "tracking.beta",
        "expected β ≥ 0",
    )?;
    need(
        fin(&t.q_diag) && t.q_diag.iter().all(|q| *q >= 0.0),
        "tracking.q_diag",
        "expected four weights ≥ 0",
    )?;
    need(
        t.r_diag.iter().all(|r| pos(*r)),
        "tracking.r_diag",
        "expected two positive weights",
    )?;
    need(
        pos(t.kf_process_noise),
        "tracking.kf_process_noise",
        "expected a positive spectral density",
    )?;
    need(
        !s.targets.is_empty(),
        "targets",
        "a scenario needs at least one target",
    )?;
    for (i, tg) in s.targets.iter().enumerate() {
        let p = |k: &str| format!("targets[{i}].{k}");
        need(
            pos(tg.max_speed_mps),
            p("max_speed_mps"),
            "expected a positive speed",
        )?;
        let m = |k: &str| format!("targets[{i}].motion.{k}");
        match &tg.motion {
            MotionSpec::Cv {
                start_m,
                velocity_mps,
            } => {
                need(fin(start_m), m("start_m"), "expected finite coordinates")?;
                need(
                    fin(velocity_mps),
                    m("velocity_mps"),
                    "expected a finite velocity",
                )?;
            }
            MotionSpec::Linear {
                start_m,
                centre_m,
                decay_per_s,
                turn_rate_rad_s,
            } => {
                need(
                    fin(start_m) && fin(centre_m),
                    m("start_m"),
                    "expected finite coordinates",
                )?;
                need(
                    decay_per_s.is_finite() && turn_rate_rad_s.is_finite(),
                    m("decay_per_s"),
                    "expected finite rates",
                )?;
            }
            MotionSpec::FigureEight {
                start_m,
                half_width_m,
                half_height_m,
                period_s,
            } => {
                need(fin(start_m), m("start_m"), "expected finite coordinates")?;
                need(
                    pos(*half_width_m) && pos(*half_height_m),
                    m("half_width_m"),
                    "expected positive sizes",
                )?;
                need(pos(*period_s), m("period_s"), "expected a positive period")?;
            }
            MotionSpec::Aggressive {
                start_m,
                heading_deg,
                initial_speed_mps,
                phases,
            } => {
                need(fin(start_m), m("start_m"), "expected finite coordinates")?;
                need(
                    heading_deg.is_finite(),
                    m("heading_deg"),
                    "expected a finite angle",
                )?;
                need(
                    initial_speed_mps.is_finite() && *initial_speed_mps >= 0.0,
                    m("initial_speed_mps"),
                    "expected a speed ≥ 0",
                )?;
                need(
                    phases.iter().all(|[d, a]| pos(*d) && a.is_finite()),
                    m("phases"),
                    "expected [duration > 0 s, acceleration m/s²] pairs",
                )?;
            }
            MotionSpec::Route { route, speed_mps } => {
                need(
                    scene.route(route).is_some(),
                    m("route"),
                    format!("the scene has no route `{route}`"),
                )?;
                need(pos(*speed_mps), m("speed_mps"), "expected a positive speed")?;
            }
        }
    }
    need(
        !s.uavs.is_empty(),
        "uavs",
        "a scenario needs at least one UAV",
    )?;
    for (j, u) in s.uavs.iter().enumerate() {
        let p = |k: &str| format!("uavs[{j}].{k}");
        need(
            pos(u.altitude_m),
            p("altitude_m"),
            "expected a positive altitude in metres",
        )?;
        need(
            pos(u.max_accel_mps2),
            p("max_accel_mps2"),
            "expected a positive limit",
        )?;
        need(
            pos(u.max_speed_mps),
            p("max_speed_mps"),
            "expected a positive limit",
        )?;
        need(
            fin(&u.start) && Vector2::new(u.start[2], u.start[3]).norm() <= u.max_speed_mps,
            p("start"),
            "expected a finite [x, y, vx, vy] within the speed limit",
        )?;
        need(
            u.target < s.targets.len(),
            p("target"),
            format!("there are {} target(s)", s.targets.len()),
        )?;
        need(
            u.fov_half_angle_deg > 0.0 && u.fov_half_angle_deg < 90.0,
            p("fov_half_angle_deg"),
            "expected an angle in (0, 90) degrees",
        )?;
        let [h0, h1] = u.altitude_band_m;
        need(
            h0.is_finite() && h1.is_finite() && h0 >= 0.0 && h0 < h1,
            p("altitude_band_m"),
            "expected [h0, h_max] with 0 ≤ h0 < h_max",
        )?;
        need(
            u.camera.width_px > 0 && u.camera.height_px > 0,
            p("camera"),
            "expected a positive image size",
        )?;
        need(
            u.camera.vertical_fov_deg > 0.0 && u.camera.vertical_fov_deg < 180.0,
            p("camera.vertical_fov_deg"),
            "expected an angle in (0, 180) degrees",
        )?;
        need(
            pos(u.gimbal_max_rate_deg_s),
            p("gimbal_max_rate_deg_s"),
            "expected a positive rate",
        )?;
        need(
            u.noise_var_m2.is_finite() && u.noise_var_m2 >= 0.0,
            p("noise_var_m2"),
            "expected σ² ≥ 0 m²",
        )?;
        need(
            u.los_min_visible_fraction > 0.0 && u.los_min_visible_fraction <= 1.0,
            p("los_min_visible_fraction"),
            "expected a share in (0, 1]",
        )?;
    }
    Ok(())
}

impl LoadedScenario {
    /// The target motions, with routes resolved against the scene.
    pub fn target_motions(&self) -> Vec<TargetMotion> {
        self.scenario
            .targets
            .iter()
            .map(|t| {
                let v = |a: &[f64; 2]| Vector2::new(a[0], a[1]);
                let (class, start) = match &t.motion {
                    MotionSpec::Cv {
                        start_m,
                        velocity_mps,
                    } => (
                        MotionClass::ConstantVelocity {
                            velocity: v(velocity_mps),
                        },
                        v(start_m),
                    ),
                    MotionSpec::Linear {
                        start_m,
                        centre_m,
                        decay_per_s,
                        turn_rate_rad_s,
                    } => (
                        MotionClass::Linear {
                            centre: v(centre_m),
                            decay_per_s: *decay_per_s,
                            turn_rate_rad_s: *turn_rate_rad_s,
                        },
                        v(start_m),
                    ),
                    MotionSpec::FigureEight {
                        start_m,
                        half_width_m,
                        half_height_m,
                        period_s,
                    } => (
                        MotionClass::FigureEight {
                            half_width_m: *half_width_m,
                            half_height_m: *half_height_m,
                            period_s: *period_s,
                        },
                        v(start_m),
                    ),
                    MotionSpec::Aggressive {
                        start_m,
                        heading_deg,
                        initial_speed_mps,
                        phases,
                    } => (
                        MotionClass::Aggressive {
                            heading_rad: heading_deg.to_radians(),
                            initial_speed_mps: *initial_speed_mps,
                            phases: phases.iter().map(|[d, a]| (*d, *a)).collect(),
                        },
                        v(start_m),
                    ),
                    MotionSpec::Route { route, speed_mps } => {
                        // Validated: the route exists.
                        let r = self
                            .scene
                            .route(route)
                            .map(|r| (r.waypoints_m.clone(), r.closed))
                            .unwrap_or_default();
                        let waypoints: Vec<Vector2<f64>> = r.0.iter().map(v).collect();
                        let start = waypoints.first().copied().unwrap_or_default();
                        (
                            MotionClass::Route {
                                waypoints,
                                speed_mps: *speed_mps,
                                closed: r.1,
                            },
                            start,
                        )
                    }
                };
                TargetMotion {
                    class,
                    start,
                    max_speed_mps: t.max_speed_mps,
                }
            })
            .collect()
    }

    /// Tracker parameters for UAV `j` (its noise variance and footprint enter them).
    pub fn tracker_params(&self, j: usize) -> TrackerParams {
        let t = &self.scenario.tracking;
        let u = &self.scenario.uavs[j];
        let max_target_speed = self.scenario.targets[u.target].max_speed_mps;
        TrackerParams {
            snapshots: t.snapshots,
            dmd: DmdOptions {
                rho: t.rho,
                observable: if t.affine {
                    Observable::Affine
                } else {
                    Observable::Position
                },
                noise_var: (t.noise_correction && u.noise_var_m2 > 0.0).then_some(u.noise_var_m2),
                stable: t.stable,
            },
            residual_threshold_m: t.beta * u.altitude_m * u.fov_half_angle_deg.to_radians().tan(),
            kf: KalmanConfig {
                process_noise_psd: t.kf_process_noise,
                measurement_var: u.noise_var_m2.max(0.01),
                initial_speed_std: max_target_speed,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
scene = "open"
[[targets]]
motion = { class = "cv", start_m = [0.0, 0.0], velocity_mps = [5.0, 0.0] }
[[uavs]]
altitude_m = 50.0
start = [0.0, -30.0, 0.0, 0.0]
"#;

    fn err(text: &str) -> ScenarioError {
        load("s.toml", text, Path::new(".")).unwrap_err()
    }

    #[test]
    fn minimal_scenario_loads_with_defaults() {
        let l = load("s.toml", MINIMAL, Path::new(".")).unwrap();
        assert_eq!(l.scenario.ts_s, 2.0);
        assert_eq!(l.scenario.measurement, vec![MeasurementModel::LineOfSight]);
        assert_eq!(l.scenario.uavs[0].camera, CameraSpec::default());
        assert_eq!(l.scene.name, "open");
    }

    #[test]
    fn unknown_field_is_located() {
        let e = err(&MINIMAL.replace("altitude_m = 50.0", "altitude_m = 50.0\nwingspan_m = 2.0"));
        assert_eq!((e.line, e.column), (7, 1), "{e}");
        assert!(e.message.contains("wingspan_m"), "{e}");
    }

    #[test]
    fn wrong_type_is_located() {
        let e = err(&MINIMAL.replace("altitude_m = 50.0", "altitude_m = \"high\""));
        assert_eq!((e.line, e.column), (6, 14), "{e}");
    }

    #[test]
    fn out_of_range_value_is_located() {
        let e = err(&MINIMAL.replace("altitude_m = 50.0", "altitude_m = -5.0"));
        assert_eq!((e.line, e.column), (6, 14), "{e}");
        assert!(
            e.to_string().starts_with("s.toml:6:14: uavs[0].altitude_m"),
            "{e}"
        );
        let e = err(&MINIMAL
            .replace("start_m = [0.0, 0.0], ", "")
            .replace(
                "class = \"cv\"",
                "class = \"route\", route = \"nowhere\", speed_mps = 5.0",
            )
            .replace(", velocity_mps = [5.0, 0.0]", ""));
        assert!(e.message.contains("no route `nowhere`"), "{e}");
        assert_eq!(e.line, 4, "{e}");
    }

    #[test]
    fn shipped_scenarios_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                load_file(&path).unwrap_or_else(|e| panic!("{e}"));
                n += 1;
            }
        }
        assert!(n >= 2);
        load(DEFAULT_SCENARIO_NAME, DEFAULT_SCENARIO, Path::new(".")).unwrap();
    }
}
