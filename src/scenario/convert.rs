//! From a validated scenario file to the domain types a run takes: target motions with routes
//! resolved, per-UAV cameras, FOV models, sensor noise, LQ designs and tracker parameters. The
//! checks that need the domain types (a target starting inside a building or on another target,
//! a UAV's LQ design) happen here, so a [`Scenario`] that exists can run.

use nalgebra::{Vector2, Vector4};
use skytrack_control::ControlError;
use skytrack_control::consensus::Graph;
use skytrack_control::dmd::{DmdOptions, Observable};
use skytrack_control::qlearning::{
    LearnerState, QEstimator, QLearningConfig, QLearningTrackerConfig, parameter_count,
};
use skytrack_control::team::{Fusion, Method, TeamConfig, TeamConsensus};
use skytrack_control::tracker::ImmConfig;
use skytrack_control::tracker::{KalmanConfig, LqrDesign};
use skytrack_control::uav::UavModel;
use skytrack_sim::motion::{MotionClass, TargetMotion};
use skytrack_sim::scene::{Building, Route, Scene};
use skytrack_sim::visibility::FovModel;
use skytrack_sim::world::VEHICLE_SIZE_M;
use skytrack_vision::camera::{Distortion, Intrinsics};
use skytrack_vision::geolocate::SensorNoise;

use super::format::{
    CameraSpec, ConsensusSpec, DetectorKind, FusionSpec, GraphSpec, MeasurementModel, MethodSpec,
    MotionSpec, QEstimatorSpec, ScenarioFile, TrackerKind, TrackingSpec, WeightsSpec,
};
use super::validate::{Invalid, need};

/// A distractor vehicle: how it drives and its colour (linear RGB).
#[derive(Debug, Clone, PartialEq)]
pub struct Distractor {
    /// Its motion (a route).
    pub motion: TargetMotion,
    /// Its colour.
    pub colour: [f64; 3],
}

/// Everything needed to build any of the trackers for one UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerParams {
    /// m, snapshots before the data-guided law.
    pub snapshots: usize,
    /// How the operator is learned.
    pub dmd: DmdOptions,
    /// Algorithm 1's ε = β c(h) (m).
    pub residual_threshold_m: f64,
    /// Kalman filter tuning.
    pub kf: KalmanConfig,
    /// IMM filter tuning.
    pub imm: ImmConfig,
    /// Q-learning settings (the exploration seed is the run's, set when a copy is made).
    pub qlearning: QLearningTrackerConfig,
}

impl TrackerParams {
    /// The parameters from the tracking tuning, the UAV's noise variance σ² (for the correction
    /// (3.8)), its footprint radius c(h) (for Algorithm 1's threshold) and the target's top speed
    /// (the Kalman filter's prior on the target's velocity).
    pub fn new(
        t: &TrackingSpec,
        noise_var_m2: f64,
        footprint_radius_m: f64,
        target_max_speed_mps: f64,
    ) -> Self {
        Self {
            snapshots: t.snapshots,
            dmd: DmdOptions {
                rho: t.rho,
                observable: if t.affine {
                    Observable::Affine
                } else {
                    Observable::Position
                },
                noise_var: (t.noise_correction && noise_var_m2 > 0.0).then_some(noise_var_m2),
                stable: t.stable,
            },
            residual_threshold_m: t.beta * footprint_radius_m,
            kf: KalmanConfig {
                process_noise_psd: t.kf_process_noise,
                initial_speed_std: target_max_speed_mps,
            },
            imm: ImmConfig {
                process_noise_psd: t.imm_process_noise,
                turn_rate_rad_s: t.imm_turn_rate_rad_s,
                switch_probability: t.imm_switch_probability,
                initial_speed_std: target_max_speed_mps,
            },
            qlearning: QLearningTrackerConfig {
                learning: QLearningConfig {
                    discount: t.qlearning_discount,
                    rls_scale: t.qlearning_rls_scale,
                    samples_per_interval: t.qlearning_samples,
                    exploration_std: t.qlearning_exploration_std,
                    estimator: match t.qlearning_estimator {
                        QEstimatorSpec::Rls => QEstimator::RecursiveLeastSquares,
                        QEstimatorSpec::Lstd => QEstimator::Lstd,
                    },
                    allow_underdetermined: t.qlearning_allow_underdetermined,
                    // A relative state of 1 km (position and velocity error together) means
                    // the learned policy has lost the target: diverged, back to K₁.
                    max_state_norm: 1000.0,
                    ..QLearningConfig::default()
                },
                // K₁ = −[0.05 I, 0.3 I], stabilising for the UAV model at Ts up to 2 s.
                initial_gain: [0.05, 0.3],
                // The tracker kind picks the learner state (`AnyTracker::new`).
                state: LearnerState::Relative,
                reference: KalmanConfig {
                    process_noise_psd: t.qlearning_reference_noise,
                    initial_speed_std: target_max_speed_mps,
                },
                exploration_seed: 0,
                settle_steps: t.qlearning_settle_steps,
            },
        }
    }
}

