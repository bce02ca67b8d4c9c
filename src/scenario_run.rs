//! The physics-backed closed loop of a scenario: the Rapier world moves the targets; each step
//! every UAV copy points its gimbal, the visibility models are evaluated, and the copy's
//! measurement model decides what its tracker gets — truth + noise when `ideal_fov` or
//! `line_of_sight` says visible (or `always`), or, in `rendered` mode, what the vision finds in
//! the camera frame: detection, flat-Earth geolocation (2.7) with noisy centroid and attitude.
//!
//! Every tracker flies its own copy of every UAV under every measurement model of the scenario,
//! so copies share the target motion and the noise draws (one seeded stream per UAV), while each
//! copy's visibility follows its own path.

use std::path::{Path, PathBuf};

use nalgebra::{Point2, Vector2, Vector3, Vector4};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal, StandardNormal};
use serde::Serialize;
use skytrack_control::uav::UavModel;
use skytrack_render::{AdapterChoice, AdapterReport, CameraView, Frame, Renderer};
use skytrack_sim::visibility::{Camera, FovModel, Gimbal, ideal_fov, line_of_sight};
use skytrack_sim::world::{VEHICLE_SIZE_M, World};
use skytrack_vision::camera::{GimbalAngles, Intrinsics};
use skytrack_vision::detect::{ColourTest, Detection, detect_colour, detect_id};
use skytrack_vision::geolocate::{SensorNoise, geolocate_with_covariance};

use crate::analytic::{RunError, invalid};
use crate::contact_sheet::ContactSheet;
use crate::frames::{
    FrameKinds, FrameWriter, TARGET_ID_BASE, camera_view, static_boxes, vehicle_boxes,
};
use crate::record::{
    AnyTracker, DetectionRecord, RunRecord, StepRecord, TrackerRun, TrackerSummary, Visibility,
    WriteError, lqr_design, stage_cost,
};
use crate::scenario::{DetectorKind, LoadedScenario, MeasurementModel, Scenario};

/// What images to save while running.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameOptions {
    /// The `frames/` folder of the run.
    pub dir: PathBuf,
    /// Colour only, or colour and ids.
    pub kinds: FrameKinds,
    /// Frames per second of simulated time; `None`: one per control period.
    pub rate_hz: Option<f64>,
}

/// One renderer per distinct camera size, made on first use, each with its reused frames.
struct Renderers {
    choice: AdapterChoice,
    by_size: Vec<((u32, u32), Renderer, Vec<Frame>)>,
    statics: Vec<skytrack_render::BoxInstance>,
}

/// Where a camera's image is after [`Renderers::render`]: (size group, position in it).
type FrameSlot = (usize, usize);

impl Renderers {
    fn group(&mut self, size: (u32, u32)) -> Result<usize, RunError> {
        if let Some(g) = self.by_size.iter().position(|(s, _, _)| *s == size) {
            return Ok(g);
        }
        let mut r = Renderer::new(&self.choice, size.0, size.1)
            .map_err(|e| invalid("adapter", e.to_string()))?;
        r.set_static(&self.statics);
        self.by_size.push((size, r, Vec::new()));
        Ok(self.by_size.len() - 1)
    }

    /// Renders every camera, one submission per camera size, into the reused frames; returns
    /// where each camera's image is, in the order of `cameras`.
    fn render(
        &mut self,
        cameras: &[((u32, u32), CameraView)],
        dynamic: &[skytrack_render::BoxInstance],
    ) -> Result<Vec<FrameSlot>, RunError> {
        let mut slots = vec![(0, 0); cameras.len()];
        let mut sizes: Vec<(u32, u32)> = cameras.iter().map(|(s, _)| *s).collect();
        sizes.sort_unstable();
        sizes.dedup();
        for size in sizes {
            let g = self.group(size)?;
            let idx: Vec<usize> = (0..cameras.len())
                .filter(|&i| cameras[i].0 == size)
                .collect();
            let views: Vec<CameraView> = idx.iter().map(|&i| cameras[i].1).collect();
            let (_, renderer, frames) = &mut self.by_size[g];
            renderer
                .render(&views, dynamic, frames)
                .map_err(|e| invalid("adapter", e.to_string()))?;
            for (p, &i) in idx.iter().enumerate() {
                slots[i] = (g, p);
            }
        }
        Ok(slots)
    }

    fn frame(&self, (g, p): FrameSlot) -> &Frame {
        &self.by_size[g].2[p]
    }

