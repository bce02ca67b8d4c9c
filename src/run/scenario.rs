//! The physics-backed closed loop of a scenario.
//!
//! Every tracker flies its own copy of every UAV under every measurement model of the scenario.
//! Copies are grouped, not indexed: a [`Fleet`] holds one [`ModelCopies`] per measurement model,
//! each holding one [`UavCopies`] per UAV with that UAV's copy for every tracker; a tracker's
//! copies of all UAVs are its team (the group that would exchange data in cooperative tracking). Copies share the target motion
//! and the noise draws (one seeded stream per UAV), while each copy's visibility follows its own
//! flight.
//!
//! One control step k is a sequence of stages, each a function below:
//! 1. [`advance_world`] — Rapier steps the targets to t_k; their true states are logged;
//! 2. [`draw_noise`] — each UAV's noise stream draws this step's noise (whether or not used);
//! 3. [`point_gimbals`] — each copy's gimbal turns toward its tracker's estimate;
//! 4. [`sense_visibility`] — ideal FOV and ray-traced line of sight for every copy;
//! 5. [`render_views`] — the rendered copies' camera frames, all in one renderer call;
//! 6. [`measure_all`] — what each copy's measurement model gives: truth + noise when its gating
//!    model says visible, or detection and flat-Earth geolocation (2.7) in the frame; all of it
//!    through one chokepoint ([`checked`]), anything else is a gap with a reason;
//! 7. [`track`] — each copy's tracker and UAV model advance ([`UavCopy::advance`]), and the
//!    step is recorded with its visibility, detection and gap reason;
//! 8. `FilmRoll::film` — each UAV's filmed copy renders the frames due in the period, to the sink.

use nalgebra::{Matrix2, Point2, Vector2, Vector3};
use rand::rngs::StdRng;
use skytrack_control::Measurement;
use skytrack_control::team::TeamConsensus;
use skytrack_render::{Frame, Renderer};
use skytrack_sim::motion::TargetState;
use skytrack_sim::visibility::{Camera, Gimbal, LineOfSight, ideal_fov, line_of_sight};
use skytrack_sim::world::{VEHICLE_SIZE_M, World};
use skytrack_vision::associate::{Association, GATE_CHI2_99, TrackGate};
use skytrack_vision::camera::GimbalAngles;
use skytrack_vision::detect::{ColourBlob, ColourTest, Detection, colour_blobs, detect_id};
use skytrack_vision::geolocate::geolocate_with_covariance;

use super::budget::Cost;
use super::contact_sheet::ContactSheet;
use super::copy::{CopyOf, UavCopy};
use super::error::RunError;
use super::frames::{FrameKinds, FrameMeta, FrameRequest, TargetInFrame};
use super::noise::{draw_drops, gaussian};
use super::options::RunOptions;
use super::record::{
    Associated, ColourOutcome, DetectionRecord, GapReason, RunRecord, TeamReport, Visibility,
};
use super::scene_render::{
    DISTRACTOR_ID_BASE, DISTRACTOR_ID_SPAN, TARGET_ID_BASE, camera_view, static_boxes,
    vehicle_boxes,
};
use crate::scenario::{DetectorKind, MeasurementModel, Scenario, Team, TrackerKind, UavSetup};

/// One UAV copy with its gimbal and what it sensed this step.
struct CameraCopy {
    copy: UavCopy,
    gimbal: Gimbal,
    sensed: Option<Sensed>,
    /// The colour detector's association gate (rendered copies with the colour detector).
    gate: TrackGate,
}

/// Process noise q of the association gate's constant-velocity model (m²/s³): enough for a
/// car turning a street corner between two frames a second apart.
const GATE_PROCESS_NOISE: f64 = 10.0;
/// Control periods without an association after which the gate's track counts as lost and the
/// largest blob is taken again.
const GATE_MAX_COAST_STEPS: usize = 5;

/// What a copy's camera saw at this step, before measuring.
struct Sensed {
    /// Camera position a = [p, h] (m).
    position: Vector3<f64>,
    ideal_fov: bool,
    los: LineOfSight,
    /// Index of its frame in this step's rendered frames (rendered copies).
    frame: Option<usize>,
}

