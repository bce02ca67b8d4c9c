//! The Rapier world: a ground slab, buildings as static boxes, and target vehicles as dynamic
//! boxes servoed to their motion class's commanded velocity.
//!
//! Vehicles are velocity-servoed boxes rather than Rapier's ray-cast vehicle controller: the
//! commanded kinematics are integrated in f64 (RK2 per physics step) and each step sets the
//! planar velocity that lands the box on that reference, so in the open the realised path is the
//! commanded one (Rapier's f32 rounding does not accumulate);
//! the solver still resolves contacts, so a vehicle stops or slides along a building instead of
//! passing through it, and continuous collision detection prevents tunnelling. Rotation is locked
//! except yaw, which turns the box to face its velocity. Ground friction is zero so nothing but
//! the command and contacts moves the box horizontally.
//!
//! Distractors — other traffic — are the same servoed boxes, driving their own motions; they
//! collide with the ground and the buildings but with no other vehicle (a collision group), so
//! they never push a target off its path; like targets, they block lines of sight
//! ([`World::vehicle_blocks`]).
//!
//! Prism buildings (from GeoJSON) are static triangle meshes of their exact surface in Rapier,
//! and a [`PrismGrid`] of their own answers line of sight in f64.
//!
//! Positions are f32 inside Rapier and f64 outside. Time advances by whole physics steps.

use nalgebra::{Vector2, Vector3};
use rapier3d::prelude::*;

use crate::footprint::Prism;
use crate::mesh::{TriMesh, segment_hits_box};
use crate::motion::{TargetMotion, TargetState};
use crate::prism_grid::PrismGrid;
use crate::scene::{Building, Scene, SceneError};

/// Vehicle box size [length, width, height] (m).
pub const VEHICLE_SIZE_M: [f64; 3] = [4.5, 1.8, 1.5];
/// Vehicle mass (kg).
const VEHICLE_MASS_KG: f64 = 1600.0;
/// The collision group of distractors: they meet fixed colliders (every group) only.
const TRAFFIC_GROUP: Group = Group::GROUP_3;

struct Vehicle {
    motion: TargetMotion,
    body: RigidBodyHandle,
    /// The commanded kinematics integrated in f64 (RK2); the body is servoed onto it each step,
    /// which keeps f32 rounding in Rapier from accumulating into drift.
    reference: Vector2<f64>,
}

/// A body further than this from its reference was stopped or pushed by a contact: the
/// reference restarts from where the body is.
const REFERENCE_RESYNC_M: f64 = 0.25;

/// The fixed boxes (the ground slab and the buildings) that block a line of sight, for an exact
/// brute-force segment test: with a few hundred boxes, rejecting each by its footprint's bounding
/// box and slab-testing the rest in the box's own frame is faster than a BVH query through the
/// physics engine. Larger scenes use the engine's BVH.
struct Occluders {
    boxes: Vec<OccluderBox>,
    /// Per box: the footprint's east/north bounding box and its top [min_x, min_y, max_x,
    /// max_y, top_z] (m).
    bounds: Vec<[f64; 5]>,
}

/// A box's centre (m), half extents in its own frame (m), and (cos, sin) of its yaw.
type OccluderBox = ([f64; 3], [f64; 3], (f64, f64));

/// Most boxes tested one by one; above this the BVH answers.
const MAX_BRUTE_FORCE_OCCLUDERS: usize = 256;

impl Occluders {
    fn new(ground: [f64; 2], buildings: &[Building]) -> Self {
        let mut boxes = vec![(
            [0.0, 0.0, -0.5],
            [ground[0] / 2.0, ground[1] / 2.0, 0.5],
            (1.0, 0.0),
        )];
        for b in buildings {
            let (s, c) = b.yaw_ccw_from_east_deg.to_radians().sin_cos();
            boxes.push((
                [b.centre_m[0], b.centre_m[1], b.height_m / 2.0],
                [b.size_m[0] / 2.0, b.size_m[1] / 2.0, b.height_m / 2.0],
                (c, s),
            ));
        }
        let bounds = boxes
            .iter()
            .map(|(centre, half, (c, s))| {
                let ex = c.abs() * half[0] + s.abs() * half[1];
                let ey = s.abs() * half[0] + c.abs() * half[1];
                [
                    centre[0] - ex,
                    centre[1] - ey,
                    centre[0] + ex,
                    centre[1] + ey,
                    centre[2] + half[2],
                ]
            })
            .collect();
        Self { boxes, bounds }
    }

    /// Whether the segment from `from` along unit direction `dir` for `len` metres enters a box
    /// (a start inside a box counts, as for a solid ray cast).
    fn blocks(&self, from: &Vector3<f64>, dir: &Vector3<f64>, len: f64) -> bool {
        let end = from + dir * len;
        let (lo_x, hi_x) = (from[0].min(end[0]), from[0].max(end[0]));
        let (lo_y, hi_y) = (from[1].min(end[1]), from[1].max(end[1]));
        let lo_z = from[2].min(end[2]);
        for ((centre, half, (c, s)), b) in self.boxes.iter().zip(&self.bounds) {
            if hi_x < b[0] || lo_x > b[2] || hi_y < b[1] || lo_y > b[3] || lo_z > b[4] {
                continue;
            }
            // Into the box's frame: rotate by −yaw about its centre.
            let (px, py) = (from[0] - centre[0], from[1] - centre[1]);
            let o = [c * px + s * py, -s * px + c * py, from[2] - centre[2]];
            let d = [c * dir[0] + s * dir[1], -s * dir[0] + c * dir[1], dir[2]];
            let (mut t0, mut t1) = (0.0f64, len);
            let mut hit = true;
            for k in 0..3 {
                if d[k].abs() < 1e-12 {
                    if o[k].abs() > half[k] {
                        hit = false;
                        break;
                    }
                } else {
                    let (a, b) = ((-half[k] - o[k]) / d[k], (half[k] - o[k]) / d[k]);
                    t0 = t0.max(a.min(b));
                    t1 = t1.min(a.max(b));
                    if t0 > t1 {
                        hit = false;
                        break;
                    }
                }
            }
            if hit {
                return true;
            }
        }
        false
    }
}