    fn adapter(&self) -> Option<AdapterReport> {
        self.by_size.first().map(|(_, r, _)| r.adapter().clone())
    }
}

/// A finished scenario run.
pub struct ScenarioRun {
    /// The scenario it ran.
    pub loaded: LoadedScenario,
    /// What happened.
    pub record: RunRecord,
    /// Building footprints, for the plot.
    pub footprints: Vec<[Vector2<f64>; 4]>,
    /// The adapter that rendered, if anything was rendered.
    pub adapter: Option<AdapterReport>,
    /// Image files written under `frames/`.
    pub frames_written: usize,
    /// A few rendered frames of the first rendered copy, with what the vision found.
    pub contact_sheet: Option<ContactSheet>,
    /// Camera images rendered in all.
    pub images_rendered: usize,
}

struct Copy {
    uav: usize,
    gating: MeasurementModel,
    tracker: AnyTracker,
    x: Vector4<f64>,
    gimbal: Gimbal,
    steps: Vec<StepRecord>,
    cost: f64,
}

/// The noise of one UAV at one step, shared by all its copies.
struct NoiseDraw {
    geolocation: Vector2<f64>,
    pixel: Vector2<f64>,
    attitude: Vector3<f64>,
}

/// Runs the scenario, saving frames when asked; `progress(k, steps)` is called after each
/// control step.
pub fn run_scenario(
    loaded: &LoadedScenario,
    adapter: &AdapterChoice,
    frames: Option<FrameOptions>,
    mut progress: impl FnMut(usize, usize),
) -> Result<ScenarioRun, RunError> {
    let s = &loaded.scenario;
    let motions = loaded.target_motions();
    let mut world = World::new(&loaded.scene, &motions, s.physics_dt_s)
        .map_err(|e| invalid("scenario", e.to_string()))?;
    let steps = (s.duration_s / s.ts_s + 1e-9).round() as usize;
    let t = &s.tracking;
    if let Some(r) = frames.as_ref().and_then(|f| f.rate_hz)
        && !(r.is_finite() && r > 0.0)
    {
        return Err(invalid(
            "frame-rate",
            format!("expected frames per second > 0, got {r}"),
        ));
    }

    let mut models = Vec::new();
    let mut designs = Vec::new();
    for u in &s.uavs {
        let model = UavModel::new(s.ts_s, u.max_accel_mps2, u.max_speed_mps)?;
        designs.push(lqr_design(model, t.q_diag, t.r_diag)?);
        models.push(model);
    }
    let mut copies = Vec::new();
    for &gating in &s.measurement {
        for (j, u) in s.uavs.iter().enumerate() {
            let params = loaded.tracker_params(j);
            for kind in &s.trackers {
                copies.push(Copy {
                    uav: j,
                    gating,
                    tracker: AnyTracker::new(*kind, &designs[j], &params)?,
                    x: Vector4::from(u.start),
                    gimbal: Gimbal::nadir(u.gimbal_max_rate_deg_s.to_radians()),
                    steps: Vec::with_capacity(steps),
                    cost: 0.0,
                });
            }
        }
    }
    let fovs: Vec<FovModel> = s
        .uavs
        .iter()
        .map(|u| FovModel {
            half_angle_rad: u.fov_half_angle_deg.to_radians(),
            min_altitude_m: u.altitude_band_m[0],
            max_altitude_m: u.altitude_band_m[1],
        })
        .collect();
    let intrinsics: Vec<Intrinsics> = s
        .uavs
        .iter()
        .map(|u| {
            Intrinsics::from_vertical_fov(
                u.camera.width_px,
                u.camera.height_px,
                u.camera.vertical_fov_deg.to_radians(),
            )
        })
        .collect();
    // One noise stream per UAV, drawn every step whether or not the target is seen.
    let mut rngs: Vec<StdRng> = (0..s.uavs.len())
        .map(|j| StdRng::seed_from_u64(s.seed ^ (j as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)))
        .collect();
    let geolocation_noise: Vec<Normal<f64>> = s
        .uavs
        .iter()
        .map(|u| Normal::new(0.0, u.noise_var_m2.sqrt()))
        .collect::<Result<_, _>>()
        .map_err(|e| invalid("scenario", e.to_string()))?;

    let rendering = s.measurement.contains(&MeasurementModel::Rendered) || frames.is_some();
    let mut renderers = Renderers {
        choice: adapter.clone(),
        by_size: Vec::new(),
        statics: if rendering {
            static_boxes(&loaded.scene, &world)
        } else {
            Vec::new()
        },
    };
    let writer = frames.as_ref().map(|_| FrameWriter::new());
    let mut next_frame = 0usize;
    let mut images_rendered = 0usize;
    let first_rendered = copies
        .iter()
        .position(|c| c.gating == MeasurementModel::Rendered);
    let mut sheet = first_rendered.map(|_| ContactSheet::new(steps));

    let mut truth = vec![Vec::with_capacity(steps); motions.len()];
    let centre_height = VEHICLE_SIZE_M[2] / 2.0;
    for k in 0..steps {
        world.advance_to(k as f64 * s.ts_s);
        for (i, tr) in truth.iter_mut().enumerate() {
            if let Some(state) = world.target_state(i) {
                tr.push(state);
            }
        }
        let draws: Vec<NoiseDraw> = rngs
            .iter_mut()
            .zip(&geolocation_noise)
            .map(|(r, n)| {
                let geolocation = Vector2::new(n.sample(r), n.sample(r));
                let mut z = || -> f64 { StandardNormal.sample(r) };
                NoiseDraw {
                    geolocation,
                    pixel: Vector2::new(z(), z()),
                    attitude: Vector3::new(z(), z(), z()),
                }
            })
            .collect();

        // Gimbals and the world-based visibility for every copy.
        let mut views = Vec::with_capacity(copies.len());
        for c in &mut copies {
            let u = &s.uavs[c.uav];
            let target = &truth[u.target][k];
            let centre = world.target_centre(u.target).unwrap_or_else(|| {
                Vector3::new(target.position[0], target.position[1], centre_height)
            });
            let a = Vector3::new(c.x[0], c.x[1], u.altitude_m);
            // Point at the tracker's estimate (the truth only with perfect pointing); before
            // there is one, at the scenario's hand-off cue, or straight down.
            let aim = if u.perfect_pointing {
                Some(centre)
            } else {
                c.tracker
                    .as_tracker()
                    .target_estimate()
                    .or(u.initial_aim_m.map(|p| Vector2::new(p[0], p[1])))
                    .map(|e| Vector3::new(e[0], e[1], centre_height))
            };
            c.gimbal
                .point_at(&a, &aim.unwrap_or(Vector3::new(a[0], a[1], 0.0)), s.ts_s);
            let camera = Camera {
                position: a,
                attitude: c.gimbal.angles,
                intrinsics: intrinsics[c.uav],
            };
            let (fov_visible, _) = ideal_fov(&fovs[c.uav], &a, &centre);
            let los = line_of_sight(&world, &camera, u.target, u.los_min_visible_fraction)
                .ok_or_else(|| invalid("scenario", "target vanished from the world"))?;
            views.push((a, fov_visible, los));
        }

        // Rendered copies: one frame each, all in as few submissions as there are camera sizes.
        let rendered_idx: Vec<usize> = (0..copies.len())
            .filter(|&i| copies[i].gating == MeasurementModel::Rendered)
            .collect();
        let rendered_slots = if rendered_idx.is_empty() {
            Vec::new()
        } else {
            let cams: Vec<_> = rendered_idx
                .iter()
                .map(|&i| {
                    let c = &copies[i];
                    let size = (intrinsics[c.uav].width_px, intrinsics[c.uav].height_px);
                    (
                        size,
                        camera_view(&views[i].0, &c.gimbal.angles, &intrinsics[c.uav]),
                    )
                })
                .collect();
            renderers.render(&cams, &vehicle_boxes(&world))?
        };
        images_rendered += rendered_slots.len();

        for (i, c) in copies.iter_mut().enumerate() {
            let u = &s.uavs[c.uav];
            let target = &truth[u.target][k];
            let (a, fov_visible, los) = views[i];
            let noise = &draws[c.uav];
            let mut detection = None;
            let mut rendered = None;
            let measurement = match c.gating {
                MeasurementModel::IdealFov => {
                    fov_visible.then(|| target.position + noise.geolocation)
                }
                MeasurementModel::LineOfSight => {
                    los.visible.then(|| target.position + noise.geolocation)
                }
                MeasurementModel::Always => Some(target.position + noise.geolocation),
                MeasurementModel::Rendered => {
                    let frame = rendered_idx
                        .iter()
                        .position(|&r| r == i)
                        .map(|p| renderers.frame(rendered_slots[p]))
                        .ok_or_else(|| invalid("scenario", "a rendered copy has no frame"))?;
                    let found: Option<Detection> = match u.detector {
                        DetectorKind::Ids => detect_id(
                            &frame.ids,
                            frame.width,
                            TARGET_ID_BASE + u.target as u32,
                            u.min_target_pixels,
                        ),
                        DetectorKind::Colour => detect_colour(
                            &frame.colour,
                            frame.width,
                            frame.height,
                            &ColourTest::default(),
                            u.min_target_pixels,
                        ),
                    };
                    rendered = Some(found.is_some());
                    let sensor = SensorNoise {
                        pixel_std_px: u.pixel_noise_std_px,
                        attitude_std_rad: u.attitude_noise_std_deg.to_radians(),
                    };
                    let measured = found.and_then(|d| {
                        // The vision reports a noisy centroid and noisy gimbal angles.
                        let px = d.centroid + noise.pixel * sensor.pixel_std_px;
                        let att = GimbalAngles {
                            yaw_rad: c.gimbal.angles.yaw_rad
                                + noise.attitude[0] * sensor.attitude_std_rad,
                            pitch_rad: c.gimbal.angles.pitch_rad
                                + noise.attitude[1] * sensor.attitude_std_rad,
                            roll_rad: c.gimbal.angles.roll_rad
                                + noise.attitude[2] * sensor.attitude_std_rad,
                        };
                        let g = geolocate_with_covariance(
                            &a,
                            &att,
                            &intrinsics[c.uav],
                            &Point2::from(px.coords),
                            u.target_height_m,
                            &sensor,
                        );
                        detection = Some(DetectionRecord {
                            pixels: d.pixel_count,
                            centroid: d.centroid.coords,
                            covariance: g.map(|g| g.covariance),
                        });
                        g.map(|g| g.position + noise.geolocation)
                    });
                    if detection.is_none()
                        && let Some(d) = found
                    {
                        detection = Some(DetectionRecord {
                            pixels: d.pixel_count,
                            centroid: d.centroid.coords,
                            covariance: None,
                        });
                    }
                    if Some(i) == first_rendered
                        && let Some(sheet) = &mut sheet
                    {
                        sheet.offer(k, frame, found.as_ref());
                    }
                    measured
                }
            };
            // A rendered measurement carries its geolocation covariance, plus the optional
            // geolocation-level noise added on top.
            let covariance = detection
                .and_then(|d| d.covariance)
                .filter(|_| measurement.is_some())
                .map(|cov| cov + nalgebra::Matrix2::identity() * u.noise_var_m2);
            let tracker = c.tracker.as_tracker();
            let commanded = tracker.step_with_covariance(&c.x, measurement, covariance);
            let st = models[c.uav].step(&c.x, &commanded);
            c.cost += stage_cost(&designs[c.uav], &c.x, target, &st.applied_accel);
            c.steps.push(StepRecord {
                uav: c.x,
                measurement,
                visibility: Some(Visibility {
                    ideal_fov: fov_visible,
                    line_of_sight: los.visible,
                    los_fraction: los.visible_fraction,
                    rendered,
                }),
                detection,
                commanded,
                applied: st.applied_accel,
                accel_saturated: st.accel_saturated,
                speed_saturated: st.speed_saturated,
                estimate: tracker.target_estimate(),
                error_m: (Vector2::new(c.x[0], c.x[1]) - target.position).norm(),
            });
            c.x = st.state;
        }

        if let (Some(opts), Some(writer)) = (&frames, &writer) {
            // Each UAV's first copy is the one filmed: its state and input of this step, its
            // gimbal held through the period.
            let period = 1.0 / opts.rate_hz.unwrap_or(1.0 / s.ts_s);
            let t0 = k as f64 * s.ts_s;
            loop {
                let tf = next_frame as f64 * period;
                if tf >= t0 + s.ts_s - 1e-9 || tf >= s.duration_s - 1e-9 {
                    break;
                }
                world.advance_to(tf);
                let tau = (tf - t0).max(0.0);
                let cams: Vec<_> = (0..s.uavs.len())
                    .map(|j| {
                        let c = &copies[j * s.trackers.len()];
                        let r = &c.steps[k];
                        let p = Vector2::new(r.uav[0], r.uav[1])
                            + Vector2::new(r.uav[2], r.uav[3]) * tau
                            + r.applied * (tau * tau / 2.0);
                        let pos = Vector3::new(p[0], p[1], s.uavs[j].altitude_m);
                        (
                            (intrinsics[j].width_px, intrinsics[j].height_px),
                            camera_view(&pos, &c.gimbal.angles, &intrinsics[j]),
                        )
                    })
                    .collect();
                let slots = renderers.render(&cams, &vehicle_boxes(&world))?;
                images_rendered += slots.len();
                for (j, slot) in slots.into_iter().enumerate() {
                    let frame = renderers.frame(slot).clone();
                    let dir = opts.dir.join(format!("uav{j}"));
                    if opts.kinds == FrameKinds::Ids {
                        writer
                            .ids(dir.join("ids").join(format!("{next_frame:06}.png")), &frame)
                            .map_err(|e| invalid("frames", e))?;
                    }
                    writer
                        .colour(dir.join(format!("{next_frame:06}.png")), frame)
                        .map_err(|e| invalid("frames", e))?;
                }
                next_frame += 1;
            }
        }
        progress(k + 1, steps);
    }
    let frames_written = match writer {
        Some(w) => w.finish().map_err(|e| invalid("frames", e))?,
        None => 0,
    };
    let footprints = world.buildings().iter().map(|b| b.corners()).collect();
    let trackers = copies
        .into_iter()
        .map(|mut c| TrackerRun {
            name: c.tracker.as_tracker().name().to_string(),
            uav: c.uav,
            target: s.uavs[c.uav].target,
            gating: Some(c.gating.name()),
            data_guided: c.tracker.report(),
            steps: c.steps,
            cost: c.cost,
        })
        .collect();
    Ok(ScenarioRun {
        loaded: loaded.clone(),
        record: RunRecord { truth, trackers },
        footprints,
        adapter: renderers.adapter(),
        frames_written,
        contact_sheet: sheet,
        images_rendered,
    })
}

