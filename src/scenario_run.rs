//! The physics-backed closed loop of a scenario, in analytic measurement mode: the Rapier world
//! moves the targets; each step every UAV copy points its gimbal, all visibility models are
//! evaluated, and the scenario's model decides whether the tracker gets truth + noise or nothing.
//!
//! Every tracker flies its own copy of every UAV, so copies share the target motion and the
//! noise draws (one seeded stream per UAV), while each copy's visibility follows its own path.

use std::path::{Path, PathBuf};

use nalgebra::{Vector2, Vector3, Vector4};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};
use serde::Serialize;
use skytrack_control::uav::UavModel;
use skytrack_sim::visibility::{Camera, FovModel, Gimbal, ideal_fov, line_of_sight};
use skytrack_sim::world::{VEHICLE_SIZE_M, World};
use skytrack_vision::camera::Intrinsics;

use skytrack_render::{AdapterChoice, AdapterReport, Renderer};

use crate::analytic::{RunError, invalid};
use crate::frames::{FrameKinds, FrameWriter, camera_view, static_boxes, vehicle_boxes};
use crate::record::{
    AnyTracker, RunRecord, StepRecord, TrackerRun, TrackerSummary, Visibility, WriteError,
    lqr_design,
};
use crate::scenario::{LoadedScenario, MeasurementModel, Scenario};

/// What images to save while running.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameOptions {
    /// The `frames/` folder of the run.
    pub dir: PathBuf,
    /// Colour only, or colour and ids.
    pub kinds: FrameKinds,
    /// Frames per second of simulated time; `None`: one per control period.
    pub rate_hz: Option<f64>,
    /// Which adapter renders.
    pub adapter: AdapterChoice,
}

/// The renderers of a run (one per distinct image size) and the frames they have written.
struct FrameSink {
    options: FrameOptions,
    /// (image size, renderer, indices of the UAVs with that camera size).
    renderers: Vec<((u32, u32), Renderer, Vec<usize>)>,
    writer: FrameWriter,
    next: usize,
    rendered: usize,
}

impl FrameSink {
    fn new(
        options: FrameOptions,
        s: &Scenario,
        loaded: &LoadedScenario,
        world: &World,
    ) -> Result<Self, RunError> {
        if let Some(r) = options.rate_hz
            && !(r.is_finite() && r > 0.0)
        {
            return Err(invalid(
                "frame-rate",
                format!("expected frames per second > 0, got {r}"),
            ));
        }
        let mut renderers: Vec<((u32, u32), Renderer, Vec<usize>)> = Vec::new();
        for (j, u) in s.uavs.iter().enumerate() {
            let size = (u.camera.width_px, u.camera.height_px);
            match renderers.iter_mut().find(|(sz, _, _)| *sz == size) {
                Some((_, _, uavs)) => uavs.push(j),
                None => {
                    let mut r = Renderer::new(&options.adapter, size.0, size.1)
                        .map_err(|e| invalid("frames", e.to_string()))?;
                    r.set_static(&static_boxes(&loaded.scene, world));
                    renderers.push((size, r, vec![j]));
                }
            }
        }
        Ok(Self {
            options,
            renderers,
            writer: FrameWriter::new(),
            next: 0,
            rendered: 0,
        })
    }

    fn adapter(&self) -> Option<AdapterReport> {
        self.renderers.first().map(|(_, r, _)| r.adapter().clone())
    }

