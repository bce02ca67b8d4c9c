//! `sim_step`: one control period (Ts = 2 s, 120 physics steps of 1/60 s) of the city scene with
//! one car on a route, plus both visibility models for three UAV cameras; line-of-sight rays
//! per second over the box city and over a city of 5 000 prism footprints (random rays, and
//! rays cast as `line_of_sight` casts them, five to each car); loading a
//! 10 000-footprint GeoJSON file into a world.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Vector2, Vector3};
use skytrack_sim::motion::{MotionClass, TargetMotion};
use skytrack_sim::scene::Scene;
use skytrack_sim::synthetic::{lattice_city_geojson, lcg};
use skytrack_sim::visibility::{Camera, FovModel, Gimbal, ideal_fov, line_of_sight};
use skytrack_sim::world::{VehicleRef, World};
use skytrack_vision::camera::Intrinsics;

/// The city scene with one car on the inner loop.
fn city_world() -> World {
    let scene: Scene = toml::from_str(include_str!("../../assets/scenes/city.toml")).unwrap();
    let route = scene.route("inner-loop").unwrap();
    let motion = TargetMotion {
        class: MotionClass::Route {
            waypoints: route
                .waypoints_m
                .iter()
                .map(|w| Vector2::new(w[0], w[1]))
                .collect(),
            speed_mps: 6.0,
            closed: true,
        },
        start: Vector2::new(-27.5, -27.5),
        max_speed_mps: 8.0,
    };
    World::new(&scene, &[motion], 1.0 / 60.0).unwrap()
}

fn bench(c: &mut Criterion) {
    let mut world = city_world();
    let fov = FovModel {
        half_angle_rad: 30f64.to_radians(),
        min_altitude_m: 10.0,
        max_altitude_m: 200.0,
    };
    let uavs = [
        Vector3::new(0.0, -40.0, 50.0),
        Vector3::new(40.0, 0.0, 60.0),
        Vector3::new(-30.0, 30.0, 80.0),
    ];
    let intrinsics = Intrinsics::from_vertical_fov(640, 480, 60f64.to_radians());
    let mut gimbals = [Gimbal::nadir(1.0); 3];
    c.bench_function("sim_step", |b| {
        b.iter(|| {
            let t = world.time_s() + 2.0;
            world.advance_to(t);
            let car = world.target_centre(0).unwrap();
            let mut seen = 0;
            for (uav, g) in uavs.iter().zip(gimbals.iter_mut()) {
                g.point_at(uav, &car, 2.0);
                let cam = Camera {
                    position: *uav,
                    attitude: g.angles,
                    intrinsics,
                };
                seen += usize::from(ideal_fov(&fov, uav, &car).0);
                seen += usize::from(
                    line_of_sight(&world, &cam, VehicleRef::Target(0), 0.2)
                        .unwrap()
                        .visible,
                );
            }
            black_box(seen)
        })
    });
}

/// Benchmarks `segment_blocked` on `segments` of `world` as `line_of_sight_rays/{name}`, after
/// saying how many are blocked.
fn ray_group(
    c: &mut Criterion,
    name: &str,
    world: &World,
    segments: &[(Vector3<f64>, Vector3<f64>)],
) {
    use criterion::Throughput;
    let count = || {
        segments
            .iter()
            .filter(|(a, b)| world.segment_blocked(a, b))
            .count()
    };
    eprintln!(
        "line_of_sight_rays/{name}: {} of {} segments blocked",
        count(),
        segments.len()
    );
    let mut group = c.benchmark_group("line_of_sight_rays");
    group.throughput(Throughput::Elements(segments.len() as u64));
    group.bench_function(name, |b| b.iter(|| black_box(count())));
    group.finish();
}

