//! `[[uavs]]`: a UAV with its camera — the spec ([`UavSpec`], [`CameraSpec`]) with its defaults,
//! the range of every value, checked as the spec converts into [`UavSetup`] (the camera into the
//! vision's [`Intrinsics`], a lens refused where it folds over), and the LQ design of its model.

use nalgebra::{Vector2, Vector4};
use serde::{Deserialize, Serialize};
use skytrack_control::tracker::LqrDesign;
use skytrack_control::uav::UavModel;
use skytrack_sim::fixed_array::{exact, exact_option};
use skytrack_sim::visibility::FovModel;
use skytrack_vision::camera::{Distortion, Intrinsics};
use skytrack_vision::geolocate::SensorNoise;

use super::target::coordinates;
use super::tracking::{TrackerParams, Tuning};
use crate::config::check::{Check, above, each, need, range, within};
use crate::config::{Invalid, KeyPath};

/// Largest image side a camera may have (px); GPUs render up to 8192 or 16384.
pub const MAX_IMAGE_SIDE_PX: u32 = 8192;
/// Smallest image side (px).
pub const MIN_IMAGE_SIDE_PX: u32 = 16;
/// Largest speed of anything (m/s).
pub const MAX_SPEED_MPS: f64 = 500.0;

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
    /// Brown–Conrady lens distortion [k1, k2, p1, p2], OpenCV's convention (zeros: a pinhole).
    #[serde(
        default,
        deserialize_with = "exact",
        skip_serializing_if = "no_distortion"
    )]
    pub distortion: [f64; 4],
}