/// The unknowns a Q-learning tracker of `kind` estimates per interval (`None` for the other
/// trackers): p = (d + 2)(d + 3)/2 for its d-dimensional learner state — the 4-D relative
/// state, or [e; z] with z the position (2-D) or the affine observable (3-D) — and one more for
/// LSTD-Q's constant.
pub fn qlearning_unknowns(kind: TrackerKind, t: &TrackingSpec) -> Option<usize> {
    let z = if t.affine { 3 } else { 2 };
    let p = match kind {
        TrackerKind::Qlearning => parameter_count(4, 2),
        TrackerKind::QlearningEz => parameter_count(4 + z, 2),
        _ => return None,
    };
    Some(p + usize::from(t.qlearning_estimator == QEstimatorSpec::Lstd))
}

/// The UAVs tracking one target that agree on its model, and how.
#[derive(Debug, Clone)]
pub struct Team {
    /// The target.
    pub target: usize,
    /// The UAVs, in order (graph node i is UAV `members[i]`).
    pub members: Vec<usize>,
    /// The communication graph.
    pub graph: Graph,
    /// λ_i.
    pub weights: Vec<f64>,
    /// The protocol.
    pub config: TeamConfig,
}

impl Team {
    /// A fresh protocol for a run.
    pub fn protocol(&self) -> Result<TeamConsensus, ControlError> {
        TeamConsensus::new(self.graph.clone(), self.weights.clone(), self.config)
    }
}

/// The team of `target` flown by the UAVs `members` (graph node i is UAV `members[i]`): its
/// communication graph, member weights and protocol settings from the `consensus` settings and
/// each member's σ² `noise_vars` (for 1/σ² weights); errors name the key within `consensus`.
pub(crate) fn team_protocol(
    target: usize,
    members: Vec<usize>,
    spec: &ConsensusSpec,
    noise_vars: &[f64],
    affine: bool,
) -> Result<Team, Invalid> {
    let n = noise_vars.len();
    let bad = |key: &str, expected: String| Invalid {
        key: key.into(),
        expected,
    };
    if affine {
        return Err(bad(
            "fusion",
            "a team agrees on the position observable's operators, which share the world's \
             origin; the affine observable's are centred on each UAV's first measurement"
                .into(),
        ));
    }
    let graph = match &spec.edges {
        Some(edges) => {
            let list: Vec<(usize, usize)> = edges.iter().map(|e| (e[0], e[1])).collect();
            Graph::new(n, &list).map_err(|e| bad("edges", e.to_string()))?
        }
        None => match spec.graph {
            GraphSpec::Path => Graph::path(n),
            GraphSpec::Ring => Graph::ring(n),
            GraphSpec::Complete => Graph::complete(n),
            GraphSpec::Star => Graph::star(n),
        }
        .map_err(|e| bad("graph", e.to_string()))?,
    };
    let weights: Vec<f64> = match spec.weights {
        WeightsSpec::InverseVariance => {
            if let Some(j) = noise_vars.iter().position(|v| *v <= 0.0) {
                return Err(bad(
                    "weights",
                    format!(
                        "inverse_variance needs σ² > 0 for every UAV; UAV {j} has σ² = {} \
                         (use `equal`)",
                        noise_vars[j]
                    ),
                ));
            }
            noise_vars.iter().map(|v| 1.0 / v).collect()
        }
        WeightsSpec::Equal => vec![1.0; n],
    };
    if !(0.0..1.0).contains(&spec.drop_probability) {
        return Err(bad(
            "drop_probability",
            format!(
                "expected a probability in [0, 1), got {}",
                spec.drop_probability
            ),
        ));
    }
    if spec.delay_exchanges > 100 {
        return Err(bad(
            "delay_exchanges",
            format!("expected at most 100, got {}", spec.delay_exchanges),
        ));
    }
    if !(1..=1000).contains(&spec.rounds) || !(1..=100_000).contains(&spec.horizon_steps) {
        return Err(bad(
            if (1..=1000).contains(&spec.rounds) {
                "horizon_steps"
            } else {
                "rounds"
            },
            format!(
                "expected rounds in [1, 1000] and horizon_steps in [1, 100000], got {} and {}",
                spec.rounds, spec.horizon_steps
            ),
        ));
    }
    let config = TeamConfig {
        fusion: match spec.fusion {
            FusionSpec::Operators => Fusion::Operators,
            FusionSpec::Data => Fusion::Data,
        },
        method: match spec.method {
            MethodSpec::Average => Method::Average,
            MethodSpec::Static => Method::Static {
                rounds: spec.rounds,
            },
            MethodSpec::Dynamic => Method::Dynamic,
            MethodSpec::Edge => Method::Edge,
        },
        step: spec.step,
        horizon_steps: spec.horizon_steps,
        hold: spec.hold,
        delay_exchanges: spec.delay_exchanges,
    };
    let team = Team {
        target,
        members,
        graph,
        weights,
        config,
    };
    // The protocol's own checks: the step below 2/λ_N, a delay the method survives.
    team.protocol().map_err(|e| {
        bad(
            if spec.step.is_some() {
                "step"
            } else {
                "delay_exchanges"
            },
            e.to_string(),
        )
    })?;
    Ok(team)
}