/// One vehicle of the world: a target, or a distractor of the traffic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VehicleRef {
    /// Target i.
    Target(usize),
    /// Distractor d.
    Distractor(usize),
}

/// The simulated world.
pub struct World {
    physics: PhysicsWorld,
    occluders: Option<Occluders>,
    buildings: Vec<Building>,
    prisms: PrismGrid,
    meshes: Vec<TriMesh>,
    vehicles: Vec<Vehicle>,
    /// Distractor vehicles.
    traffic: Vec<Vehicle>,
    dt_s: f64,
    steps: u64,
}

fn v3(v: &Vector3<f64>) -> Vector {
    Vector::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

impl World {
    /// Builds the scene's buildings and one vehicle per target motion, at its start, on the
    /// ground, facing its initial velocity. `dt_s` is the fixed physics step.
    pub fn new(scene: &Scene, targets: &[TargetMotion], dt_s: f64) -> Result<Self, SceneError> {
        Self::with_traffic(scene, targets, &[], dt_s)
    }

    /// [`World::new`] plus one distractor vehicle per motion in `traffic`.
    pub fn with_traffic(
        scene: &Scene,
        targets: &[TargetMotion],
        traffic: &[TargetMotion],
        dt_s: f64,
    ) -> Result<Self, SceneError> {
        scene.validate()?;
        if !(dt_s.is_finite() && dt_s > 0.0 && dt_s <= 0.1) {
            return Err(SceneError {
                field: "physics_dt_s".into(),
                reason: format!("expected a step in (0, 0.1] s, got {dt_s}"),
            });
        }
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = dt_s as f32;
        let [gx, gy] = scene.ground_size_m;
        physics.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.5)),
            ColliderBuilder::cuboid(gx as f32 / 2.0, gy as f32 / 2.0, 0.5),
        );
        let buildings = scene.all_buildings();
        for b in &buildings {
            physics.insert(
                RigidBodyBuilder::fixed()
                    .translation(Vector::new(
                        b.centre_m[0] as f32,
                        b.centre_m[1] as f32,
                        b.height_m as f32 / 2.0,
                    ))
                    .rotation(Vector::new(
                        0.0,
                        0.0,
                        b.yaw_ccw_from_east_deg.to_radians() as f32,
                    )),
                ColliderBuilder::cuboid(
                    b.size_m[0] as f32 / 2.0,
                    b.size_m[1] as f32 / 2.0,
                    b.height_m as f32 / 2.0,
                ),
            );
        }
        for p in &scene.prisms {
            insert_triangles(&mut physics, &p.triangles(true), "geojson.file")?;
        }
        for (i, m) in scene.mesh_models.iter().enumerate() {
            insert_triangles(&mut physics, m.triangles(), &format!("meshes[{i}].file"))?;
        }
        // Targets meet everything but traffic; traffic meets fixed colliders only.
        let target_groups = InteractionGroups::new(
            Group::ALL,
            Group::ALL.difference(TRAFFIC_GROUP),
            InteractionTestMode::And,
        );
        let traffic_groups =
            InteractionGroups::new(TRAFFIC_GROUP, Group::GROUP_1, InteractionTestMode::And);
        let vehicles = targets
            .iter()
            .map(|m| add_vehicle(&mut physics, m, target_groups))
            .collect();
        let traffic = traffic
            .iter()
            .map(|m| add_vehicle(&mut physics, m, traffic_groups))
            .collect();
        // Queries see nothing until collisions were detected once.
        physics.detect_collisions(&(), &());
        let occluders = (buildings.len() < MAX_BRUTE_FORCE_OCCLUDERS)
            .then(|| Occluders::new(scene.ground_size_m, &buildings));
        Ok(Self {
            physics,
            occluders,
            buildings,
            prisms: PrismGrid::new(scene.prisms.clone()),
            meshes: scene.mesh_models.clone(),
            vehicles,
            traffic,
            dt_s,
            steps: 0,
        })
    }

    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }

    /// The fixed physics step (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// All buildings (explicit and generated).
    pub fn buildings(&self) -> &[Building] {
        &self.buildings
    }

    /// The prism buildings (from the scene's GeoJSON), in file order.
    pub fn prisms(&self) -> &[Prism] {
        self.prisms.prisms()
    }

    /// The scene's static meshes, in the order of its `[[meshes]]`.
    pub fn meshes(&self) -> &[TriMesh] {
        &self.meshes
    }

    /// Number of target vehicles.
    pub fn target_count(&self) -> usize {
        self.vehicles.len()
    }

    /// One physics step: servo every vehicle to its command, then integrate.
    pub fn step(&mut self) {
        let t = self.time_s();
        let dt = self.dt_s;
        for v in self.vehicles.iter_mut().chain(self.traffic.iter_mut()) {
            if let Some(body) = self.physics.bodies.get_mut(v.body) {
                servo(v, body, t, dt);
            }
        }
        self.physics.step();
        self.steps += 1;
    }

    /// Steps until the simulated time reaches `t_s` (to the nearest whole step).
    pub fn advance_to(&mut self, t_s: f64) {
        let target_steps = (t_s / self.dt_s).round() as u64;
        while self.steps < target_steps {
            self.step();
        }
    }

    /// True planar state of target `i`.
    pub fn target_state(&self, i: usize) -> Option<TargetState> {
        let body = self.physics.bodies.get(self.vehicles.get(i)?.body)?;
        let (p, v) = (body.translation(), body.linvel());
        Some(TargetState {
            t_s: self.time_s(),
            position: Vector2::new(p.x as f64, p.y as f64),
            velocity: Vector2::new(v.x as f64, v.y as f64),
        })
    }

    /// Number of distractor vehicles.
    pub fn distractor_count(&self) -> usize {
        self.traffic.len()
    }

    /// Centre (m) and heading (rad, counter-clockwise from east) of distractor `i`'s box.
    pub fn distractor_pose(&self, i: usize) -> Option<(Vector3<f64>, f64)> {
        let body = self.physics.bodies.get(self.traffic.get(i)?.body)?;
        let p = body.translation();
        let fwd = body.rotation() * Vector::X;
        Some((
            Vector3::new(p.x as f64, p.y as f64, p.z as f64),
            (fwd.y as f64).atan2(fwd.x as f64),
        ))
    }

    /// Centre of target `i`'s box (m).
    pub fn target_centre(&self, i: usize) -> Option<Vector3<f64>> {
        let body = self.physics.bodies.get(self.vehicles.get(i)?.body)?;
        let p = body.translation();
        Some(Vector3::new(p.x as f64, p.y as f64, p.z as f64))
    }

    /// Heading of target `i`'s box, counter-clockwise from east (rad).
    pub fn target_yaw_ccw_from_east_rad(&self, i: usize) -> Option<f64> {
        let body = self.physics.bodies.get(self.vehicles.get(i)?.body)?;
        let fwd = body.rotation() * Vector::X;
        Some((fwd.y as f64).atan2(fwd.x as f64))
    }

    /// The line-of-sight sample points of `vehicle`: the box centre and its four top corners.
    pub fn sample_points(&self, vehicle: VehicleRef) -> Option<[Vector3<f64>; 5]> {
        let pose = self.physics.bodies.get(self.body_of(vehicle)?)?.position();
        let [l, w, h] = VEHICLE_SIZE_M;
        let (hx, hy, hz) = (l as f32 / 2.0, w as f32 / 2.0, h as f32 / 2.0);
        let world = |x: f32, y: f32, z: f32| {
            let q = pose * Vector::new(x, y, z);
            Vector3::new(q.x as f64, q.y as f64, q.z as f64)
        };
        Some([
            world(0.0, 0.0, 0.0),
            world(hx, hy, hz),
            world(hx, -hy, hz),
            world(-hx, hy, hz),
            world(-hx, -hy, hz),
        ])
    }

    /// The line-of-sight sample points of target `i` (see [`World::sample_points`]).
    pub fn target_sample_points(&self, i: usize) -> Option<[Vector3<f64>; 5]> {
        self.sample_points(VehicleRef::Target(i))
    }

    fn body_of(&self, vehicle: VehicleRef) -> Option<RigidBodyHandle> {
        Some(match vehicle {
            VehicleRef::Target(i) => self.vehicles.get(i)?.body,
            VehicleRef::Distractor(d) => self.traffic.get(d)?.body,
        })
    }

    /// Whether a vehicle other than `except` — a target or a distractor, its box exactly —
    /// blocks the segment from `from` to `to` (a hair short of `to`, as for buildings).
    pub fn vehicle_blocks(
        &self,
        from: &Vector3<f64>,
        to: &Vector3<f64>,
        except: VehicleRef,
    ) -> bool {
        let others = (0..self.vehicles.len())
            .map(VehicleRef::Target)
            .chain((0..self.traffic.len()).map(VehicleRef::Distractor))
            .filter(|&v| v != except);
        let len = (to - from).norm();
        if len < 1e-9 {
            return false;
        }
        let t_max = (len - 1e-3) / len;
        let half = VEHICLE_SIZE_M.map(|x| x / 2.0);
        others
            .filter_map(|v| self.physics.bodies.get(self.body_of(v)?))
            .any(|body| {
                let inverse = body.position().inverse();
                let local = |p: &Vector3<f64>| {
                    let q = inverse * Vector::new(p[0] as f32, p[1] as f32, p[2] as f32);
                    [f64::from(q.x), f64::from(q.y), f64::from(q.z)]
                };
                segment_hits_box(local(from), local(to), half, t_max)
            })
    }

    /// Whether a building (the ground, a box or a prism) blocks the segment from `from` to
    /// `to`.
    pub fn segment_blocked(&self, from: &Vector3<f64>, to: &Vector3<f64>) -> bool {
        let d = to - from;
        let len = d.norm();
        if len < 1e-9 {
            return false;
        }
        // Stop a hair short of the end point so the target's own surface never counts.
        let dir = d / len;
        let boxes = match &self.occluders {
            Some(o) => o.blocks(from, &dir, len - 1e-3),
            None => self.segment_blocked_bvh(from, &dir, len - 1e-3),
        };
        let (a, b) = ([from[0], from[1], from[2]], [to[0], to[1], to[2]]);
        let t_max = (len - 1e-3) / len;
        boxes
            || self.prisms.blocks(a, b, t_max)
            || self.meshes.iter().any(|m| m.blocks(a, b, t_max))
    }

    /// The same test through the physics engine's BVH (f32), for the ground and the boxes.
    fn segment_blocked_bvh(&self, from: &Vector3<f64>, dir: &Vector3<f64>, len: f64) -> bool {
        let ray = Ray::new(v3(from), v3(dir));
        let boxes_only = |_: ColliderHandle, c: &Collider| c.shape().as_trimesh().is_none();
        self.physics
            .cast_ray(
                &ray,
                len as f32,
                true,
                QueryFilter::only_fixed().predicate(&boxes_only),
            )
            .is_some()
    }
}