fn no_distortion(k: &[f64; 4]) -> bool {
    *k == [0.0; 4]
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self {
            width_px: 640,
            height_px: 480,
            vertical_fov_deg: 60.0,
            distortion: [0.0; 4],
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
    #[serde(deserialize_with = "exact")]
    pub start: [f64; 4],
    /// Index of the target it tracks.
    #[serde(default)]
    pub target: usize,
    /// Ideal-FOV half-angle θ of (2.5) (deg).
    #[serde(default = "default_fov_half_angle_deg")]
    pub fov_half_angle_deg: f64,
    /// (h₀, h_max) of (2.5) (m).
    #[serde(default = "default_altitude_band_m", deserialize_with = "exact")]
    pub altitude_band_m: [f64; 2],
    /// Camera intrinsics.
    #[serde(default)]
    pub camera: CameraSpec,
    /// Gimbal yaw/pitch rate limit (deg/s).
    #[serde(default = "default_gimbal_rate")]
    pub gimbal_max_rate_deg_s: f64,
    /// Point the gimbal at the true target instead of the tracker's estimate.
    #[serde(default)]
    pub perfect_pointing: bool,
    /// Where the gimbal looks before the tracker has an estimate (a hand-off cue) [east, north]
    /// (m); without it the camera looks straight down until it first sees the target.
    #[serde(default, deserialize_with = "exact_option")]
    pub initial_aim_m: Option<[f64; 2]>,
    /// Measurement noise variance σ² per axis (m²).
    #[serde(default = "default_noise_var")]
    pub noise_var_m2: f64,
    /// Acceleration limit ū per axis (m/s²).
    #[serde(default = "default_max_accel")]
    pub max_accel_mps2: f64,
    /// Speed limit v̄_a (m/s).
    #[serde(default = "default_uav_max_speed")]
    pub max_speed_mps: f64,
    /// Share of the target's sample points that must be visible for line of sight.
    #[serde(default = "default_los_fraction")]
    pub los_min_visible_fraction: f64,
    /// Rendered mode: centroid noise per image axis (px).
    #[serde(default = "default_pixel_noise")]
    pub pixel_noise_std_px: f64,
    /// Rendered mode: gimbal-angle noise per angle (deg).
    #[serde(default = "default_attitude_noise")]
    pub attitude_noise_std_deg: f64,
    /// Rendered mode: which detector finds the target.
    #[serde(default)]
    pub detector: DetectorKind,
    /// Rendered mode: fewest target pixels that count as a detection.
    #[serde(default = "default_min_pixels")]
    pub min_target_pixels: usize,
    /// Rendered mode: h₀ of (2.7), the height of the target's reference point (m); default the
    /// vehicle's centre height, which makes the flat-Earth estimate unbiased on flat ground.
    #[serde(default = "default_target_height")]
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

fn default_fov_half_angle_deg() -> f64 {
    30.0
}
fn default_altitude_band_m() -> [f64; 2] {
    [10.0, 150.0]
}
fn default_gimbal_rate() -> f64 {
    60.0
}
fn default_noise_var() -> f64 {
    1.0
}
fn default_max_accel() -> f64 {
    5.0
}
fn default_uav_max_speed() -> f64 {
    10.0
}
fn default_los_fraction() -> f64 {
    0.2
}
fn default_pixel_noise() -> f64 {
    0.5
}
fn default_attitude_noise() -> f64 {
    0.1
}
fn default_min_pixels() -> usize {
    20
}
fn default_target_height() -> f64 {
    skytrack_sim::world::VEHICLE_SIZE_M[2] / 2.0
}

impl TryFrom<&CameraSpec> for Intrinsics {
    type Error = Invalid;

    /// The image size, field of view and lens against their ranges; a lens that folds over
    /// inside the image (its distortion cannot be inverted at a corner or an edge) is refused.
    fn try_from(c: &CameraSpec) -> Result<Self, Invalid> {
        for (key, side) in [("width_px", c.width_px), ("height_px", c.height_px)] {
            need(
                (MIN_IMAGE_SIDE_PX..=MAX_IMAGE_SIDE_PX).contains(&side),
                key,
                format!(
                    "expected an image side in [{MIN_IMAGE_SIDE_PX}, {MAX_IMAGE_SIDE_PX}] px, got {side}"
                ),
            )?;
        }
        range(
            "vertical_fov_deg",
            c.vertical_fov_deg,
            [1.0, 170.0],
            "a field of view (deg)",
        )?;
        each(
            "distortion",
            &c.distortion,
            [-2.0, 2.0],
            "Brown–Conrady coefficients [k1, k2, p1, p2]",
        )?;
        let [k1, k2, p1, p2] = c.distortion;
        let k =
            Intrinsics::from_vertical_fov(c.width_px, c.height_px, c.vertical_fov_deg.to_radians())
                .with_distortion(Distortion { k1, k2, p1, p2 });
        lens_inverts(&k, c.distortion)?;
        Ok(k)
    }
}

/// Intervals per image side of the grid a lens is checked on (one per pixel on a smaller image).
const LENS_GRID: u32 = 64;

/// The lens `k` inverts at every point of a grid over the whole image, interior included (a
/// fold between the border's pixels is found there), and the pinhole image behind it is at
/// most three times the image's size (the margins the renderer can draw).
fn lens_inverts(k: &Intrinsics, coefficients: [f64; 4]) -> Result<(), Invalid> {
    if k.distortion.is_none() {
        return Ok(());
    }
    let (w, h) = (f64::from(k.width_px), f64::from(k.height_px));
    let steps = |side: u32| side.min(LENS_GRID);
    let (nu, nv) = (steps(k.width_px), steps(k.height_px));
    for i in 0..=nu {
        for j in 0..=nv {
            let (u, v) = (
                w * f64::from(i) / f64::from(nu),
                h * f64::from(j) / f64::from(nv),
            );
            let fold = || {
                format!(
                    "the lens {coefficients:?} cannot be inverted at pixel ({u:.0}, {v:.0}): it \
                     folds over inside the image; expected a distortion monotonic over the field \
                     of view"
                )
            };
            let pinhole = k
                .undistort_pixel(&nalgebra::Point2::new(u, v))
                .ok_or_else(|| Invalid::at("distortion", fold()))?;
            let on_border = i == 0 || j == 0 || i == nu || j == nv;
            let (mx, my) = (
                (pinhole.x - w / 2.0).abs() - w / 2.0,
                (pinhole.y - h / 2.0).abs() - h / 2.0,
            );
            need(
                !on_border || (mx <= w && my <= h),
                "distortion",
                format!(
                    "the lens {coefficients:?} maps pixel ({u:.0}, {v:.0}) to ({:.0}, {:.0}) in \
                     the pinhole image, more than the image's own size beyond its edge; expected \
                     a milder distortion",
                    pinhole.x, pinhole.y
                ),
            )?;
        }
    }
    Ok(())
}

/// One UAV of a scenario, ready to fly.
#[derive(Debug, Clone)]
pub struct UavSetup {
    /// Fixed altitude h (m).
    pub altitude_m: f64,
    /// Start state [p_x, p_y, v_x, v_y].
    pub start: Vector4<f64>,
    /// Index of the target it tracks.
    pub target: usize,
    /// The ideal-FOV disc (2.5).
    pub fov: FovModel,
    /// The camera's pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// Gimbal rate limit (rad/s).
    pub gimbal_max_rate_rad_s: f64,
    /// Point at the truth instead of the tracker's estimate.
    pub perfect_pointing: bool,
    /// The hand-off cue [east, north] (m).
    pub initial_aim_m: Option<Vector2<f64>>,
    /// σ² per axis of the geolocation-level noise (m²).
    pub noise_var_m2: f64,
    /// Share of sample points that must be visible for line of sight.
    pub los_min_visible_fraction: f64,
    /// Rendered mode: centroid and attitude noise.
    pub sensor: SensorNoise,
    /// Rendered mode: the detector.
    pub detector: DetectorKind,
    /// Rendered mode: fewest target pixels that count as a detection.
    pub min_target_pixels: usize,
    /// Rendered mode: h₀ of (2.7) (m).
    pub target_height_m: f64,
    /// The LQ design (model (2.1) with this UAV's limits, the scenario's weights).
    pub design: LqrDesign,
    /// The trackers' parameters for this UAV.
    pub trackers: TrackerParams,
}

/// A UAV spec with what its conversion needs from the rest of the scenario.
#[derive(Debug, Clone, Copy)]
pub struct UavInput<'a> {
    /// The UAV as written.
    pub spec: &'a UavSpec,
    /// The control period (s).
    pub ts_s: f64,
    /// The scenario's tracker tuning.
    pub tuning: &'a Tuning,
    /// Top speeds of the scenario's targets (m/s): the UAV's target must be one of them.
    pub target_max_speeds_mps: &'a [f64],
}

/// The limits of the UAV's model (2.1) and its start, whose speed they bound.
fn check_flight(u: &UavSpec) -> Check {
    range(
        "altitude_m",
        u.altitude_m,
        [1.0, 10_000.0],
        "an altitude (m)",
    )?;
    range(
        "max_accel_mps2",
        u.max_accel_mps2,
        [0.01, 100.0],
        "an acceleration limit (m/s²)",
    )?;
    range(
        "max_speed_mps",
        u.max_speed_mps,
        [0.01, MAX_SPEED_MPS],
        "a speed limit (m/s)",
    )?;
    coordinates("start", &u.start[..2])?;
    let speed = u.start[2].hypot(u.start[3]);
    need(
        speed.is_finite() && speed <= u.max_speed_mps,
        "start",
        format!(
            "expected [x, y, vx, vy] with a speed within max_speed_mps = {} m/s, got {speed} m/s",
            u.max_speed_mps
        ),
    )?;
    range(
        "gimbal_max_rate_deg_s",
        u.gimbal_max_rate_deg_s,
        [0.1, 3600.0],
        "a rate (deg/s)",
    )?;
    if let Some(aim) = &u.initial_aim_m {
        coordinates("initial_aim_m", aim)?;
    }
    Ok(())
}

/// The ideal-FOV disc (2.5) and line-of-sight threshold.
fn check_visibility(u: &UavSpec) -> Result<FovModel, Invalid> {
    range(
        "fov_half_angle_deg",
        u.fov_half_angle_deg,
        [0.1, 89.9],
        "an angle (deg)",
    )?;
    let [h0, h1] = u.altitude_band_m;
    need(
        within(h0, [0.0, 1e5]) && within(h1, [0.0, 1e5]) && h0 < h1,
        "altitude_band_m",
        format!("expected [h0, h_max] with 0 ≤ h0 < h_max ≤ 100000 m, got [{h0}, {h1}]"),
    )?;
    above(
        "los_min_visible_fraction",
        u.los_min_visible_fraction,
        0.0,
        1.0,
        "a share",
    )?;
    Ok(FovModel {
        half_angle_rad: u.fov_half_angle_deg.to_radians(),
        min_altitude_m: h0,
        max_altitude_m: h1,
    })
}

/// The measurement noise and the detector's settings.
fn check_sensing(u: &UavSpec) -> Check {
    range(
        "noise_var_m2",
        u.noise_var_m2,
        [0.0, 1e4],
        "a variance σ² (m²)",
    )?;
    range(
        "pixel_noise_std_px",
        u.pixel_noise_std_px,
        [0.0, 100.0],
        "a standard deviation (px)",
    )?;
    range(
        "attitude_noise_std_deg",
        u.attitude_noise_std_deg,
        [0.0, 10.0],
        "a standard deviation (deg)",
    )?;
    let pixels = u.camera.width_px as usize * u.camera.height_px as usize;
    need(
        (1..=pixels).contains(&u.min_target_pixels),
        "min_target_pixels",
        format!(
            "expected a pixel count in [1, {pixels}] (the image size), got {}",
            u.min_target_pixels
        ),
    )?;
    need(
        within(u.target_height_m, [0.0, 100.0]) && u.target_height_m < u.altitude_m,
        "target_height_m",
        format!(
            "expected a height in [0, 100] m below the UAV's altitude, got {}",
            u.target_height_m
        ),
    )
}

impl TryFrom<UavInput<'_>> for UavSetup {
    type Error = Invalid;

    /// Every value against its range (keys relative to the UAV's table), the LQ design of its
    /// model and its trackers' parameters.
    fn try_from(input: UavInput<'_>) -> Result<Self, Invalid> {
        let u = input.spec;
        check_flight(u)?;
        let targets = input.target_max_speeds_mps;
        need(
            u.target < targets.len(),
            "target",
            format!(
                "expected a target index below {}, got {}",
                targets.len(),
                u.target
            ),
        )?;
        let fov = check_visibility(u)?;
        let camera = KeyPath::root().key("camera");
        let intrinsics = Intrinsics::try_from(&u.camera).map_err(|e| e.within(&camera))?;
        check_sensing(u)?;
        let design = UavModel::new(input.ts_s, u.max_accel_mps2, u.max_speed_mps)
            .and_then(|model| input.tuning.design(model))
            .map_err(|e| {
                Invalid::new(
                    KeyPath::root(),
                    "the LQ design of this UAV (ts_s, tracking.q_diag, tracking.r_diag and its \
                     limits) has no solution",
                )
                .caused_by(e)
            })?;
        let trackers = input.tuning.for_uav(
            u.noise_var_m2,
            fov.footprint_radius_m(u.altitude_m),
            targets[u.target],
        );
        Ok(Self {
            altitude_m: u.altitude_m,
            start: Vector4::from(u.start),
            target: u.target,
            fov,
            intrinsics,
            gimbal_max_rate_rad_s: u.gimbal_max_rate_deg_s.to_radians(),
            perfect_pointing: u.perfect_pointing,
            initial_aim_m: u.initial_aim_m.map(|p| Vector2::new(p[0], p[1])),
            noise_var_m2: u.noise_var_m2,
            los_min_visible_fraction: u.los_min_visible_fraction,
            sensor: SensorNoise {
                pixel_std_px: u.pixel_noise_std_px,
                attitude_std_rad: u.attitude_noise_std_deg.to_radians(),
            },
            detector: u.detector,
            min_target_pixels: u.min_target_pixels,
            target_height_m: u.target_height_m,
            design,
            trackers,
        })
    }
}
