//! The scenario file format (`assets/scenarios/*.toml`): what each field means, its unit and its
//! default. Unknown fields are refused; fixed-length arrays must have exactly their length. The
//! ranges each value must lie in are checked in `validate` and listed in the README.
//!
//! The same structs serialise the scenario echo in `summary.json`.

use serde::{Deserialize, Serialize};
use skytrack_render::{Look, Sensor, Sun};
use skytrack_sim::fixed_array::{exact, exact_each, exact_option};

/// Which tracker a copy of a UAV flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TrackerKind {
    /// Position-feedback LQR baseline.
    Lqr,
    /// Constant-velocity Kalman filter + LQR.
    Kf,
    /// Interacting multiple model filter (constant velocity + coordinated turns) + LQR.
    Imm,
    /// Data-guided augmented LQR, Algorithm 1 (re-solve when ℰ > β c(h)).
    Dg1,
    /// Data-guided augmented LQR, Algorithm 2 (re-solve every step).
    Dg2,
    /// Algorithm 2 with its line-8 feed-forward (the constant-reference servo law on the
    /// model's one-step prediction) instead of the Stein feed-forward.
    #[value(name = "dg2-line8")]
    #[serde(rename = "dg2-line8")]
    Dg2Line8,
    /// Model-free Q-learning policy iteration (Algorithm 3) on the relative state to a Kalman
    /// reference.
    Qlearning,
    /// Q-learning on [e; z]: the UAV's error to the reference L z and the target's observable
    /// z, with the target operator learned online as the data-guided tracker learns it.
    #[value(name = "qlearning-ez")]
    #[serde(rename = "qlearning-ez")]
    QlearningEz,
    /// Algorithm 2 flown by a team: the copies of every UAV agree on the target model every
    /// N_h steps (Algorithm 5, the `consensus` settings).
    #[value(name = "dg2-team")]
    #[serde(rename = "dg2-team")]
    Dg2Team,
}

impl TrackerKind {
    /// The name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            TrackerKind::Lqr => "lqr",
            TrackerKind::Kf => "kf",
            TrackerKind::Imm => "imm",
            TrackerKind::Dg1 => "dg-alg1",
            TrackerKind::Dg2 => "dg-alg2",
            TrackerKind::Dg2Line8 => "dg-alg2-line8",
            TrackerKind::Qlearning => "qlearning",
            TrackerKind::QlearningEz => "qlearning-ez",
            TrackerKind::Dg2Team => "dg-alg2-team",
        }
    }

    /// Every tracker, in table order.
    pub const ALL: [TrackerKind; 9] = [
        TrackerKind::Lqr,
        TrackerKind::Kf,
        TrackerKind::Imm,
        TrackerKind::Dg1,
        TrackerKind::Dg2,
        TrackerKind::Dg2Line8,
        TrackerKind::Qlearning,
        TrackerKind::QlearningEz,
        TrackerKind::Dg2Team,
    ];

    /// The tracker η (3.26) is measured against.
    pub const BASELINE: TrackerKind = TrackerKind::Lqr;
}

/// Where a step's measurement comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeasurementModel {
    /// Truth + noise when the dissertation's disc test d_k < c(h) passes.
    IdealFov,
    /// Truth + noise when the ray-traced line of sight through the camera frustum is clear.
    #[default]
    LineOfSight,
    /// Truth + noise at every step (no occlusion at all).
    Always,
    /// The camera frame is rendered, the target detected and geolocated (2.7).
    Rendered,
}

impl MeasurementModel {
    /// The name used in files and tables.
    pub fn name(self) -> &'static str {
        match self {
            MeasurementModel::IdealFov => "ideal_fov",
            MeasurementModel::LineOfSight => "line_of_sight",
            MeasurementModel::Always => "always",
            MeasurementModel::Rendered => "rendered",
        }
    }
}