/// The content of `summary.json` for a scenario run.
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioSummary {
    /// "scenario".
    pub mode: &'static str,
    /// The skytrack version that wrote it.
    pub skytrack_version: &'static str,
    /// Where the scenario came from.
    pub scenario_file: String,
    /// Echo of the scenario (includes the seed).
    pub scenario: Scenario,
    /// Scene name.
    pub scene: String,
    /// Number of buildings in the scene.
    pub buildings: usize,
    /// Number of control steps.
    pub steps: usize,
    /// The adapter that rendered (absent when nothing was rendered).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub renderer: Option<RendererSummary>,
    /// Camera images rendered (measurements and saved frames).
    pub images_rendered: usize,
    /// Image files written under `frames/`.
    pub frames_written: usize,
    /// One entry per (measurement model, UAV, tracker) copy, with its visibility shares.
    pub trackers: Vec<TrackerSummary>,
}

/// The adapter in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RendererSummary {
    /// Adapter name.
    pub adapter: String,
    /// Backend.
    pub backend: String,
    /// Device type.
    pub device_type: String,
    /// Driver.
    pub driver: String,
}

impl ScenarioRun {
    /// The run's metrics.
    pub fn summary(&self) -> ScenarioSummary {
        ScenarioSummary {
            mode: "scenario",
            skytrack_version: env!("CARGO_PKG_VERSION"),
            scenario_file: self.loaded.source_name.clone(),
            scenario: self.loaded.scenario.clone(),
            scene: self.loaded.scene.name.clone(),
            buildings: self.footprints.len(),
            steps: self.record.truth.first().map_or(0, Vec::len),
            renderer: self.adapter.as_ref().map(|a| RendererSummary {
                adapter: a.name.clone(),
                backend: a.backend.clone(),
                device_type: a.device_type.clone(),
                driver: a.driver.clone(),
            }),
            images_rendered: self.images_rendered,
            frames_written: self.frames_written,
            trackers: self.record.summaries(),
        }
    }

    /// Writes steps.csv, summary.json, the plots and (for rendered runs) the contact sheet.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, RunError> {
        let s = &self.loaded.scenario;
        let gating: Vec<&str> = s.measurement.iter().map(|m| m.name()).collect();
        let title = format!(
            "{} scene, {} measurements, seed {}",
            self.loaded.scene.name,
            gating.join(" / "),
            s.seed
        );
        let mut files = self
            .record
            .write(dir, &self.summary(), &title, &self.footprints)?;
        if let Some(sheet) = &self.contact_sheet {
            let path = dir.join("contact_sheet.png");
            sheet.write(&path).map_err(|reason| WriteError::Plot {
                path: path.clone(),
                reason,
            })?;
            files.push(path);
        }
        Ok(files)
    }
}
