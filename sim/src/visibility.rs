//! Visibility of a target from a UAV's camera, two of the three models (ARCHITECTURE.md, "One
//! step"):
//!
//! - [`ideal_fov`]: the dissertation's disc test d_k < c(h), eqs. (2.5)–(2.6), with the altitude
//!   band (h₀, h_max) outside of which c(h) = 0;
//! - [`line_of_sight`]: rays from the camera centre to the target's sample points (box centre and
//!   top corners); a point counts when no building blocks its ray and it projects inside the
//!   image. The third model, `rendered`, comes with the renderer.
//!
//! Also the gimbal: yaw/pitch pointing with rate limits.

use nalgebra::Vector3;
use skytrack_vision::camera::{GimbalAngles, Intrinsics};

use crate::world::{VehicleRef, World};

/// The sensor altitude band and half-angle of (2.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FovModel {
    /// Half-angle θ (rad).
    pub half_angle_rad: f64,
    /// h₀: lowest altitude where vision is viable (m).
    pub min_altitude_m: f64,
    /// h_max: highest altitude where vision is viable (m).
    pub max_altitude_m: f64,
}

impl FovModel {
    /// c(h) of (2.5): h tan θ inside the band, 0 outside.
    pub fn footprint_radius_m(&self, altitude_m: f64) -> f64 {
        if (self.min_altitude_m..=self.max_altitude_m).contains(&altitude_m) {
            altitude_m * self.half_angle_rad.tan()
        } else {
            0.0
        }
    }
}

/// The ideal-FOV verdict and the planar distance d_k (2.6).
pub fn ideal_fov(
    fov: &FovModel,
    uav_position: &Vector3<f64>,
    target_position: &Vector3<f64>,
) -> (bool, f64) {
    let d = (uav_position.xy() - target_position.xy()).norm();
    (d < fov.footprint_radius_m(uav_position[2]), d)
}

/// A camera: where it is and how it is pointed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Optical centre in ENU (m).
    pub position: Vector3<f64>,
    /// Gimbal attitude.
    pub attitude: GimbalAngles,
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
}

/// The line-of-sight verdict for one vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineOfSight {
    /// Whether at least `min_visible_fraction` of the sample points are visible.
    pub visible: bool,
    /// Share of the sample points that are unblocked and inside the image.
    pub visible_fraction: f64,
    /// Share of the sample points inside the image (ignoring what blocks them).
    pub in_frustum_fraction: f64,
}

/// Ray-traced line of sight from `camera` to `vehicle` of `world`: a sample point is visible
/// when it is in the image and neither a building nor another vehicle blocks the ray to it.
pub fn line_of_sight(
    world: &World,
    camera: &Camera,
    vehicle: VehicleRef,
    min_visible_fraction: f64,
) -> Option<LineOfSight> {
    let points = world.sample_points(vehicle)?;
    let camera_from_world = camera.attitude.world_from_camera().inverse();
    let mut in_frustum = 0;
    let mut visible = 0;
    for p in &points {
        let in_image = camera
            .intrinsics
            .project(&(camera_from_world * (p - camera.position)))
            .is_some_and(|px| camera.intrinsics.contains(&px));
        if in_image {
            in_frustum += 1;
            if !world.segment_blocked(&camera.position, p)
                && !world.vehicle_blocks(&camera.position, p, vehicle)
            {
                visible += 1;
            }
        }
    }
    let n = points.len() as f64;
    let visible_fraction = visible as f64 / n;
    Some(LineOfSight {
        visible: visible > 0 && visible_fraction >= min_visible_fraction,
        visible_fraction,
        in_frustum_fraction: in_frustum as f64 / n,
    })
}

/// A two-axis (yaw, pitch) gimbal with a rate limit; roll stays 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gimbal {
    /// Current attitude.
    pub angles: GimbalAngles,
    /// Largest yaw and pitch rate (rad/s).
    pub max_rate_rad_s: f64,
}

impl Gimbal {
    /// A gimbal looking straight down.
    pub fn nadir(max_rate_rad_s: f64) -> Self {
        Self {
            angles: GimbalAngles {
                yaw_cw_from_north_rad: 0.0,
                pitch_rad: -std::f64::consts::FRAC_PI_2,
                roll_rad: 0.0,
            },
            max_rate_rad_s,
        }
    }

    /// Turns toward `aim` from `camera_position` for `dt_s`, each axis by at most the rate
    /// limit (yaw the short way round). Returns whether the limit cut the motion.
    pub fn point_at(
        &mut self,
        camera_position: &Vector3<f64>,
        aim: &Vector3<f64>,
        dt_s: f64,
    ) -> bool {
        let want = GimbalAngles::looking_along(&(aim - camera_position));
        let step = self.max_rate_rad_s * dt_s;
        let pi = std::f64::consts::PI;
        // Straight down, yaw is arbitrary: keep the current one.
        let horizontal = (aim - camera_position).xy().norm();
        let yaw_err = if horizontal > 1e-6 {
            (want.yaw_cw_from_north_rad - self.angles.yaw_cw_from_north_rad + pi)
                .rem_euclid(2.0 * pi)
                - pi
        } else {
            0.0
        };
        let pitch_err = want.pitch_rad - self.angles.pitch_rad;
        let limited = yaw_err.abs() > step || pitch_err.abs() > step;
        self.angles.yaw_cw_from_north_rad =
            (self.angles.yaw_cw_from_north_rad + yaw_err.clamp(-step, step) + pi)
                .rem_euclid(2.0 * pi)
                - pi;
        self.angles.pitch_rad += pitch_err.clamp(-step, step);
        limited
    }
}