/// One UAV's copies under one measurement model: one per tracker, in the scenario's order.
/// The copies of all UAVs at one tracker index form that tracker's team (the group that would
/// exchange data in cooperative tracking).
struct UavCopies {
    by_tracker: Vec<CameraCopy>,
}

/// All copies flown under one measurement model, one [`UavCopies`] per UAV.
struct ModelCopies {
    model: MeasurementModel,
    uavs: Vec<UavCopies>,
}

/// Every copy of the run, stored in record order: model, then UAV, then tracker.
struct Fleet {
    models: Vec<ModelCopies>,
}

impl Fleet {
    fn new(s: &Scenario) -> Result<Self, RunError> {
        let steps = s.steps();
        let copy = |model, j: usize, u: &UavSetup, tracker| -> Result<CameraCopy, RunError> {
            let of = CopyOf {
                uav: j,
                target: u.target,
                gating: Some(model),
            };
            Ok(CameraCopy {
                copy: UavCopy::new(
                    tracker,
                    of,
                    &u.design,
                    &u.trackers,
                    u.start,
                    steps,
                    s.streams(),
                )
                .map_err(RunError::Tracker)?,
                gimbal: Gimbal::nadir(u.gimbal_max_rate_rad_s),
                sensed: None,
                gate: TrackGate::new(
                    GATE_PROCESS_NOISE,
                    GATE_CHI2_99,
                    s.targets[u.target].max_speed_mps,
                    GATE_MAX_COAST_STEPS,
                ),
            })
        };
        let mut models = Vec::with_capacity(s.models().len());
        for &model in s.models() {
            let mut uavs = Vec::with_capacity(s.uavs.len());
            for (j, u) in s.uavs.iter().enumerate() {
                let by_tracker = s
                    .trackers()
                    .iter()
                    .map(|&tracker| copy(model, j, u, tracker))
                    .collect::<Result<_, _>>()?;
                uavs.push(UavCopies { by_tracker });
            }
            models.push(ModelCopies { model, uavs });
        }
        Ok(Self { models })
    }

    /// Every copy with its measurement model, in record order.
    fn copies_mut(&mut self) -> impl Iterator<Item = (MeasurementModel, &mut CameraCopy)> {
        self.models.iter_mut().flat_map(|m| {
            let model = m.model;
            m.uavs
                .iter_mut()
                .flat_map(|u| u.by_tracker.iter_mut())
                .map(move |c| (model, c))
        })
    }

    /// The copy whose camera is filmed for UAV `uav`: the first model's first tracker's.
    fn filmed(&self, uav: usize) -> Option<&CameraCopy> {
        self.models.first()?.uavs.get(uav)?.by_tracker.first()
    }

    fn finish(self) -> Vec<super::record::CopyRecord> {
        self.models
            .into_iter()
            .flat_map(|m| m.uavs)
            .flat_map(|u| u.by_tracker)
            .map(|c| c.copy.finish())
            .collect()
    }
}

/// The renderer of a run and this step's frames of the rendered copies.
struct Rendering {
    renderer: Renderer,
    frames: Vec<Frame>,
    images: usize,
}

/// The noise of one UAV at one step, shared by all its copies.
struct NoiseDraw {
    geolocation: Vector2<f64>,
    pixel: Vector2<f64>,
    attitude: Vector3<f64>,
}

