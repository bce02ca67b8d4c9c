//! The renderer's tests: geometry against the projection, occlusion, several cameras and sizes,
//! each realism option against its model, ids exact under every option, GL against Vulkan.

use super::*;
use glam::{DMat3, DVec3, Vec3};

use super::lens::{distort, undistort};
use crate::look::Look;

const W: u32 = 640;
const H: u32 = 480;

fn renderer(choice: &AdapterChoice) -> Renderer {
    Renderer::new(choice).unwrap_or_else(|e| panic!("{e}"))
}

fn focal() -> f64 {
    H as f64 / 2.0 / (30f64.to_radians()).tan()
}

/// Looking straight down from `position`, image right = east, image down = south.
fn nadir(position: DVec3) -> CameraView {
    CameraView {
        width_px: W,
        height_px: H,
        position,
        world_from_camera: DMat3::from_cols(DVec3::X, DVec3::NEG_Y, DVec3::NEG_Z),
        focal_px: focal(),
        centre_px: [W as f64 / 2.0, H as f64 / 2.0],
        distortion: [0.0; 4],
    }
}

fn ground() -> BoxInstance {
    BoxInstance {
        centre: Vec3::new(0.0, 0.0, -0.5),
        half_extents: Vec3::new(500.0, 500.0, 0.5),
        yaw_ccw_from_east_rad: 0.0,
        colour: [0.5, 0.55, 0.5],
        id: 1,
        surface: Surface::Grid,
    }
}

fn car(centre: Vec3, yaw: f32) -> BoxInstance {
    BoxInstance {
        centre,
        half_extents: Vec3::new(2.25, 0.9, 0.75),
        yaw_ccw_from_east_rad: yaw,
        colour: [0.9, 0.1, 0.1],
        id: 7,
        surface: Surface::Plain,
    }
}

/// Area and centroid of the convex hull of points (shoelace over the hull).
fn hull(points: &[[f64; 2]]) -> (f64, [f64; 2]) {
    let mut pts = points.to_vec();
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = h.len();
        let iter: Vec<[f64; 2]> = if pass == 0 {
            pts.clone()
        } else {
            pts.iter().rev().copied().collect()
        };
        for p in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
    }
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..h.len() {
        let (p, q) = (h[i], h[(i + 1) % h.len()]);
        let c = p[0] * q[1] - q[0] * p[1];
        a += c;
        cx += (p[0] + q[0]) * c;
        cy += (p[1] + q[1]) * c;
    }
    (a.abs() / 2.0, [cx / (3.0 * a), cy / (3.0 * a)])
}

fn id_stats(frame: &Frame, id: u32) -> (usize, [f64; 2]) {
    let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
    for (i, v) in frame.ids.iter().enumerate() {
        if *v == id {
            n += 1;
            sx += (i % frame.width as usize) as f64 + 0.5;
            sy += (i / frame.width as usize) as f64 + 0.5;
        }
    }
    (n, [sx / n.max(1) as f64, sy / n.max(1) as f64])
}

#[test]
fn box_lands_on_its_projected_pixels() {
    let mut r = renderer(&AdapterChoice::Auto);
    r.set_static(&[ground()]);
    let cam = nadir(DVec3::new(0.0, 0.0, 50.0));
    let b = car(Vec3::new(6.0, -4.0, 0.75), 0.4);
    let mut frames = Vec::new();
    r.render(&[cam], &[b], &mut frames).unwrap();
    let f = &frames[0];
    assert_eq!(
        (f.width, f.height, f.ids.len(), f.colour.len()),
        (W, H, (W * H) as usize, (W * H * 4) as usize)
    );
    // Analytic silhouette: the convex hull of the 8 corners through the pinhole written out
    // for this nadir camera (x_cam = east, y_cam = south, z_cam = down from 50 m).
    let pinhole = |p: DVec3| {
        [
            320.0 + focal() * p.x / (50.0 - p.z),
            240.0 + focal() * (-p.y) / (50.0 - p.z),
        ]
    };
    let (c, s) = (0.4f64.cos(), 0.4f64.sin());
    let mut corners = Vec::new();
    for (dx, dy, dz) in [
        (1.0, 1.0, 1.0),
        (1.0, -1.0, 1.0),
        (-1.0, 1.0, 1.0),
        (-1.0, -1.0, 1.0),
        (1.0, 1.0, -1.0),
        (1.0, -1.0, -1.0),
        (-1.0, 1.0, -1.0),
        (-1.0, -1.0, -1.0),
    ] {
        let (lx, ly, lz) = (2.25 * dx, 0.9 * dy, 0.75 * dz);
        let p = DVec3::new(6.0 + c * lx - s * ly, -4.0 + s * lx + c * ly, 0.75 + lz);
        corners.push(pinhole(p));
    }
    let (area, centroid) = hull(&corners);
    let (n, got) = id_stats(f, 7);
    assert!(
        (n as f64 - area).abs() <= 0.1 * area,
        "area {n} px vs {area:.1} px"
    );
    let off = ((got[0] - centroid[0]).powi(2) + (got[1] - centroid[1]).powi(2)).sqrt();
    assert!(off <= 1.0, "centroid {got:?} vs {centroid:?}");
    // East of the nadir point is right of the centre, south is below it.
    assert!(got[0] > 320.0 && got[1] > 240.0);
    // The rest of the view is ground; the box's pixels are red.
    assert_eq!(
        f.ids.iter().filter(|v| **v == 1).count() + n,
        (W * H) as usize
    );
    let i = (got[1] as usize) * W as usize + got[0] as usize;
    let px = &f.colour[i * 4..i * 4 + 4];
    assert!(px[0] > 100 && px[1] < 60 && px[2] < 60, "{px:?}");
    let distinct: std::collections::HashSet<&[u8]> = f.colour.chunks_exact(4).collect();
    assert!(distinct.len() > 3, "the colour frame is not blank");
}