/// Adds a fixed triangle mesh: a prism's closed surface, or a mesh of the scene.
fn insert_triangles(
    physics: &mut PhysicsWorld,
    triangles: &[[[f64; 3]; 3]],
    field: &str,
) -> Result<(), SceneError> {
    let vertices = triangles
        .iter()
        .flatten()
        .map(|p| Vector::new(p[0] as f32, p[1] as f32, p[2] as f32))
        .collect();
    let indices = (0..triangles.len() as u32)
        .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
        .collect();
    let collider = ColliderBuilder::trimesh(vertices, indices).map_err(|e| SceneError {
        field: field.into(),
        reason: format!("the surface is not a valid triangle mesh: {e}"),
    })?;
    physics.insert(RigidBodyBuilder::fixed(), collider);
    Ok(())
}

/// Adds a vehicle box at its motion's start, on the ground, facing its initial velocity.
fn add_vehicle(
    physics: &mut PhysicsWorld,
    motion: &TargetMotion,
    groups: InteractionGroups,
) -> Vehicle {
    let [l, w, h] = VEHICLE_SIZE_M;
    let density = VEHICLE_MASS_KG / (l * w * h);
    let v0 = motion.velocity(0.0, &motion.start);
    let yaw = if v0.norm() > 1e-9 {
        v0[1].atan2(v0[0])
    } else {
        0.0
    };
    let (body, _) = physics.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(
                motion.start[0] as f32,
                motion.start[1] as f32,
                h as f32 / 2.0,
            ))
            .rotation(Vector::new(0.0, 0.0, yaw as f32))
            .enabled_rotations(false, false, true)
            .ccd_enabled(true)
            .can_sleep(false),
        ColliderBuilder::cuboid(l as f32 / 2.0, w as f32 / 2.0, h as f32 / 2.0)
            .density(density as f32)
            .friction(0.0)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .collision_groups(groups),
    );
    Vehicle {
        motion: motion.clone(),
        body,
        reference: motion.start,
    }
}