/// `measurement = "rendered"` or `measurement = ["ideal_fov", "rendered"]`: one model, or several
/// to compare on the same targets (each gets its own copies of every UAV and tracker).
fn one_or_many<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<MeasurementModel>, D::Error> {
    use serde::de::{self, IntoDeserializer, SeqAccess, Visitor};
    struct OneOrMany;
    impl<'de> Visitor<'de> for OneOrMany {
        type Value = Vec<MeasurementModel>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("a measurement model (ideal_fov, line_of_sight, always, rendered) or a list of them")
        }
        fn visit_str<E: de::Error>(self, s: &str) -> Result<Self::Value, E> {
            MeasurementModel::deserialize(s.into_deserializer()).map(|m| vec![m])
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut models = Vec::new();
            while let Some(m) = seq.next_element()? {
                models.push(m);
            }
            Ok(models)
        }
    }
    d.deserialize_any(OneOrMany)
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// `open` or `city` (the shipped scenes), or a scene file path relative to this file.
    pub scene: String,
    /// Control period Ts (s).
    #[serde(default = "defaults::ts_s")]
    pub ts_s: f64,
    /// Simulated time (s).
    #[serde(default = "defaults::duration_s")]
    pub duration_s: f64,
    /// Fixed physics step (s); Ts must be a whole number of them.
    #[serde(default = "defaults::physics_dt_s")]
    pub physics_dt_s: f64,
    /// Seed of the measurement-noise streams.
    #[serde(default = "defaults::seed")]
    pub seed: u64,
    /// Where measurements come from; several models are compared side by side.
    #[serde(default = "defaults::measurement", deserialize_with = "one_or_many")]
    pub measurement: Vec<MeasurementModel>,
    /// Trackers compared; each flies its own copy of every UAV.
    #[serde(default = "defaults::trackers")]
    pub trackers: Vec<TrackerKind>,
    /// Tracker tuning.
    #[serde(default)]
    pub tracking: TrackingSpec,
    /// How the `dg2-team` copies of the UAVs tracking one target agree (chapter 5).
    #[serde(default)]
    pub consensus: ConsensusSpec,
    /// How the cameras' pictures look (realism options; all off by default).
    #[serde(default, skip_serializing_if = "RenderSpec::is_off")]
    pub render: RenderSpec,
    /// Other traffic on the streets (none by default).
    #[serde(default, skip_serializing_if = "DistractorSpec::is_none")]
    pub distractors: DistractorSpec,
    /// Target vehicles.
    pub targets: Vec<TargetSpec>,
    /// UAVs.
    pub uavs: Vec<UavSpec>,
}

/// `[render]`: the realism options of the rendered frames, all off by default (flat-shaded
/// boxes, a fixed fill light, a uniform sky, an ideal sensor). Lens distortion is a camera's
/// (`uavs[j].camera.distortion`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderSpec {
    /// 4× multisampling of the colour image (the id image stays exact).
    pub msaa: bool,
    /// A sun with shadow mapping.
    pub sun: bool,
    /// The sun's azimuth, clockwise from north (deg).
    pub sun_azimuth_deg: f64,
    /// The sun's elevation (deg), in (0, 90].
    pub sun_elevation_deg: f64,
    /// Side of the shadow map (px), 256–8192.
    pub shadow_map_px: u32,
    /// A sky gradient by view direction.
    pub sky: bool,
    /// Varied building colours, facades with windows, roofs and an asphalt ground.
    pub textures: bool,
    /// Sensor shot and read noise.
    pub sensor_noise: bool,
    /// Exposure gain before the 8-bit clip (1: as rendered).
    pub exposure: f64,
    /// Read noise σ (8-bit digital numbers).
    pub read_noise_dn: f64,
    /// Full-well capacity (e⁻ at full scale) setting the shot noise.
    pub full_well_e: f64,
}

impl Default for RenderSpec {
    fn default() -> Self {
        Self {
            msaa: false,
            sun: false,
            sun_azimuth_deg: 135.0,
            sun_elevation_deg: 50.0,
            shadow_map_px: 1024,
            sky: false,
            textures: false,
            sensor_noise: false,
            exposure: 1.0,
            read_noise_dn: 4.0,
            full_well_e: 2000.0,
        }
    }
}