#[test]
fn a_building_between_camera_and_car_hides_the_car() {
    let mut r = renderer(&AdapterChoice::Auto);
    let building = BoxInstance {
        centre: Vec3::new(20.0, 0.0, 20.0),
        half_extents: Vec3::new(10.0, 20.0, 20.0),
        yaw_ccw_from_east_rad: 0.0,
        colour: [0.8, 0.75, 0.7],
        id: 1000,
        surface: Surface::Plain,
    };
    r.set_static(&[ground(), building]);
    // UAV west of the building at 50 m, looking at a car hidden east of it.
    let position = DVec3::new(0.0, 0.0, 50.0);
    let target = DVec3::new(35.0, 0.0, 0.75);
    let fwd = (target - position).normalize();
    let right = fwd.cross(DVec3::Z).normalize();
    let down = fwd.cross(right);
    let cam = CameraView {
        width_px: W,
        height_px: H,
        position,
        world_from_camera: DMat3::from_cols(right, down, fwd),
        focal_px: focal(),
        centre_px: [320.0, 240.0],
        distortion: [0.0; 4],
    };
    let mut frames = Vec::new();
    r.render(&[cam], &[car(target.as_vec3(), 0.0)], &mut frames)
        .unwrap();
    assert_eq!(
        id_stats(&frames[0], 7).0,
        0,
        "car pixels behind the building"
    );
    assert!(
        id_stats(&frames[0], 1000).0 > 1000,
        "the building fills the view"
    );
    // Without the building the same view sees the car.
    r.set_static(&[ground()]);
    r.render(&[cam], &[car(target.as_vec3(), 0.0)], &mut frames)
        .unwrap();
    assert!(id_stats(&frames[0], 7).0 > 50);
}

#[test]
fn several_cameras_in_one_submission() {
    let mut r = renderer(&AdapterChoice::Auto);
    r.set_static(&[ground()]);
    let b = car(Vec3::new(0.0, 0.0, 0.75), 0.0);
    let cams = [
        nadir(DVec3::new(0.0, 0.0, 50.0)),
        nadir(DVec3::new(0.0, 0.0, 100.0)),
        nadir(DVec3::new(10.0, 0.0, 50.0)),
    ];
    let mut frames = Vec::new();
    r.render(&cams, &[b], &mut frames).unwrap();
    assert_eq!(frames.len(), 3);
    let (n50, c50) = id_stats(&frames[0], 7);
    let (n100, _) = id_stats(&frames[1], 7);
    let (_, c_off) = id_stats(&frames[2], 7);
    // Twice the altitude, about a quarter of the pixels (perspective of a 1.5 m tall box).
    let ratio = n50 as f64 / n100 as f64;
    assert!((3.5..4.6).contains(&ratio), "{ratio}");
    // A camera 10 m east sees the car 10 m west of its nadir: f·10/48.5 px left of the centre.
    let shift = focal() * 10.0 / (50.0 - 1.5);
    assert!(
        (c50[0] - c_off[0] - shift).abs() < 3.0,
        "{c50:?} {c_off:?} {shift}"
    );
}

#[test]
fn cameras_of_different_sizes_share_one_call() {
    let mut r = renderer(&AdapterChoice::Auto);
    r.set_static(&[ground()]);
    let b = car(Vec3::new(0.0, 0.0, 0.75), 0.0);
    let big = nadir(DVec3::new(0.0, 0.0, 50.0));
    // Half the image size and half the focal length: the same view at half resolution.
    let small = CameraView {
        width_px: W / 2,
        height_px: H / 2,
        focal_px: focal() / 2.0,
        centre_px: [W as f64 / 4.0, H as f64 / 4.0],
        ..big
    };
    let mut frames = Vec::new();
    r.render(&[small, big, small], &[b], &mut frames).unwrap();
    assert_eq!(
        frames
            .iter()
            .map(|f| (f.width, f.height))
            .collect::<Vec<_>>(),
        [(W / 2, H / 2), (W, H), (W / 2, H / 2)]
    );
    assert_eq!(frames[0].ids, frames[2].ids, "same camera, same image");
    let (n_big, c_big) = id_stats(&frames[1], 7);
    let (n_small, c_small) = id_stats(&frames[0], 7);
    // A quarter of the pixels (to edge effects), the centroid at half the coordinates.
    let ratio = n_big as f64 / n_small as f64;
    assert!((3.5..4.6).contains(&ratio), "{ratio}");
    assert!((c_big[0] / 2.0 - c_small[0]).abs() < 0.5 && (c_big[1] / 2.0 - c_small[1]).abs() < 0.5);
    // An impossible size is refused with the adapter's limit, before anything is drawn.
    let huge = CameraView {
        width_px: r.max_image_side() + 1,
        ..big
    };
    let e = r.render(&[huge], &[b], &mut frames).unwrap_err();
    assert!(matches!(e, RenderError::Size { .. }), "{e}");
}

