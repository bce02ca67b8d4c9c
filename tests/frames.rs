//! End-to-end tests of the image sequences and of the one projection the renderer and the
//! camera model share.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

mod common;

use std::path::Path;
use std::process::Output;

use common::{ROOT, run_dir, temp_dir};

use glam::{DMat4, DVec3, Vec3};
use nalgebra::{Point2, Vector3};
use skytrack::run::scene_render::{DISTRACTOR_ID_BASE, TARGET_ID_BASE, camera_view};
use skytrack_render::projection::{camera_from_world, clip_from_camera, pixel_of};
use skytrack_render::{AdapterChoice, BoxInstance, Renderer, Surface};
use skytrack_vision::camera::{GimbalAngles, Intrinsics};

fn skytrack(args: &[&str]) -> Output {
    common::skytrack_in(Path::new(ROOT), args)
}

/// An oblique gimbal pose and its renderer matrix.
fn oblique() -> (Vector3<f64>, GimbalAngles, Intrinsics, DMat4) {
    let a = Vector3::new(-20.0, 15.0, 60.0);
    let att = GimbalAngles {
        yaw_cw_from_north_rad: 2.2,
        pitch_rad: -0.9,
        roll_rad: 0.0,
    };
    let k = Intrinsics::from_vertical_fov(640, 480, 55f64.to_radians());
    let v = camera_view(&a, &att, &k);
    let clip = clip_from_camera(640, 480, v.focal_px, v.centre_px)
        * camera_from_world(v.world_from_camera, v.position);
    (a, att, k, clip)
}

#[test]
fn renderer_and_camera_model_project_to_the_same_pixel() {
    let (a, att, k, clip) = oblique();
    let camera_from_world = att.world_from_camera().inverse();
    // Points around where the boresight meets the ground, at several heights.
    let look = att.world_from_camera() * Vector3::z();
    let hit = a + look * (-a[2] / look[2]);
    let mut checked = 0;
    for offset in [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(-12.0, 7.0, 0.0),
        Vector3::new(9.0, -4.0, 12.0),
        Vector3::new(20.0, 15.0, 1.5),
        Vector3::new(-25.0, -18.0, 30.0),
    ] {
        let p = hit + offset;
        let Some(want) = k.project(&(camera_from_world * (p - a))) else {
            continue;
        };
        if !k.contains(&want) {
            continue;
        }
        let got = pixel_of(&clip, 640, 480, DVec3::new(p[0], p[1], p[2])).unwrap();
        assert!(
            (got[0] - want[0]).abs() < 0.5 && (got[1] - want[1]).abs() < 0.5,
            "{got:?} vs {want}"
        );
        checked += 1;
    }
    assert!(
        checked >= 4,
        "enough test points fall inside the image ({checked})"
    );
}

#[test]
fn a_rendered_car_sits_where_the_camera_model_projects_it() {
    let (a, att, k, _) = oblique();
    let look = att.world_from_camera() * Vector3::z();
    // A car on the ground where the boresight meets it: it must render at the image centre.
    let t = -a[2] / look[2];
    let ground_hit = a + look * t;
    let mut r = Renderer::new(&AdapterChoice::Auto).unwrap_or_else(|e| panic!("{e}"));
    r.set_static(&[BoxInstance {
        centre: Vec3::new(0.0, 0.0, -0.5),
        half_extents: Vec3::new(500.0, 500.0, 0.5),
        yaw_ccw_from_east_rad: 0.0,
        colour: [0.5, 0.5, 0.5],
        id: 1,
        surface: Surface::Grid,
    }]);
    // A thin 4 × 4 m plate, so its centroid is the projection of its centre.
    let plate = BoxInstance {
        centre: Vec3::new(ground_hit[0] as f32, ground_hit[1] as f32, 0.02),
        half_extents: Vec3::new(2.0, 2.0, 0.02),
        yaw_ccw_from_east_rad: 0.0,
        colour: [0.9, 0.1, 0.1],
        id: TARGET_ID_BASE,
        surface: Surface::Plain,
    };
    let mut frames = Vec::new();
    r.render(&[camera_view(&a, &att, &k)], &[plate], &mut frames)
        .unwrap();
    let f = &frames[0];
    let (mut n, mut su, mut sv) = (0.0, 0.0, 0.0);
    for (i, id) in f.ids.iter().enumerate() {
        if *id == TARGET_ID_BASE {
            n += 1.0;
            su += (i % 640) as f64 + 0.5;
            sv += (i / 640) as f64 + 0.5;
        }
    }
    let want = k
        .project(
            &(att.world_from_camera().inverse()
                * (Vector3::new(ground_hit[0], ground_hit[1], 0.04) - a)),
        )
        .unwrap();
    assert!(n > 100.0);
    // The perspective centroid of a plate is within a fraction of a pixel of its centre's image.
    assert!(
        (su / n - want[0]).abs() < 1.0 && (sv / n - want[1]).abs() < 1.0,
        "{} {} vs {want}",
        su / n,
        sv / n
    );
    assert!((want - Point2::new(320.0, 240.0)).norm() < 0.5);
}

