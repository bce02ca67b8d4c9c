//! `render_frame`: render + readback of colour and id images on a city-like scene (ground, a
//! 3 × 3 block grid of buildings 10–60 m, one car), at 640×480 and 1280×720, with one and with
//! three cameras per submission, each with colour and ids, ids alone, and with depth. Throughput
//! is reported in frames (one camera image each). `render_floor`: an empty id frame, the
//! adapter's floor.
//! `start_up`: what a run pays before its first frame, with a device of its own or the shared one.
//! `SKYTRACK_ADAPTER` (auto, vulkan, gl, or part of a name) picks the adapter.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{DMat3, DVec3, Vec3};
use skytrack_render::{
    AdapterChoice, BoxInstance, CameraView, Gpu, Images, Look, Renderer, Sensor, Sun, Surface,
};

fn city() -> Vec<BoxInstance> {
    let mut boxes = vec![BoxInstance {
        centre: Vec3::new(0.0, 0.0, -0.5),
        half_extents: Vec3::new(200.0, 200.0, 0.5),
        yaw_ccw_from_east_rad: 0.0,
        colour: [0.5, 0.55, 0.5],
        id: 1,
        surface: Surface::Grid,
    }];
    for j in 0..3 {
        for i in 0..3 {
            let h = 10.0 + 50.0 * (((i * 3 + j) * 7 % 9) as f32 / 8.0);
            boxes.push(BoxInstance {
                centre: Vec3::new(-55.0 + 55.0 * i as f32, -55.0 + 55.0 * j as f32, h / 2.0),
                half_extents: Vec3::new(20.0, 20.0, h / 2.0),
                yaw_ccw_from_east_rad: 0.0,
                colour: [0.8, 0.75, 0.7],
                id: 1000 + (i * 3 + j) as u32,
                surface: Surface::Facade,
            });
        }
    }
    boxes
}

fn camera(position: DVec3, target: DVec3, width: u32, height: u32) -> CameraView {
    let fwd = (target - position).normalize();
    let right = fwd.cross(DVec3::Z).normalize();
    CameraView {
        width_px: width,
        height_px: height,
        position,
        world_from_camera: DMat3::from_cols(right, fwd.cross(right), fwd),
        focal_px: height as f64 / 2.0 / 30f64.to_radians().tan(),
        centre_px: [width as f64 / 2.0, height as f64 / 2.0],
        distortion: [0.0; 4],
    }
}

/// The adapter `SKYTRACK_ADAPTER` names (auto when unset).
fn adapter_choice() -> AdapterChoice {
    std::env::var("SKYTRACK_ADAPTER")
        .unwrap_or_default()
        .parse()
        .unwrap_or_default()
}

/// The car, in the street west of the central block.
fn car() -> BoxInstance {
    BoxInstance {
        centre: Vec3::new(-27.5, 0.0, 0.75),
        half_extents: Vec3::new(2.25, 0.9, 0.75),
        yaw_ccw_from_east_rad: 1.57,
        colour: [0.9, 0.1, 0.1],
        id: 2,
        surface: Surface::Plain,
    }
}

fn bench(c: &mut Criterion) {
    let (choice, car) = (adapter_choice(), [car()]);
    let mut group = c.benchmark_group("render_frame");
    let mut r = Renderer::new(&choice).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "adapter: {} ({}, {})",
        r.adapter().name,
        r.adapter().backend,
        r.adapter().device_type
    );
    r.set_static(&city());
    for (w, h) in [(640u32, 480u32), (1280, 720)] {
        let target = DVec3::new(-27.5, 0.0, 0.75);
        let cams = [
            camera(DVec3::new(-27.5, -30.0, 50.0), target, w, h),
            camera(DVec3::new(10.0, 10.0, 60.0), target, w, h),
            camera(DVec3::new(-60.0, 20.0, 80.0), target, w, h),
        ];
        let mut frames = Vec::new();
        let images = [
            ("", Images::default()),
            ("_ids", Images::IDS),
            (
                "_depth",
                Images {
                    colour: true,
                    depth: true,
                },
            ),
            (
                "_ids_depth",
                Images {
                    colour: false,
                    depth: true,
                },
            ),
        ];
        for n in [1usize, 3] {
            group.throughput(Throughput::Elements(n as u64));
            for (name, images) in images {
                r.set_images(images);
                group.bench_function(format!("{w}x{h}_{n}cam{name}"), |b| {
                    b.iter(|| {
                        r.render(&cams[..n], &car, &mut frames).unwrap();
                        black_box(frames[0].ids[0])
                    })
                });
            }
        }
    }
    group.finish();
}

/// The floor of a frame on this adapter: clearing an empty 640×480 id target and reading it
/// back, nothing drawn.
fn floor(c: &mut Criterion) {
    let mut group = c.benchmark_group("render_floor");
    group.throughput(Throughput::Elements(1));
    let mut r = Renderer::new(&adapter_choice()).unwrap_or_else(|e| panic!("{e}"));
    r.set_images(Images::IDS);
    let cam = camera(DVec3::new(0.0, 0.0, 50.0), DVec3::ZERO, 640, 480);
    let mut frames = Vec::new();
    group.bench_function("640x480_empty_ids", |b| {
        b.iter(|| {
            r.render(&[cam], &[], &mut frames).unwrap();
            black_box(frames[0].ids[0])
        })
    });
    group.finish();
}

