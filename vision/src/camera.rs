//! Camera model: gimbal attitude and pinhole intrinsics (docs/design.md, "Frames and units").
//!
//! Frames:
//! - world: ENU (x east, y north, z up);
//! - gimbal body: x forward along the boresight, y right, z down, reached from NED by the 3-2-1
//!   Euler sequence yaw ψ (about down, clockwise from north seen from above), pitch θ (positive
//!   nose up, so a nadir view is θ = −90°), roll φ — the rotation T_Sᵀ(θ) of (2.7);
//! - camera optical: x right, y down, z forward (pinhole convention).
//!
//! Pixels: (u, v) from the top-left corner of the top-left pixel; pixel centres at +0.5.
//!
//! Lens distortion is Brown–Conrady with OpenCV's convention and coefficient order
//! (k1, k2, p1, p2): a normalised pinhole point (x, y) = (X/Z, Y/Z) lands at
//! x_d = x (1 + k1 r² + k2 r⁴) + 2 p1 x y + p2 (r² + 2x²),
//! y_d = y (1 + k1 r² + k2 r⁴) + p1 (r² + 2y²) + 2 p2 x y, r² = x² + y²,
//! and then at the pixel (c_x + f x_d, c_y + f y_d). [`Intrinsics::project`] applies it,
//! [`Intrinsics::unproject`] inverts it (Newton's method), so geolocation sees the undistorted ray.

use nalgebra::{Matrix3, Point2, Rotation3, Vector3};

/// Gimbal attitude as 3-2-1 Euler angles (rad).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GimbalAngles {
    /// Yaw ψ: heading of the boresight, clockwise from north (rad).
    pub yaw_cw_from_north_rad: f64,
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
        let yaw_cw_from_north_rad = if horizontal > 1e-12 { e.atan2(n) } else { 0.0 };
        Self {
            yaw_cw_from_north_rad,
            pitch_rad: u.atan2(horizontal),
            roll_rad: 0.0,
        }
    }

    /// The rotation from the camera optical frame to ENU:
    /// world_from_camera = ENU_from_NED · R_z(ψ) R_y(θ) R_x(φ) · body_from_camera.
    pub fn world_from_camera(&self) -> Rotation3<f64> {
        let ned_from_body =
            Rotation3::from_axis_angle(&Vector3::z_axis(), self.yaw_cw_from_north_rad)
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

/// Brown–Conrady lens distortion, OpenCV's (k1, k2, p1, p2); all zero is a pinhole.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Distortion {
    /// Radial r² coefficient.
    pub k1: f64,
    /// Radial r⁴ coefficient.
    pub k2: f64,
    /// First tangential coefficient.
    pub p1: f64,
    /// Second tangential coefficient.
    pub p2: f64,
}