impl RenderSpec {
    /// Everything at its default (off).
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }

    /// The renderer's realism options; the sensor noise stream is seeded from `seed`. Exposure
    /// other than 1 without `sensor_noise` is a noiseless sensor.
    pub fn look(&self, seed: u64) -> Look {
        let noisy = self.sensor_noise;
        Look {
            sun: self.sun.then_some(self.sun_parameters()),
            sensor: (noisy || self.exposure != 1.0).then_some(Sensor {
                read_noise_dn: if noisy { self.read_noise_dn } else { 0.0 },
                full_well_e: if noisy { self.full_well_e } else { 0.0 },
                ..self.sensor_parameters(seed)
            }),
            ..self.every_parameter()
        }
    }

    /// Every parameter present, whether its option is on or not, so that all are checked.
    pub(crate) fn every_parameter(&self) -> Look {
        Look {
            msaa_samples: if self.msaa { 4 } else { 1 },
            sun: Some(self.sun_parameters()),
            sky: self.sky,
            textures: self.textures,
            sensor: Some(self.sensor_parameters(0)),
        }
    }

    fn sun_parameters(&self) -> Sun {
        Sun {
            azimuth_deg: self.sun_azimuth_deg,
            elevation_deg: self.sun_elevation_deg,
            shadow_map_px: self.shadow_map_px,
        }
    }

    fn sensor_parameters(&self, seed: u64) -> Sensor {
        Sensor {
            exposure: self.exposure,
            read_noise_dn: self.read_noise_dn,
            full_well_e: self.full_well_e,
            seed: seed ^ 0x7365_6e73_6f72,
        }
    }

    /// The key in this table of a [`Look`] field as `Look::validate` names it.
    pub(crate) fn key_of(look_field: &str) -> &'static str {
        match look_field {
            "msaa_samples" => "msaa",
            "sun.azimuth_deg" => "sun_azimuth_deg",
            "sun.elevation_deg" => "sun_elevation_deg",
            "sun.shadow_map_px" => "shadow_map_px",
            "sensor.exposure" => "exposure",
            "sensor.read_noise_dn" => "read_noise_dn",
            _ => "full_well_e",
        }
    }

    /// Every option on, at the defaults of its parameters.
    pub fn all_on() -> Self {
        Self {
            msaa: true,
            sun: true,
            sky: true,
            textures: true,
            sensor_noise: true,
            ..Self::default()
        }
    }
}

/// `[distractors]`: other vehicles driving the scene's routes, some perhaps in the target's
/// colour, for the colour detector to tell apart. Distractor i drives `routes[i mod n]` in
/// `colours[i mod m]`, starting at a seeded random point along it, at a seeded random speed in
/// `speed_mps`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DistractorSpec {
    /// How many.
    pub count: usize,
    /// Routes of the scene they drive (empty: every route of the scene).
    pub routes: Vec<String>,
    /// Linear RGB colours in [0, 1], cycled.
    pub colours: Vec<[f64; 3]>,
    /// Range of their cruise speeds [min, max] (m/s).
    #[serde(deserialize_with = "exact")]
    pub speed_mps: [f64; 2],
    /// Seed of their starts and speeds (default: the scenario's seed).
    pub seed: Option<u64>,
}

/// The colour of the target vehicles (linear RGB).
pub const TARGET_COLOUR: [f64; 3] = [0.92, 0.12, 0.10];

impl Default for DistractorSpec {
    fn default() -> Self {
        Self {
            count: 0,
            routes: Vec::new(),
            colours: vec![
                TARGET_COLOUR,
                [0.15, 0.35, 0.75],
                [0.90, 0.90, 0.88],
                [0.20, 0.20, 0.22],
            ],
            speed_mps: [4.0, 9.0],
            seed: None,
        }
    }
}