/// Learning-sized images (64×48): n cameras in one submission, as one scene (`render`), as n
/// scenes with their own moving boxes (`render_scenes`, what a vectorised environment renders)
/// and as n scenes in the tiles of one pass (`render_tiled`).
fn small(c: &mut Criterion) {
    let choice = adapter_choice();
    let mut group = c.benchmark_group("render_small");
    let mut r = Renderer::new(&choice).unwrap_or_else(|e| panic!("{e}"));
    r.set_static(&city());
    let target = DVec3::new(-27.5, 0.0, 0.75);
    let cams: Vec<CameraView> = (0..8)
        .map(|i| {
            camera(
                DVec3::new(-27.5 + 5.0 * i as f64, -30.0, 50.0),
                target,
                64,
                48,
            )
        })
        .collect();
    let cars: Vec<[BoxInstance; 1]> = (0..8)
        .map(|i| {
            let mut c = car();
            c.centre.x += i as f32;
            [c]
        })
        .collect();
    let mut frames = Vec::new();
    for n in [1usize, 8] {
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("64x48_{n}cam_one_scene"), |b| {
            b.iter(|| {
                r.render(&cams[..n], &cars[0], &mut frames).unwrap();
                black_box(frames[0].ids[0])
            })
        });
        let scenes: Vec<(&[CameraView], &[BoxInstance])> = (0..n)
            .map(|i| (std::slice::from_ref(&cams[i]), cars[i].as_slice()))
            .collect();
        group.bench_function(format!("64x48_{n}_scenes"), |b| {
            b.iter(|| {
                r.render_scenes(&scenes, &mut frames).unwrap();
                black_box(frames[0].ids[0])
            })
        });
        group.bench_function(format!("64x48_{n}_scenes_tiled"), |b| {
            b.iter(|| {
                r.render_tiled(&scenes, &mut frames).unwrap();
                black_box(frames[0].ids[0])
            })
        });
    }
    group.finish();
}

/// The realism options' cost: 640×480, one camera, each option alone and all of them on.
fn realism(c: &mut Criterion) {
    let (choice, car) = (adapter_choice(), [car()]);
    let lens = [-0.28, 0.09, 0.0012, -0.0008];
    let off = Look::default();
    let options: [(&str, Look, bool); 9] = [
        ("off", off, false),
        (
            "msaa4",
            Look {
                msaa_samples: 4,
                ..off
            },
            false,
        ),
        (
            "sun",
            Look {
                sun: Some(Sun::default()),
                ..off
            },
            false,
        ),
        ("sky", Look { sky: true, ..off }, false),
        (
            "textures",
            Look {
                textures: true,
                ..off
            },
            false,
        ),
        (
            "sensor",
            Look {
                sensor: Some(Sensor::default()),
                ..off
            },
            false,
        ),
        ("lens", off, true),
        ("all", Look::all_on(), true),
        // MuJoCo's default look: 4× MSAA and a 4096² shadow map (its peer's `render` without
        // `--shadows 0 --msaa 0`), for the side-by-side figure.
        (
            "mujoco_default",
            Look {
                msaa_samples: 4,
                sun: Some(Sun {
                    shadow_map_px: 4096,
                    ..Sun::default()
                }),
                ..off
            },
            false,
        ),
    ];
    let mut group = c.benchmark_group("render_realism");
    group.throughput(Throughput::Elements(1));
    for (name, look, distorted) in options {
        let mut r = Renderer::with_look(&choice, look).unwrap_or_else(|e| panic!("{e}"));
        r.set_static(&city());
        let mut cam = camera(
            DVec3::new(-27.5, -30.0, 50.0),
            DVec3::new(-27.5, 0.0, 0.75),
            640,
            480,
        );
        if distorted {
            cam.distortion = lens;
        }
        let mut frames = Vec::new();
        group.bench_function(format!("640x480_{name}"), |b| {
            b.iter(|| {
                r.render(&[cam], &car, &mut frames).unwrap();
                black_box(frames[0].ids[0])
            })
        });
        if name == "all" {
            // What the realism options cost a frame that asks for ids alone: nothing.
            r.set_images(Images::IDS);
            group.bench_function("640x480_all_ids", |b| {
                b.iter(|| {
                    r.render(&[cam], &car, &mut frames).unwrap();
                    black_box(frames[0].ids[0])
                })
            });
        }
    }
    group.finish();
}

/// What a rendered run pays before its first frame: a device of its own and the pipelines (as
/// every run did before devices were shared), or the pipelines alone on the thread's shared
/// device; and each with the first 640×480 frame (its slot, the city's buffers).
fn start_up(c: &mut Criterion) {
    let (choice, car) = (adapter_choice(), [car()]);
    let mut group = c.benchmark_group("start_up");
    group.sample_size(10);
    let cam = camera(
        DVec3::new(-27.5, -30.0, 50.0),
        DVec3::new(-27.5, 0.0, 0.75),
        640,
        480,
    );
    let shared = Gpu::for_this_thread(&choice).unwrap_or_else(|e| panic!("{e}"));
    let own = || Arc::new(Gpu::new(&choice).unwrap_or_else(|e| panic!("{e}")));
    let renderer = |gpu: Arc<Gpu>| Renderer::on(gpu, Look::default()).unwrap();
    let first_frame = |mut r: Renderer| {
        r.set_static(&city());
        let mut frames = Vec::new();
        r.render(&[cam], &car, &mut frames).unwrap();
        frames[0].ids[0]
    };
    group.bench_function("own_device", |b| b.iter(|| black_box(renderer(own()))));
    group.bench_function("shared_device", |b| {
        b.iter(|| black_box(renderer(Arc::clone(&shared))))
    });
    group.bench_function("own_device_first_frame", |b| {
        b.iter(|| black_box(first_frame(renderer(own()))))
    });
    group.bench_function("shared_device_first_frame", |b| {
        b.iter(|| black_box(first_frame(renderer(Arc::clone(&shared)))))
    });
    group.finish();
}

criterion_group!(benches, bench, floor, small, realism, start_up);
criterion_main!(benches);