/// A block of four buildings round a crossing, a car in the street, seen obliquely.
fn street_scene() -> (Vec<BoxInstance>, BoxInstance, CameraView) {
    let mut boxes = vec![ground()];
    for (k, (x, y, h)) in [
        (-25.0, -25.0, 30.0),
        (25.0, -25.0, 18.0),
        (-25.0, 25.0, 45.0),
        (25.0, 25.0, 24.0),
    ]
    .into_iter()
    .enumerate()
    {
        boxes.push(BoxInstance {
            centre: Vec3::new(x, y, h / 2.0),
            half_extents: Vec3::new(18.0, 18.0, h / 2.0),
            yaw_ccw_from_east_rad: 0.0,
            colour: [0.8, 0.76, 0.7],
            id: 1000 + k as u32,
            surface: Surface::Facade,
        });
    }
    let position = DVec3::new(-10.0, -60.0, 60.0);
    let target = DVec3::new(0.0, 0.0, 0.0);
    let fwd = (target - position).normalize();
    let right = fwd.cross(DVec3::Z).normalize();
    let cam = CameraView {
        width_px: W,
        height_px: H,
        position,
        world_from_camera: DMat3::from_cols(right, fwd.cross(right), fwd),
        focal_px: focal(),
        centre_px: [W as f64 / 2.0, H as f64 / 2.0],
        distortion: [0.0; 4],
    };
    (boxes, car(Vec3::new(2.0, -3.0, 0.75), 0.3), cam)
}

fn render_one(look: Look, boxes: &[BoxInstance], cam: CameraView, moving: &[BoxInstance]) -> Frame {
    render_images(look, Images::default(), (boxes, moving), &[cam]).swap_remove(0)
}

#[test]
fn realism_leaves_the_id_image_exact() {
    let (boxes, car, cam) = street_scene();
    let plain = render_one(Look::default(), &boxes, cam, &[car]);
    let real = render_one(Look::all_on(), &boxes, cam, &[car]);
    assert_eq!(
        plain.ids, real.ids,
        "MSAA, sun, sky, textures and noise change no id"
    );
    let differ = plain
        .colour
        .chunks_exact(4)
        .zip(real.colour.chunks_exact(4))
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differ > (W * H) as usize * 9 / 10,
        "only {differ} colour pixels changed"
    );
}

/// The mean of channel `c` over pixels with `id` whose ground point (nadir camera at
/// `altitude`, pinhole written out) satisfies `keep`.
fn ground_mean(f: &Frame, id: u32, altitude: f64, keep: impl Fn(f64, f64) -> bool) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for (i, px) in f.colour.chunks_exact(4).enumerate() {
        let (u, v) = ((i % W as usize) as f64 + 0.5, (i / W as usize) as f64 + 0.5);
        let (x, y) = (
            (u - 320.0) * altitude / focal(),
            -(v - 240.0) * altitude / focal(),
        );
        if f.ids[i] == id && keep(x, y) {
            sum += px[0] as f64;
            n += 1;
        }
    }
    assert!(n > 100, "only {n} pixels");
    sum / n as f64
}

#[test]
fn the_sun_casts_a_building_s_shadow_away_from_it() {
    // A 20 m tower, the sun due east 45° up: its shadow covers the ground 5…25 m west.
    let tower = BoxInstance {
        centre: Vec3::new(0.0, 0.0, 10.0),
        half_extents: Vec3::new(5.0, 5.0, 10.0),
        yaw_ccw_from_east_rad: 0.0,
        colour: [0.8, 0.76, 0.7],
        id: 1000,
        surface: Surface::Facade,
    };
    let look = Look {
        sun: Some(crate::look::Sun {
            azimuth_cw_from_north_deg: 90.0,
            elevation_deg: 45.0,
            shadow_map_px: 1024,
        }),
        ..Look::default()
    };
    let f = render_one(
        look,
        &[ground(), tower],
        nadir(DVec3::new(0.0, 0.0, 100.0)),
        &[],
    );
    let strip = |x0: f64, x1: f64| move |x: f64, y: f64| (x0..x1).contains(&x) && y.abs() < 3.0;
    let west = ground_mean(&f, 1, 100.0, strip(-22.0, -8.0));
    let east = ground_mean(&f, 1, 100.0, strip(8.0, 22.0));
    let beyond = ground_mean(&f, 1, 100.0, strip(-45.0, -30.0));
    // Shadowed ground gets the ambient 0.38 only, lit ground 0.38 + 0.72·sin 45° = 0.89.
    let ratio = west / east;
    assert!(
        (ratio - 0.38 / 0.89).abs() < 0.06,
        "shadow/lit {west:.1}/{east:.1} = {ratio:.3}"
    );
    assert!(
        (beyond / east - 1.0).abs() < 0.05,
        "past the shadow {beyond:.1} vs {east:.1}"
    );
}

