//! Ground-truth labels of a saved image sequence, as COCO (`frames/uav{j}/coco.json`).
//!
//! Pixel convention: the origin is the top-left corner of the image, u to the right, v down;
//! pixel (c, r) covers [c, c + 1) × [r, r + 1), so its centre is (c + ½, r + ½). A camera-frame
//! point p = (x, y, z) (x right, y down, z along the boresight; DESIGN §2) lands at
//! (u, v) = (c_x + f x/z, c_y + f y/z), and a world (ENU) point q at p = Rᵀ (q − t) with
//! [R t] the image's `world_from_camera`. `bbox` is [x, y, w, h] of the visible pixels,
//! `segmentation` their mask as uncompressed COCO RLE (column-major run lengths starting with
//! a run of zeros), `bbox_amodal` the bounds of the whole projected vehicle box, hidden parts
//! included.

use serde_json::{Value, json};
use skytrack_render::Frame;

use super::mot::{MotRow, MotSequence, track_id};
use crate::run::{FrameMeta, TargetInFrame};

/// COCO category of the tracked targets.
pub const TARGET_CATEGORY: u64 = 1;
/// COCO category of the other traffic.
pub const DISTRACTOR_CATEGORY: u64 = 2;

/// One UAV's sequence: its images and annotations so far.
#[derive(Debug, Default)]
pub struct CocoSequence {
    images: Vec<Value>,
    annotations: Vec<Value>,
    /// The same labels in the MOTChallenge format.
    mot: MotSequence,
}

/// Uncompressed COCO RLE of the mask `on(i)` over the row-major pixels i of a `width` ×
/// `height` image: the lengths of alternating runs of 0 and 1 in column-major order, starting
/// with 0s.
pub fn rle_encode(width: usize, height: usize, on: impl Fn(usize) -> bool) -> Vec<u64> {
    let mut counts = Vec::new();
    let (mut current, mut run) = (false, 0u64);
    for c in 0..width {
        for r in 0..height {
            let v = on(r * width + c);
            if v != current {
                counts.push(run);
                current = v;
                run = 0;
            }
            run += 1;
        }
    }
    counts.push(run);
    counts
}

/// The row-major mask of uncompressed COCO RLE `counts` for a `width` × `height` image;
/// `None` when the runs do not cover the image exactly.
pub fn rle_decode(counts: &[u64], width: usize, height: usize) -> Option<Vec<bool>> {
    let mut mask = vec![false; width * height];
    let mut i = 0usize;
    for (k, &n) in counts.iter().enumerate() {
        let on = k % 2 == 1;
        for _ in 0..n {
            if i >= width * height {
                return None;
            }
            if on {
                let (c, r) = (i / height, i % height);
                mask[r * width + c] = true;
            }
            i += 1;
        }
    }
    (i == width * height).then_some(mask)
}

/// The 8 corners of a vehicle box (centre, size [l, w, h], yaw about up) in ENU.
fn corners(
    centre: &nalgebra::Vector3<f64>,
    size: [f64; 3],
    yaw: f64,
) -> Vec<nalgebra::Vector3<f64>> {
    let (s, c) = yaw.sin_cos();
    let mut out = Vec::with_capacity(8);
    for sx in [-0.5, 0.5] {
        for sy in [-0.5, 0.5] {
            for sz in [-0.5, 0.5] {
                let (x, y) = (sx * size[0], sy * size[1]);
                out.push(
                    centre + nalgebra::Vector3::new(c * x - s * y, s * x + c * y, sz * size[2]),
                );
            }
        }
    }
    out
}

/// Area of the convex hull of `points` (monotone chain and the shoelace formula).
fn hull_area(points: &mut [(f64, f64)]) -> f64 {
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(points.iter())
        } else {
            Box::new(points.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    let n = hull.len();
    (0..n)
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % n]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum::<f64>()
        .abs()
        / 2.0
}

