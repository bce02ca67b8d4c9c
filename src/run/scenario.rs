//! The physics-backed closed loop of a scenario.
//!
//! Every tracker flies its own copy of every UAV under every measurement model of the scenario.
//! Copies are grouped, not indexed: a `Fleet` holds one `ModelCopies` per measurement model,
//! each holding one `UavCopies` per UAV with that UAV's copy for every tracker; a tracker's
//! copies of all UAVs are its team (the group that would exchange data in cooperative tracking). Copies share the target motion
//! and the noise draws (one seeded stream per UAV), while each copy's visibility follows its own
//! flight.
//!
//! One control step k is a sequence of stages, each a function below; stages 1–6 are
//! [`ScenarioRun::sense`], 7–8 [`ScenarioRun::act`] (whoever steps the loop may look between):
//! 1. `advance_world` — Rapier steps the targets to t_k; their true states are logged;
//! 2. `draw_noise` — each UAV's noise stream draws this step's noise (whether or not used);
//! 3. `point_gimbals` — each copy's gimbal turns toward its tracker's estimate;
//! 4. `sense_visibility` — ideal FOV and ray-traced line of sight for every copy;
//! 5. `render_views` — the rendered copies' camera frames, all in one renderer call;
//! 6. `measure_all` (`run::measure`) — what each copy's measurement model gives: truth + noise
//!    when its gating model says visible, or detection and flat-Earth geolocation (2.7) in the
//!    frame; all of it through one chokepoint, anything else is a gap with a reason;
//! 7. `track` — each copy's tracker and UAV model advance (`UavCopy::advance`), and the
//!    step is recorded with its visibility, detection and gap reason;
//! 8. `FilmRoll::film` (`run::film`) — each UAV's filmed copy renders the frames due in the
//!    period, to the sink.
//!
//! The copies themselves (the fleet, each copy's gimbal and gate) are in `run::fleet`.

use std::borrow::Borrow;

use nalgebra::{Vector2, Vector3};
use rand::rngs::StdRng;
use skytrack_control::team::TeamConsensus;
use skytrack_render::{BoxInstance, CameraView, Frame, Images, Renderer};
use skytrack_sim::motion::TargetState;
use skytrack_sim::visibility::{Camera, ideal_fov, line_of_sight};

use super::copy::UavCopy;
use skytrack_sim::world::{VEHICLE_SIZE_M, VehicleRef, World};
use skytrack_vision::camera::{Distortion, GimbalAngles, Intrinsics};

use super::budget::Cost;
use super::contact_sheet::ContactSheet;
use super::error::RunError;
use super::external::TrackerChoice;
use super::film::FilmRoll;
use super::fleet::{Fleet, NoiseDraw, Rendering, Sensed, TargetNow, camera_position};
use super::measure::{Measured, measure_all};
use super::noise::{draw_drops, gaussian};
use super::options::RunOptions;
use super::record::{RunRecord, SensedStep, TeamReport, Visibility};
use super::scene_render::{camera_view, set_statics, vehicle_boxes};
use crate::scenario::{DetectorKind, MeasurementModel, Scenario, Team, TrackerKind};

/// Runs the scenario. Checks the budget first; renders only if a model or the frames need it.
pub fn scenario(s: &Scenario, options: &RunOptions) -> Result<RunRecord, RunError> {
    let mut run = ScenarioRun::new(s, options.clone())?;
    while !run.is_finished() {
        run.step()?;
    }
    Ok(run.finish())
}