/// Line-of-sight rays per second on the city scene: segments from UAV positions at 30–120 m to
/// points on the streets and blocks; most (88 %) are blocked by a building.
fn rays(c: &mut Criterion) {
    let mut world = city_world();
    world.advance_to(0.1);
    // A fixed pseudo-random set of segments, the same every run.
    let mut next = lcg(0x9E37_79B9_7F4A_7C15);
    let segments: Vec<(Vector3<f64>, Vector3<f64>)> = (0..4096)
        .map(|_| {
            let from = Vector3::new(
                next() * 200.0 - 100.0,
                next() * 200.0 - 100.0,
                30.0 + next() * 90.0,
            );
            let to = Vector3::new(next() * 160.0 - 80.0, next() * 160.0 - 80.0, 0.75);
            (from, to)
        })
        .collect();
    ray_group(c, "city_4096", &world, &segments);
}

fn lattice_scene(side: usize) -> Scene {
    let mut scene: Scene = toml::from_str(
        "name = \"lattice\"\nground_size_m = [4000.0, 4000.0]\n[geojson]\nfile = \"x\"\ncoordinates = \"metres\"\n",
    )
    .unwrap();
    scene.add_geojson(&lattice_city_geojson(side)).unwrap();
    scene
}

/// A UAV anywhere over the 5 041-prism city at 30–120 m, and a ground point within 100 m of it
/// horizontally.
fn camera_and_point(next: &mut impl FnMut() -> f64) -> (Vector3<f64>, Vector3<f64>) {
    let from = Vector3::new(
        next() * 1700.0 - 850.0,
        next() * 1700.0 - 850.0,
        30.0 + next() * 90.0,
    );
    let to = Vector3::new(
        from[0] + next() * 200.0 - 100.0,
        from[1] + next() * 200.0 - 100.0,
        0.75,
    );
    (from, to)
}

/// Line-of-sight rays per second through 5 041 prisms: from UAVs at 30–120 m anywhere over the
/// city to ground points within 100 m of them horizontally, as a camera looks at a car; and the
/// same five at a time to the points of a car, as a study casts them.
fn prism_rays(c: &mut Criterion) {
    let world = World::new(&lattice_scene(71), &[], 1.0 / 60.0).unwrap();
    let mut next = lcg(0x9E37_79B9_7F4A_7C15);
    let segments: Vec<(Vector3<f64>, Vector3<f64>)> =
        (0..4096).map(|_| camera_and_point(&mut next)).collect();
    ray_group(c, "prisms_5041", &world, &segments);
    // As `line_of_sight` casts them: from each of 820 cameras, one ray to each of a car's five
    // sample points (its centre and its four top corners, the car turned at random).
    let segments: Vec<(Vector3<f64>, Vector3<f64>)> = (0..820)
        .flat_map(|_| {
            let (from, centre) = camera_and_point(&mut next);
            let (sin, cos) = (next() * std::f64::consts::TAU).sin_cos();
            let corner =
                |x: f64, y: f64| centre + Vector3::new(cos * x - sin * y, sin * x + cos * y, 0.75);
            let points = [
                centre,
                corner(2.25, 0.9),
                corner(2.25, -0.9),
                corner(-2.25, 0.9),
                corner(-2.25, -0.9),
            ];
            points.map(|p| (from, p))
        })
        .collect();
    ray_group(c, "prisms_5041_car_points", &world, &segments);
}

/// Reading a 10 000-footprint GeoJSON file (parse, validate, project) and building its world
/// (Rapier meshes and the line-of-sight hierarchy).
fn geojson_load(c: &mut Criterion) {
    let text = lattice_city_geojson(100);
    let base = lattice_scene(1);
    let mut group = c.benchmark_group("geojson_load");
    group.sample_size(10);
    group.bench_function("footprints_10000", |b| {
        b.iter(|| {
            let mut scene = base.clone();
            scene.add_geojson(&text).unwrap();
            black_box(World::new(&scene, &[], 1.0 / 60.0).unwrap().prisms().len())
        })
    });
    group.finish();
}

criterion_group!(benches, bench, rays, prism_rays, geojson_load);
criterion_main!(benches);