impl Distortion {
    /// Whether every coefficient is zero.
    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }

    /// The coefficients in OpenCV's order [k1, k2, p1, p2].
    pub fn coefficients(&self) -> [f64; 4] {
        [self.k1, self.k2, self.p1, self.p2]
    }

    /// The distorted normalised point of the pinhole point `x` (the model in the module doc).
    pub fn distort(&self, x: [f64; 2]) -> [f64; 2] {
        let [x, y] = x;
        let r2 = x * x + y * y;
        let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
        [
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        ]
    }

    /// The Jacobian ∂distort/∂x at `x`, row-major.
    fn jacobian(&self, x: [f64; 2]) -> [[f64; 2]; 2] {
        let [x, y] = x;
        let r2 = x * x + y * y;
        let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
        // ∂radial/∂x = (2 k1 + 4 k2 r²) x, likewise for y.
        let dr = 2.0 * self.k1 + 4.0 * self.k2 * r2;
        [
            [
                radial + x * dr * x + 2.0 * self.p1 * y + 6.0 * self.p2 * x,
                x * dr * y + 2.0 * self.p1 * x + 2.0 * self.p2 * y,
            ],
            [
                y * dr * x + 2.0 * self.p1 * x + 2.0 * self.p2 * y,
                radial + y * dr * y + 6.0 * self.p1 * y + 2.0 * self.p2 * x,
            ],
        ]
    }

    /// Whether the radial part r (1 + k1 r² + k2 r⁴) increases on [0, √r2]: its derivative
    /// 1 + 3 k1 ρ + 5 k2 ρ², a quadratic in ρ = r², is positive at both ends and at its vertex.
    fn radially_monotonic(&self, r2: f64) -> bool {
        let d = |rho: f64| 1.0 + 3.0 * self.k1 * rho + 5.0 * self.k2 * rho * rho;
        let vertex = if self.k2 != 0.0 {
            -3.0 * self.k1 / (10.0 * self.k2)
        } else {
            0.0
        };
        d(r2) > 0.0 && (!(0.0..r2).contains(&vertex) || d(vertex) > 0.0)
    }

    /// The pinhole point whose distortion is `xd`: Newton's method from x = xd, to 10⁻¹⁴ or
    /// 50 steps; `None` where the model folds over (beyond where r (1 + k1 r² + k2 r⁴) stops
    /// increasing, where a second, spurious preimage lies) or does not converge.
    pub fn undistort(&self, xd: [f64; 2]) -> Option<[f64; 2]> {
        if self.is_none() {
            return Some(xd);
        }
        let accept = |x: [f64; 2]| {
            let same_side = x[0] * xd[0] + x[1] * xd[1] >= 0.0;
            (same_side && self.radially_monotonic(x[0] * x[0] + x[1] * x[1])).then_some(x)
        };
        let mut x = xd;
        for _ in 0..50 {
            let d = self.distort(x);
            let (ex, ey) = (d[0] - xd[0], d[1] - xd[1]);
            if ex.hypot(ey) < 1e-14 {
                return accept(x);
            }
            let j = self.jacobian(x);
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if !(det.is_finite() && det.abs() > 1e-12) {
                return None;
            }
            x[0] -= (j[1][1] * ex - j[0][1] * ey) / det;
            x[1] -= (-j[1][0] * ex + j[0][0] * ey) / det;
        }
        let d = self.distort(x);
        if (d[0] - xd[0]).hypot(d[1] - xd[1]) < 1e-10 {
            accept(x)
        } else {
            None
        }
    }
}

/// Camera intrinsics: image size, square pixels with a centred principal point, and the lens
/// distortion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Focal length (px).
    pub focal_px: f64,
    /// Lens distortion (none for a pinhole).
    pub distortion: Distortion,
}

impl Intrinsics {
    /// From image size and the full vertical field of view (rad, in (0, π)).
    pub fn from_vertical_fov(width_px: u32, height_px: u32, vertical_fov_rad: f64) -> Self {
        Self {
            width_px,
            height_px,
            focal_px: height_px as f64 / 2.0 / (vertical_fov_rad / 2.0).tan(),
            distortion: Distortion::default(),
        }
    }

    /// The same camera with lens `distortion`.
    pub fn with_distortion(self, distortion: Distortion) -> Self {
        Self { distortion, ..self }
    }

    /// Principal point (px).
    pub fn centre(&self) -> Point2<f64> {
        Point2::new(self.width_px as f64 / 2.0, self.height_px as f64 / 2.0)
    }

    /// Pixel of a point in the camera frame, lens distortion included, or `None` behind the
    /// camera (z ≤ 0).
    pub fn project(&self, p_camera: &Vector3<f64>) -> Option<Point2<f64>> {
        if p_camera[2] <= 0.0 {
            return None;
        }
        let c = self.centre();
        let [xd, yd] = self
            .distortion
            .distort([p_camera[0] / p_camera[2], p_camera[1] / p_camera[2]]);
        Some(Point2::new(
            c[0] + self.focal_px * xd,
            c[1] + self.focal_px * yd,
        ))
    }

    /// Unit ray in the camera frame through a pixel, lens distortion removed. A pixel the
    /// distortion model cannot invert (beyond where it folds over) falls back to its pinhole ray.
    pub fn unproject(&self, pixel: &Point2<f64>) -> Vector3<f64> {
        let c = self.centre();
        let xd = [
            (pixel[0] - c[0]) / self.focal_px,
            (pixel[1] - c[1]) / self.focal_px,
        ];
        let [x, y] = self.distortion.undistort(xd).unwrap_or(xd);
        Vector3::new(x, y, 1.0).normalize()
    }