/// A scenario run in progress, stepped one control period at a time ([`ScenarioRun::step`]);
/// [`scenario`] is this to the end. `S` is how the scenario is held (borrowed, or shared).
pub struct ScenarioRun<S: Borrow<Scenario>> {
    s: S,
    options: RunOptions,
    trackers: Vec<TrackerChoice>,
    world: World,
    fleet: Fleet,
    rendering: Option<Rendering>,
    /// One noise stream per UAV, drawn every step whether or not the target is seen.
    rngs: Vec<StdRng>,
    sheet: Option<ContactSheet>,
    /// Whether every step's frames need colour (a colour or external detector); otherwise only
    /// the contact sheet's steps render colour, and the rest ids alone.
    colour_every_step: bool,
    truth: Vec<Vec<TargetState>>,
    /// One protocol per team (a target's UAVs) and measurement model.
    teams: Vec<(MeasurementModel, Team, TeamConsensus)>,
    /// The one message-drop stream.
    drops: StdRng,
    film_roll: Option<FilmRoll>,
    /// Step k sensed and not yet acted on: the targets' states and every copy's measurement.
    sensed: Option<(Vec<TargetNow>, Vec<Measured>)>,
    /// The next step's index.
    k: usize,
}

impl<S: Borrow<Scenario>> ScenarioRun<S> {
    /// Builds the world, the copies and (if a model or the frames need one) the renderer;
    /// checks the budget first.
    pub fn new(s: S, options: RunOptions) -> Result<Self, RunError> {
        let sc = s.borrow();
        let trackers = options.trackers(sc.trackers())?;
        let frames = options.frames.clone();
        let cost = Cost::of_scenario_flying(
            sc,
            trackers.len(),
            frames.as_ref().map(|f| (f.kinds, f.rate_hz)),
        )?;
        options.budget.check(&cost)?;
        let traffic: Vec<_> = sc.distractors.iter().map(|d| d.motion.clone()).collect();
        let world = World::with_traffic(&sc.scene, &sc.targets, &traffic, sc.timing.physics_dt_s)
            .map_err(RunError::World)?;
        let fleet = Fleet::new(sc, &trackers)?;
        let needs_renderer = sc.models().contains(&MeasurementModel::Rendered) || frames.is_some();
        let rendering = if needs_renderer {
            Some(start_renderer(sc, &world, &options)?)
        } else {
            None
        };
        let mut teams = Vec::new();
        for &model in sc.models() {
            for team in &sc.teams {
                let protocol = team.protocol().map_err(RunError::Tracker)?;
                teams.push((model, team.clone(), protocol));
            }
        }
        let steps = sc.steps();
        Ok(Self {
            rngs: (0..sc.uavs.len())
                .map(|j| sc.streams().uav_noise(j))
                .collect(),
            // The contact sheet shows the first rendered copy in record order.
            sheet: sc
                .models()
                .contains(&MeasurementModel::Rendered)
                .then(|| ContactSheet::new(steps)),
            colour_every_step: options.detector.is_some()
                || sc.uavs.iter().any(|u| u.detector == DetectorKind::Colour),
            truth: vec![Vec::with_capacity(steps); sc.targets.len()],
            drops: sc.streams().message_drops(),
            film_roll: frames.map(|request| FilmRoll {
                request,
                next_frame: 0,
                images: 0,
            }),
            sensed: None,
            k: 0,
            trackers,
            world,
            fleet,
            rendering,
            teams,
            options,
            s,
        })
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        self.s.borrow()
    }

    /// Steps done.
    pub fn steps_done(&self) -> usize {
        self.k
    }

    /// Whether every step is done.
    pub fn is_finished(&self) -> bool {
        self.k >= self.scenario().steps()
    }

    /// The copies, in record order (model, UAV, tracker).
    pub fn copies(&self) -> impl Iterator<Item = &UavCopy> {
        self.fleet.copies().map(|(_, c)| &c.copy)
    }

    /// The camera of copy `index` (record order) as it is now: at the UAV's position, its
    /// gimbal as last pointed.
    pub fn camera(&self, index: usize) -> Option<Camera> {
        let (_, c) = self.fleet.copies().nth(index)?;
        let u = &self.scenario().uavs[c.copy.of().uav];
        Some(Camera {
            position: camera_position(c, u),
            attitude: c.gimbal.angles,
            intrinsics: u.intrinsics,
        })
    }