/// The LQ design from diagonal weights.
pub fn lqr_design(
    model: UavModel,
    q_diag: [f64; 4],
    r_diag: [f64; 2],
) -> Result<LqrDesign, ControlError> {
    LqrDesign::new(
        model,
        nalgebra::Matrix4::from_diagonal(&Vector4::from(q_diag)),
        nalgebra::Matrix2::from_diagonal(&Vector2::from(r_diag)),
    )
}

/// One UAV of a scenario, ready to fly.
#[derive(Debug, Clone)]
pub struct UavSetup {
    /// Fixed altitude h (m).
    pub altitude_m: f64,
    /// Start state [p_x, p_y, v_x, v_y].
    pub start: Vector4<f64>,
    /// Index of the target it tracks.
    pub target: usize,
    /// The ideal-FOV disc (2.5).
    pub fov: FovModel,
    /// The camera's pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// Gimbal rate limit (rad/s).
    pub gimbal_max_rate_rad_s: f64,
    /// Point at the truth instead of the tracker's estimate.
    pub perfect_pointing: bool,
    /// The hand-off cue [east, north] (m).
    pub initial_aim_m: Option<Vector2<f64>>,
    /// σ² per axis of the geolocation-level noise (m²).
    pub noise_var_m2: f64,
    /// Share of sample points that must be visible for line of sight.
    pub los_min_visible_fraction: f64,
    /// Rendered mode: centroid and attitude noise.
    pub sensor: SensorNoise,
    /// Rendered mode: the detector.
    pub detector: DetectorKind,
    /// Rendered mode: fewest target pixels that count as a detection.
    pub min_target_pixels: usize,
    /// Rendered mode: h₀ of (2.7) (m).
    pub target_height_m: f64,
    /// The LQ design (model (2.1) with this UAV's limits, the scenario's weights).
    pub design: LqrDesign,
    /// The trackers' parameters for this UAV.
    pub trackers: TrackerParams,
}

/// A validated scenario with its scene: what `run::scenario` takes.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where it came from (a path, or the embedded default's name).
    pub source_name: String,
    /// The file as read, with defaults filled in (echoed in `summary.json`).
    pub file: ScenarioFile,
    /// The scene it runs in.
    pub scene: Scene,
    /// The target motions, routes resolved.
    pub targets: Vec<TargetMotion>,
    /// Other traffic.
    pub distractors: Vec<Distractor>,
    /// The UAVs.
    pub uavs: Vec<UavSetup>,
    /// The `dg2-team` teams, one per target with UAVs tracking it (none when no copy flies
    /// `dg2-team`).
    pub teams: Vec<Team>,
}

impl Scenario {
    /// Control period Ts (s).
    pub fn ts_s(&self) -> f64 {
        self.file.ts_s
    }

    /// Simulated time (s).
    pub fn duration_s(&self) -> f64 {
        self.file.duration_s
    }

    /// Number of control steps, round(duration / Ts).
    pub fn steps(&self) -> usize {
        (self.file.duration_s / self.file.ts_s + 1e-9).round() as usize
    }