/// Servos one vehicle's body onto its commanded kinematics for the step from `t` to `t + dt`.
fn servo(v: &mut Vehicle, body: &mut RigidBody, t: f64, dt: f64) {
    let p = body.translation();
    let p = Vector2::new(p.x as f64, p.y as f64);
    if (v.reference - p).norm() > REFERENCE_RESYNC_M {
        v.reference = p;
    }
    // RK2 (midpoint) step of the commanded kinematics, then the velocity that lands the body on
    // the new reference point.
    let r = v.reference;
    let k1 = v.motion.velocity(t, &r);
    let v_mid = v.motion.velocity(t + dt / 2.0, &(r + k1 * (dt / 2.0)));
    v.reference = r + v_mid * dt;
    let mut vel = (v.reference - p) / dt;
    let v_max = v.motion.max_speed_mps * 1.05;
    if vel.norm() > v_max {
        vel *= v_max / vel.norm();
    }
    let vz = body.linvel().z;
    body.set_linvel(Vector::new(vel[0] as f32, vel[1] as f32, vz), true);
    if vel.norm() > 0.05 {
        let fwd = body.rotation() * Vector::X;
        let yaw = (fwd.y as f64).atan2(fwd.x as f64);
        let want = vel[1].atan2(vel[0]);
        let err = (want - yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        body.set_angvel(Vector::new(0.0, 0.0, (err / dt) as f32), true);
    } else {
        body.set_angvel(Vector::ZERO, true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::MotionClass;

    #[test]
    fn brute_force_occlusion_agrees_with_the_physics_bvh() {
        // Rotated and axis-aligned boxes; segments from the air to the ground and between
        // rooftops, many grazing. The two tests differ only by f32 rounding at a surface.
        let mut buildings = vec![
            Building {
                centre_m: [0.0, 0.0],
                size_m: [40.0, 20.0],
                height_m: 30.0,
                yaw_ccw_from_east_deg: 0.0,
            },
            Building {
                centre_m: [50.0, 10.0],
                size_m: [15.0, 35.0],
                height_m: 55.0,
                yaw_ccw_from_east_deg: 33.0,
            },
            Building {
                centre_m: [-45.0, -30.0],
                size_m: [10.0, 10.0],
                height_m: 12.0,
                yaw_ccw_from_east_deg: -70.0,
            },
        ];
        buildings.push(Building {
            centre_m: [10.0, 60.0],
            size_m: [25.0, 8.0],
            height_m: 80.0,
            yaw_ccw_from_east_deg: 90.0,
        });
        let w = World::new(&scene(buildings), &[], 1.0 / 60.0).unwrap();
        let mut state: u64 = 12345;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut blocked, mut differ) = (0, 0);
        let n = 20_000;
        for _ in 0..n {
            let from = Vector3::new(
                next() * 200.0 - 100.0,
                next() * 200.0 - 100.0,
                next() * 100.0,
            );
            let to = Vector3::new(
                next() * 200.0 - 100.0,
                next() * 200.0 - 100.0,
                next() * 40.0,
            );
            let d = to - from;
            let len = d.norm();
            let dir = d / len;
            let brute = w.segment_blocked(&from, &to);
            blocked += usize::from(brute);
            differ += usize::from(brute != w.segment_blocked_bvh(&from, &dir, len - 1e-3));
        }
        assert!(
            blocked > n / 10 && blocked < n * 9 / 10,
            "{blocked} blocked"
        );
        assert!(differ <= n / 2000, "{differ} of {n} differ");
    }
    use crate::scene::Building;
    use crate::visibility::{Camera, FovModel, Gimbal, ideal_fov, line_of_sight};
    use skytrack_vision::camera::Intrinsics;

    fn scene(buildings: Vec<Building>) -> Scene {
        Scene {
            name: "test".into(),
            ground_size_m: [2000.0, 2000.0],
            buildings,
            city_grid: None,
            routes: vec![],
            geojson: None,
            prisms: vec![],
            streets: vec![],
            meshes: vec![],
            mesh_models: vec![],
        }
    }

    fn motion(class: MotionClass, start: Vector2<f64>) -> TargetMotion {
        TargetMotion {
            class,
            start,
            max_speed_mps: 8.0,
        }
    }

    #[test]
    fn open_ground_path_matches_the_commanded_kinematics() {
        let targets = vec![
            motion(
                MotionClass::ConstantVelocity {
                    velocity: Vector2::new(6.0, 3.0),
                },
                // Far from the others: the vehicles would collide otherwise.
                Vector2::new(-100.0, -400.0),
            ),
            motion(
                MotionClass::Linear {
                    centre: Vector2::zeros(),
                    decay_per_s: 0.005,
                    turn_rate_rad_s: 0.04,
                },
                Vector2::new(150.0, 20.0),
            ),
            motion(
                MotionClass::FigureEight {
                    half_width_m: 100.0,
                    half_height_m: 50.0,
                    period_s: 120.0,
                },
                Vector2::new(-50.0, -20.0),
            ),
            motion(
                MotionClass::Aggressive {
                    heading_ccw_from_east_rad: 0.5,
                    initial_speed_mps: 2.0,
                    phases: vec![(6.0, 0.0), (3.0, 2.0), (10.0, 0.0), (3.0, -2.0)],
                },
                Vector2::new(-300.0, 100.0),
            ),
        ];
        let open: Scene = toml::from_str(include_str!("../../assets/scenes/open.toml")).unwrap();
        let mut world = World::new(&open, &targets, 1.0 / 60.0).unwrap();
        let truth: Vec<_> = targets.iter().map(|m| m.sample(1.0, 61)).collect();
        let mut worst: f64 = 0.0;
        for k in 0..=60 {
            world.advance_to(k as f64);
            for (i, tr) in truth.iter().enumerate() {
                let s = world.target_state(i).unwrap();
                let e = (s.position - tr[k].position).norm();
                worst = worst.max(e);
                // On the ground, upright.
                let c = world.target_centre(i).unwrap();
                assert!((c[2] - 0.75).abs() < 0.02, "height {}", c[2]);
            }
        }
        assert!(worst < 0.05, "worst deviation {worst} m over 60 s");
    }

    /// A scene of prisms only: an L, a courtyard block and a rotated octagon.
    fn prism_scene() -> Scene {
        use crate::footprint::Footprint;
        let l = [
            [0.0, 0.0],
            [40.0, 0.0],
            [40.0, 10.0],
            [10.0, 10.0],
            [10.0, 40.0],
            [0.0, 40.0],
        ];
        let outer = [
            [-60.0, -60.0],
            [-20.0, -60.0],
            [-20.0, -20.0],
            [-60.0, -20.0],
        ];
        let hole = vec![
            [-50.0, -50.0],
            [-50.0, -30.0],
            [-30.0, -30.0],
            [-30.0, -50.0],
        ];
        let octagon: Vec<[f64; 2]> = (0..8)
            .map(|k| {
                let a = 0.3 + k as f64 * std::f64::consts::FRAC_PI_4;
                [50.0 + 12.0 * a.cos(), -40.0 + 12.0 * a.sin()]
            })
            .collect();
        let mut s = scene(vec![]);
        s.prisms = vec![
            Prism {
                footprint: Footprint::new(&l, &[]).unwrap(),
                height_m: 25.0,
            },
            Prism {
                footprint: Footprint::new(&outer, &[hole]).unwrap(),
                height_m: 18.0,
            },
            Prism {
                footprint: Footprint::new(&octagon, &[]).unwrap(),
                height_m: 70.0,
            },
        ];
        s
    }

    /// Over `n` pseudo-random segments from `from` to `to` (each drawn uniformly in its box
    /// [lo, hi] per axis), how many the exact test finds blocked and how many it and Parry's
    /// ray cast against the fixed triangle meshes (f32, an independent implementation)
    /// disagree on; they may differ only where a ray grazes a surface.
    fn agreement_with_the_trimesh(
        w: &World,
        boxes: [[[f64; 2]; 3]; 2],
        n: usize,
    ) -> (usize, usize) {
        let mut unit = crate::synthetic::lcg(99);
        let mut next = |[lo, hi]: [f64; 2]| lo + (hi - lo) * unit();
        let (mut blocked, mut differ) = (0, 0);
        for _ in 0..n {
            let [from, to] = boxes.map(|b| Vector3::new(next(b[0]), next(b[1]), next(b[2])));
            let d = to - from;
            let len = d.norm();
            let exact = w.segment_blocked(&from, &to);
            let ray = Ray::new(v3(&from), v3(&(d / len)));
            let meshes = |_: ColliderHandle, c: &Collider| c.shape().as_trimesh().is_some();
            let filter = QueryFilter::only_fixed().predicate(&meshes);
            let physics = w
                .physics
                .cast_ray(&ray, (len - 1e-3) as f32, true, filter)
                .is_some();
            blocked += usize::from(exact);
            differ += usize::from(exact != physics);
        }
        (blocked, differ)
    }

    #[test]
    fn the_exact_prism_test_agrees_with_the_physics_trimesh() {
        let w = World::new(&prism_scene(), &[], 1.0 / 60.0).unwrap();
        let n = 20_000;
        let air = [[-100.0, 100.0], [-100.0, 100.0], [0.5, 100.5]];
        let low = [[-100.0, 100.0], [-100.0, 100.0], [0.5, 30.5]];
        let (blocked, differ) = agreement_with_the_trimesh(&w, [air, low], n);
        assert!(
            blocked > n / 10 && blocked < n * 9 / 10,
            "{blocked} of {n} blocked"
        );
        assert!(differ <= n / 1000, "{differ} of {n} segments disagree");
    }

    #[test]
    fn a_vehicle_stops_at_a_prism_wall() {
        // 8 m/s east along y = 5 into the L's long arm, whose west face is at x = 0.
        let t = vec![motion(
            MotionClass::ConstantVelocity {
                velocity: Vector2::new(8.0, 0.0),
            },
            Vector2::new(-30.0, 5.0),
        )];
        let mut world = World::new(&prism_scene(), &t, 1.0 / 60.0).unwrap();
        world.advance_to(10.0);
        let x = world.target_state(0).unwrap().position[0];
        assert!(x < -2.25 + 0.05 && x > -10.0, "x = {x}");
    }

    /// The shipped gate scene, its mesh read.
    fn gate_scene() -> Scene {
        let mut s: Scene = toml::from_str(include_str!("../../assets/scenes/gate.toml")).unwrap();
        s.add_mesh(0, include_str!("../../assets/scenes/gate.obj"))
            .unwrap();
        s
    }

    #[test]
    fn a_car_drives_through_the_gate_and_stops_at_its_pillar() {
        let along = motion(
            MotionClass::ConstantVelocity {
                velocity: Vector2::new(-0.5, 0.866_025_403_784_438_6) * 6.0,
            },
            Vector2::new(45.0, -43.3),
        );
        // From the middle of the opening along the gate's own x axis (turned 30°), into the
        // eastern pillar.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let into = motion(
            MotionClass::ConstantVelocity {
                velocity: Vector2::new(c, s) * 6.0,
            },
            Vector2::new(20.0, 0.0),
        );
        let mut w = World::new(&gate_scene(), &[along, into], 1.0 / 60.0).unwrap();
        w.advance_to(15.0);
        let through = w.target_state(0).unwrap().position;
        assert!(
            (through - Vector2::new(45.0, -43.3)).norm() > 85.0,
            "{through:?}"
        );
        // The second car meets the pillar's face at x = 6 of the gate's frame and stops with
        // its front there.
        let stopped = w.target_state(1).unwrap().position - Vector2::new(20.0, 0.0);
        let gate_x = stopped[0] * c + stopped[1] * s;
        assert!(gate_x < 6.0 - 2.25 + 0.05 && gate_x > 0.0, "{gate_x}");
    }

    #[test]
    fn the_mesh_test_agrees_with_the_physics_trimesh() {
        let w = World::new(&gate_scene(), &[], 1.0 / 60.0).unwrap();
        let n = 20_000;
        let air = [[0.0, 40.0], [-20.0, 20.0], [0.5, 30.5]];
        let low = [[0.0, 40.0], [-20.0, 20.0], [0.5, 15.5]];
        let (blocked, differ) = agreement_with_the_trimesh(&w, [air, low], n);
        assert!(
            blocked > n / 20 && blocked < n * 19 / 20,
            "{blocked} of {n} blocked"
        );
        assert!(differ <= n / 1000, "{differ} of {n} segments disagree");
    }

    #[test]
    fn a_vehicle_stops_at_a_wall_instead_of_passing_through() {
        let wall = Building {
            centre_m: [30.0, 0.0],
            size_m: [2.0, 40.0],
            height_m: 10.0,
            yaw_ccw_from_east_deg: 0.0,
        };
        // 8 m/s straight at the wall from 20 m away.
        let t = vec![motion(
            MotionClass::ConstantVelocity {
                velocity: Vector2::new(8.0, 0.0),
            },
            Vector2::new(10.0, 0.0),
        )];
        let mut world = World::new(&scene(vec![wall]), &t, 1.0 / 60.0).unwrap();
        world.advance_to(10.0);
        let x = world.target_state(0).unwrap().position[0];
        // Wall face at x = 29, car half-length 2.25.
        assert!(x < 29.0 - 2.25 + 0.05 && x > 20.0, "x = {x}");
    }

    #[test]
    fn traffic_drives_through_a_target_without_touching_it_but_stops_at_a_wall() {
        let wall = Building {
            centre_m: [-60.0, 0.0],
            size_m: [2.0, 40.0],
            height_m: 10.0,
            yaw_ccw_from_east_deg: 0.0,
        };
        // The target drives east along y = 0; a distractor comes head-on along the same line,
        // and another follows the same line towards the wall.
        let target = vec![motion(
            MotionClass::ConstantVelocity {
                velocity: Vector2::new(6.0, 0.0),
            },
            Vector2::new(-40.0, 0.0),
        )];
        let traffic = vec![
            motion(
                MotionClass::ConstantVelocity {
                    velocity: Vector2::new(-6.0, 0.0),
                },
                Vector2::new(40.0, 0.0),
            ),
            motion(
                MotionClass::ConstantVelocity {
                    velocity: Vector2::new(-8.0, 0.0),
                },
                Vector2::new(-45.0, 0.0),
            ),
        ];
        let sc = scene(vec![wall]);
        let mut alone = World::new(&sc, &target, 1.0 / 60.0).unwrap();
        let mut busy = World::with_traffic(&sc, &target, &traffic, 1.0 / 60.0).unwrap();
        assert_eq!((busy.target_count(), busy.distractor_count()), (1, 2));
        alone.advance_to(12.0);
        busy.advance_to(12.0);
        // They met head-on at t ≈ 6.7 s; the target's path is untouched (to f32 rounding).
        let (a, b) = (
            alone.target_state(0).unwrap(),
            busy.target_state(0).unwrap(),
        );
        assert!((a.position - b.position).norm() < 1e-4, "{a:?} vs {b:?}");
        assert!((b.position[0] - 32.0).abs() < 0.05, "{b:?}");
        let (oncoming, _) = busy.distractor_pose(0).unwrap();
        assert!(
            (oncoming[0] + 32.0).abs() < 0.05,
            "it drove through: {oncoming}"
        );
        // The wall's east face is at x = −59: the second distractor stopped there.
        let (stopped, _) = busy.distractor_pose(1).unwrap();
        assert!(
            stopped[0] > -59.0 + 2.25 - 0.05 && stopped[0] < -50.0,
            "{stopped}"
        );
        assert!(busy.distractor_pose(2).is_none());
    }

    fn camera_at(position: Vector3<f64>, aim: Vector3<f64>) -> Camera {
        let mut g = Gimbal::nadir(10.0);
        g.point_at(&position, &aim, 1.0);
        Camera {
            position,
            attitude: g.angles,
            intrinsics: Intrinsics::from_vertical_fov(640, 480, 60f64.to_radians()),
        }
    }

    const FOV: FovModel = FovModel {
        half_angle_rad: std::f64::consts::FRAC_PI_4,
        min_altitude_m: 10.0,
        max_altitude_m: 200.0,
    };

    fn parked(at: Vector2<f64>) -> Vec<TargetMotion> {
        vec![motion(
            MotionClass::ConstantVelocity {
                velocity: Vector2::zeros(),
            },
            at,
        )]
    }

    #[test]
    fn building_blocks_the_line_of_sight_but_not_the_ideal_fov() {
        let tower = Building {
            centre_m: [20.0, 0.0],
            size_m: [20.0, 40.0],
            height_m: 40.0,
            yaw_ccw_from_east_deg: 0.0,
        };
        let world = World::new(
            &scene(vec![tower]),
            &parked(Vector2::new(35.0, 0.0)),
            1.0 / 60.0,
        )
        .unwrap();
        let uav = Vector3::new(0.0, 0.0, 50.0);
        let car = world.target_centre(0).unwrap();
        let cam = camera_at(uav, car);
        let (in_fov, d) = ideal_fov(&FOV, &uav, &car);
        assert!(in_fov, "d = {d} m < c(50 m) = 50 m");
        let los = line_of_sight(&world, &cam, VehicleRef::Target(0), 0.2).unwrap();
        assert_eq!(los.in_frustum_fraction, 1.0, "the camera looks at the car");
        assert!(!los.visible && los.visible_fraction == 0.0, "{los:?}");

        // The same car seen from above its own side is visible.
        let uav2 = Vector3::new(45.0, 0.0, 50.0);
        let los2 =
            line_of_sight(&world, &camera_at(uav2, car), VehicleRef::Target(0), 0.2).unwrap();
        assert!(los2.visible && los2.visible_fraction == 1.0, "{los2:?}");
    }

    #[test]
    fn a_vehicle_between_camera_and_car_hides_it_and_is_seen_itself() {
        let car_at = Vector2::new(35.0, 0.0);
        let truck = parked(Vector2::new(29.0, 0.0));
        let blocked =
            World::with_traffic(&scene(vec![]), &parked(car_at), &truck, 1.0 / 60.0).unwrap();
        let clear = World::new(&scene(vec![]), &parked(car_at), 1.0 / 60.0).unwrap();
        // A camera 1 m up, 17 m short of the car: every ray to the car passes through the truck.
        let eye = Vector3::new(18.0, 0.0, 1.0);
        let cam = camera_at(eye, blocked.target_centre(0).unwrap());
        let hidden = line_of_sight(&blocked, &cam, VehicleRef::Target(0), 0.2).unwrap();
        assert_eq!(hidden.in_frustum_fraction, 1.0);
        assert!(
            !hidden.visible && hidden.visible_fraction == 0.0,
            "{hidden:?}"
        );
        let seen = line_of_sight(&clear, &cam, VehicleRef::Target(0), 0.2).unwrap();
        assert!(seen.visible && seen.visible_fraction == 1.0, "{seen:?}");
        // The truck itself is in plain view: the car behind it does not count.
        let truck_seen = line_of_sight(&blocked, &cam, VehicleRef::Distractor(0), 0.2).unwrap();
        assert_eq!(truck_seen.visible_fraction, 1.0, "{truck_seen:?}");
        // From high above, nothing is in the way.
        let above = Vector3::new(30.0, 0.0, 60.0);
        let cam = camera_at(above, blocked.target_centre(0).unwrap());
        assert!(
            line_of_sight(&blocked, &cam, VehicleRef::Target(0), 0.2)
                .unwrap()
                .visible_fraction
                == 1.0
        );
    }

    #[test]
    fn the_slab_test_meets_the_box_exactly() {
        let half = [2.0, 1.0, 0.5];
        // Through the middle, along each axis.
        assert!(segment_hits_box(
            [-5.0, 0.0, 0.0],
            [5.0, 0.0, 0.0],
            half,
            1.0
        ));
        assert!(segment_hits_box(
            [0.0, -5.0, 0.0],
            [0.0, 5.0, 0.0],
            half,
            1.0
        ));
        // Passing just above, just beside, stopping just short.
        assert!(!segment_hits_box(
            [-5.0, 0.0, 0.51],
            [5.0, 0.0, 0.51],
            half,
            1.0
        ));
        assert!(!segment_hits_box(
            [-5.0, 1.01, 0.0],
            [5.0, 1.01, 0.0],
            half,
            1.0
        ));
        assert!(!segment_hits_box(
            [-5.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            half,
            0.74
        ));
        assert!(segment_hits_box(
            [-5.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            half,
            0.76
        ));
        // A diagonal that clips a corner: x + y = 2.9 meets |x| ≤ 2, |y| ≤ 1.
        assert!(segment_hits_box(
            [2.9, 0.0, 0.0],
            [0.0, 2.9, 0.0],
            half,
            1.0
        ));
        assert!(!segment_hits_box(
            [3.1, 0.0, 0.0],
            [0.0, 3.1, 0.0],
            half,
            1.0
        ));
    }

    #[test]
    fn open_ground_car_is_visible_under_both_models_and_far_car_is_outside_the_fov() {
        let world =
            World::new(&scene(vec![]), &parked(Vector2::new(35.0, 0.0)), 1.0 / 60.0).unwrap();
        let uav = Vector3::new(0.0, 0.0, 50.0);
        let car = world.target_centre(0).unwrap();
        assert!(ideal_fov(&FOV, &uav, &car).0);
        assert!(
            line_of_sight(&world, &camera_at(uav, car), VehicleRef::Target(0), 0.2)
                .unwrap()
                .visible
        );
        // 60 m away at 50 m altitude: outside c(h) = 50 m.
        let far = World::new(&scene(vec![]), &parked(Vector2::new(60.0, 0.0)), 1.0 / 60.0).unwrap();
        let car = far.target_centre(0).unwrap();
        assert!(!ideal_fov(&FOV, &uav, &car).0);
        // Outside the altitude band c(h) = 0.
        assert!(!ideal_fov(&FOV, &Vector3::new(35.0, 0.0, 300.0), &car).0);
        // A nadir camera at 50 m does not see a car 60 m to the side (outside the frustum).
        let nadir = Camera {
            position: uav,
            attitude: Gimbal::nadir(1.0).angles,
            intrinsics: Intrinsics::from_vertical_fov(640, 480, 60f64.to_radians()),
        };
        let los = line_of_sight(&far, &nadir, VehicleRef::Target(0), 0.2).unwrap();
        assert!(!los.visible && los.in_frustum_fraction == 0.0);
    }

    #[test]
    fn gimbal_turns_no_faster_than_its_rate() {
        let mut g = Gimbal::nadir(0.5);
        let from = Vector3::new(0.0, 0.0, 50.0);
        let limited = g.point_at(&from, &Vector3::new(50.0, 0.0, 0.0), 1.0);
        assert!(limited);
        // Desired: yaw 90° (east), pitch −45°; moved 0.5 rad on each axis.
        assert!((g.angles.yaw_cw_from_north_rad - 0.5).abs() < 1e-12);
        assert!((g.angles.pitch_rad - (-std::f64::consts::FRAC_PI_2 + 0.5)).abs() < 1e-12);
        for _ in 0..10 {
            g.point_at(&from, &Vector3::new(50.0, 0.0, 0.0), 1.0);
        }
        assert!((g.angles.yaw_cw_from_north_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((g.angles.pitch_rad + std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    }
}