impl DistractorSpec {
    /// No distractors, and nothing else set.
    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }
}

/// The defaults of the scenario format.
pub(crate) mod defaults {
    use super::*;
    pub fn ts_s() -> f64 {
        2.0
    }
    pub fn duration_s() -> f64 {
        60.0
    }
    pub fn physics_dt_s() -> f64 {
        1.0 / 60.0
    }
    pub fn seed() -> u64 {
        1
    }
    pub fn measurement() -> Vec<MeasurementModel> {
        vec![MeasurementModel::default()]
    }
    pub fn trackers() -> Vec<TrackerKind> {
        vec![
            TrackerKind::Lqr,
            TrackerKind::Kf,
            TrackerKind::Imm,
            TrackerKind::Dg1,
            TrackerKind::Dg2,
        ]
    }
    pub fn max_speed() -> f64 {
        8.0
    }
    pub fn fov_half_angle_deg() -> f64 {
        30.0
    }
    pub fn altitude_band_m() -> [f64; 2] {
        [10.0, 150.0]
    }
    pub fn gimbal_rate() -> f64 {
        60.0
    }
    pub fn noise_var() -> f64 {
        1.0
    }
    pub fn max_accel() -> f64 {
        5.0
    }
    pub fn uav_max_speed() -> f64 {
        10.0
    }
    pub fn los_fraction() -> f64 {
        0.2
    }
    pub fn pixel_noise() -> f64 {
        0.5
    }
    pub fn attitude_noise() -> f64 {
        0.1
    }
    pub fn min_pixels() -> usize {
        20
    }
    pub fn target_height() -> f64 {
        skytrack_sim::world::VEHICLE_SIZE_M[2] / 2.0
    }
    pub fn q_diag() -> [f64; 4] {
        [1.0, 1.0, 0.1, 0.1]
    }
    pub fn r_diag() -> [f64; 2] {
        [0.5, 0.5]
    }
}

/// Tracker tuning, shared by scenarios and the analytic loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingSpec {
    /// m, snapshots before the data-guided law.
    pub snapshots: usize,
    /// Forgetting factor ρ.
    pub rho: f64,
    /// Stability-constrained fit.
    pub stable: bool,
    /// Affine observable.
    pub affine: bool,
    /// Noise-bias correction (3.8) with each UAV's σ².
    pub noise_correction: bool,
    /// β of Algorithm 1.
    pub beta: f64,
    /// Diagonal of Q.
    #[serde(deserialize_with = "exact")]
    pub q_diag: [f64; 4],
    /// Diagonal of R.
    #[serde(deserialize_with = "exact")]
    pub r_diag: [f64; 2],
    /// Kalman filter's acceleration noise spectral density (m²/s³).
    pub kf_process_noise: f64,
    /// IMM filter's acceleration noise spectral density, every mode (m²/s³).
    pub imm_process_noise: f64,
    /// |ω| of the IMM's two coordinated-turn modes (rad/s).
    pub imm_turn_rate_rad_s: f64,
    /// Probability that the IMM's target leaves its mode from one period to the next.
    pub imm_switch_probability: f64,
    /// Q-learning: N, samples per estimation interval (at least the Q-function's parameters:
    /// 21 for `qlearning`, 36 for `qlearning-ez`, 45 with the affine observable).
    pub qlearning_samples: usize,
    /// Q-learning: run with N below the parameter count anyway, to show the failure.
    pub qlearning_allow_underdetermined: bool,
    /// Q-learning: how each interval is estimated, `rls` (4.12) or `lstd` (LSTD-Q with a
    /// constant feature, unbiased under noise).
    pub qlearning_estimator: QEstimatorSpec,
    /// Q-learning: β of S₀ = β I (4.12).
    pub qlearning_rls_scale: f64,
    /// Q-learning: σ_e, exploration per input, divided by √j (m/s²).
    pub qlearning_exploration_std: f64,
    /// Q-learning: discount factor γ.
    pub qlearning_discount: f64,
    /// Q-learning: steps with a reference before the learner takes samples.
    pub qlearning_settle_steps: usize,
    /// Q-learning: the acceleration noise spectral density of the `qlearning` tracker's
    /// reference Kalman filter (m²/s³). Its innovations are process noise to the learner, so it
    /// is far smoother than the tracking filter's: the default suits a constant-velocity target
    /// (chapter 4's) and lags a manoeuvring one.
    pub qlearning_reference_noise: f64,
}