/// Runs the scenario. Checks the budget first; renders only if a model or the frames need it.
pub fn scenario(s: &Scenario, options: &RunOptions) -> Result<RunRecord, RunError> {
    let frames = options.frames;
    let cost = Cost::of_scenario(s, frames.map(|f| (f.kinds, f.rate_hz)))?;
    options.budget.check(&cost)?;
    let steps = s.steps();
    let traffic: Vec<_> = s.distractors.iter().map(|d| d.motion.clone()).collect();
    let mut world = World::with_traffic(&s.scene, &s.targets, &traffic, s.timing.physics_dt_s)
        .map_err(RunError::World)?;
    let mut fleet = Fleet::new(s)?;
    let mut rendering = if s.models().contains(&MeasurementModel::Rendered) || frames.is_some() {
        let mut renderer =
            Renderer::with_look(&options.adapter, s.look()).map_err(RunError::Render)?;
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
        renderer.set_static(&static_boxes(&s.scene, &world));
        Some(Rendering {
            renderer,
            frames: Vec::new(),
            images: 0,
        })
    } else {
        None
    };
    // One noise stream per UAV, drawn every step whether or not the target is seen.
    let mut rngs: Vec<StdRng> = (0..s.uavs.len())
        .map(|j| s.streams().uav_noise(j))
        .collect();
    // The contact sheet shows the first rendered copy in record order.
    let mut sheet = s
        .models()
        .contains(&MeasurementModel::Rendered)
        .then(|| ContactSheet::new(steps));
    let mut truth = vec![Vec::with_capacity(steps); s.targets.len()];
    // One protocol per team (a target's UAVs) and measurement model; one drop stream.
    let mut teams: Vec<(MeasurementModel, Team, TeamConsensus)> = Vec::new();
    for &model in s.models() {
        for team in &s.teams {
            let protocol = team.protocol().map_err(RunError::Tracker)?;
            teams.push((model, team.clone(), protocol));
        }
    }
    let mut drops = s.streams().message_drops();
    let mut film_roll = frames.as_ref().map(|request| FilmRoll {
        request,
        next_frame: 0,
        images: 0,
    });

    for k in 0..steps {
        options.check_cancel(k, steps)?;
        let now = advance_world(&mut world, s, k)?;
        for (tr, n) in truth.iter_mut().zip(&now) {
            tr.push(n.state);
        }
        let draws = draw_noise(&mut rngs, s);
        point_gimbals(&mut fleet, s, &now);
        sense_visibility(&mut fleet, s, &world, &now)?;
        if let Some(r) = &mut rendering {
            render_views(&mut fleet, s, &world, r)?;
        }
        let measured = measure_all(
            &mut fleet,
            s,
            &now,
            &draws,
            rendering.as_ref(),
            sheet.as_mut(),
            k,
        );
        track(&mut fleet, &now, measured)?;
        exchange(&mut fleet, s, &mut teams, &mut drops, k)?;
        if let (Some(roll), Some(r)) = (&mut film_roll, &mut rendering) {
            roll.film(&fleet, s, &mut world, r, k, options)?;
        }
        options.report(k + 1, steps);
    }
    Ok(RunRecord {
        truth,
        copies: fleet.finish(),
        buildings: world.buildings().iter().map(|b| b.corners()).collect(),
        adapter: rendering.as_ref().map(|r| r.renderer.adapter().clone()),
        images_rendered: rendering.as_ref().map_or(0, |r| r.images),
        frame_images: film_roll.map_or(0, |f| f.images),
        contact_sheet: sheet,
        transient_steps: s.transient_steps,
        teams: teams
            .into_iter()
            .map(|(model, team, protocol)| {
                TeamReport::of(&protocol, team.target, team.members, Some(model.name()))
            })
            .collect(),
    })
}