#[test]
fn msaa_blends_the_edges_of_a_box() {
    let plain_ground = BoxInstance {
        surface: Surface::Plain,
        ..ground()
    };
    let cam = nadir(DVec3::new(0.0, 0.0, 30.0));
    let b = [car(Vec3::new(1.0, 2.0, 0.75), 0.5)];
    let distinct = |f: &Frame| {
        f.colour
            .chunks_exact(4)
            .collect::<std::collections::HashSet<_>>()
            .len()
    };
    let one = render_one(Look::default(), &[plain_ground], cam, &b);
    let four = render_one(
        Look {
            msaa_samples: 4,
            ..Look::default()
        },
        &[plain_ground],
        cam,
        &b,
    );
    // Without MSAA: ground, car top and at most two sides. With it: blends along every edge.
    assert!(
        distinct(&one) <= 4,
        "{} colours without MSAA",
        distinct(&one)
    );
    assert!(distinct(&four) > 8, "{} colours with MSAA", distinct(&four));
    assert_eq!(one.ids, four.ids);
}

#[test]
fn sensor_noise_has_the_modelled_mean_and_variance() {
    let plain_ground = BoxInstance {
        surface: Surface::Plain,
        ..ground()
    };
    let cam = nadir(DVec3::new(0.0, 0.0, 30.0));
    let clean = render_one(Look::default(), &[plain_ground], cam, &[]);
    let sensor = crate::look::Sensor {
        exposure: 1.0,
        read_noise_dn: 4.0,
        full_well_e: 2000.0,
        seed: 42,
    };
    let look = Look {
        sensor: Some(sensor),
        ..Look::default()
    };
    let mut r = Renderer::with_look(&AdapterChoice::Auto, look).unwrap_or_else(|e| panic!("{e}"));
    r.set_static(&[plain_ground]);
    let (mut first, mut second) = (Vec::new(), Vec::new());
    r.render(&[cam], &[], &mut first).unwrap();
    r.render(&[cam], &[], &mut second).unwrap();
    for c in 0..3 {
        let s = clean.colour[c] as f64;
        let values: Vec<f64> = first[0]
            .colour
            .chunks_exact(4)
            .map(|p| p[c] as f64)
            .collect();
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
        // σ² = read² + shot² (s/255 of full scale times 2000 e⁻, in DN) + 1/12 for rounding.
        let want = 4.0f64.powi(2) + s / 255.0 / 2000.0 * 255.0f64.powi(2) + 1.0 / 12.0;
        assert!((mean - s).abs() < 0.3, "channel {c}: mean {mean:.2} vs {s}");
        assert!(
            (var / want - 1.0).abs() < 0.05,
            "channel {c}: variance {var:.2} vs {want:.2}"
        );
    }
    assert_ne!(
        first[0].colour, second[0].colour,
        "each frame draws new noise"
    );
    // The same seed and the same sequence of calls give the same images.
    let mut again = Renderer::with_look(&AdapterChoice::Auto, look).unwrap();
    again.set_static(&[plain_ground]);
    let mut repeat = Vec::new();
    again.render(&[cam], &[], &mut repeat).unwrap();
    assert_eq!(first[0].colour, repeat[0].colour);
    // Exposure 2 doubles the signal.
    let bright = render_one(
        Look {
            sensor: Some(crate::look::Sensor {
                exposure: 2.0,
                read_noise_dn: 0.0,
                full_well_e: 0.0,
                seed: 0,
            }),
            ..Look::default()
        },
        &[plain_ground],
        cam,
        &[],
    );
    let s = clean.colour[1] as f64;
    assert!(((bright.colour[1] as f64) - (2.0 * s).min(255.0)).abs() <= 1.0);
}

/// OpenCV's Brown–Conrady model, written out: the distorted normalised point of x.
fn brown_conrady(k: [f64; 4], x: [f64; 2]) -> [f64; 2] {
    let r2 = x[0] * x[0] + x[1] * x[1];
    let radial = 1.0 + k[0] * r2 + k[1] * r2 * r2;
    [
        x[0] * radial + 2.0 * k[2] * x[0] * x[1] + k[3] * (r2 + 2.0 * x[0] * x[0]),
        x[1] * radial + k[2] * (r2 + 2.0 * x[1] * x[1]) + 2.0 * k[3] * x[0] * x[1],
    ]
}

const LENS: [f64; 4] = [-0.28, 0.09, 0.0012, -0.0008];