#[test]
fn frames_and_id_images_are_written_per_uav_at_the_frame_rate() {
    let base = temp_dir("seq");
    let scenario = base.join("short.toml");
    let text = std::fs::read_to_string(format!("{ROOT}/assets/scenarios/default.toml"))
        .unwrap()
        .replace("duration_s = 90.0", "duration_s = 4.0")
        .replace(
            "trackers = [\"lqr\", \"kf\", \"dg1\", \"dg2\"]",
            "trackers = [\"lqr\"]",
        );
    std::fs::write(&scenario, text).unwrap();
    let dir = run_dir(
        Path::new(ROOT),
        &skytrack(&[
            "run",
            scenario.to_str().unwrap(),
            "--frames",
            "ids",
            "--frame-rate",
            "5",
            "--out",
            base.to_str().unwrap(),
        ]),
    );
    let frames = dir.join("frames/uav0");
    // 4 s at 5 frames/s.
    let colour: Vec<_> = (0..20)
        .map(|n| frames.join(format!("{n:06}.png")))
        .collect();
    assert!(colour.iter().all(|p| p.is_file()));
    assert!(!frames.join("000020.png").exists());
    let img = image::open(&colour[0]).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (640, 480));
    // The car (red) is in the first frame: the gimbal starts on the hand-off cue.
    let red = img
        .pixels()
        .filter(|p| p[0] > 150 && p[1] < 60 && p[2] < 60)
        .count();
    assert!(red > 20, "{red} red pixels");
    // The id image is 16-bit and holds the car's id exactly, on as many pixels as are red.
    let ids = image::open(frames.join("ids/000000.png")).unwrap();
    let ids = ids.as_luma16().expect("16-bit grey").clone();
    let car = ids
        .pixels()
        .filter(|p| p[0] == TARGET_ID_BASE as u16)
        .count();
    assert!(
        car > 20 && (car as f64 - red as f64).abs() <= 0.25 * car as f64,
        "{car} vs {red}"
    );
    assert!(
        ids.pixels()
            .all(|p| p[0] == 0 || p[0] == 1 || p[0] == TARGET_ID_BASE as u16 || p[0] >= 1000)
    );
    check_coco(&frames, 20);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["frames_written"], 40);
    assert!(
        summary["renderer"]["adapter"]
            .as_str()
            .is_some_and(|a| !a.is_empty())
    );
    std::fs::remove_dir_all(&base).unwrap();
}