    /// Renders the frames due in [t0, t0 + Ts): the world advanced to each frame time, every
    /// UAV's reference copy moved along (2.1) with its held input, its gimbal held.
    fn render_period(
        &mut self,
        world: &mut World,
        t0: f64,
        s: &Scenario,
        poses: &[(
            Vector4<f64>,
            Vector2<f64>,
            skytrack_vision::camera::GimbalAngles,
        )],
        intrinsics: &[Intrinsics],
    ) -> Result<(), RunError> {
        let period = 1.0 / self.options.rate_hz.unwrap_or(1.0 / s.ts_s);
        let mut frames = Vec::new();
        loop {
            let t = self.next as f64 * period;
            if t >= t0 + s.ts_s - 1e-9 || t >= s.duration_s - 1e-9 {
                return Ok(());
            }
            world.advance_to(t);
            let tau = (t - t0).max(0.0);
            let dynamic = vehicle_boxes(world);
            for (_, renderer, uavs) in &mut self.renderers {
                let cams: Vec<_> = uavs
                    .iter()
                    .map(|&j| {
                        let (x, u, att) = &poses[j];
                        let p = Vector2::new(x[0], x[1])
                            + Vector2::new(x[2], x[3]) * tau
                            + u * (tau * tau / 2.0);
                        camera_view(
                            &Vector3::new(p[0], p[1], s.uavs[j].altitude_m),
                            att,
                            &intrinsics[j],
                        )
                    })
                    .collect();
                renderer
                    .render(&cams, &dynamic, &mut frames)
                    .map_err(|e| invalid("frames", e.to_string()))?;
                for (&j, frame) in uavs.iter().zip(frames.drain(..)) {
                    let dir = self.options.dir.join(format!("uav{j}"));
                    if self.options.kinds == FrameKinds::Ids {
                        self.writer
                            .ids(
                                dir.join("ids").join(format!("{:06}.png", self.next)),
                                &frame,
                            )
                            .map_err(|e| invalid("frames", e))?;
                    }
                    self.writer
                        .colour(dir.join(format!("{:06}.png", self.next)), frame)
                        .map_err(|e| invalid("frames", e))?;
                    self.rendered += 1;
                }
            }
            self.next += 1;
        }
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
    /// The adapter that rendered the frames, if any were rendered.
    pub adapter: Option<AdapterReport>,
    /// Image files written.
    pub frames_written: usize,
}

struct Copy {
    uav: usize,
    tracker: AnyTracker,
    x: Vector4<f64>,
    gimbal: Gimbal,
    steps: Vec<StepRecord>,
    cost: f64,
}

/// Runs the scenario, saving frames when asked; `progress(k, steps)` is called after each
/// control step.
pub fn run_scenario(
    loaded: &LoadedScenario,
    frames: Option<FrameOptions>,
    mut progress: impl FnMut(usize, usize),
) -> Result<ScenarioRun, RunError> {
    let s = &loaded.scenario;
    let motions = loaded.target_motions();
    let mut world = World::new(&loaded.scene, &motions, s.physics_dt_s)
        .map_err(|e| invalid("scenario", e.to_string()))?;
    let steps = (s.duration_s / s.ts_s + 1e-9).round() as usize;
    let t = &s.tracking;

    let mut models = Vec::new();
    let mut designs = Vec::new();
    let mut copies = Vec::new();
    for (j, u) in s.uavs.iter().enumerate() {
        let model = UavModel::new(s.ts_s, u.max_accel_mps2, u.max_speed_mps)?;
        let design = lqr_design(model, t.q_diag, t.r_diag)?;
        let params = loaded.tracker_params(j);
        for kind in &s.trackers {
            copies.push(Copy {
                uav: j,
                tracker: AnyTracker::new(*kind, &design, &params)?,
                x: Vector4::from(u.start),
                gimbal: Gimbal::nadir(u.gimbal_max_rate_deg_s.to_radians()),
                steps: Vec::with_capacity(steps),
                cost: 0.0,
            });
        }
        models.push(model);
        designs.push(design);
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
    let noises: Vec<Normal<f64>> = s
        .uavs
        .iter()
        .map(|u| Normal::new(0.0, u.noise_var_m2.sqrt()))
        .collect::<Result<_, _>>()
        .map_err(|e| invalid("scenario", e.to_string()))?;

    let mut sink = match frames {
        Some(f) => Some(FrameSink::new(f, s, loaded, &world)?),
        None => None,
    };
    let mut truth = vec![Vec::with_capacity(steps); motions.len()];
    let centre_height = VEHICLE_SIZE_M[2] / 2.0;
    for k in 0..steps {
        world.advance_to(k as f64 * s.ts_s);
        for (i, tr) in truth.iter_mut().enumerate() {
            if let Some(state) = world.target_state(i) {
                tr.push(state);
            }
        }
        let noise: Vec<Vector2<f64>> = rngs
            .iter_mut()
            .zip(&noises)
            .map(|(r, n)| Vector2::new(n.sample(r), n.sample(r)))
            .collect();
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
            let aim = aim.unwrap_or(Vector3::new(a[0], a[1], 0.0));
            c.gimbal.point_at(&a, &aim, s.ts_s);
            let camera = Camera {
                position: a,
                attitude: c.gimbal.angles,
                intrinsics: intrinsics[c.uav],
            };
            let (fov_visible, _) = ideal_fov(&fovs[c.uav], &a, &centre);
            let los = line_of_sight(&world, &camera, u.target, u.los_min_visible_fraction)
                .ok_or_else(|| invalid("scenario", "target vanished from the world"))?;
            let measured = match s.measurement {
                MeasurementModel::IdealFov => fov_visible,
                MeasurementModel::LineOfSight => los.visible,
                MeasurementModel::Always => true,
            };
            let measurement = measured.then(|| target.position + noise[c.uav]);
            let tracker = c.tracker.as_tracker();
            let commanded = tracker.step(&c.x, measurement);
            let st = models[c.uav].step(&c.x, &commanded);
            let design = &designs[c.uav];
            let e = c.x
                - Vector4::new(
                    target.position[0],
                    target.position[1],
                    target.velocity[0],
                    target.velocity[1],
                );
            c.cost += (e.transpose() * &design.q * e)[0]
                + (st.applied_accel.transpose() * &design.r * st.applied_accel)[0];
            c.steps.push(StepRecord {
                uav: c.x,
                measurement,
                visibility: Some(Visibility {
                    ideal_fov: fov_visible,
                    line_of_sight: los.visible,
                    los_fraction: los.visible_fraction,
                }),
                commanded,
                applied: st.applied_accel,
                accel_saturated: st.accel_saturated,
                speed_saturated: st.speed_saturated,
                estimate: tracker.target_estimate(),
                error_m: (Vector2::new(c.x[0], c.x[1]) - target.position).norm(),
            });
            c.x = st.state;
        }
        if let Some(sink) = &mut sink {
            // Each UAV's first tracker copy is the one filmed: its state and input of this step.
            let poses: Vec<_> = (0..s.uavs.len())
                .map(|j| {
                    let c = &copies[j * s.trackers.len()];
                    let r = c.steps[k];
                    (r.uav, r.applied, c.gimbal.angles)
                })
                .collect();
            sink.render_period(&mut world, k as f64 * s.ts_s, s, &poses, &intrinsics)?;
        }
        progress(k + 1, steps);
    }
    let (adapter, frames_written) = match sink {
        Some(sink) => {
            let adapter = sink.adapter();
            let rendered = sink.rendered;
            let written = sink.writer.finish().map_err(|e| invalid("frames", e))?;
            debug_assert!(written >= rendered);
            (adapter, written)
        }
        None => (None, 0),
    };
    let footprints = world.buildings().iter().map(|b| b.corners()).collect();
    let trackers = copies
        .into_iter()
        .map(|mut c| TrackerRun {
            name: c.tracker.as_tracker().name().to_string(),
            uav: c.uav,
            target: s.uavs[c.uav].target,
            data_guided: c.tracker.report(),
            steps: c.steps,
            cost: c.cost,
        })
        .collect();
    Ok(ScenarioRun {
        loaded: loaded.clone(),
        record: RunRecord { truth, trackers },
        footprints,
        adapter,
        frames_written,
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
    /// The adapter that rendered frames (absent when nothing was rendered).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub renderer: Option<RendererSummary>,
    /// Image files written under `frames/`.
    pub frames_written: usize,
    /// One entry per (UAV, tracker) copy, with its visibility shares.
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
            frames_written: self.frames_written,
            trackers: self.record.summaries(),
        }
    }

    /// Writes steps.csv, summary.json and the plots into `dir`.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, RunError> {
        let summary = serde_json::to_value(self.summary()).map_err(|e| WriteError::Io {
            path: dir.join("summary.json"),
            source: e.into(),
        })?;
        let s = &self.loaded.scenario;
        let gating = match s.measurement {
            MeasurementModel::IdealFov => "ideal-FOV",
            MeasurementModel::LineOfSight => "line-of-sight",
            MeasurementModel::Always => "no",
        };
        let title = format!(
            "{} scene, {gating} gating, seed {}",
            self.loaded.scene.name, s.seed
        );
        Ok(self.record.write(dir, &summary, &title, &self.footprints)?)
    }
}