impl Default for TrackingSpec {
    fn default() -> Self {
        // The data-guided, Kalman and IMM defaults were chosen on training seeds, each by the
        // same rule (assets/studies/ch3-tuning-*.toml; docs/results.md, "Tuning"). The
        // dissertation's Table 3.1 has m = 10 and leaves ρ open (ρ = 1 is no forgetting). The
        // Q-learning estimator and reference filter were chosen the same way on the chapter-4
        // setting (assets/studies/ch4-tuning-noise.toml; docs/results-ch4.md); N, σ_e, β and γ
        // are the text's.
        Self {
            snapshots: 3,
            rho: 0.3,
            stable: false,
            affine: false,
            noise_correction: true,
            beta: 0.2,
            q_diag: defaults::q_diag(),
            r_diag: defaults::r_diag(),
            kf_process_noise: 2.0,
            imm_process_noise: 0.5,
            imm_turn_rate_rad_s: 0.25,
            imm_switch_probability: 0.1,
            qlearning_samples: 80,
            qlearning_allow_underdetermined: false,
            qlearning_estimator: QEstimatorSpec::Lstd,
            qlearning_rls_scale: 1e6,
            qlearning_exploration_std: 1.0,
            qlearning_discount: 0.99,
            qlearning_settle_steps: 10,
            qlearning_reference_noise: 1e-8,
        }
    }
}

/// How a team agrees on the target model (Chapter 5; the `dg2-team` tracker).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConsensusSpec {
    /// What is agreed on: `operators` (the learned 𝒜_j, the chapter's) or `data` (the DMD sums
    /// C_j, G_j; 𝒜 = G C⁻¹).
    pub fusion: FusionSpec,
    /// `average` (the exact weighted average (5.4)), `static` (rounds of (I − εL)), `dynamic`
    /// (5.9) or `edge` (per-edge running sums, robust to drops and delays).
    pub method: MethodSpec,
    /// Rounds per exchange of `static`.
    pub rounds: usize,
    /// The communication graph: `path`, `ring`, `complete` or `star` over the team's UAVs in
    /// order, unless `edges` lists them.
    pub graph: GraphSpec,
    /// An explicit edge list [[i, j], …] of UAV indices (overrides `graph`).
    pub edges: Option<Vec<[usize; 2]>>,
    /// ε or k_I; default 2/(λ₂ + λ_N), halved for `edge`. Must lie below 2/λ_N.
    pub step: Option<f64>,
    /// N_h: an exchange every this many control steps.
    pub horizon_steps: usize,
    /// Hold the agreed law until the next exchange (default: refine it from each UAV's own
    /// later measurements).
    pub hold: bool,
    /// Member weights: `inverse_variance` (1/σ_j², the default) or `equal`.
    pub weights: WeightsSpec,
    /// Probability that a directed message is dropped (`dynamic`, `edge`).
    pub drop_probability: f64,
    /// Exchanges a message arrives late by (`dynamic`, `edge`).
    pub delay_exchanges: usize,
    /// Drop a link's two directions together (one draw per edge and step) instead of each
    /// direction on its own.
    pub symmetric_drops: bool,
    /// Members that leave mid-run: [[uav, step], …] — from that control step on the UAV
    /// sends and adopts nothing and flies its own model.
    pub leave: Vec<[usize; 2]>,
}