/// `coco.json` next to `images` frames: the fields and types COCO requires (and ours), every
/// RLE mask decoding to the id image's pixels of its vehicle, and the truth reprojected with
/// nothing but the metadata landing on the vehicle's pixels: p = Rᵀ (q − t) with
/// [R t] = world_from_camera, x = p_x/p_z, y = p_y/p_z through OpenCV's Brown–Conrady model
/// with the image's `distortion` [k1, k2, p1, p2] (r² = x² + y²,
/// x_d = x (1 + k1 r² + k2 r⁴) + 2 p1 x y + p2 (r² + 2x²),
/// y_d = y (1 + k1 r² + k2 r⁴) + p1 (r² + 2y²) + 2 p2 x y), (u, v) = K (x_d, y_d, 1), pixel
/// (⌊u⌋, ⌊v⌋). Returns the annotations of targets and of distractors checked by reprojection.
fn check_coco(frames: &Path, images: usize) -> [usize; 2] {
    use skytrack::output::coco::rle_decode;
    let coco: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(frames.join("coco.json")).unwrap()).unwrap();
    let imgs = coco["images"].as_array().unwrap();
    assert_eq!(imgs.len(), images);
    assert_eq!(coco["categories"][0]["id"], 1);
    assert_eq!(coco["categories"][0]["name"], "target");
    assert_eq!(coco["categories"][1]["id"], 2);
    assert_eq!(coco["categories"][1]["name"], "distractor");
    let anns = coco["annotations"].as_array().unwrap();
    let mut reprojected = [0, 0];
    for img in imgs {
        let id = img["id"].as_u64().unwrap();
        let (w, h) = (
            img["width"].as_u64().unwrap() as usize,
            img["height"].as_u64().unwrap() as usize,
        );
        assert!(img["file_name"].as_str().unwrap().ends_with(".png"));
        assert!(img["t_s"].as_f64().is_some());
        let ids = image::open(frames.join("ids").join(img["file_name"].as_str().unwrap()))
            .unwrap()
            .as_luma16()
            .unwrap()
            .clone();
        let k = |r: usize, c: usize| img["K"][r][c].as_f64().unwrap();
        let m = |r: usize, c: usize| img["world_from_camera"][r][c].as_f64().unwrap();
        let lens: Vec<f64> = (0..4)
            .map(|i| img["distortion"][i].as_f64().unwrap())
            .collect();
        for a in anns.iter().filter(|a| a["image_id"] == id) {
            // The fields COCO requires, with their types.
            assert!(a["id"].as_u64().is_some() && a["iscrowd"] == 0);
            assert_eq!(a["bbox"].as_array().unwrap().len(), 4);
            let area = a["area"].as_u64().unwrap() as usize;
            let is_target = a["category_id"] == 1;
            let target = if is_target {
                TARGET_ID_BASE as u16 + a["target_id"].as_u64().unwrap() as u16
            } else {
                assert_eq!(a["category_id"], 2);
                DISTRACTOR_ID_BASE as u16 + a["distractor_id"].as_u64().unwrap() as u16
            };
            let truth: Vec<bool> = ids.pixels().map(|p| p[0] == target).collect();
            assert_eq!(area, truth.iter().filter(|v| **v).count());
            if area == 0 {
                assert!(
                    a.get("segmentation").is_none(),
                    "a hidden target has no mask"
                );
                assert_eq!(a["visible_fraction"], 0.0);
                continue;
            }
            let seg = &a["segmentation"];
            assert_eq!(seg["size"], serde_json::json!([h, w]));
            let counts: Vec<u64> = seg["counts"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_u64().unwrap())
                .collect();
            assert_eq!(
                rle_decode(&counts, w, h).unwrap(),
                truth,
                "RLE of image {id}"
            );
            // Reprojection of the box centre.
            let q: Vec<f64> = (0..3)
                .map(|i| a["position_m"][i].as_f64().unwrap())
                .collect();
            let d: Vec<f64> = (0..3).map(|i| q[i] - m(i, 3)).collect();
            let p: Vec<f64> = (0..3)
                .map(|j| (0..3).map(|i| m(i, j) * d[i]).sum::<f64>())
                .collect();
            let (x, y) = (p[0] / p[2], p[1] / p[2]);
            let r2 = x * x + y * y;
            let radial = 1.0 + lens[0] * r2 + lens[1] * r2 * r2;
            let xd = x * radial + 2.0 * lens[2] * x * y + lens[3] * (r2 + 2.0 * x * x);
            let yd = y * radial + lens[2] * (r2 + 2.0 * y * y) + 2.0 * lens[3] * x * y;
            let u = k(0, 0) * xd + k(0, 2);
            let v = k(1, 1) * yd + k(1, 2);
            let bbox: Vec<f64> = (0..4).map(|i| a["bbox"][i].as_f64().unwrap()).collect();
            // Targets and distractors alike: where line of sight (buildings and the other
            // vehicles as occluders) sees all of it and most of the box is visible.
            let clear = a["los_fraction"] == 1.0 && a["visible_fraction"].as_f64().unwrap() > 0.5;
            if clear {
                let (c, r) = (u.floor() as u32, v.floor() as u32);
                assert_eq!(ids.get_pixel(c, r)[0], target, "image {id}: ({u}, {v})");
                assert!(
                    u >= bbox[0]
                        && u <= bbox[0] + bbox[2]
                        && v >= bbox[1]
                        && v <= bbox[1] + bbox[3]
                );
                reprojected[usize::from(!is_target)] += 1;
            }
        }
    }
    assert!(
        reprojected[0] > 5,
        "{reprojected:?} annotations reprojected"
    );
    reprojected
}

