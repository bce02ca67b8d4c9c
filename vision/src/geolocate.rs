//! Flat-Earth geolocation (2.7) and its first-order covariance.
//!
//! t̂ = a + r̂ ℓ̂ with ℓ̂ = world_from_camera · ray(pixel) the unit line of sight in ENU and
//! r̂ = (h₀ − h)/ℓ̂_z, h₀ the height of the target's reference point. A ray that does not point
//! down (ℓ̂_z ≥ 0) never meets the ground: no measurement.
//!
//! Covariance: Σ_t = J Σ Jᵀ, J the Jacobian of the ground point with respect to the centroid
//! (u, v) and the gimbal angles (ψ, θ, φ), Σ = diag(σ_px², σ_px², σ_att², σ_att², σ_att²). J is
//! taken by central differences (steps 10⁻² px and 10⁻⁵ rad, far below the noise levels). Off
//! nadir the line of sight grazes the ground, so the ellipse stretches along the horizontal line
//! of sight and grows with the distance — the geometry Section 2.3 describes.

use nalgebra::{Matrix2, Point2, SMatrix, Vector2, Vector3};

use crate::camera::{GimbalAngles, Intrinsics};

/// The ground point seen through `pixel` from a camera at `uav` with `attitude`, or `None` when
/// the ray does not reach the plane z = `ground_height_m` in front of the camera.
pub fn geolocate(
    uav: &Vector3<f64>,
    attitude: &GimbalAngles,
    intrinsics: &Intrinsics,
    pixel: &Point2<f64>,
    ground_height_m: f64,
) -> Option<Vector3<f64>> {
    let los = attitude.world_from_camera() * intrinsics.unproject(pixel);
    if los[2] >= -1e-12 || uav[2] <= ground_height_m {
        return None;
    }
    let range = (ground_height_m - uav[2]) / los[2]; // eq. (2.7): r̂ = (h₀ − h)/ℓ̂_z
    Some(uav + los * range)
}

/// Standard deviations of the sensor noise the covariance accounts for.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorNoise {
    /// Centroid noise per image axis (px).
    pub pixel_std_px: f64,
    /// Gimbal-angle noise per angle (rad).
    pub attitude_std_rad: f64,
}

/// A geolocated measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geolocation {
    /// Planar ground position [east, north] (m).
    pub position: Vector2<f64>,
    /// First-order covariance of `position` (m²).
    pub covariance: Matrix2<f64>,
}