impl Default for ConsensusSpec {
    fn default() -> Self {
        Self {
            fusion: FusionSpec::Operators,
            method: MethodSpec::Average,
            rounds: 1,
            graph: GraphSpec::Path,
            edges: None,
            step: None,
            horizon_steps: 1,
            hold: false,
            weights: WeightsSpec::InverseVariance,
            drop_probability: 0.0,
            delay_exchanges: 0,
            symmetric_drops: false,
            leave: Vec::new(),
        }
    }
}

/// [`ConsensusSpec::fusion`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum FusionSpec {
    /// The learned operators.
    #[default]
    Operators,
    /// The DMD data sums.
    Data,
}

/// [`ConsensusSpec::method`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum MethodSpec {
    /// The exact weighted average (5.4).
    #[default]
    Average,
    /// Static consensus (5.5)–(5.6).
    Static,
    /// Dynamic average consensus (5.9).
    Dynamic,
    /// Per-edge running sums.
    Edge,
}

/// [`ConsensusSpec::graph`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum GraphSpec {
    /// 0 – 1 – … – (n−1).
    #[default]
    Path,
    /// The path closed into a ring.
    Ring,
    /// Every pair joined.
    Complete,
    /// UAV 0 joined to every other.
    Star,
}

/// [`ConsensusSpec::weights`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WeightsSpec {
    /// λ_j = 1/σ_j².
    #[default]
    InverseVariance,
    /// λ_j = 1.
    Equal,
}

/// The Q-learner's estimator, as files name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum QEstimatorSpec {
    /// Recursive least squares (4.12), as Algorithm 3 prints it.
    Rls,
    /// LSTD-Q with a constant feature.
    #[default]
    Lstd,
}

/// A target vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Top speed v̄_t (m/s).
    #[serde(default = "defaults::max_speed")]
    pub max_speed_mps: f64,
    /// How it moves.
    pub motion: MotionSpec,
}

/// A motion class and its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "class", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MotionSpec {
    /// Constant velocity.
    Cv {
        /// Start [east, north] (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Velocity (m/s).
        #[serde(deserialize_with = "exact")]
        velocity_mps: [f64; 2],
    },
    /// Spiral ṗ = (−λ I + ω J)(p − c), the uncontrolled linear system (`class = "linear"` is
    /// accepted too: the name it had before the controlled linear class existed).
    #[serde(alias = "linear")]
    Spiral {
        /// Start (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Centre c (m).
        #[serde(deserialize_with = "exact")]
        centre_m: [f64; 2],
        /// λ (1/s).
        decay_per_s: f64,
        /// ω (rad/s).
        turn_rate_rad_s: f64,
    },
    /// The controlled linear system: the double integrator driven by a rotating input of
    /// constant magnitude.
    ControlledLinear {
        /// Start (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Velocity at t = 0 (m/s).
        #[serde(deserialize_with = "exact")]
        velocity_mps: [f64; 2],
        /// Input magnitude (m/s²).
        accel_mps2: f64,
        /// Period of the input's rotation (s).
        period_s: f64,
    },
    /// A unicycle whose speed and turn rate vary sinusoidally in time.
    Unicycle {
        /// Start (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Heading at t = 0, counter-clockwise from east (deg).
        heading_deg: f64,
        /// Mean speed (m/s).
        speed_mps: f64,
        /// Speed amplitude (m/s).
        speed_amplitude_mps: f64,
        /// Turn-rate amplitude (rad/s).
        turn_rate_amplitude_rad_s: f64,
        /// Period of both inputs (s).
        period_s: f64,
    },
    /// Figure-eight.
    FigureEight {
        /// Start (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Half width (m).
        half_width_m: f64,
        /// Half height (m).
        half_height_m: f64,
        /// Period (s).
        period_s: f64,
    },
    /// Hard acceleration and braking along a heading.
    Aggressive {
        /// Start (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Heading, counter-clockwise from east (deg).
        heading_deg: f64,
        /// Speed at t = 0 (m/s).
        initial_speed_mps: f64,
        /// [duration s, acceleration m/s²] phases.
        #[serde(deserialize_with = "exact_each")]
        phases: Vec<[f64; 2]>,
    },
    /// Follow a route of the scene.
    Route {
        /// Route name in the scene.
        route: String,
        /// Cruise speed (m/s).
        speed_mps: f64,
    },
}