    /// Physics steps per control period (≥ 1 by validation).
    pub fn physics_steps_per_period(&self) -> u64 {
        (self.file.ts_s / self.file.physics_dt_s).round() as u64
    }

    /// The seed of the run's random streams.
    pub fn seed(&self) -> u64 {
        self.file.seed
    }

    /// The same scenario with another seed (the echo shows it).
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.file.seed = seed;
        self
    }

    /// The measurement models compared.
    pub fn models(&self) -> &[MeasurementModel] {
        &self.file.measurement
    }

    /// The trackers compared.
    pub fn trackers(&self) -> &[TrackerKind] {
        &self.file.trackers
    }
}

/// Where a design failed.
pub(crate) enum ConvertError {
    /// A value that the domain check refuses.
    Invalid(Invalid),
    /// UAV `uav`'s LQ design failed.
    Design {
        /// The UAV.
        uav: usize,
        /// Why.
        source: ControlError,
    },
}

impl From<Invalid> for ConvertError {
    fn from(e: Invalid) -> Self {
        ConvertError::Invalid(e)
    }
}

/// The target motion of a spec (routes resolved against the validated scene).
fn motion(
    spec: &MotionSpec,
    scene: &Scene,
    max_speed_mps: f64,
    key: &str,
) -> Result<TargetMotion, Invalid> {
    let v = |a: &[f64; 2]| Vector2::new(a[0], a[1]);
    let (class, start) = match spec {
        MotionSpec::Cv {
            start_m,
            velocity_mps,
        } => (
            MotionClass::ConstantVelocity {
                velocity: v(velocity_mps),
            },
            v(start_m),
        ),
        MotionSpec::Spiral {
            start_m,
            centre_m,
            decay_per_s,
            turn_rate_rad_s,
        } => (
            MotionClass::Linear {
                centre: v(centre_m),
                decay_per_s: *decay_per_s,
                turn_rate_rad_s: *turn_rate_rad_s,
            },
            v(start_m),
        ),
        MotionSpec::ControlledLinear {
            start_m,
            velocity_mps,
            accel_mps2,
            period_s,
        } => (
            MotionClass::ControlledLinear {
                initial_velocity: v(velocity_mps),
                accel_mps2: *accel_mps2,
                period_s: *period_s,
            },
            v(start_m),
        ),
        MotionSpec::Unicycle {
            start_m,
            heading_deg,
            speed_mps,
            speed_amplitude_mps,
            turn_rate_amplitude_rad_s,
            period_s,
        } => (
            MotionClass::Unicycle {
                heading_rad: heading_deg.to_radians(),
                speed_mps: *speed_mps,
                speed_amplitude_mps: *speed_amplitude_mps,
                turn_rate_amplitude_rad_s: *turn_rate_amplitude_rad_s,
                period_s: *period_s,
            },
            v(start_m),
        ),
        MotionSpec::FigureEight {
            start_m,
            half_width_m,
            half_height_m,
            period_s,
        } => (
            MotionClass::FigureEight {
                half_width_m: *half_width_m,
                half_height_m: *half_height_m,
                period_s: *period_s,
            },
            v(start_m),
        ),
        MotionSpec::Aggressive {
            start_m,
            heading_deg,
            initial_speed_mps,
            phases,
        } => (
            MotionClass::Aggressive {
                heading_rad: heading_deg.to_radians(),
                initial_speed_mps: *initial_speed_mps,
                phases: phases.iter().map(|[d, a]| (*d, *a)).collect(),
            },
            v(start_m),
        ),
        MotionSpec::Route { route, speed_mps } => {
            let r = scene.route(route).ok_or_else(|| Invalid {
                key: format!("{key}.route"),
                expected: "a route of the scene".into(),
            })?;
            let waypoints: Vec<Vector2<f64>> = r.waypoints_m.iter().map(v).collect();
            let start = waypoints.first().copied().unwrap_or_default();
            (
                MotionClass::Route {
                    waypoints,
                    speed_mps: *speed_mps,
                    closed: r.closed,
                },
                start,
            )
        }
    };
    Ok(TargetMotion {
        class,
        start,
        max_speed_mps,
    })
}

/// The vehicle's footprint at its start, as a [`Building`]-shaped box for overlap tests.
fn start_footprint(m: &TargetMotion) -> Building {
    let v0 = m.velocity(0.0, &m.start);
    let yaw = if v0.norm() > 1e-9 {
        v0[1].atan2(v0[0])
    } else {
        0.0
    };
    Building {
        centre_m: [m.start[0], m.start[1]],
        size_m: [VEHICLE_SIZE_M[0], VEHICLE_SIZE_M[1]],
        height_m: VEHICLE_SIZE_M[2],
        yaw_deg: yaw.to_degrees(),
    }
}