/// [`geolocate`] plus the first-order covariance under `noise`.
pub fn geolocate_with_covariance(
    uav: &Vector3<f64>,
    attitude: &GimbalAngles,
    intrinsics: &Intrinsics,
    pixel: &Point2<f64>,
    ground_height_m: f64,
    noise: &SensorNoise,
) -> Option<Geolocation> {
    let centre = geolocate(uav, attitude, intrinsics, pixel, ground_height_m)?;
    let at = |du: f64, dv: f64, dpsi: f64, dtheta: f64, dphi: f64| {
        let att = GimbalAngles {
            yaw_cw_from_north_rad: attitude.yaw_cw_from_north_rad + dpsi,
            pitch_rad: attitude.pitch_rad + dtheta,
            roll_rad: attitude.roll_rad + dphi,
        };
        geolocate(
            uav,
            &att,
            intrinsics,
            &Point2::new(pixel[0] + du, pixel[1] + dv),
            ground_height_m,
        )
        .map(|p| p.xy())
    };
    let (hp, ha) = (1e-2, 1e-5);
    let steps = [
        [hp, 0.0, 0.0, 0.0, 0.0],
        [0.0, hp, 0.0, 0.0, 0.0],
        [0.0, 0.0, ha, 0.0, 0.0],
        [0.0, 0.0, 0.0, ha, 0.0],
        [0.0, 0.0, 0.0, 0.0, ha],
    ];
    let mut jacobian = SMatrix::<f64, 2, 5>::zeros();
    for (j, s) in steps.iter().enumerate() {
        let h = s.iter().copied().fold(0.0, f64::max);
        let plus = at(s[0], s[1], s[2], s[3], s[4])?;
        let minus = at(-s[0], -s[1], -s[2], -s[3], -s[4])?;
        jacobian.set_column(j, &((plus - minus) / (2.0 * h)));
    }
    let (p2, a2) = (noise.pixel_std_px.powi(2), noise.attitude_std_rad.powi(2));
    let sigma = SMatrix::<f64, 5, 5>::from_diagonal(&nalgebra::SVector::<f64, 5>::from([
        p2, p2, a2, a2, a2,
    ]));
    Some(Geolocation {
        position: centre.xy(),
        covariance: jacobian * sigma * jacobian.transpose(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

    fn k() -> Intrinsics {
        Intrinsics::from_vertical_fov(640, 480, 60f64.to_radians())
    }

    #[test]
    fn nadir_centre_pixel_is_straight_below() {
        let att = GimbalAngles {
            yaw_cw_from_north_rad: 0.3,
            pitch_rad: -FRAC_PI_2,
            roll_rad: 0.0,
        };
        let p = geolocate(
            &Vector3::new(10.0, 20.0, 50.0),
            &att,
            &k(),
            &Point2::new(320.0, 240.0),
            0.75,
        )
        .unwrap();
        assert!((p - Vector3::new(10.0, 20.0, 0.75)).norm() < 1e-9);
    }

    #[test]
    fn oblique_45_degrees_by_hand() {
        // Looking east 45° down from 50 m: the boresight meets z = 0.75 at 49.25 m east.
        let att = GimbalAngles {
            yaw_cw_from_north_rad: FRAC_PI_2,
            pitch_rad: -FRAC_PI_4,
            roll_rad: 0.0,
        };
        let p = geolocate(
            &Vector3::new(0.0, 0.0, 50.0),
            &att,
            &k(),
            &Point2::new(320.0, 240.0),
            0.75,
        )
        .unwrap();
        assert!((p - Vector3::new(49.25, 0.0, 0.75)).norm() < 1e-9, "{p}");
    }

    #[test]
    fn geolocation_inverts_the_projection() {
        let a = Vector3::new(-5.0, 12.0, 60.0);
        let att = GimbalAngles {
            yaw_cw_from_north_rad: 2.0,
            pitch_rad: -0.8,
            roll_rad: 0.05,
        };
        let target = Vector3::new(-40.0, -8.0, 0.75);
        let px = k()
            .project(&(att.world_from_camera().inverse() * (target - a)))
            .unwrap();
        let back = geolocate(&a, &att, &k(), &px, 0.75).unwrap();
        assert!((back - target).norm() < 1e-9);
    }

    #[test]
    fn geolocation_through_a_distorted_lens_is_unbiased() {
        // Ground points all over the view of a barrel-distorted camera: the distorted pixel it
        // projects to geolocates back onto the point. The same pixels read as a pinhole would
        // miss by metres towards the image edge — the bias the inversion removes.
        let lens = crate::camera::Distortion {
            k1: -0.28,
            k2: 0.09,
            p1: 0.0012,
            p2: -0.0008,
        };
        let distorted = k().with_distortion(lens);
        let a = Vector3::new(0.0, 0.0, 60.0);
        let att = GimbalAngles {
            yaw_cw_from_north_rad: 0.4,
            pitch_rad: -1.1,
            roll_rad: 0.0,
        };
        let camera_from_world = att.world_from_camera().inverse();
        let (mut worst, mut worst_pinhole) = (0.0f64, 0.0f64);
        for i in -4..=4 {
            for j in -4..=4 {
                let target = Vector3::new(20.0 + 6.0 * i as f64, 30.0 + 6.0 * j as f64, 0.75);
                let Some(px) = distorted.project(&(camera_from_world * (target - a))) else {
                    continue;
                };
                if !distorted.contains(&px) {
                    continue;
                }
                let back = geolocate(&a, &att, &distorted, &px, 0.75).unwrap();
                worst = worst.max((back - target).norm());
                if let Some(naive) = geolocate(&a, &att, &k(), &px, 0.75) {
                    worst_pinhole = worst_pinhole.max((naive - target).norm());
                }
            }
        }
        assert!(worst < 1e-6, "distortion inverted to {worst} m");
        assert!(
            worst_pinhole > 1.0,
            "pinhole reading off by only {worst_pinhole} m"
        );
    }

    #[test]
    fn rays_above_the_horizon_give_no_measurement() {
        let att = GimbalAngles {
            yaw_cw_from_north_rad: 0.0,
            pitch_rad: 0.1,
            roll_rad: 0.0,
        };
        assert!(
            geolocate(
                &Vector3::new(0.0, 0.0, 50.0),
                &att,
                &k(),
                &Point2::new(320.0, 240.0),
                0.0
            )
            .is_none()
        );
    }

    #[test]
    fn covariance_stretches_along_the_line_of_sight_and_grows_with_distance() {
        let noise = SensorNoise {
            pixel_std_px: 1.0,
            attitude_std_rad: 0.2f64.to_radians(),
        };
        let a = Vector3::new(0.0, 0.0, 50.0);
        let mut last_size = 0.0;
        for (d, bearing) in [
            (5.0, 0.3),
            (20.0, 0.3),
            (40.0, 0.3),
            (80.0, 0.3),
            (80.0, 2.0),
        ] {
            let t = Vector3::new(d * f64::cos(bearing), d * f64::sin(bearing), 0.75);
            let att = GimbalAngles::looking_along(&(t - a));
            let g =
                geolocate_with_covariance(&a, &att, &k(), &Point2::new(320.0, 240.0), 0.75, &noise)
                    .unwrap();
            assert!((g.position - t.xy()).norm() < 1e-9);
            let eig = g.covariance.symmetric_eigen();
            let major = if eig.eigenvalues[0] > eig.eigenvalues[1] {
                0
            } else {
                1
            };
            let axis = eig.eigenvectors.column(major);
            let los = Vector2::new(bearing.cos(), bearing.sin());
            // The major axis is the horizontal line of sight (up to sign).
            assert!(axis.dot(&los).abs() > 0.99, "d = {d}: axis {axis} vs {los}");
            let size = g.covariance.trace();
            if bearing == 0.3 {
                assert!(size > last_size, "d = {d}: {size} ≤ {last_size}");
                last_size = size;
            }
        }
    }
}
