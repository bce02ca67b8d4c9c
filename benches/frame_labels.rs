//! `frame_labels`: labelling one saved 640×480 frame for `coco.json` — the target's mask from
//! the id image, its bbox and RLE, the amodal box and the image's metadata — with the car in
//! view, as `--frames` does per frame and UAV.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a bench failure

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use skytrack::output::coco::CocoSequence;
use skytrack::run::{FrameMeta, TargetInFrame};
use skytrack_render::Frame;
use skytrack_sim::visibility::Camera;
use skytrack_vision::camera::{GimbalAngles, Intrinsics};

fn bench(c: &mut Criterion) {
    let (w, h) = (640u32, 480u32);
    // A 40×20 px car in the middle of the image.
    let ids: Vec<u32> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            if (300..340).contains(&x) && (230..250).contains(&y) {
                2
            } else {
                1
            }
        })
        .collect();
    let frame = Frame {
        width: w,
        height: h,
        colour: vec![0; (w * h * 4) as usize],
        ids,
    };
    let meta = FrameMeta {
        t_s: 1.0,
        camera: Camera {
            position: Vector3::new(0.0, 0.0, 50.0),
            attitude: GimbalAngles {
                yaw_rad: 0.0,
                pitch_rad: -std::f64::consts::FRAC_PI_2,
                roll_rad: 0.0,
            },
            intrinsics: Intrinsics::from_vertical_fov(w, h, 60f64.to_radians()),
        },
        uav_velocity_mps: [0.0, 0.0],
        targets: vec![TargetInFrame {
            target: 0,
            id: 2,
            centre_m: Vector3::new(0.0, 0.0, 0.75),
            size_m: [4.5, 1.8, 1.5],
            yaw_rad: 0.0,
            los_fraction: Some(1.0),
        }],
        distractors: Vec::new(),
    };
    c.bench_function("coco_label_640x480", |b| {
        b.iter(|| {
            let mut seq = CocoSequence::default();
            seq.add("000000.png", black_box(&frame), black_box(&meta));
            black_box(seq.len())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