/// Builds the domain types of a validated file.
pub(crate) fn convert(
    source_name: &str,
    file: ScenarioFile,
    scene: Scene,
) -> Result<Scenario, ConvertError> {
    let mut targets = Vec::with_capacity(file.targets.len());
    for (i, t) in file.targets.iter().enumerate() {
        targets.push(motion(
            &t.motion,
            &scene,
            t.max_speed_mps,
            &format!("targets[{i}].motion"),
        )?);
    }
    // Nobody starts inside a building or on another vehicle.
    let buildings = scene.all_buildings();
    let half = [VEHICLE_SIZE_M[0] / 2.0, VEHICLE_SIZE_M[1] / 2.0];
    for (i, m) in targets.iter().enumerate() {
        let car = start_footprint(m);
        let yaw = car.yaw_deg.to_radians();
        let key = format!("targets[{i}].motion");
        if let Some(b) = buildings
            .iter()
            .position(|b| b.overlaps_rectangle(m.start, half, yaw))
        {
            need(
                false,
                key.clone(),
                format!(
                    "the target starts at ({}, {}) m inside building {b} of the scene (footprint \
                     centre ({}, {}) m); start it on a street",
                    m.start[0], m.start[1], buildings[b].centre_m[0], buildings[b].centre_m[1]
                ),
            )?;
        }
        if let Some(o) = targets[..i]
            .iter()
            .position(|o| start_footprint(o).overlaps_rectangle(m.start, half, yaw))
        {
            need(
                false,
                key,
                format!("the target starts on top of target {o}; give each its own start"),
            )?;
        }
    }
    let mut uavs = Vec::with_capacity(file.uavs.len());
    for (j, u) in file.uavs.iter().enumerate() {
        let fov = FovModel {
            half_angle_rad: u.fov_half_angle_deg.to_radians(),
            min_altitude_m: u.altitude_band_m[0],
            max_altitude_m: u.altitude_band_m[1],
        };
        let design = UavModel::new(file.ts_s, u.max_accel_mps2, u.max_speed_mps)
            .and_then(|model| lqr_design(model, file.tracking.q_diag, file.tracking.r_diag))
            .map_err(|source| ConvertError::Design { uav: j, source })?;
        let footprint = u.altitude_m * u.fov_half_angle_deg.to_radians().tan();
        uavs.push(UavSetup {
            altitude_m: u.altitude_m,
            start: Vector4::from(u.start),
            target: u.target,
            fov,
            intrinsics: camera_intrinsics(&u.camera, j)?,
            gimbal_max_rate_rad_s: u.gimbal_max_rate_deg_s.to_radians(),
            perfect_pointing: u.perfect_pointing,
            initial_aim_m: u.initial_aim_m.map(|p| Vector2::new(p[0], p[1])),
            noise_var_m2: u.noise_var_m2,
            los_min_visible_fraction: u.los_min_visible_fraction,
            sensor: SensorNoise {
                pixel_std_px: u.pixel_noise_std_px,
                attitude_std_rad: u.attitude_noise_std_deg.to_radians(),
            },
            detector: u.detector,
            min_target_pixels: u.min_target_pixels,
            target_height_m: u.target_height_m,
            design,
            trackers: TrackerParams::new(
                &file.tracking,
                u.noise_var_m2,
                footprint,
                file.targets[u.target].max_speed_mps,
            ),
        });
    }
    if let Some([uav, _]) = file.consensus.leave.iter().find(|l| l[0] >= uavs.len()) {
        return Err(Invalid {
            key: "consensus.leave".into(),
            expected: format!("UAV {uav} is not one of the {} UAVs", uavs.len()),
        }
        .into());
    }
    // Each target's team, when `dg2-team` flies: its graph, weights and step must work.
    let mut teams = Vec::new();
    if file.trackers.contains(&TrackerKind::Dg2Team) {
        for t in 0..targets.len() {
            let members: Vec<usize> = (0..uavs.len()).filter(|&j| uavs[j].target == t).collect();
            if members.is_empty() {
                continue;
            }
            let vars: Vec<f64> = members.iter().map(|&j| uavs[j].noise_var_m2).collect();
            let team = team_protocol(t, members, &file.consensus, &vars, file.tracking.affine)
                .map_err(|e| Invalid {
                    key: format!("consensus.{}", e.key),
                    expected: format!("the team of target {t}: {}", e.expected),
                })?;
            teams.push(team);
        }
    }
    let distractors = traffic(&file, &scene, &targets)?;
    Ok(Scenario {
        source_name: source_name.to_string(),
        file,
        scene,
        targets,
        distractors,
        uavs,
        teams,
    })
}