/// Camera intrinsics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Full vertical field of view (deg).
    pub vertical_fov_deg: f64,
    /// Brown–Conrady lens distortion [k1, k2, p1, p2], OpenCV's convention (zeros: a pinhole).
    #[serde(
        default,
        deserialize_with = "exact",
        skip_serializing_if = "no_distortion"
    )]
    pub distortion: [f64; 4],
}

fn no_distortion(k: &[f64; 4]) -> bool {
    *k == [0.0; 4]
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self {
            width_px: 640,
            height_px: 480,
            vertical_fov_deg: 60.0,
            distortion: [0.0; 4],
        }
    }
}

/// A UAV with its camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavSpec {
    /// Fixed altitude h (m).
    pub altitude_m: f64,
    /// Start state [p_x, p_y, v_x, v_y].
    #[serde(deserialize_with = "exact")]
    pub start: [f64; 4],
    /// Index of the target it tracks.
    #[serde(default)]
    pub target: usize,
    /// Ideal-FOV half-angle θ of (2.5) (deg).
    #[serde(default = "defaults::fov_half_angle_deg")]
    pub fov_half_angle_deg: f64,
    /// (h₀, h_max) of (2.5) (m).
    #[serde(default = "defaults::altitude_band_m", deserialize_with = "exact")]
    pub altitude_band_m: [f64; 2],
    /// Camera intrinsics.
    #[serde(default)]
    pub camera: CameraSpec,
    /// Gimbal yaw/pitch rate limit (deg/s).
    #[serde(default = "defaults::gimbal_rate")]
    pub gimbal_max_rate_deg_s: f64,
    /// Point the gimbal at the true target instead of the tracker's estimate.
    #[serde(default)]
    pub perfect_pointing: bool,
    /// Where the gimbal looks before the tracker has an estimate (a hand-off cue) [east, north]
    /// (m); without it the camera looks straight down until it first sees the target.
    #[serde(default, deserialize_with = "exact_option")]
    pub initial_aim_m: Option<[f64; 2]>,
    /// Measurement noise variance σ² per axis (m²).
    #[serde(default = "defaults::noise_var")]
    pub noise_var_m2: f64,
    /// Acceleration limit ū per axis (m/s²).
    #[serde(default = "defaults::max_accel")]
    pub max_accel_mps2: f64,
    /// Speed limit v̄_a (m/s).
    #[serde(default = "defaults::uav_max_speed")]
    pub max_speed_mps: f64,
    /// Share of the target's sample points that must be visible for line of sight.
    #[serde(default = "defaults::los_fraction")]
    pub los_min_visible_fraction: f64,
    /// Rendered mode: centroid noise per image axis (px).
    #[serde(default = "defaults::pixel_noise")]
    pub pixel_noise_std_px: f64,
    /// Rendered mode: gimbal-angle noise per angle (deg).
    #[serde(default = "defaults::attitude_noise")]
    pub attitude_noise_std_deg: f64,
    /// Rendered mode: which detector finds the target.
    #[serde(default)]
    pub detector: DetectorKind,
    /// Rendered mode: fewest target pixels that count as a detection.
    #[serde(default = "defaults::min_pixels")]
    pub min_target_pixels: usize,
    /// Rendered mode: h₀ of (2.7), the height of the target's reference point (m); default the
    /// vehicle's centre height, which makes the flat-Earth estimate unbiased on flat ground.
    #[serde(default = "defaults::target_height")]
    pub target_height_m: f64,
}

/// How rendered frames are searched for the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DetectorKind {
    /// The renderer's exact per-object id image.
    #[default]
    Ids,
    /// The colour image alone: colour segmentation and connected components.
    Colour,
}