/// Renderers on two threads sharing one device (one queue, each thread's poll able to run
/// the other's readback callbacks) each get exactly the frames a renderer alone gets.
#[test]
fn renderers_sharing_a_device_across_threads_get_their_own_frames() {
    let cam = nadir(DVec3::new(0.0, 0.0, 50.0));
    let cars = [
        car(Vec3::new(-10.0, 5.0, 0.75), 0.2),
        car(Vec3::new(12.0, -4.0, 0.75), 1.1),
    ];
    let alone: Vec<Frame> = cars
        .iter()
        .map(|c| render_one(Look::default(), &[ground()], cam, std::slice::from_ref(c)))
        .collect();
    let gpu = Arc::new(Gpu::new(&AdapterChoice::Auto).unwrap_or_else(|e| panic!("{e}")));
    std::thread::scope(|scope| {
        for (c, want) in cars.iter().zip(&alone) {
            let gpu = Arc::clone(&gpu);
            scope.spawn(move || {
                let mut r = Renderer::on(gpu, Look::default()).unwrap();
                r.set_static(&[ground()]);
                let mut frames = Vec::new();
                for _ in 0..12 {
                    r.render(&[cam], std::slice::from_ref(c), &mut frames)
                        .unwrap();
                    assert!(frames[0].ids == want.ids && frames[0].colour == want.colour);
                }
            });
        }
    });
}

#[test]
fn a_strong_pincushion_lens_has_a_margin_where_newton_inverts_it() {
    // k1 = 1 is monotonic everywhere, but x ← x + (x_d − distort(x)) diverges at the
    // corners (the Jacobian exceeds 2 there); the post pass's Newton inverts it.
    let lens = CameraView {
        distortion: [1.0, 0.0, 0.0, 0.0],
        ..nadir(DVec3::new(0.0, 0.0, 50.0))
    };
    assert_eq!(lens_margin(&lens).unwrap(), [2, 2]);
    let corner = undistort(&lens.distortion, [0.5, 0.4]);
    let back = distort(&lens.distortion, corner);
    assert!((back[0] - 0.5).hypot(back[1] - 0.4) < 1e-12, "{back:?}");
}

#[test]
fn lens_distortion_moves_pixels_where_the_model_says_and_keeps_ids_exact() {
    let cam = nadir(DVec3::new(0.0, 0.0, 50.0));
    let lens = CameraView {
        distortion: LENS,
        ..cam
    };
    // A car near the top-left corner, where barrel distortion pulls it tens of px inwards.
    let b = [car(Vec3::new(-30.0, 20.0, 0.75), 0.2)];
    let pinhole = render_one(Look::default(), &[ground()], cam, &b);
    let distorted = render_one(Look::default(), &[ground()], lens, &b);
    let (n0, c0) = id_stats(&pinhole, 7);
    let (n1, c1) = id_stats(&distorted, 7);
    let f = focal();
    let want = brown_conrady(LENS, [(c0[0] - 320.0) / f, (c0[1] - 240.0) / f]);
    let want = [320.0 + f * want[0], 240.0 + f * want[1]];
    let moved = (c0[0] - want[0]).hypot(c0[1] - want[1]);
    let off = (c1[0] - want[0]).hypot(c1[1] - want[1]);
    assert!(moved > 15.0, "the lens moved the car only {moved:.1} px");
    assert!(
        off < 0.5,
        "centroid {c1:?} vs the model's {want:?}: {off:.2} px"
    );
    assert!(
        n1 < n0,
        "barrel distortion shrinks the car off-centre ({n1} vs {n0} px)"
    );
    // Every distorted pixel's id is the pinhole image's id where the model says its ray
    // went (fixed-point inversion written out here), barring rays within 0.02 px of a
    // pixel edge.
    let (mut checked, mut wrong) = (0usize, 0usize);
    for v in (0..H).step_by(3) {
        for u in (0..W).step_by(3) {
            let xd = [(u as f64 + 0.5 - 320.0) / f, (v as f64 + 0.5 - 240.0) / f];
            let mut x = xd;
            for _ in 0..200 {
                let d = brown_conrady(LENS, x);
                x = [x[0] + xd[0] - d[0], x[1] + xd[1] - d[1]];
            }
            let (pu, pv) = (320.0 + f * x[0], 240.0 + f * x[1]);
            let near_edge = |p: f64| (p - p.round()).abs() < 0.02;
            if !(0.0..W as f64).contains(&pu)
                || !(0.0..H as f64).contains(&pv)
                || near_edge(pu)
                || near_edge(pv)
            {
                continue;
            }
            checked += 1;
            let want = pinhole.ids[pv as usize * W as usize + pu as usize];
            if distorted.ids[(v * W + u) as usize] != want {
                wrong += 1;
            }
        }
    }
    assert!(checked > 20_000, "{checked}");
    assert!(wrong * 1000 <= checked, "{wrong} of {checked} ids differ");
}

#[test]
fn impossible_options_are_refused_by_name() {
    let r = renderer(&AdapterChoice::Auto);
    let folding = CameraView {
        distortion: [-1.5, 0.0, 0.0, 0.0],
        ..nadir(DVec3::new(0.0, 0.0, 50.0))
    };
    let e = r.check_camera(&folding).unwrap_err();
    assert!(matches!(e, RenderError::Distortion { .. }), "{e}");
    assert!(e.to_string().contains("folds over"), "{e}");
    let e = Look {
        msaa_samples: 3,
        ..Look::default()
    }
    .validate()
    .unwrap_err();
    assert!(e.to_string().contains("msaa_samples"), "{e}");
}

