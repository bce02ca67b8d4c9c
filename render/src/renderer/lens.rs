//! The lens model on the CPU side: Brown–Conrady distortion and its inverse by Newton's method
//! (as the post pass traces it), and the margin a distorted camera's pinhole image needs.

use super::scene::CameraView;
use crate::error::RenderError;

/// An image size and the bits of a lens: f, c_x, c_y, k1, k2, p1, p2.
pub(super) type LensKey = ((u32, u32), [u64; 7]);

/// The bits of `cam`'s f, c_x, c_y, k1, k2, p1, p2.
pub(super) fn lens_bits(cam: &CameraView) -> [u64; 7] {
    let [cx, cy] = cam.centre_px;
    let [k1, k2, p1, p2] = cam.distortion;
    [cam.focal_px, cx, cy, k1, k2, p1, p2].map(f64::to_bits)
}

/// Brown–Conrady distortion of a normalised point (OpenCV's convention).
pub(super) fn distort(k: &[f64; 4], x: [f64; 2]) -> [f64; 2] {
    let r2 = x[0] * x[0] + x[1] * x[1];
    let radial = 1.0 + k[0] * r2 + k[1] * r2 * r2;
    [
        x[0] * radial + 2.0 * k[2] * x[0] * x[1] + k[3] * (r2 + 2.0 * x[0] * x[0]),
        x[1] * radial + k[2] * (r2 + 2.0 * x[1] * x[1]) + 2.0 * k[3] * x[0] * x[1],
    ]
}

/// The pinhole point whose distortion is `xd`, by Newton's method from x = xd as the post
/// pass traces it (50 steps at most; the caller checks the residual).
pub(super) fn undistort(k: &[f64; 4], xd: [f64; 2]) -> [f64; 2] {
    let mut x = xd;
    for _ in 0..50 {
        let r2 = x[0] * x[0] + x[1] * x[1];
        let radial = 1.0 + k[0] * r2 + k[1] * r2 * r2;
        let dr = 2.0 * k[0] + 4.0 * k[1] * r2;
        let j00 = radial + dr * x[0] * x[0] + 2.0 * k[2] * x[1] + 6.0 * k[3] * x[0];
        let j01 = dr * x[0] * x[1] + 2.0 * k[2] * x[0] + 2.0 * k[3] * x[1];
        let j11 = radial + dr * x[1] * x[1] + 6.0 * k[2] * x[1] + 2.0 * k[3] * x[0];
        let d = distort(k, x);
        let e = [d[0] - xd[0], d[1] - xd[1]];
        let det = j00 * j11 - j01 * j01;
        x = [
            x[0] - (j11 * e[0] - j01 * e[1]) / det,
            x[1] - (-j01 * e[0] + j00 * e[1]) / det,
        ];
    }
    x
}

/// How far the pinhole image must extend beyond the output on each side (px) for every output
/// pixel to trace back into it: the output's border pulled back through the lens
/// ([`undistort`]), plus 2 px. An error where the iteration does not
/// settle (the lens folds over inside the image) or the margin exceeds the image itself.
pub(super) fn lens_margin(cam: &CameraView) -> Result<[u32; 2], RenderError> {
    let k = cam.distortion;
    if k == [0.0; 4] {
        return Ok([0, 0]);
    }
    let fail = |reason: String| RenderError::Distortion {
        coefficients: k,
        reason,
    };
    if k.iter().any(|c| !c.is_finite()) {
        return Err(fail("expected finite coefficients".into()));
    }
    let (w, h) = (cam.width_px as f64, cam.height_px as f64);
    let (f, [cx, cy]) = (cam.focal_px, cam.centre_px);
    let mut border = Vec::new();
    for i in 0..=64 {
        let t = i as f64 / 64.0;
        border.extend([[t * w, 0.0], [t * w, h], [0.0, t * h], [w, t * h]]);
    }
    let (mut mx, mut my) = (0.0f64, 0.0f64);
    for [u, v] in border {
        let xd = [(u - cx) / f, (v - cy) / f];
        let x = undistort(&k, xd);
        let d = distort(&k, x);
        let residual_px = (d[0] - xd[0]).hypot(d[1] - xd[1]) * f;
        if residual_px.is_nan() || residual_px >= 1e-3 {
            return Err(fail(format!(
                "the lens does not invert at output pixel ({u:.0}, {v:.0}) — it folds over \
                 inside the image; expected a distortion monotonic over the field of view"
            )));
        }
        let (su, sv) = (cx + f * x[0], cy + f * x[1]);
        mx = mx.max(-su).max(su - w);
        my = my.max(-sv).max(sv - h);
    }
    if mx > w || my > h {
        return Err(fail(format!(
            "the pinhole image behind the lens would need margins of {mx:.0} × {my:.0} px, more \
             than the {w} × {h} px image itself"
        )));
    }
    Ok([mx.ceil() as u32 + 2, my.ceil() as u32 + 2])
}

/// Lens margins computed so far, by image size and lens.
#[derive(Default)]
pub(super) struct Margins(Vec<(LensKey, [u32; 2])>);

impl Margins {
    /// The margin `cam`'s lens needs ([`lens_margin`]), computed once per size and lens.
    pub(super) fn of(&mut self, cam: &CameraView) -> Result<[u32; 2], RenderError> {
        if cam.distortion == [0.0; 4] {
            return Ok([0, 0]);
        }
        let lens = ((cam.width_px, cam.height_px), lens_bits(cam));
        if let Some((_, margin)) = self.0.iter().find(|(l, _)| *l == lens) {
            return Ok(*margin);
        }
        let margin = lens_margin(cam)?;
        self.0.push((lens, margin));
        Ok(margin)
    }
}