    /// Target `target`'s true state at step `k`.
    pub fn truth(&self, target: usize, k: usize) -> Option<&TargetState> {
        self.truth.get(target)?.get(k)
    }

    /// Where pixel `pixel` (px, x right, y down) of copy `index`'s camera lands on the ground
    /// by (2.7), with its first-order covariance under the UAV's sensor noise; `None` where the
    /// ray misses the ground (or there is no such copy).
    pub fn geolocate(
        &self,
        index: usize,
        pixel: Vector2<f64>,
    ) -> Option<skytrack_vision::geolocate::Geolocation> {
        let camera = self.camera(index)?;
        let of = self.copies().nth(index)?.of();
        let u = &self.scenario().uavs[of.uav];
        skytrack_vision::geolocate::geolocate_with_covariance(
            &camera.position,
            &camera.attitude,
            &camera.intrinsics,
            &nalgebra::Point2::from(pixel),
            u.target_height_m,
            &u.sensor,
        )
    }

    /// Renders `images` of what copy `index`'s camera sees now (starting a renderer if the
    /// run has none).
    pub fn render(&mut self, index: usize, images: Images) -> Result<(Frame, Camera), RunError> {
        let camera = self.camera(index).ok_or(RunError::NoCopy { index })?;
        let r = match self.rendering.take() {
            Some(r) => self.rendering.insert(r),
            None => {
                self.rendering
                    .insert(start_renderer(self.s.borrow(), &self.world, &self.options)?)
            }
        };
        let view = camera_view(&camera.position, &camera.attitude, &camera.intrinsics);
        let mut frames = Vec::with_capacity(1);
        r.renderer.set_images(images);
        r.renderer
            .render(
                &[view],
                &vehicle_boxes(&self.world, self.s.borrow()),
                &mut frames,
            )
            .map_err(RunError::Render)?;
        r.images += 1;
        match frames.pop() {
            Some(frame) => Ok((frame, camera)),
            None => Err(RunError::NoCopy { index }),
        }
    }

    /// Copy `index`'s camera as a render view of `width_px` × `height_px` with the camera's
    /// vertical field of view (the focal length scaled with the height; no lens distortion).
    pub fn view_at(&self, index: usize, width_px: u32, height_px: u32) -> Option<CameraView> {
        let camera = self.camera(index)?;
        let own = camera.intrinsics;
        let intrinsics = Intrinsics {
            width_px,
            height_px,
            focal_px: own.focal_px * f64::from(height_px) / f64::from(own.height_px),
            distortion: Distortion::default(),
        };
        Some(camera_view(&camera.position, &camera.attitude, &intrinsics))
    }

    /// Sets `renderer`'s static scene to this run's: boxes and prism meshes.
    pub fn set_statics(&self, renderer: &mut Renderer) {
        set_statics(renderer, &self.scenario().scene, &self.world);
    }

    /// The vehicles (targets and traffic) where they are now, as the renderer's moving boxes.
    pub fn moving_boxes(&self) -> Vec<BoxInstance> {
        vehicle_boxes(&self.world, self.scenario())
    }

    /// One control step k (the stages of the module doc): [`ScenarioRun::sense`], then
    /// [`ScenarioRun::act`].
    pub fn step(&mut self) -> Result<(), RunError> {
        self.sense()?;
        self.act()
    }

