//! Stage 8 of a scenario step: with frames asked for, each UAV's filmed copy renders the frames
//! due in the period and hands them, with what each shows, to the frame sink.

use nalgebra::{Vector2, Vector3};
use skytrack_render::Images;
use skytrack_sim::visibility::{Camera, line_of_sight};
use skytrack_sim::world::{VEHICLE_SIZE_M, VehicleRef, World};
use skytrack_vision::camera::GimbalAngles;

use super::error::RunError;
use super::fleet::{Fleet, Rendering};
use super::frames::{FrameMeta, FrameRequest, TargetInFrame};
use super::options::RunOptions;
use super::scene_render::{DISTRACTOR_ID_BASE, TARGET_ID_BASE, camera_view, vehicle_boxes};
use crate::scenario::{Scenario, UavSetup};

/// What UAV `u`'s camera at `position` with `attitude` sees of the targets at time `t_s`.
pub(super) fn frame_meta(
    world: &World,
    u: &UavSetup,
    position: Vector3<f64>,
    attitude: GimbalAngles,
    velocity: [f64; 2],
    t_s: f64,
) -> FrameMeta {
    let camera = Camera {
        position,
        attitude,
        intrinsics: u.intrinsics,
    };
    let los = |v| {
        line_of_sight(world, &camera, v, u.los_min_visible_fraction).map(|l| l.visible_fraction)
    };
    let targets = (0..world.target_count())
        .filter_map(|i| {
            Some(TargetInFrame {
                target: i,
                id: TARGET_ID_BASE + i as u32,
                centre_m: world.target_centre(i)?,
                size_m: VEHICLE_SIZE_M,
                yaw_ccw_from_east_rad: world.target_yaw_ccw_from_east_rad(i)?,
                los_fraction: los(VehicleRef::Target(i)),
            })
        })
        .collect();
    let distractors = (0..world.distractor_count())
        .filter_map(|i| {
            let (centre_m, yaw_ccw_from_east_rad) = world.distractor_pose(i)?;
            Some(TargetInFrame {
                target: i,
                id: DISTRACTOR_ID_BASE + i as u32,
                centre_m,
                size_m: VEHICLE_SIZE_M,
                yaw_ccw_from_east_rad,
                los_fraction: los(VehicleRef::Distractor(i)),
            })
        })
        .collect();
    FrameMeta {
        t_s,
        camera,
        uav_velocity_mps: velocity,
        targets,
        distractors,
    }
}

/// The image sequences being saved: where they go and how far they got.
pub(super) struct FilmRoll {
    pub(super) request: FrameRequest,
    /// The number of the next frame (frames are numbered over the whole run).
    pub(super) next_frame: usize,
    /// Images handed to the sink (colour and id images count one each).
    pub(super) images: usize,
}

impl FilmRoll {
    /// Stage 8: the frames due in period k, rendered from each UAV's filmed copy (its state and
    /// input of this step, its gimbal held through the period) and handed to the sink.
    pub(super) fn film(
        &mut self,
        fleet: &Fleet,
        s: &Scenario,
        world: &mut World,
        r: &mut Rendering,
        k: usize,
        options: &RunOptions,
    ) -> Result<(), RunError> {
        let request = self.request.clone();
        let ts = s.ts_s();
        let period = 1.0 / request.rate_hz.unwrap_or(1.0 / ts);
        let t0 = k as f64 * ts;
        loop {
            let next_frame = self.next_frame;
            let tf = next_frame as f64 * period;
            if tf >= t0 + ts - 1e-9 || tf >= s.duration_s() - 1e-9 {
                break;
            }
            options.check_cancel(k, s.steps())?;
            world.advance_to(tf);
            let tau = (tf - t0).max(0.0);
            let mut uavs = Vec::with_capacity(s.uavs.len());
            let mut views = Vec::with_capacity(s.uavs.len());
            let mut metas = Vec::with_capacity(s.uavs.len());
            for (j, u) in s.uavs.iter().enumerate() {
                let Some(c) = fleet.filmed(j) else { continue };
                let Some(step) = c.copy.steps().get(k) else {
                    continue;
                };
                let p = Vector2::new(step.uav[0], step.uav[1])
                    + Vector2::new(step.uav[2], step.uav[3]) * tau
                    + step.applied * (tau * tau / 2.0);
                let v = Vector2::new(step.uav[2], step.uav[3]) + step.applied * tau;
                let pos = Vector3::new(p[0], p[1], u.altitude_m);
                uavs.push(j);
                views.push(camera_view(&pos, &c.gimbal.angles, &u.intrinsics));
                metas.push(frame_meta(world, u, pos, c.gimbal.angles, [v[0], v[1]], tf));
            }
            r.renderer.set_images(Images {
                colour: true,
                depth: request.kinds.depth(),
            });
            r.renderer
                .render(&views, &vehicle_boxes(world, s), &mut r.frames)
                .map_err(RunError::Render)?;
            r.images += views.len();
            for ((&j, frame), meta) in uavs.iter().zip(&r.frames).zip(&metas) {
                request
                    .sink
                    .frame(j, next_frame, frame, request.kinds, meta)
                    .map_err(RunError::Frames)?;
                self.images += request.kinds.files_per_image();
            }
            self.next_frame += 1;
        }
        Ok(())
    }
}