/// The `images[]` entry of `frame`: size, time, intrinsics, lens, pose and UAV state.
fn image_json(
    image_id: u64,
    file_name: &str,
    frame: &Frame,
    meta: &FrameMeta,
) -> serde_json::Value {
    let cam = &meta.camera;
    let (w, h) = (frame.width as usize, frame.height as usize);
    let t = cam.position;
    let mut image = json!({
        "id": image_id,
        "file_name": file_name,
        "width": w,
        "height": h,
        "t_s": meta.t_s,
    });
    if let (Some(image), Value::Object(camera)) = (image.as_object_mut(), camera_json(cam)) {
        image.extend(camera);
    }
    if let Some(image) = image.as_object_mut() {
        image.insert(
            "uav_state".into(),
            json!({
                "position_m": [t[0], t[1], t[2]],
                "velocity_mps": [meta.uav_velocity_mps[0], meta.uav_velocity_mps[1]],
            }),
        );
    }
    image
}

/// A camera as the labels give it: `K`, `distortion` [k1, k2, p1, p2], `world_from_camera`
/// [R t; 0 1] and the gimbal angles.
pub fn camera_json(cam: &skytrack_sim::visibility::Camera) -> Value {
    let r = cam.attitude.world_from_camera();
    let m = r.matrix();
    let t = cam.position;
    let c = cam.intrinsics.centre();
    let f = cam.intrinsics.focal_px;
    json!({
        "K": [[f, 0.0, c[0]], [0.0, f, c[1]], [0.0, 0.0, 1.0]],
        "distortion": cam.intrinsics.distortion.coefficients(),
        "world_from_camera": [
            [m[(0, 0)], m[(0, 1)], m[(0, 2)], t[0]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)], t[1]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)], t[2]],
            [0.0, 0.0, 0.0, 1.0],
        ],
        "gimbal_rad": {
            "yaw": cam.attitude.yaw_cw_from_north_rad,
            "pitch": cam.attitude.pitch_rad,
            "roll": cam.attitude.roll_rad,
        },
    })
}

/// Each vehicle's visible pixel count and pixel bounds (count, col₀, row₀, col₁, row₁), from
/// one pass over the id image.
fn visible_boxes(
    frame: &Frame,
    vehicles: &[(&TargetInFrame, bool)],
) -> Vec<(usize, usize, usize, usize, usize)> {
    let w = frame.width as usize;
    let mut seen = vec![(0usize, usize::MAX, usize::MAX, 0usize, 0usize); vehicles.len()];
    // Which vehicle an id is, by table: vehicle ids are small, and this runs per pixel.
    let top = vehicles
        .iter()
        .map(|(t, _)| t.id as usize)
        .max()
        .unwrap_or(0);
    let mut vehicle_of = vec![None; top + 1];
    for (k, (t, _)) in vehicles.iter().enumerate() {
        vehicle_of[t.id as usize] = Some(k);
    }
    for (i, id) in frame.ids.iter().enumerate() {
        if let Some(&Some(k)) = vehicle_of.get(*id as usize) {
            let (col, row) = (i % w, i / w);
            let s = &mut seen[k];
            *s = (
                s.0 + 1,
                s.1.min(col),
                s.2.min(row),
                s.3.max(col),
                s.4.max(row),
            );
        }
    }
    seen
}

