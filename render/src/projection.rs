//! The clip-space projection of a pinhole camera.
//!
//! Camera optical frame: x right, y down, z forward; pixel (u, v) = (c_x + f x/z, c_y + f y/z)
//! with the origin at the top-left corner of the image, so the centre of pixel (i, j) is at
//! (i + ½, j + ½) — exactly where the rasteriser samples. wgpu's normalised device coordinates
//! have x right, y up and depth in [0, 1], hence
//!
//! clip = [ (2f/W) x + (2c_x/W − 1) z,  −(2f/H) y − (2c_y/H − 1) z,  a z + b,  z ]
//!
//! with a = far/(far − near), b = −far·near/(far − near) (depth 0 at `near`, 1 at `far`).

use glam::{DMat3, DMat4, DVec3, DVec4};

/// Near and far planes (m).
pub const NEAR_M: f64 = 0.5;
/// Far plane (m).
pub const FAR_M: f64 = 5000.0;

/// clip_from_camera for an image of `width` × `height` px, focal length `focal_px`, principal
/// point `centre_px`.
pub fn clip_from_camera(width: u32, height: u32, focal_px: f64, centre_px: [f64; 2]) -> DMat4 {
    let (w, h) = (width as f64, height as f64);
    let a = FAR_M / (FAR_M - NEAR_M);
    let b = -FAR_M * NEAR_M / (FAR_M - NEAR_M);
    DMat4::from_cols(
        DVec4::new(2.0 * focal_px / w, 0.0, 0.0, 0.0),
        DVec4::new(0.0, -2.0 * focal_px / h, 0.0, 0.0),
        DVec4::new(
            2.0 * centre_px[0] / w - 1.0,
            -(2.0 * centre_px[1] / h - 1.0),
            a,
            1.0,
        ),
        DVec4::new(0.0, 0.0, b, 0.0),
    )
}

/// camera_from_world for a camera at `position` with attitude `world_from_camera`.
pub fn camera_from_world(world_from_camera: DMat3, position: DVec3) -> DMat4 {
    let r = world_from_camera.transpose();
    let t = -(r * position);
    DMat4::from_cols(
        r.x_axis.extend(0.0),
        r.y_axis.extend(0.0),
        r.z_axis.extend(0.0),
        t.extend(1.0),
    )
}

/// The pixel a world point lands on through `clip_from_world`, or `None` behind the camera.
pub fn pixel_of(
    clip_from_world: &DMat4,
    width: u32,
    height: u32,
    p_world: DVec3,
) -> Option<[f64; 2]> {
    let c = *clip_from_world * p_world.extend(1.0);
    if c.w <= 0.0 {
        return None;
    }
    let (x, y) = (c.x / c.w, c.y / c.w);
    Some([
        (x + 1.0) / 2.0 * width as f64,
        (1.0 - y) / 2.0 * height as f64,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinhole_pixels_by_hand() {
        let (w, h, f) = (640, 480, 400.0);
        let clip = clip_from_camera(w, h, f, [320.0, 240.0]);
        // A point on the optical axis lands on the image centre; one at x/z = 0.5 lands
        // f/2 = 200 px to the right; y/z = 0.25 lands 100 px down.
        let px = |p: DVec3| pixel_of(&clip, w, h, p).unwrap();
        assert_eq!(px(DVec3::new(0.0, 0.0, 10.0)), [320.0, 240.0]);
        let q = px(DVec3::new(5.0, 2.5, 10.0));
        assert!((q[0] - 520.0).abs() < 1e-9 && (q[1] - 340.0).abs() < 1e-9);
        // Depth: 0 at the near plane, 1 at the far plane.
        let depth = |z: f64| {
            let c = clip * DVec4::new(0.0, 0.0, z, 1.0);
            c.z / c.w
        };
        assert!(depth(NEAR_M).abs() < 1e-12 && (depth(FAR_M) - 1.0).abs() < 1e-12);
        assert!(pixel_of(&clip, w, h, DVec3::new(0.0, 0.0, -1.0)).is_none());
    }

    #[test]
    fn camera_from_world_inverts_the_pose() {
        let r = DMat3::from_rotation_z(0.3) * DMat3::from_rotation_x(-2.0);
        let pos = DVec3::new(10.0, -4.0, 50.0);
        let m = camera_from_world(r, pos);
        let p_cam = DVec3::new(1.0, 2.0, 30.0);
        let p_world = r * p_cam + pos;
        let back = m * p_world.extend(1.0);
        assert!((back.truncate() - p_cam).length() < 1e-12);
    }
}