    /// The pixel a pinhole camera of the same K would have seen where this camera sees `pixel`
    /// (`None` where the distortion cannot be inverted).
    pub fn undistort_pixel(&self, pixel: &Point2<f64>) -> Option<Point2<f64>> {
        let c = self.centre();
        let f = self.focal_px;
        let [x, y] = self
            .distortion
            .undistort([(pixel[0] - c[0]) / f, (pixel[1] - c[1]) / f])?;
        Some(Point2::new(c[0] + f * x, c[1] + f * y))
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
            yaw_cw_from_north_rad: 0.0,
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
            yaw_cw_from_north_rad: std::f64::consts::FRAC_PI_2,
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

    /// A wide-angle lens of the strength OpenCV calibrations of action cameras report.
    fn lens() -> Distortion {
        Distortion {
            k1: -0.28,
            k2: 0.09,
            p1: 0.0012,
            p2: -0.0008,
        }
    }

    #[test]
    fn distortion_by_hand_at_one_point() {
        // x = (0.3, −0.2): r² = 0.13, radial = 1 − 0.28·0.13 + 0.09·0.0169 = 0.965121;
        // x_d = 0.3·0.965121 + 2·0.0012·0.3·(−0.2) − 0.0008·(0.13 + 0.18) = 0.2891443,
        // y_d = −0.2·0.965121 + 0.0012·(0.13 + 0.08) + 2·(−0.0008)·0.3·(−0.2) = −0.1926762
        // (OpenCV's projectPoints with K = I gives the same to 7 digits).
        let d = lens().distort([0.3, -0.2]);
        assert!((d[0] - 0.2891443).abs() < 1e-9, "{d:?}");
        assert!((d[1] + 0.1926762).abs() < 1e-9, "{d:?}");
        assert_eq!(Distortion::default().distort([0.3, -0.2]), [0.3, -0.2]);
    }

    #[test]
    fn distortion_round_trip_below_a_hundredth_of_a_pixel() {
        // Every 8th pixel of a 640×480, 60° camera: project the undistorted ray back and land on
        // the pixel again. The bound asked for is 0.01 px; Newton's method gets far below it.
        let k = Intrinsics::from_vertical_fov(640, 480, 60f64.to_radians()).with_distortion(lens());
        let mut worst = 0.0f64;
        for v in (0..=480).step_by(8) {
            for u in (0..=640).step_by(8) {
                let px = Point2::new(u as f64, v as f64);
                let back = k.project(&(k.unproject(&px) * 25.0)).unwrap();
                worst = worst.max((back - px).norm());
                let pinhole = k.undistort_pixel(&px).unwrap();
                let again = k.project(&Vector3::new(
                    (pinhole[0] - 320.0) / k.focal_px,
                    (pinhole[1] - 240.0) / k.focal_px,
                    1.0,
                ));
                worst = worst.max((again.unwrap() - px).norm());
            }
        }
        assert!(worst < 0.01, "worst round trip {worst} px");
        assert!(worst < 1e-6, "Newton converged only to {worst} px");
        // Barrel distortion pulls the corner in: its pinhole position lies further out.
        let corner = k.undistort_pixel(&Point2::new(0.0, 0.0)).unwrap();
        assert!(corner[0] < 0.0 && corner[1] < 0.0, "{corner:?}");
        // A lens so strong it folds over: r (1 − 0.3 r²) peaks at 0.70 (r = 1.05), so the
        // distorted radius 1.67 has only the spurious preimage behind the fold, r = −2.28.
        let folding = Distortion {
            k1: -0.3,
            ..Distortion::default()
        };
        let xd = [4.0 / 3.0, 1.0];
        assert!(folding.undistort(xd).is_none());
        assert!(folding.undistort([0.5, 0.2]).is_some(), "inside the fold");
    }
}
