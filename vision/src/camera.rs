//! Camera model: gimbal attitude and pinhole intrinsics (DESIGN.md §2).
//!
//! Frames:
//! - world: ENU (x east, y north, z up);
//! - gimbal body: x forward along the boresight, y right, z down, reached from NED by the 3-2-1
//!   Euler sequence yaw ψ (about down, clockwise from north seen from above), pitch θ (positive
//!   nose up, so a nadir view is θ = −90°), roll φ — the rotation T_Sᵀ(θ) of (2.7);
//! - camera optical: x right, y down, z forward (pinhole convention).
//!
//! Pixels: (u, v) from the top-left corner of the top-left pixel; pixel centres at +0.5.

use nalgebra::{Matrix3, Point2, Rotation3, Vector3};

/// Gimbal attitude as 3-2-1 Euler angles (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GimbalAngles {
    /// Yaw ψ: heading of the boresight, clockwise from north (rad).
    pub yaw_rad: f64,
    /// Pitch θ: elevation of the boresight, positive up (rad); −π/2 looks straight down.
    pub pitch_rad: f64,
    /// Roll φ about the boresight (rad).
    pub roll_rad: f64,
}

impl GimbalAngles {
    /// The angles that point the boresight along `direction_world` (ENU) with zero roll.
    /// Straight down gives yaw 0.
    pub fn looking_along(direction_world: &Vector3<f64>) -> Self {
        let (e, n, u) = (direction_world[0], direction_world[1], direction_world[2]);
        let horizontal = e.hypot(n);
        let yaw_rad = if horizontal > 1e-12 { e.atan2(n) } else { 0.0 };
        Self {
            yaw_rad,
            pitch_rad: u.atan2(horizontal),
            roll_rad: 0.0,
        }
    }

    /// The rotation from the camera optical frame to ENU:
    /// world_from_camera = ENU_from_NED · R_z(ψ) R_y(θ) R_x(φ) · body_from_camera.
    pub fn world_from_camera(&self) -> Rotation3<f64> {
        let ned_from_body = Rotation3::from_axis_angle(&Vector3::z_axis(), self.yaw_rad)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), self.pitch_rad)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.roll_rad);
        #[rustfmt::skip]
        let enu_from_ned = Rotation3::from_matrix_unchecked(Matrix3::new(
            0.0, 1.0, 0.0,
            1.0, 0.0, 0.0,
            0.0, 0.0, -1.0,
        ));
        // Columns: the camera's x (right), y (down), z (forward) in body axes.
        #[rustfmt::skip]
        let body_from_camera = Rotation3::from_matrix_unchecked(Matrix3::new(
            0.0, 0.0, 1.0,
            1.0, 0.0, 0.0,
            0.0, 1.0, 0.0,
        ));
        enu_from_ned * ned_from_body * body_from_camera
    }
}

/// Pinhole intrinsics from image size and vertical field of view (square pixels, centred
/// principal point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Focal length (px).
    pub focal_px: f64,
}

impl Intrinsics {
    /// From image size and the full vertical field of view (rad, in (0, π)).
    pub fn from_vertical_fov(width_px: u32, height_px: u32, vertical_fov_rad: f64) -> Self {
        Self {
            width_px,
            height_px,
            focal_px: height_px as f64 / 2.0 / (vertical_fov_rad / 2.0).tan(),
        }
    }

    /// Principal point (px).
    pub fn centre(&self) -> Point2<f64> {
        Point2::new(self.width_px as f64 / 2.0, self.height_px as f64 / 2.0)
    }

    /// Pixel of a point in the camera frame, or `None` behind the camera (z ≤ 0).
    pub fn project(&self, p_camera: &Vector3<f64>) -> Option<Point2<f64>> {
        if p_camera[2] <= 0.0 {
            return None;
        }
        let c = self.centre();
        Some(Point2::new(
            c[0] + self.focal_px * p_camera[0] / p_camera[2],
            c[1] + self.focal_px * p_camera[1] / p_camera[2],
        ))
    }

    /// Unit ray in the camera frame through a pixel.
    pub fn unproject(&self, pixel: &Point2<f64>) -> Vector3<f64> {
        let c = self.centre();
        Vector3::new(
            (pixel[0] - c[0]) / self.focal_px,
            (pixel[1] - c[1]) / self.focal_px,
            1.0,
        )
        .normalize()
    }

    /// Whether a pixel lies inside the image.
    pub fn contains(&self, pixel: &Point2<f64>) -> bool {
        (0.0..=self.width_px as f64).contains(&pixel[0])
            && (0.0..=self.height_px as f64).contains(&pixel[1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Vector3<f64>, b: &Vector3<f64>) -> bool {
        (a - b).norm() < 1e-12
    }

    #[test]
    fn nadir_view_by_hand() {
        // Yaw 0 (north), pitch −90°: forward = down, right = east, image-down = south.
        let r = GimbalAngles {
            yaw_rad: 0.0,
            pitch_rad: -std::f64::consts::FRAC_PI_2,
            roll_rad: 0.0,
        }
        .world_from_camera();
        assert!(close(&(r * Vector3::z()), &Vector3::new(0.0, 0.0, -1.0)));
        assert!(close(&(r * Vector3::x()), &Vector3::new(1.0, 0.0, 0.0)));
        assert!(close(&(r * Vector3::y()), &Vector3::new(0.0, -1.0, 0.0)));
    }

    #[test]
    fn oblique_45_degrees_by_hand() {
        // Yaw 90° (east), pitch −45°: forward = (1, 0, −1)/√2, right = south,
        // image-down = (−1, 0, −1)/√2... down in the image points forward-down.
        let r = GimbalAngles {
            yaw_rad: std::f64::consts::FRAC_PI_2,
            pitch_rad: -std::f64::consts::FRAC_PI_4,
            roll_rad: 0.0,
        }
        .world_from_camera();
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert!(close(&(r * Vector3::z()), &Vector3::new(s, 0.0, -s)));
        assert!(close(&(r * Vector3::x()), &Vector3::new(0.0, -1.0, 0.0)));
        assert!(close(&(r * Vector3::y()), &Vector3::new(-s, 0.0, -s)));
        assert!((r.matrix().determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn looking_along_points_the_boresight() {
        for d in [
            Vector3::new(3.0, -4.0, -10.0),
            Vector3::new(-1.0, 2.0, -0.5),
            Vector3::new(0.0, 0.0, -1.0),
        ] {
            let r = GimbalAngles::looking_along(&d).world_from_camera();
            assert!(close(&(r * Vector3::z()), &d.normalize()), "{d}");
        }
    }

    #[test]
    fn project_unproject_round_trip() {
        let k = Intrinsics::from_vertical_fov(640, 480, 60f64.to_radians());
        // The top image edge is at half the vertical FOV.
        let edge = k
            .project(&Vector3::new(0.0, -(30f64.to_radians().tan()), 1.0))
            .unwrap();
        assert!((edge[1] - 0.0).abs() < 1e-9 && (edge[0] - 320.0).abs() < 1e-9);
        for (u, v) in [(0.5, 0.5), (320.0, 240.0), (639.5, 10.25), (100.0, 479.5)] {
            let px = Point2::new(u, v);
            let back = k.project(&(k.unproject(&px) * 37.0)).unwrap();
            assert!((back - px).norm() < 1e-9);
        }
        assert!(k.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
    }
}
