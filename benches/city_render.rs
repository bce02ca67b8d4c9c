//! `city_render`: one 640×480 camera, colour + ids, rendered and read back over three cities —
//! the box city of the embedded default scenario (9 boxes), the shipped GeoJSON district (54
//! prisms) and a synthetic lattice of 5 041 prisms — from a UAV at 60 m looking 40 m ahead of
//! the point below it, as a tracking camera does; every realism option off, and all on.
//! `SKYTRACK_ADAPTER` picks the adapter.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a bench failure

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Vector3;
use skytrack::run::scene_render::{camera_view, set_statics};
use skytrack::scenario::load_default;
use skytrack_render::{AdapterChoice, Look, Renderer};
use skytrack_sim::scene::Scene;
use skytrack_sim::synthetic::lattice_city_geojson;
use skytrack_sim::world::World;
use skytrack_vision::camera::{GimbalAngles, Intrinsics};

fn district() -> Scene {
    let s = skytrack::scenario::load(
        "bench.toml",
        "scene = \"district\"\n[[targets]]\nmotion = { class = \"route\", route = \"inner-loop\", speed_mps = 8.0 }\n[[uavs]]\naltitude_m = 60.0\nstart = [-53.84, -95.52, 0.0, 0.0]\n",
        std::path::Path::new("."),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    s.scene.clone()
}

fn lattice() -> Scene {
    let mut scene: Scene = toml::from_str(
        "name = \"lattice\"\nground_size_m = [4000.0, 4000.0]\n[geojson]\nfile = \"x\"\ncoordinates = \"metres\"\n",
    )
    .unwrap();
    scene.add_geojson(&lattice_city_geojson(71)).unwrap();
    scene
}

fn bench(c: &mut Criterion) {
    let choice: AdapterChoice = std::env::var("SKYTRACK_ADAPTER")
        .unwrap_or_default()
        .parse()
        .unwrap_or_default();
    let cities = [
        (
            "box_city",
            load_default().unwrap().scene.clone(),
            Vector3::new(-27.5, -27.5, 0.0),
        ),
        ("district", district(), Vector3::new(9.56, -76.03, 0.0)),
        ("lattice_5041", lattice(), Vector3::new(12.5, 12.5, 0.0)),
    ];
    let intrinsics = Intrinsics::from_vertical_fov(640, 480, 60f64.to_radians());
    let mut group = c.benchmark_group("city_render");
    group.throughput(Throughput::Elements(1));
    for (name, scene, street) in &cities {
        let world = World::new(scene, &[], 1.0 / 60.0).unwrap();
        let position = street + Vector3::new(0.0, -40.0, 60.0);
        let attitude = GimbalAngles::looking_along(&(street - position));
        let view = camera_view(&position, &attitude, &intrinsics);
        for (look_name, look) in [("off", Look::default()), ("all", Look::all_on())] {
            let mut r = Renderer::with_look(&choice, look).unwrap_or_else(|e| panic!("{e}"));
            set_statics(&mut r, scene, &world);
            let mut frames = Vec::new();
            group.bench_function(format!("640x480_{name}_{look_name}"), |b| {
                b.iter(|| {
                    r.render(&[view], &[], &mut frames).unwrap();
                    black_box(frames[0].ids[0])
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