    /// Stages 1–6 of step k: the world advances to t_k and every copy senses and measures.
    /// Does nothing when step k is sensed already; the copies act on it in [`ScenarioRun::act`].
    pub fn sense(&mut self) -> Result<(), RunError> {
        if self.sensed.is_some() {
            return Ok(());
        }
        let s = self.s.borrow();
        let (k, steps) = (self.k, s.steps());
        if k >= steps {
            return Err(RunError::Finished { steps });
        }
        self.options.check_cancel(k, steps)?;
        let now = advance_world(&mut self.world, s, k)?;
        for (tr, n) in self.truth.iter_mut().zip(&now) {
            tr.push(n.state);
        }
        let draws = draw_noise(&mut self.rngs, s);
        point_gimbals(&mut self.fleet, s, &now);
        sense_visibility(&mut self.fleet, s, &self.world, &now)?;
        if let Some(r) = &mut self.rendering {
            let colour = self.colour_every_step || self.sheet.as_ref().is_some_and(|c| c.wants(k));
            r.renderer.set_images(Images {
                colour,
                depth: false,
            });
            render_views(&mut self.fleet, s, &self.world, r)?;
        }
        let measured = measure_all(
            &mut self.fleet,
            s,
            &now,
            &draws,
            self.rendering.as_ref(),
            self.sheet.as_mut(),
            self.options.detector.as_deref(),
            k,
        )?;
        self.sensed = Some((now, measured));
        Ok(())
    }

    /// What copy `index` sensed at step k, sensed and not yet acted on (`None` otherwise).
    pub fn sensed(&self, index: usize) -> Option<SensedStep> {
        let (_, measured) = self.sensed.as_ref()?;
        let m = measured.get(index)?;
        let (_, c) = self.fleet.copies().nth(index)?;
        Some(SensedStep {
            measurement: m.measurement,
            visibility: c.sensed.as_ref().map(|v| visibility(v, m.rendered)),
        })
    }

    /// Stages 7–8 of step k (sensing it first if that is not done): every copy's tracker and
    /// UAV advance, teams exchange, frames are filmed; then k + 1 is next.
    pub fn act(&mut self) -> Result<(), RunError> {
        self.sense()?;
        let Some((now, measured)) = self.sensed.take() else {
            return Err(RunError::Finished {
                steps: self.scenario().steps(),
            });
        };
        let s = self.s.borrow();
        let (k, steps) = (self.k, s.steps());
        track(&mut self.fleet, &now, measured)?;
        let team_tracker = self
            .trackers
            .iter()
            .position(|t| t.id().is(TrackerKind::Dg2Team));
        exchange(
            &mut self.fleet,
            s,
            team_tracker,
            &mut self.teams,
            &mut self.drops,
            k,
        )?;
        if let (Some(roll), Some(r)) = (&mut self.film_roll, &mut self.rendering) {
            roll.film(&self.fleet, s, &mut self.world, r, k, &self.options)?;
        }
        self.k += 1;
        self.options.report(k + 1, steps);
        Ok(())
    }

    /// The record of the steps done.
    pub fn finish(self) -> RunRecord {
        let s = self.s.borrow();
        RunRecord {
            truth: self.truth,
            copies: self.fleet.finish(),
            buildings: self
                .world
                .buildings()
                .iter()
                .map(|b| b.corners().to_vec())
                .chain(
                    self.world
                        .prisms()
                        .iter()
                        .map(|p| p.footprint.outer().to_vec()),
                )
                .collect(),
            courtyards: (self.world.prisms().iter())
                .flat_map(|p| p.footprint.holes().iter().cloned())
                .collect(),
            adapter: self
                .rendering
                .as_ref()
                .map(|r| r.renderer.adapter().clone()),
            images_rendered: self.rendering.as_ref().map_or(0, |r| r.images),
            frame_images: self.film_roll.map_or(0, |f| f.images),
            contact_sheet: self.sheet,
            transient_steps: s.transient_steps,
            external_detector: self.options.detector.as_ref().map(|d| d.name().to_string()),
            footprints_m: s
                .uavs
                .iter()
                .map(|u| u.fov.footprint_radius_m(u.altitude_m))
                .collect(),
            teams: self
                .teams
                .into_iter()
                .map(|(model, team, protocol)| {
                    TeamReport::of(&protocol, team.target, team.members, Some(model.name()))
                })
                .collect(),
        }
    }
}