/// A target at t_k: its true planar state and the centre of its box.
struct TargetNow {
    state: TargetState,
    centre: Vector3<f64>,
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

/// The camera position a = [p, h] of a copy.
fn camera_position(c: &CameraCopy, u: &UavSetup) -> Vector3<f64> {
    let x = c.copy.state();
    Vector3::new(x[0], x[1], u.altitude_m)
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
        let los = line_of_sight(world, &camera, u.target, u.los_min_visible_fraction)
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

/// What measuring gave one copy.
struct Measured {
    measurement: Result<Measurement, GapReason>,
    /// Rendered copies: what the detector found.
    found: Option<Detection>,
    detection: Option<DetectionRecord>,
    rendered: Option<bool>,
    /// The colour detector's association, scored.
    colour: Option<ColourOutcome>,
}

impl Measured {
    /// No detection in a rendered frame.
    fn not_detected() -> Self {
        Self {
            measurement: Err(GapReason::NotDetected),
            found: None,
            detection: None,
            rendered: Some(false),
            colour: None,
        }
    }
}

/// The one chokepoint between sensors and trackers: a position with its covariance becomes a
/// [`Measurement`] or, if refused (non-finite, bad covariance), a gap with the reason.
fn checked(position: Vector2<f64>, covariance: Matrix2<f64>) -> Result<Measurement, GapReason> {
    Measurement::new(position, covariance).map_err(GapReason::Refused)
}

/// Stage 6 for one copy: its measurement model's verdict.
fn measure(
    model: MeasurementModel,
    c: &mut CameraCopy,
    u: &UavSetup,
    truth: &TargetState,
    noise: &NoiseDraw,
    frame: Option<&Frame>,
    ts_s: f64,
) -> Measured {
    let sensed = c.sensed.as_ref();
    let gated = |visible: bool| Measured {
        measurement: if visible {
            checked(
                truth.position + noise.geolocation,
                Matrix2::identity() * u.noise_var_m2,
            )
        } else {
            Err(GapReason::NotVisible)
        },
        found: None,
        detection: None,
        rendered: None,
        colour: None,
    };
    match model {
        MeasurementModel::IdealFov => gated(sensed.is_some_and(|v| v.ideal_fov)),
        MeasurementModel::LineOfSight => gated(sensed.is_some_and(|v| v.los.visible)),
        MeasurementModel::Always => gated(true),
        MeasurementModel::Rendered => {
            // The gate's clock runs every step, frame or not.
            if u.detector == DetectorKind::Colour {
                c.gate.predict(ts_s);
            }
            let (Some(frame), Some(position)) = (frame, sensed.map(|v| v.position)) else {
                return Measured::not_detected();
            };
            let target_id = TARGET_ID_BASE + c.copy.of().target as u32;
            let attitude = noisy_attitude(c.gimbal.angles, u, noise);
            match u.detector {
                DetectorKind::Ids => {
                    let found = detect_id(&frame.ids, frame.width, target_id, u.min_target_pixels);
                    geolocate(found, &attitude, position, u, noise)
                }
                DetectorKind::Colour => {
                    associate_colour(frame, &mut c.gate, &attitude, position, u, noise, target_id)
                }
            }
        }
    }
}

/// The gimbal angles the vision reports: the true ones plus this step's attitude noise.
fn noisy_attitude(attitude: GimbalAngles, u: &UavSetup, noise: &NoiseDraw) -> GimbalAngles {
    let sd = u.sensor.attitude_std_rad;
    GimbalAngles {
        yaw_cw_from_north_rad: attitude.yaw_cw_from_north_rad + noise.attitude[0] * sd,
        pitch_rad: attitude.pitch_rad + noise.attitude[1] * sd,
        roll_rad: attitude.roll_rad + noise.attitude[2] * sd,
    }
}

/// A measured ground position and its covariance.
type Located = (Vector2<f64>, Matrix2<f64>);

/// A detection's centroid, with this step's pixel noise, geolocated by (2.7): the measured
/// position and its covariance (first order plus the geolocation-level σ² I).
fn locate(
    d: &Detection,
    attitude: &GimbalAngles,
    position: Vector3<f64>,
    u: &UavSetup,
    noise: &NoiseDraw,
) -> Option<Located> {
    let px = d.centroid + noise.pixel * u.sensor.pixel_std_px;
    let g = geolocate_with_covariance(
        &position,
        attitude,
        &u.intrinsics,
        &Point2::from(px.coords),
        u.target_height_m,
        &u.sensor,
    )?;
    Some((
        g.position + noise.geolocation,
        g.covariance + Matrix2::identity() * u.noise_var_m2,
    ))
}

/// A detection geolocated ([`locate`]), or the gap it leaves.
fn geolocate(
    found: Option<Detection>,
    attitude: &GimbalAngles,
    position: Vector3<f64>,
    u: &UavSetup,
    noise: &NoiseDraw,
) -> Measured {
    let Some(d) = found else {
        return Measured::not_detected();
    };
    let located = locate(&d, attitude, position, u, noise);
    Measured {
        measurement: match located {
            Some((z, r)) => checked(z, r),
            None => Err(GapReason::MissesGround),
        },
        found: Some(d),
        detection: Some(DetectionRecord {
            pixels: d.pixel_count,
            centroid: d.centroid.coords,
            covariance: located.map(|(_, r)| r),
        }),
        rendered: Some(true),
        colour: None,
    }
}

/// The colour detector with association: every blob of the target's colour is geolocated,
/// and the one nearest the gate's prediction inside its gate is the measurement (the largest
/// before there is a prediction). The choice is scored against the id image: what the chosen
/// blob's pixels mostly are, and whether the target was there to be found.
fn associate_colour(
    frame: &Frame,
    gate: &mut TrackGate,
    attitude: &GimbalAngles,
    position: Vector3<f64>,
    u: &UavSetup,
    noise: &NoiseDraw,
    target_id: u32,
) -> Measured {
    let blobs = colour_blobs(
        &frame.colour,
        frame.width,
        frame.height,
        &ColourTest::default(),
        u.min_target_pixels,
    );
    let truth_pixels = frame.ids.iter().filter(|&&id| id == target_id).count();
    let located: Vec<(usize, Located)> = blobs
        .iter()
        .enumerate()
        .filter_map(|(i, b)| Some((i, locate(&b.detection, attitude, position, u, noise)?)))
        .collect();
    let candidates: Vec<_> = located.iter().map(|(_, zr)| *zr).collect();
    let association = gate.associate(&candidates);
    let chosen = association.index().map(|k| (located[k].0, candidates[k]));
    if let Some((_, (z, r))) = &chosen {
        gate.update(z, r);
    }
    let colour = Some(ColourOutcome {
        truth_pixels,
        truth_visible: truth_pixels >= u.min_target_pixels.max(1),
        candidates: blobs.len(),
        associated: chosen.map(|(b, _)| what_is(&blobs[b], &frame.ids, target_id)),
        distance2: match association {
            Association::Gated { distance2, .. } => Some(distance2),
            _ => None,
        },
    });
    let Some((b, (z, r))) = chosen else {
        return Measured {
            measurement: Err(if blobs.is_empty() {
                GapReason::NotDetected
            } else if located.is_empty() {
                GapReason::MissesGround
            } else {
                GapReason::OutsideGate
            }),
            found: None,
            detection: None,
            rendered: Some(false),
            colour,
        };
    };
    let d = blobs[b].detection;
    Measured {
        measurement: checked(z, r),
        found: Some(d),
        detection: Some(DetectionRecord {
            pixels: d.pixel_count,
            centroid: d.centroid.coords,
            covariance: Some(r),
        }),
        rendered: Some(true),
        colour,
    }
}

/// What a blob is by the id image under its pixels: the target, a distractor, or clutter —
/// whichever has the most of its pixels.
fn what_is(blob: &ColourBlob, ids: &[u32], target_id: u32) -> Associated {
    let mut counts: Vec<(u32, usize)> = Vec::new();
    for &i in &blob.pixels {
        let id = ids.get(i).copied().unwrap_or(0);
        match counts.iter_mut().find(|(k, _)| *k == id) {
            Some((_, n)) => *n += 1,
            None => counts.push((id, 1)),
        }
    }
    let most = counts
        .iter()
        .max_by_key(|(_, n)| *n)
        .map_or(0, |(id, _)| *id);
    if most == target_id {
        Associated::Target
    } else if (DISTRACTOR_ID_BASE..DISTRACTOR_ID_BASE + DISTRACTOR_ID_SPAN).contains(&most) {
        Associated::Distractor((most - DISTRACTOR_ID_BASE) as usize)
    } else {
        Associated::Clutter
    }
}

/// Stage 6: every copy's measurement (or gap), in record order; the first rendered copy's frame
/// goes on the contact sheet.
fn measure_all(
    fleet: &mut Fleet,
    s: &Scenario,
    now: &[TargetNow],
    draws: &[NoiseDraw],
    rendering: Option<&Rendering>,
    mut sheet: Option<&mut ContactSheet>,
    k: usize,
) -> Vec<Measured> {
    let mut all = Vec::new();
    for (model, c) in fleet.copies_mut() {
        let of = c.copy.of();
        let u = &s.uavs[of.uav];
        let frame = c
            .sensed
            .as_ref()
            .and_then(|v| v.frame)
            .and_then(|i| rendering.and_then(|r| r.frames.get(i)));
        let measured = measure(
            model,
            c,
            u,
            &now[of.target].state,
            &draws[of.uav],
            frame,
            s.ts_s(),
        );
        if model == MeasurementModel::Rendered
            && let (Some(frame), Some(sheet)) = (frame, sheet.take())
        {
            sheet.offer(k, frame, measured.found.as_ref());
        }
        all.push(measured);
    }
    all
}

/// Stage 7: every copy's tracker and UAV advance one step ([`UavCopy::advance`]) on its
/// measurement (`measured` is in record order), and the step is recorded with what the copy
/// sensed and measured.
fn track(fleet: &mut Fleet, now: &[TargetNow], measured: Vec<Measured>) -> Result<(), RunError> {
    for ((_, c), measured) in fleet.copies_mut().zip(measured) {
        let target = c.copy.of().target;
        let sensed = c.sensed.take();
        let record = c.copy.advance(measured.measurement, &now[target].state)?;
        record.visibility = sensed.map(|v| Visibility {
            ideal_fov: v.ideal_fov,
            line_of_sight: v.los.visible,
            los_fraction: v.los.visible_fraction,
            rendered: measured.rendered,
        });
        record.detection = measured.detection;
        record.colour = measured.colour;
    }
    Ok(())
}

/// After the step: each team's `dg2-team` copies (one per member UAV, under one measurement
/// model) share and adopt what they agree on; one drop draw per directed pair and team.
fn exchange(
    fleet: &mut Fleet,
    s: &Scenario,
    teams: &mut [(MeasurementModel, Team, TeamConsensus)],
    drops: &mut StdRng,
    k: usize,
) -> Result<(), RunError> {
    let Some(index) = s.trackers().iter().position(|&t| t == TrackerKind::Dg2Team) else {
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

/// What UAV `u`'s camera at `position` with `attitude` sees of the targets at time `t_s`.
fn frame_meta(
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
    let targets = (0..world.target_count())
        .filter_map(|i| {
            Some(TargetInFrame {
                target: i,
                id: TARGET_ID_BASE + i as u32,
                centre_m: world.target_centre(i)?,
                size_m: VEHICLE_SIZE_M,
                yaw_ccw_from_east_rad: world.target_yaw_ccw_from_east_rad(i)?,
                los_fraction: line_of_sight(world, &camera, i, u.los_min_visible_fraction)
                    .map(|l| l.visible_fraction),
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
                los_fraction: None,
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
struct FilmRoll<'a> {
    request: &'a FrameRequest<'a>,
    /// The number of the next frame (frames are numbered over the whole run).
    next_frame: usize,
    /// Images handed to the sink (colour and id images count one each).
    images: usize,
}

impl FilmRoll<'_> {
    /// Stage 8: the frames due in period k, rendered from each UAV's filmed copy (its state and
    /// input of this step, its gimbal held through the period) and handed to the sink.
    fn film(
        &mut self,
        fleet: &Fleet,
        s: &Scenario,
        world: &mut World,
        r: &mut Rendering,
        k: usize,
        options: &RunOptions,
    ) -> Result<(), RunError> {
        let request = self.request;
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
            r.renderer
                .render(&views, &vehicle_boxes(world, s), &mut r.frames)
                .map_err(RunError::Render)?;
            r.images += views.len();
            for ((&j, frame), meta) in uavs.iter().zip(&r.frames).zip(&metas) {
                request
                    .sink
                    .frame(j, next_frame, frame, request.kinds, meta)
                    .map_err(RunError::Frames)?;
                self.images += if request.kinds == FrameKinds::Ids {
                    2
                } else {
                    1
                };
            }
            self.next_frame += 1;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;

    fn blob(pixels: Vec<usize>) -> ColourBlob {
        ColourBlob {
            detection: Detection {
                pixel_count: pixels.len(),
                centroid: Point2::origin(),
                bbox: [0, 0, 0, 0],
            },
            pixels,
        }
    }

    #[test]
    fn a_blob_is_what_most_of_its_pixels_are_in_the_id_image() {
        let target = TARGET_ID_BASE;
        let d3 = DISTRACTOR_ID_BASE + 3;
        let building = super::super::scene_render::BUILDING_ID_BASE;
        // Pixels 0–5: target, target, distractor 3, building, distractor 3, distractor 3.
        let ids = [target, target, d3, building, d3, d3];
        assert_eq!(
            what_is(&blob(vec![0, 1, 2, 3]), &ids, target),
            Associated::Target
        );
        assert_eq!(
            what_is(&blob(vec![0, 2, 4, 5]), &ids, target),
            Associated::Distractor(3)
        );
        assert_eq!(what_is(&blob(vec![3]), &ids, target), Associated::Clutter);
        // Another target's pixels are not this copy's target.
        assert_eq!(
            what_is(&blob(vec![0, 1]), &ids, target + 1),
            Associated::Clutter
        );
    }
}