/// Whether Mesa's CPU driver for `backend` is installed (Debian's file layout): the lavapipe
/// ICD of `mesa-vulkan-drivers`, the Mesa EGL vendor of `libegl-mesa0`.
fn mesa_driver_installed(backend: wgpu::Backend) -> bool {
    let (dir, prefix) = match backend {
        wgpu::Backend::Vulkan => ("/usr/share/vulkan/icd.d", "lvp_icd"),
        _ => ("/usr/share/glvnd/egl_vendor.d", "50_mesa"),
    };
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries
            .flatten()
            .any(|e| e.file_name().to_string_lossy().starts_with(prefix))
    })
}

#[test]
fn gl_and_vulkan_agree_where_both_exist() {
    let installed = [wgpu::Backend::Gl, wgpu::Backend::Vulkan].map(mesa_driver_installed);
    if installed != [true, true] {
        eprintln!("skipped: Mesa drivers installed (gl, vulkan) = {installed:?}");
        return;
    }
    // Both drivers are installed: each backend must be found, or this machine is broken.
    let mut gl = renderer(&AdapterChoice::Backend(wgpu::Backend::Gl));
    let mut vk = renderer(&AdapterChoice::Backend(wgpu::Backend::Vulkan));
    let cam = nadir(DVec3::new(3.0, 1.0, 40.0));
    let b = [
        car(Vec3::new(6.0, -4.0, 0.75), 0.7),
        car(Vec3::new(-8.0, 5.0, 0.75), -0.2),
    ];
    let (mut fg, mut fv) = (Vec::new(), Vec::new());
    for r in [&mut gl, &mut vk] {
        r.set_static(&[ground()]);
    }
    gl.render(&[cam], &b, &mut fg).unwrap();
    vk.render(&[cam], &b, &mut fv).unwrap();
    let differ = fg[0]
        .ids
        .iter()
        .zip(&fv[0].ids)
        .filter(|(a, b)| a != b)
        .count();
    let edge = id_stats(&fg[0], 7).0 / 10;
    assert!(
        differ <= edge.max(10),
        "{differ} id pixels differ between GL and Vulkan"
    );
    // Every realism option and a lens: both backends build the pipelines and agree on the
    // id image (the lens maps are computed in f32 on each, so edge pixels may differ).
    let (boxes, car, street) = street_scene();
    let lens = CameraView {
        distortion: LENS,
        ..street
    };
    let mut ids = Vec::new();
    for backend in [wgpu::Backend::Gl, wgpu::Backend::Vulkan] {
        let mut r = Renderer::with_look(&AdapterChoice::Backend(backend), Look::all_on())
            .unwrap_or_else(|e| panic!("{e}"));
        r.set_static(&boxes);
        let mut f = Vec::new();
        r.render(&[lens], &[car], &mut f).unwrap();
        ids.push(f.swap_remove(0).ids);
    }
    let differ = ids[0].iter().zip(&ids[1]).filter(|(a, b)| a != b).count();
    assert!(
        differ <= ids[0].len() / 200,
        "{differ} id pixels differ between GL and Vulkan with realism on"
    );
    cached_shadow_frames_match_fresh_ones(&AdapterChoice::Backend(wgpu::Backend::Gl));
}

/// Tiled cameras see what they see alone: each tile's id image matches the camera rendered
/// by itself but for edge pixels, each camera sees only its own scene's car, and a look the
/// tiles cannot take (the sun) is rendered camera by camera, exactly.
#[test]
fn tiled_cameras_see_what_they_see_alone() {
    let (boxes, car_box, cam) = street_scene();
    let mut r = renderer(&AdapterChoice::Auto);
    r.set_static(&boxes);
    let cams: Vec<CameraView> = (0..5)
        .map(|i| CameraView {
            position: cam.position + DVec3::new(3.0 * i as f64, 0.0, 0.0),
            ..cam
        })
        .collect();
    let cars: Vec<[BoxInstance; 1]> = (0..5)
        .map(|i| {
            let mut c = car_box;
            c.centre.x += 2.0 * i as f32;
            [c]
        })
        .collect();
    let scenes: Vec<(&[CameraView], &[BoxInstance])> = (0..5)
        .map(|i| (std::slice::from_ref(&cams[i]), cars[i].as_slice()))
        .collect();
    let (mut tiled, mut alone) = (Vec::new(), Vec::new());
    r.render_tiled(&scenes, &mut tiled).unwrap();
    r.render_scenes(&scenes, &mut alone).unwrap();
    assert_eq!(tiled.len(), 5);
    for (t, a) in tiled.iter().zip(&alone) {
        assert_eq!((t.width, t.height), (a.width, a.height));
        let differ = t.ids.iter().zip(&a.ids).filter(|(x, y)| x != y).count();
        assert!(differ <= t.ids.len() / 100, "{differ} id pixels differ");
        let car = |f: &Frame| f.ids.iter().filter(|&&i| i == car_box.id).count();
        assert!(
            car(t).abs_diff(car(a)) <= car(a) / 10 + 2,
            "{} vs {}",
            car(t),
            car(a)
        );
    }
    let sunny = Look {
        sun: Some(crate::look::Sun::default()),
        ..Look::default()
    };
    let mut r = Renderer::with_look(&AdapterChoice::Auto, sunny).unwrap_or_else(|e| panic!("{e}"));
    r.set_static(&boxes);
    r.render_tiled(&scenes, &mut tiled).unwrap();
    r.render_scenes(&scenes, &mut alone).unwrap();
    assert_eq!(tiled, alone);
}

