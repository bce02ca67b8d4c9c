//! `frame_labels`: labelling one saved 640×480 frame for `coco.json` — the target's mask from
//! the id image, its bbox and RLE, the amodal box and the image's metadata — with the car in
//! view, as `--frames` does per frame and UAV; and `render_and_label`: rendering that frame in
//! the embedded default scenario's city, as a run builds it (every realism option off, and all on
//! with a distorted lens), and labelling it.
//! `SKYTRACK_ADAPTER` picks the adapter.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a bench failure

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use nalgebra::Vector3;
use skytrack::output::coco::CocoSequence;
use skytrack::run::scene_render::{camera_view, static_boxes};
use skytrack::run::{FrameMeta, TargetInFrame};
use skytrack::scenario::load_default;
use skytrack_render::{AdapterChoice, BoxInstance, Frame, Look, Renderer, Surface};
use skytrack_sim::visibility::Camera;
use skytrack_sim::world::World;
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
        depth_m: Vec::new(),
    };
    let meta = FrameMeta {
        t_s: 1.0,
        camera: Camera {
            position: Vector3::new(0.0, 0.0, 50.0),
            attitude: GimbalAngles {
                yaw_cw_from_north_rad: 0.0,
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
            yaw_ccw_from_east_rad: 0.0,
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

fn render_and_label(c: &mut Criterion) {
    let choice: AdapterChoice = std::env::var("SKYTRACK_ADAPTER")
        .unwrap_or_default()
        .parse()
        .unwrap_or_default();
    let car = BoxInstance {
        centre: Vec3::new(-27.5, 0.0, 0.75),
        half_extents: Vec3::new(2.25, 0.9, 0.75),
        yaw_ccw_from_east_rad: 1.57,
        colour: [0.92, 0.12, 0.10],
        id: 2,
        surface: Surface::Plain,
    };
    let position = Vector3::new(-27.5, -30.0, 50.0);
    let attitude = GimbalAngles::looking_along(&(Vector3::new(-27.5, 0.0, 0.75) - position));
    let pinhole = Intrinsics::from_vertical_fov(640, 480, 60f64.to_radians());
    let lens = pinhole.with_distortion(skytrack_vision::camera::Distortion {
        k1: -0.25,
        k2: 0.07,
        p1: 0.0005,
        p2: -0.0005,
    });
    let s = load_default().unwrap_or_else(|e| panic!("{e}"));
    let world = World::new(&s.scene, &s.targets, s.timing.physics_dt_s).unwrap();
    let buildings = static_boxes(&s.scene, &world);
    let mut group = c.benchmark_group("render_and_label");
    group.throughput(Throughput::Elements(1));
    for (name, look, intrinsics) in [
        ("off", Look::default(), pinhole),
        ("all", Look::all_on(), lens),
    ] {
        let mut r = Renderer::with_look(&choice, look).unwrap_or_else(|e| panic!("{e}"));
        r.set_static(&buildings);
        let view = camera_view(&position, &attitude, &intrinsics);
        let meta = FrameMeta {
            t_s: 1.0,
            camera: Camera {
                position,
                attitude,
                intrinsics,
            },
            uav_velocity_mps: [0.0, 0.0],
            targets: vec![TargetInFrame {
                target: 0,
                id: 2,
                centre_m: Vector3::new(-27.5, 0.0, 0.75),
                size_m: [4.5, 1.8, 1.5],
                yaw_ccw_from_east_rad: 1.57,
                los_fraction: Some(1.0),
            }],
            distractors: Vec::new(),
        };
        let mut frames = Vec::new();
        group.bench_function(format!("640x480_{name}"), |b| {
            b.iter(|| {
                r.render(&[view], &[car], &mut frames).unwrap();
                let mut seq = CocoSequence::default();
                seq.add("000000.png", &frames[0], &meta);
                black_box(seq.len())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench, render_and_label);
criterion_main!(benches);
