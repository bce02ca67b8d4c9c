//! The world as the renderer sees it: the ground and box buildings as static boxes, prism
//! buildings as static meshes, the vehicles
//! where they are now, and a UAV camera's view from its position, gimbal and intrinsics. This is
//! where the simulator's types meet the renderer's (the two crates do not know each other).

use glam::{DMat3, DVec3, Vec3};
use nalgebra::Vector3;
use skytrack_render::{BoxInstance, CameraView, MeshInstance, Renderer, Surface};
use skytrack_sim::scene::Scene;
use skytrack_sim::world::{VEHICLE_SIZE_M, World};

use crate::scenario::Scenario;
use crate::scenario::TARGET_COLOUR;
use skytrack_vision::camera::{GimbalAngles, Intrinsics};

/// Id of the ground in id images; 0 is "nothing" (sky).
pub const GROUND_ID: u32 = 1;
/// Id of target i is `TARGET_ID_BASE + i`.
pub const TARGET_ID_BASE: u32 = 2;
/// Id of distractor d is `DISTRACTOR_ID_BASE + d` (targets end below it, buildings start above).
pub const DISTRACTOR_ID_BASE: u32 = 500;
/// Distractor ids span `DISTRACTOR_ID_BASE … DISTRACTOR_ID_BASE + DISTRACTOR_ID_SPAN − 1`.
pub const DISTRACTOR_ID_SPAN: u32 = crate::scenario::MAX_DISTRACTORS as u32;
/// Id of building b is `BUILDING_ID_BASE + b`: the boxes first, then the prisms in file order,
/// then the meshes.
pub const BUILDING_ID_BASE: u32 = 1000;
const _: () = assert!(DISTRACTOR_ID_BASE + DISTRACTOR_ID_SPAN <= BUILDING_ID_BASE);

/// The ground and the buildings of a scene, for `Renderer::set_static`.
pub fn static_boxes(scene: &Scene, world: &World) -> Vec<BoxInstance> {
    let [gx, gy] = scene.ground_size_m;
    let mut out = vec![BoxInstance {
        centre: Vec3::new(0.0, 0.0, -0.5),
        half_extents: Vec3::new(gx as f32 / 2.0, gy as f32 / 2.0, 0.5),
        yaw_ccw_from_east_rad: 0.0,
        colour: [0.50, 0.55, 0.50],
        id: GROUND_ID,
        surface: Surface::Grid,
    }];
    for (i, b) in world.buildings().iter().enumerate() {
        out.push(BoxInstance {
            centre: Vec3::new(
                b.centre_m[0] as f32,
                b.centre_m[1] as f32,
                b.height_m as f32 / 2.0,
            ),
            half_extents: Vec3::new(
                b.size_m[0] as f32 / 2.0,
                b.size_m[1] as f32 / 2.0,
                b.height_m as f32 / 2.0,
            ),
            yaw_ccw_from_east_rad: b.yaw_ccw_from_east_deg.to_radians() as f32,
            colour: [0.80, 0.76, 0.70],
            id: BUILDING_ID_BASE + i as u32,
            surface: Surface::Facade,
        });
    }
    out
}

/// The prism buildings (from the scene's GeoJSON) and the scene's meshes as static meshes,
/// their ids after the boxes': the prisms in file order, then the meshes. A mesh is drawn from
/// both sides, since files do not agree on which winding faces out.
pub fn static_meshes(world: &World) -> Vec<MeshInstance> {
    let first = BUILDING_ID_BASE + world.buildings().len() as u32;
    let f32s = |t: &[[f64; 3]; 3]| t.map(|v| Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32));
    let prisms = world.prisms().iter().map(|p| MeshInstance {
        triangles: p.triangles(false).iter().map(f32s).collect(),
        colour: [0.80, 0.76, 0.70],
        id: 0,
        surface: Surface::Facade,
    });
    let meshes = world.meshes().iter().map(|m| MeshInstance {
        triangles: m
            .triangles()
            .iter()
            .flat_map(|t| [f32s(t), f32s(&[t[0], t[2], t[1]])])
            .collect(),
        colour: [0.70, 0.70, 0.74],
        id: 0,
        surface: Surface::Plain,
    });
    prisms
        .chain(meshes)
        .enumerate()
        .map(|(j, m)| MeshInstance {
            id: first + j as u32,
            ..m
        })
        .collect()
}

/// Sets what `renderer` draws in every frame: the ground and the buildings, boxes and meshes.
pub fn set_statics(renderer: &mut Renderer, scene: &Scene, world: &World) {
    renderer.set_static(&static_boxes(scene, world));
    renderer.set_static_meshes(&static_meshes(world));
}

/// The target vehicles and the distractors where they are now.
pub fn vehicle_boxes(world: &World, s: &Scenario) -> Vec<BoxInstance> {
    let [l, w, h] = VEHICLE_SIZE_M;
    let half = Vec3::new(l as f32 / 2.0, w as f32 / 2.0, h as f32 / 2.0);
    let f32s = |c: [f64; 3]| c.map(|x| x as f32);
    let targets = (0..world.target_count()).filter_map(|i| {
        let c = world.target_centre(i)?;
        Some(BoxInstance {
            centre: Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32),
            half_extents: half,
            yaw_ccw_from_east_rad: world.target_yaw_ccw_from_east_rad(i)? as f32,
            colour: f32s(TARGET_COLOUR),
            id: TARGET_ID_BASE + i as u32,
            surface: Surface::Plain,
        })
    });
    let traffic = s.distractors.iter().enumerate().filter_map(|(i, d)| {
        let (c, yaw) = world.distractor_pose(i)?;
        Some(BoxInstance {
            centre: Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32),
            half_extents: half,
            yaw_ccw_from_east_rad: yaw as f32,
            colour: f32s(d.colour),
            id: DISTRACTOR_ID_BASE + i as u32,
            surface: Surface::Plain,
        })
    });
    targets.chain(traffic).collect()
}

/// The render camera of a UAV: its position, the gimbal's `world_from_camera`, its intrinsics.
pub fn camera_view(
    position: &Vector3<f64>,
    attitude: &GimbalAngles,
    intrinsics: &Intrinsics,
) -> CameraView {
    let r = attitude.world_from_camera();
    let m = r.matrix();
    let col = |j: usize| DVec3::new(m[(0, j)], m[(1, j)], m[(2, j)]);
    let c = intrinsics.centre();
    CameraView {
        width_px: intrinsics.width_px,
        height_px: intrinsics.height_px,
        position: DVec3::new(position[0], position[1], position[2]),
        world_from_camera: DMat3::from_cols(col(0), col(1), col(2)),
        focal_px: intrinsics.focal_px,
        centre_px: [c[0], c[1]],
        distortion: intrinsics.distortion.coefficients(),
    }
}