impl CocoSequence {
    /// Adds image `file_name` (`frame`, as `meta` describes it) and one annotation per target.
    pub fn add(&mut self, file_name: &str, frame: &Frame, meta: &FrameMeta) {
        let image_id = self.images.len() as u64 + 1;
        self.images
            .push(image_json(image_id, file_name, frame, meta));
        let mot_frame = self.mot.next_frame(frame.width, frame.height, meta.t_s);
        let cam = &meta.camera;
        let (w, h) = (frame.width as usize, frame.height as usize);
        let r = cam.attitude.world_from_camera();
        let t = cam.position;
        let camera_from_world = r.inverse();
        // One pass over the id image: each vehicle's visible pixel count and bounds.
        let vehicles: Vec<(&TargetInFrame, bool)> = meta
            .targets
            .iter()
            .map(|t| (t, false))
            .chain(meta.distractors.iter().map(|d| (d, true)))
            .collect();
        let seen = visible_boxes(frame, &vehicles);
        for (&(target, distractor), &(area, c0, r0, c1, r1)) in vehicles.iter().zip(&seen) {
            let mut projected: Vec<(f64, f64)> = corners(
                &target.centre_m,
                target.size_m,
                target.yaw_ccw_from_east_rad,
            )
            .iter()
            .filter_map(|q| cam.intrinsics.project(&(camera_from_world * (q - t))))
            .map(|p| (p[0], p[1]))
            .collect();
            let amodal = (projected.len() == 8).then(|| {
                let (u0, u1) = projected
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
                        (a.0.min(p.0), a.1.max(p.0))
                    });
                let (v0, v1) = projected
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
                        (a.0.min(p.1), a.1.max(p.1))
                    });
                [u0, v0, u1 - u0, v1 - v0]
            });
            // A distractor is labelled when some of it is seen or its box reaches into the
            // image; the tracked targets are labelled in every image, hidden or not.
            let in_frame = amodal.is_some_and(|[u, v, bw, bh]| {
                u < w as f64 && v < h as f64 && u + bw > 0.0 && v + bh > 0.0
            });
            if distractor && area == 0 && !in_frame {
                continue;
            }
            let hull = if projected.len() == 8 {
                hull_area(&mut projected)
            } else {
                0.0
            };
            let visible_fraction = if area == 0 || hull <= 0.0 {
                0.0
            } else {
                (area as f64 / hull).min(1.0)
            };
            let mut a = json!({
                "id": self.annotations.len() as u64 + 1,
                "image_id": image_id,
                "category_id": if distractor { DISTRACTOR_CATEGORY } else { TARGET_CATEGORY },
                "iscrowd": 0,
                "area": area,
                "bbox": if area > 0 {
                    json!([c0, r0, c1 - c0 + 1, r1 - r0 + 1])
                } else {
                    json!([0, 0, 0, 0])
                },
                if distractor { "distractor_id" } else { "target_id" }: target.target,
                "position_m": [target.centre_m[0], target.centre_m[1], target.centre_m[2]],
                "size_m": target.size_m,
                "yaw_rad": target.yaw_ccw_from_east_rad,
                "bbox_amodal": amodal,
                "visible_fraction": visible_fraction,
                "los_fraction": target.los_fraction,
            });
            if area > 0 {
                let counts = rle_encode(w, h, |i| frame.ids[i] == target.id);
                a["segmentation"] = json!({ "counts": counts, "size": [h, w] });
            }
            self.annotations.push(a);
            if let Some(bbox) = amodal {
                self.mot.add(MotRow {
                    frame: mot_frame,
                    track: track_id(target.target, distractor),
                    bbox,
                    consider: area > 0,
                    visibility: visible_fraction,
                });
            }
        }
    }

    /// The labels in the MOTChallenge format.
    pub fn mot(&self) -> &MotSequence {
        &self.mot
    }

    /// Images added.
    pub fn len(&self) -> usize {
        self.images.len()
    }

    /// No images yet.
    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }

    /// The COCO document.
    pub fn to_json(&self) -> Value {
        json!({
            "info": {
                "description": "skytrack image sequence with ground truth",
                "version": env!("CARGO_PKG_VERSION"),
            },
            "licenses": [],
            "images": self.images,
            "annotations": self.annotations,
            "categories": [
                { "id": TARGET_CATEGORY, "name": "target", "supercategory": "vehicle" },
                { "id": DISTRACTOR_CATEGORY, "name": "distractor", "supercategory": "vehicle" },
            ],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rle_round_trips_and_is_column_major_starting_with_zeros() {
        // 3 × 2 image, row-major: [1 0 1 / 1 1 0]; columns: (1,1), (0,1), (1,0).
        let mask = [true, false, true, true, true, false];
        let counts = rle_encode(3, 2, |i| mask[i]);
        assert_eq!(counts, vec![0, 2, 1, 2, 1]);
        assert_eq!(rle_decode(&counts, 3, 2).unwrap(), mask);
        let empty = [false; 6];
        assert_eq!(rle_encode(3, 2, |i| empty[i]), vec![6]);
        assert!(
            rle_decode(&[5], 3, 2).is_none(),
            "runs must cover the image"
        );
    }

    #[test]
    fn the_hull_of_a_square_and_its_centre_is_its_area() {
        let mut pts = vec![(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0), (1.0, 1.0)];
        assert!((hull_area(&mut pts) - 4.0).abs() < 1e-12);
    }
}
