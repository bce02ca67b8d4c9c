//! `vision_frame`: detect the target in one 640×480 frame and geolocate it with its covariance —
//! from the id image, and from the colour image (segmentation + connected components).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use skytrack_vision::camera::{GimbalAngles, Intrinsics};
use skytrack_vision::detect::{ColourTest, detect_colour, detect_id};
use skytrack_vision::geolocate::{SensorNoise, geolocate_with_covariance};

fn bench(c: &mut Criterion) {
    let (w, h) = (640u32, 480u32);
    // A synthetic frame: ground everywhere, a 40 × 18 px car.
    let mut ids = vec![1u32; (w * h) as usize];
    let mut rgba = vec![0u8; (w * h * 4) as usize];
    for px in rgba.chunks_exact_mut(4) {
        px.copy_from_slice(&[128, 140, 128, 255]);
    }
    for v in 231..249 {
        for u in 300..340 {
            let i = (v * w + u) as usize;
            ids[i] = 2;
            rgba[i * 4..i * 4 + 4].copy_from_slice(&[210, 28, 22, 255]);
        }
    }
    let k = Intrinsics::from_vertical_fov(w, h, 60f64.to_radians());
    let uav = Vector3::new(0.0, -20.0, 50.0);
    let att = GimbalAngles::looking_along(&Vector3::new(0.0, 20.0, -49.25));
    let noise = SensorNoise {
        pixel_std_px: 0.5,
        attitude_std_rad: 0.002,
    };
    c.bench_function("vision_frame_ids", |b| {
        b.iter(|| {
            let d = detect_id(black_box(&ids), w, 2, 20).unwrap();
            black_box(geolocate_with_covariance(
                &uav,
                &att,
                &k,
                &d.centroid,
                0.75,
                &noise,
            ))
        })
    });
    c.bench_function("vision_frame_colour", |b| {
        b.iter(|| {
            let d = detect_colour(black_box(&rgba), w, h, &ColourTest::default(), 20).unwrap();
            black_box(geolocate_with_covariance(
                &uav,
                &att,
                &k,
                &d.centroid,
                0.75,
                &noise,
            ))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