/// `cam` rendered over `boxes` (and `moving`) with `look`, giving `images`.
fn render_images(
    look: Look,
    images: Images,
    (boxes, moving): (&[BoxInstance], &[BoxInstance]),
    cams: &[CameraView],
) -> Vec<Frame> {
    let mut r = Renderer::with_look(&AdapterChoice::Auto, look).unwrap_or_else(|e| panic!("{e}"));
    r.set_static(boxes);
    r.set_images(images);
    let mut frames = Vec::new();
    r.render(cams, moving, &mut frames)
        .unwrap_or_else(|e| panic!("{e}"));
    frames
}

#[test]
fn ids_alone_are_the_colour_frame_s_ids_under_every_look_and_lens() {
    let (boxes, car, cam) = street_scene();
    let lens = CameraView {
        distortion: LENS,
        ..cam
    };
    let sensor_only = Look {
        sensor: Some(crate::look::Sensor::default()),
        ..Look::default()
    };
    for look in [Look::default(), Look::all_on(), sensor_only] {
        let scene = (boxes.as_slice(), std::slice::from_ref(&car));
        let both = render_images(look, Images::default(), scene, &[cam, lens]);
        let ids = render_images(look, Images::IDS, scene, &[cam, lens]);
        for (b, i) in both.iter().zip(&ids) {
            assert!(i.colour.is_empty() && i.depth_m.is_empty());
            assert_eq!(b.colour.len(), (W * H * 4) as usize);
            assert!(b.ids == i.ids, "ids differ under {look:?}");
            assert!(i.ids.contains(&car.id) && i.ids.contains(&1000));
        }
    }
}

/// Depth along the optical axis of the ray through pinhole pixel (u, v) (centre at +0.5) to
/// the ground plane z = 0, written out: the ray's camera z component is 1.
fn ground_depth(cam: &CameraView, scene_centre: [f64; 2], (u, v): (f64, f64)) -> f64 {
    let ray = DVec3::new(
        (u + 0.5 - scene_centre[0]) / cam.focal_px,
        (v + 0.5 - scene_centre[1]) / cam.focal_px,
        1.0,
    );
    -cam.position.z / (cam.world_from_camera * ray).z
}

#[test]
fn depth_is_the_distance_along_the_optical_axis_and_infinite_on_the_sky() {
    let (boxes, car, cam) = street_scene();
    // Tilted up to the horizon: the top rows see the sky.
    let level = CameraView {
        world_from_camera: DMat3::from_cols(
            DVec3::X,
            DVec3::new(0.0, -0.2, -1.0).normalize(),
            DVec3::new(0.0, 1.0, -0.2).normalize(),
        ),
        ..cam
    };
    let images = Images {
        colour: true,
        depth: true,
    };
    for look in [Look::default(), Look::all_on()] {
        let scene = (boxes.as_slice(), std::slice::from_ref(&car));
        let frames = render_images(look, images, scene, &[cam, level]);
        let plain = render_images(look, Images::default(), scene, &[cam, level]);
        for (f, (p, c)) in frames.iter().zip(plain.iter().zip([cam, level])) {
            assert!(
                f.ids == p.ids && f.colour == p.colour,
                "depth changes nothing else"
            );
            assert_eq!(f.depth_m.len(), (W * H) as usize);
            let (mut ground, mut worst) = (0, 0.0f64);
            for (i, (&id, &d)) in f.ids.iter().zip(&f.depth_m).enumerate() {
                let (u, v) = ((i % W as usize) as f64, (i / W as usize) as f64);
                match id {
                    0 => assert_eq!(d, f32::INFINITY, "sky at ({u}, {v})"),
                    1 => {
                        let want = ground_depth(&c, c.centre_px, (u, v));
                        worst = worst.max((f64::from(d) - want).abs() / want);
                        ground += 1;
                    }
                    _ => assert!(d.is_finite() && d > 0.0),
                }
            }
            assert!(ground > 10_000, "{ground} ground pixels");
            assert!(
                worst < 1e-4,
                "relative depth error {worst:.2e} on the ground"
            );
        }
        assert!(frames[1].ids.contains(&0), "the level camera sees the sky");
    }
}