#[test]
fn the_dataset_scenario_labels_targets_and_distractors_through_the_lens() {
    // The shipped dataset scenario, 6 s of it with one tracker, frames at 2 per second.
    let base = temp_dir("dataset");
    let scenario = base.join("dataset.toml");
    let text = std::fs::read_to_string(format!("{ROOT}/assets/scenarios/dataset.toml"))
        .unwrap()
        .replace("duration_s = 180.0", "duration_s = 6.0")
        .replace("trackers = [\"kf\", \"dg2\"]", "trackers = [\"kf\"]");
    std::fs::write(&scenario, text).unwrap();
    let out = skytrack(&[
        "run",
        scenario.to_str().unwrap(),
        "--frames",
        "ids",
        "--frame-rate",
        "2",
        "--out",
        base.to_str().unwrap(),
    ]);
    let dir = run_dir(Path::new(ROOT), &out);
    // The printed table scores each colour-detector copy.
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(
        printed.contains("colour detector vs the id image")
            && printed.contains("precision  recall  correct  distractor  clutter  missed"),
        "{printed}"
    );
    let mut distractors_reprojected = 0;
    for j in 0..3 {
        let frames = dir.join(format!("frames/uav{j}"));
        let [_, d] = check_coco(&frames, 12);
        distractors_reprojected += d;
        // The lens is in the metadata; every annotation names a target or a distractor.
        let coco: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(frames.join("coco.json")).unwrap())
                .unwrap();
        assert!(coco["images"][0]["distortion"][0].as_f64().unwrap() < 0.0);
        // Sensor noise: neighbouring pixels of one surface differ.
        let img = image::open(frames.join("000003.png")).unwrap().to_rgba8();
        let differ = img
            .as_raw()
            .chunks_exact(4)
            .collect::<Vec<_>>()
            .windows(2)
            .filter(|w| w[0] != w[1])
            .count();
        assert!(
            differ > 640 * 480 / 2,
            "{differ} neighbouring pixels differ"
        );
    }
    assert!(
        distractors_reprojected > 0,
        "no distractor was seen whole by any UAV"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for t in summary["trackers"].as_array().unwrap() {
        let c = &t["colour_detector"];
        assert_eq!(c["frames"], 6, "{c}");
        let detections = ["correct", "wrong_distractor", "wrong_clutter"]
            .map(|k| c[k].as_u64().unwrap())
            .iter()
            .sum::<u64>();
        assert!(detections > 0, "{c}");
        let p = c["precision"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&p));
    }
    // steps.csv says what each association was.
    let steps = std::fs::read_to_string(dir.join("steps.csv")).unwrap();
    let header: Vec<&str> = steps.lines().next().unwrap().split(',').collect();
    let column = header.iter().position(|h| *h == "associated").unwrap();
    let associated: Vec<&str> = steps
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(column).unwrap())
        .collect();
    assert!(associated.contains(&"target"), "{associated:?}");
    assert!(
        associated.iter().all(|a| a.is_empty()
            || *a == "target"
            || *a == "clutter"
            || a.starts_with("distractor:")),
        "{associated:?}"
    );
    std::fs::remove_dir_all(&base).unwrap();
}