/// A camera's intrinsics with its lens; a lens that folds over inside the image (its
/// distortion cannot be inverted at a corner or an edge) is refused.
fn camera_intrinsics(c: &CameraSpec, uav: usize) -> Result<Intrinsics, Invalid> {
    let [k1, k2, p1, p2] = c.distortion;
    let k = Intrinsics::from_vertical_fov(c.width_px, c.height_px, c.vertical_fov_deg.to_radians())
        .with_distortion(Distortion { k1, k2, p1, p2 });
    let (w, h) = (f64::from(c.width_px), f64::from(c.height_px));
    for (u, v) in [
        (0.0, 0.0),
        (w, 0.0),
        (0.0, h),
        (w, h),
        (w / 2.0, 0.0),
        (0.0, h / 2.0),
    ] {
        need(
            k.undistort_pixel(&nalgebra::Point2::new(u, v)).is_some(),
            format!("uavs[{uav}].camera.distortion"),
            format!(
                "the lens {:?} cannot be inverted at pixel ({u}, {v}): it folds over inside the                  image; expected a distortion monotonic over the field of view",
                c.distortion
            ),
        )?;
    }
    Ok(k)
}

/// The distractor vehicles of `[distractors]`: distractor i drives `routes[i mod n]` from a
/// seeded random point along it at a seeded random speed, in `colours[i mod m]`; a start within
/// 8 m of a target's is drawn again (up to 20 times).
fn traffic(
    file: &ScenarioFile,
    scene: &Scene,
    targets: &[TargetMotion],
) -> Result<Vec<Distractor>, Invalid> {
    use rand::{RngExt, SeedableRng};
    let d = &file.distractors;
    if d.count == 0 {
        return Ok(Vec::new());
    }
    let routes: Vec<&Route> = if d.routes.is_empty() {
        scene.routes.iter().collect()
    } else {
        d.routes
            .iter()
            .enumerate()
            .map(|(i, name)| {
                scene.route(name).ok_or_else(|| Invalid {
                    key: format!("distractors.routes[{i}]"),
                    expected: format!("a route of scene `{}`, got `{name}`", scene.name),
                })
            })
            .collect::<Result<_, _>>()?
    };
    need(
        !routes.is_empty(),
        "distractors.routes",
        format!("scene `{}` has no routes for traffic to drive", scene.name),
    )?;
    let mut rng = rand::rngs::StdRng::seed_from_u64(d.seed.unwrap_or(file.seed) ^ 0x7472_6166);
    let mut out = Vec::with_capacity(d.count);
    for i in 0..d.count {
        let r = routes[i % routes.len()];
        let waypoints: Vec<Vector2<f64>> = r
            .waypoints_m
            .iter()
            .map(|w| Vector2::new(w[0], w[1]))
            .collect();
        let mut start = waypoints[0];
        for _ in 0..20 {
            start = point_along(&waypoints, r.closed, rng.random_range(0.0..1.0));
            if targets.iter().all(|t| (t.start - start).norm() > 8.0) {
                break;
            }
        }
        let [lo, hi] = d.speed_mps;
        let speed = if hi > lo {
            rng.random_range(lo..hi)
        } else {
            lo
        };
        out.push(Distractor {
            motion: TargetMotion {
                class: MotionClass::Route {
                    waypoints,
                    speed_mps: speed,
                    closed: r.closed,
                },
                start,
                max_speed_mps: speed,
            },
            colour: d.colours[i % d.colours.len()],
        });
    }
    Ok(out)
}

/// The point a `fraction` of the way along a polyline (by arc length).
fn point_along(waypoints: &[Vector2<f64>], closed: bool, fraction: f64) -> Vector2<f64> {
    let mut points = waypoints.to_vec();
    if closed && let Some(&first) = waypoints.first() {
        points.push(first);
    }
    let total: f64 = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let mut left = fraction * total;
    for w in points.windows(2) {
        let len = (w[1] - w[0]).norm();
        if left <= len && len > 0.0 {
            return w[0] + (w[1] - w[0]) * (left / len);
        }
        left -= len;
    }
    points.last().copied().unwrap_or_default()
}