/// The renderer with the scenario's look and static scene, every UAV's camera checked.
fn start_renderer(
    s: &Scenario,
    world: &World,
    options: &RunOptions,
) -> Result<Rendering, RunError> {
    let mut renderer = Renderer::with_look(&options.adapter, s.look()).map_err(RunError::Render)?;
    for (j, u) in s.uavs.iter().enumerate() {
        let (w, h) = (u.intrinsics.width_px, u.intrinsics.height_px);
        let view = camera_view(&Vector3::zeros(), &GimbalAngles::default(), &u.intrinsics);
        renderer
            .check_camera(&view)
            .map_err(|source| RunError::Camera {
                uav: j,
                width: w,
                height: h,
                source,
            })?;
    }
    set_statics(&mut renderer, &s.scene, world);
    Ok(Rendering {
        renderer,
        frames: Vec::new(),
        images: 0,
    })
}

/// Stage 1: steps the world to t_k and reads every target's true state; a target that fell off
/// the ground stops the run.
fn advance_world(world: &mut World, s: &Scenario, k: usize) -> Result<Vec<TargetNow>, RunError> {
    let t = k as f64 * s.ts_s();
    world.advance_to(t);
    (0..s.targets.len())
        .map(|i| {
            let now = world
                .target_state(i)
                .zip(world.target_centre(i))
                .filter(|(_, c)| c[2] > -VEHICLE_SIZE_M[2])
                .map(|(state, centre)| TargetNow { state, centre });
            now.ok_or(RunError::OffGround {
                target: i,
                t_s: t,
                half_x: s.scene.ground_size_m[0] / 2.0,
                half_y: s.scene.ground_size_m[1] / 2.0,
            })
        })
        .collect()
}

/// Stage 2: this step's noise for every UAV.
fn draw_noise(rngs: &mut [StdRng], s: &Scenario) -> Vec<NoiseDraw> {
    rngs.iter_mut()
        .zip(&s.uavs)
        .map(|(r, u)| {
            let sigma = u.noise_var_m2.sqrt();
            let geolocation = Vector2::new(gaussian(r, sigma), gaussian(r, sigma));
            let mut z = || gaussian(r, 1.0);
            NoiseDraw {
                geolocation,
                pixel: Vector2::new(z(), z()),
                attitude: Vector3::new(z(), z(), z()),
            }
        })
        .collect()
}

/// Stage 3: every gimbal turns toward its tracker's estimate (the truth only with perfect
/// pointing); before there is one, toward the hand-off cue, or straight down.
fn point_gimbals(fleet: &mut Fleet, s: &Scenario, now: &[TargetNow]) {
    // Estimates are planar: aim at the height of a vehicle's centre.
    let centre_height = VEHICLE_SIZE_M[2] / 2.0;
    for (_, c) in fleet.copies_mut() {
        let u = &s.uavs[c.copy.of().uav];
        let a = camera_position(c, u);
        let aim = if u.perfect_pointing {
            Some(now[u.target].centre)
        } else {
            c.copy
                .target_estimate()
                .or(u.initial_aim_m)
                .map(|e| Vector3::new(e[0], e[1], centre_height))
        };
        c.gimbal
            .point_at(&a, &aim.unwrap_or(Vector3::new(a[0], a[1], 0.0)), s.ts_s());
    }
}

/// Stage 4: the ideal-FOV disc and the ray-traced line of sight, for every copy.
fn sense_visibility(
    fleet: &mut Fleet,
    s: &Scenario,
    world: &World,
    now: &[TargetNow],
) -> Result<(), RunError> {
    for (_, c) in fleet.copies_mut() {
        let u = &s.uavs[c.copy.of().uav];
        let a = camera_position(c, u);
        let centre = now[u.target].centre;
        let camera = Camera {
            position: a,
            attitude: c.gimbal.angles,
            intrinsics: u.intrinsics,
        };
        let (fov_visible, _) = ideal_fov(&u.fov, &a, &centre);
        let los = line_of_sight(
            world,
            &camera,
            VehicleRef::Target(u.target),
            u.los_min_visible_fraction,
        )
        .ok_or(RunError::World(missing(u.target)))?;
        c.sensed = Some(Sensed {
            position: a,
            ideal_fov: fov_visible,
            los,
            frame: None,
        });
    }
    Ok(())
}