#[test]
fn depth_through_a_lens_is_the_pinhole_depth_where_the_ray_lands() {
    let (boxes, car, cam) = street_scene();
    let lens = CameraView {
        distortion: LENS,
        ..cam
    };
    let [mx, my] = lens_margin(&lens).unwrap();
    let scene_centre = [
        cam.centre_px[0] + f64::from(mx),
        cam.centre_px[1] + f64::from(my),
    ];
    let depth = Images {
        colour: false,
        depth: true,
    };
    let scene = (boxes.as_slice(), std::slice::from_ref(&car));
    let f = &render_images(Look::default(), depth, scene, &[lens])[0];
    let ids = &render_images(Look::default(), Images::IDS, scene, &[lens])[0];
    assert!(f.ids == ids.ids && f.colour.is_empty());
    let (mut ground, mut off) = (0, 0);
    for (i, (&id, &d)) in f.ids.iter().zip(&f.depth_m).enumerate() {
        if id != 1 {
            continue;
        }
        let (u, v) = ((i % W as usize) as f64 + 0.5, (i / W as usize) as f64 + 0.5);
        let xd = [
            (u - cam.centre_px[0]) / cam.focal_px,
            (v - cam.centre_px[1]) / cam.focal_px,
        ];
        let x = undistort(&LENS, xd);
        let src = (
            (scene_centre[0] + cam.focal_px * x[0]).floor(),
            (scene_centre[1] + cam.focal_px * x[1]).floor(),
        );
        let want = ground_depth(&cam, scene_centre, src);
        ground += 1;
        if (f64::from(d) - want).abs() > 1e-4 * want {
            off += 1;
        }
    }
    // The lens map is traced in f32 on the device: a pixel whose ray lands on a pixel edge
    // may take its neighbour.
    assert!(
        ground > 10_000 && off * 200 < ground,
        "{off} of {ground} ground pixels off"
    );
}

#[test]
fn tiled_cameras_give_ids_and_depth_alone_as_they_give_them_with_colour() {
    let (boxes, car_box, cam) = street_scene();
    let cams: Vec<CameraView> = (0..3)
        .map(|i| CameraView {
            width_px: 160,
            height_px: 120,
            focal_px: cam.focal_px / 4.0,
            centre_px: [80.0, 60.0],
            position: cam.position + DVec3::new(3.0 * i as f64, 0.0, 0.0),
            ..cam
        })
        .collect();
    let scenes: Vec<(&[CameraView], &[BoxInstance])> = cams
        .iter()
        .map(|c| (std::slice::from_ref(c), std::slice::from_ref(&car_box)))
        .collect();
    let mut r = renderer(&AdapterChoice::Auto);
    r.set_static(&boxes);
    let (mut with_colour, mut alone) = (Vec::new(), Vec::new());
    r.set_images(Images {
        colour: true,
        depth: true,
    });
    r.render_tiled(&scenes, &mut with_colour).unwrap();
    r.set_images(Images {
        colour: false,
        depth: true,
    });
    r.render_tiled(&scenes, &mut alone).unwrap();
    for (c, a) in with_colour.iter().zip(&alone) {
        assert!(a.colour.is_empty() && c.colour.len() == 160 * 120 * 4);
        assert!(c.ids == a.ids && c.depth_m == a.depth_m);
        assert_eq!(a.depth_m.len(), 160 * 120);
    }
}

/// The shadow map's cache of static casters changes no pixel: a car driving through the
/// street scene (off the map's fitted bounds and back, and with an id-only call between) gives
/// each frame the bytes a fresh renderer gives it. (GL is checked in
/// `gl_and_vulkan_agree_where_both_exist`: EGL refuses adapters to two test threads at once.)
#[test]
fn a_cached_shadow_map_gives_the_frames_of_a_fresh_one() {
    cached_shadow_frames_match_fresh_ones(&AdapterChoice::Auto);
}

fn cached_shadow_frames_match_fresh_ones(choice: &AdapterChoice) {
    let (boxes, _, cam) = street_scene();
    let look = Look {
        sun: Some(crate::look::Sun {
            shadow_map_px: 2048,
            ..crate::look::Sun::default()
        }),
        textures: true,
        ..Look::default()
    };
    // Frames 0–3 drive along the street, 4 is far away (the map refits), 5–9 come back, so
    // the cache is dropped, rebuilt and used again.
    let path = [
        (2.0, -3.0),
        (4.0, -2.0),
        (6.0, 0.0),
        (8.0, 3.0),
        (400.0, 0.0),
        (8.0, 3.0),
        (6.0, 0.0),
        (4.0, -2.0),
        (2.0, -3.0),
        (0.0, -6.0),
    ];
    let fresh = || {
        let mut r = Renderer::with_look(choice, look).unwrap_or_else(|e| panic!("{e}"));
        r.set_static(&boxes);
        r
    };
    let mut cached = fresh();
    let mut frames = Vec::new();
    for (k, &(x, y)) in path.iter().enumerate() {
        let moving = [car(Vec3::new(x, y, 0.75), 0.1 * k as f32)];
        if k == 7 {
            cached.set_images(Images::IDS);
            cached.render(&[cam], &moving, &mut frames).unwrap();
            cached.set_images(Images::default());
        }
        cached.render(&[cam], &moving, &mut frames).unwrap();
        let mut expected = Vec::new();
        fresh().render(&[cam], &moving, &mut expected).unwrap();
        assert!(
            frames[0].colour == expected[0].colour,
            "{choice:?}, frame {k}: the cached shadow map changed the colour"
        );
        assert_eq!(frames[0].ids, expected[0].ids, "{choice:?}, frame {k}");
    }
}