fn missing(target: usize) -> skytrack_sim::scene::SceneError {
    skytrack_sim::scene::SceneError {
        field: format!("targets[{target}]"),
        reason: "the target is not in the world".into(),
    }
}

/// Stage 5: one frame per rendered copy, all in one renderer call.
fn render_views(
    fleet: &mut Fleet,
    s: &Scenario,
    world: &World,
    r: &mut Rendering,
) -> Result<(), RunError> {
    let mut views = Vec::new();
    for (model, c) in fleet.copies_mut() {
        if model != MeasurementModel::Rendered {
            continue;
        }
        let u = &s.uavs[c.copy.of().uav];
        if let Some(sensed) = &mut c.sensed {
            sensed.frame = Some(views.len());
            views.push(camera_view(
                &sensed.position,
                &c.gimbal.angles,
                &u.intrinsics,
            ));
        }
    }
    if !views.is_empty() {
        r.renderer
            .render(&views, &vehicle_boxes(world, s), &mut r.frames)
            .map_err(RunError::Render)?;
        r.images += views.len();
    }
    Ok(())
}

/// Stage 7: every copy's tracker and UAV advance one step ([`UavCopy::advance`]) on its
/// measurement (`measured` is in record order), and the step is recorded with what the copy
/// sensed and measured.
fn track(fleet: &mut Fleet, now: &[TargetNow], measured: Vec<Measured>) -> Result<(), RunError> {
    for ((_, c), measured) in fleet.copies_mut().zip(measured) {
        let target = c.copy.of().target;
        let sensed = c.sensed.take();
        let record = c.copy.advance(measured.measurement, &now[target].state)?;
        record.visibility = sensed.map(|v| visibility(&v, measured.rendered));
        record.detection = measured.detection;
        record.colour = measured.colour;
    }
    Ok(())
}

/// The visibility record of what a copy sensed.
fn visibility(sensed: &Sensed, rendered: Option<bool>) -> Visibility {
    Visibility {
        ideal_fov: sensed.ideal_fov,
        line_of_sight: sensed.los.visible,
        los_fraction: sensed.los.visible_fraction,
        rendered,
    }
}

/// After the step: each team's `dg2-team` copies (one per member UAV, under one measurement
/// model) share and adopt what they agree on; one drop draw per directed pair and team.
fn exchange(
    fleet: &mut Fleet,
    s: &Scenario,
    team_tracker: Option<usize>,
    teams: &mut [(MeasurementModel, Team, TeamConsensus)],
    drops: &mut StdRng,
    k: usize,
) -> Result<(), RunError> {
    let Some(index) = team_tracker else {
        return Ok(());
    };
    for (model, team, protocol) in teams.iter_mut() {
        let n = team.members.len();
        for &(uav, at) in &s.consensus.leave {
            if let (true, Some(i)) = (at == k, team.members.iter().position(|&m| m == uav)) {
                protocol.leave(i);
            }
        }
        let dropped = draw_drops(drops, n, &s.consensus);
        let delivered = |from: usize, to: usize| !dropped[from * n + to];
        let Some(copies) = fleet.models.iter_mut().find(|m| m.model == *model) else {
            continue;
        };
        let mut members: Vec<_> = copies
            .uavs
            .iter_mut()
            .enumerate()
            .filter(|(j, _)| team.members.contains(j))
            .filter_map(|(_, u)| u.by_tracker[index].copy.data_guided_mut())
            .collect();
        protocol
            .after_step(k, &mut members, &delivered)
            .map_err(RunError::Tracker)?;
    }
    Ok(())
}
