//! What a run is asked to do, from the user's files and overrides to validated domain types.
//!
//! One file per table of the scenario file, each holding the spec of that table (its fields,
//! units and defaults), the range of every value and the conversion into the domain type the
//! run takes — "parse, don't validate": a [`Scenario`] exists only if its file parsed, every value
//! is in range, its scene is sane and every UAV's LQ design solved, so a run never meets bad
//! input.
//!
//! - [`spec`]: the top-level table ([`ScenarioSpec`]); [`kinds`]: trackers and measurement models;
//! - [`tracking`], [`consensus`], [`render`], [`traffic`], [`target`], [`uav`]: the tables;
//! - [`scene`]: the scene a scenario names; [`build`]: the spec and scene → [`Scenario`];
//! - [`analytic`]: the analytic loop's spec ([`AnalyticSpec`]) → [`AnalyticSetup`].

pub mod analytic;
pub mod build;
pub mod consensus;
pub mod kinds;
pub mod render;
pub mod scene;
pub mod spec;
pub mod target;
pub mod tracking;
pub mod traffic;
pub mod uav;

use std::path::Path;

use skytrack_render::Look;
use skytrack_sim::motion::TargetMotion;
use skytrack_sim::scene::Scene;

pub use analytic::{AnalyticSetup, AnalyticSpec, TargetClass};
pub use build::ScenarioInput;
pub use consensus::{
    Consensus, ConsensusSpec, FusionSpec, GraphSpec, MethodSpec, Team, WeightsSpec,
};
pub use kinds::{MeasurementModel, TrackerKind};
pub use render::RenderSpec;
pub use spec::ScenarioSpec;
pub use target::{MotionSpec, TargetSpec};
pub use tracking::{QEstimatorSpec, TrackerParams, TrackingSpec, Tuning, lqr_design};
pub use traffic::{Distractor, DistractorSpec, MAX_DISTRACTORS, TARGET_COLOUR};
pub use uav::{CameraSpec, DetectorKind, MAX_IMAGE_SIDE_PX, MIN_IMAGE_SIDE_PX, UavSetup, UavSpec};

use crate::config::{self, ConfigError, Document, Override};
use crate::streams::Streams;

/// The scenario `skytrack run` uses when given none.
pub const DEFAULT_SCENARIO: &str = include_str!("../../assets/scenarios/default.toml");
/// Name the embedded default scenario goes by in messages.
pub const DEFAULT_SCENARIO_NAME: &str = "<embedded default scenario>";

/// A run's clock: the control period, the simulated time and the physics step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Control period Ts (s).
    pub ts_s: f64,
    /// Simulated time (s).
    pub duration_s: f64,
    /// Fixed physics step (s); Ts is a whole number of them.
    pub physics_dt_s: f64,
}

impl Timing {
    /// Number of control steps, round(duration / Ts).
    pub fn steps(&self) -> usize {
        (self.duration_s / self.ts_s + 1e-9).round() as usize
    }

    /// Physics steps per control period (≥ 1 by validation).
    pub fn physics_steps_per_period(&self) -> u64 {
        (self.ts_s / self.physics_dt_s).round() as u64
    }
}

/// A validated scenario with its scene: what `run::scenario` takes.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where it came from (a path, or the embedded default's name).
    pub source_name: String,
    /// The clock.
    pub timing: Timing,
    streams: Streams,
    /// The measurement models compared.
    pub models: Vec<MeasurementModel>,
    /// The trackers compared.
    pub trackers: Vec<TrackerKind>,
    look: Look,
    /// Steps of the transient: the m snapshots before the data-guided law may act.
    pub transient_steps: usize,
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
    /// The teams' exchange settings: departures and message drops.
    pub consensus: Consensus,
    /// The spec as read, defaults filled in: echoed in `summary.json`, never read by the run.
    echo: ScenarioSpec,
}

impl Scenario {
    /// Control period Ts (s).
    pub fn ts_s(&self) -> f64 {
        self.timing.ts_s
    }

    /// Simulated time (s).
    pub fn duration_s(&self) -> f64 {
        self.timing.duration_s
    }

    /// Number of control steps.
    pub fn steps(&self) -> usize {
        self.timing.steps()
    }

    /// Physics steps per control period.
    pub fn physics_steps_per_period(&self) -> u64 {
        self.timing.physics_steps_per_period()
    }

    /// The seed of the run's random streams.
    pub fn seed(&self) -> u64 {
        self.streams.seed()
    }

    /// The run's random streams.
    pub fn streams(&self) -> Streams {
        self.streams
    }

    /// The same scenario with another seed (the echo shows it; the traffic, drawn from the
    /// scenario file's seed, stays where it is).
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.streams = Streams::new(seed);
        self.echo.seed = seed;
        self
    }

    /// The measurement models compared.
    pub fn models(&self) -> &[MeasurementModel] {
        &self.models
    }

    /// The trackers compared.
    pub fn trackers(&self) -> &[TrackerKind] {
        &self.trackers
    }

    /// The renderer's realism options, the sensor noise seeded from the run's streams.
    pub fn look(&self) -> Look {
        let mut look = self.look;
        if let Some(sensor) = &mut look.sensor {
            sensor.seed = self.streams.sensor_noise_seed();
        }
        look
    }

    /// The spec as read with every default, as `summary.json` echoes it.
    pub fn echo(&self) -> &ScenarioSpec {
        &self.echo
    }
}

/// The scenario of `doc` with `overrides` applied; `dir` resolves a relative scene path. Every
/// error is located where its value came from.
pub fn from_document(
    mut doc: Document,
    dir: &Path,
    overrides: &[Override],
) -> Result<Scenario, ConfigError> {
    let spec: ScenarioSpec = doc.apply(overrides)?;
    from_spec(&doc, spec, dir)
}

/// The scenario `spec` parsed from `doc` (which locates its errors): its scene loaded from
/// `dir`, every table converted.
pub fn from_spec(doc: &Document, spec: ScenarioSpec, dir: &Path) -> Result<Scenario, ConfigError> {
    let scene = scene::load_scene(doc, &spec.scene, dir)?;
    Scenario::try_from(ScenarioInput {
        source_name: doc.name().to_string(),
        spec,
        scene,
    })
    .map_err(|e| doc.invalid(e))
}

/// Loads a scenario from its text; `dir` resolves relative scene paths.
pub fn load(source_name: &str, text: &str, dir: &Path) -> Result<Scenario, ConfigError> {
    from_document(Document::parse(source_name, text)?, dir, &[])
}

/// Reads and loads a scenario file (a regular UTF-8 file of at most 1 MiB) with `overrides`.
pub fn load_file_with(path: &Path, overrides: &[Override]) -> Result<Scenario, ConfigError> {
    let doc = config::read_document(path)?;
    from_document(doc, path.parent().unwrap_or(Path::new(".")), overrides)
}

/// Reads and loads a scenario file.
pub fn load_file(path: &Path) -> Result<Scenario, ConfigError> {
    load_file_with(path, &[])
}

/// The embedded default scenario, as a document.
pub fn default_document() -> Result<Document, ConfigError> {
    Document::parse(DEFAULT_SCENARIO_NAME, DEFAULT_SCENARIO)
}

/// The embedded default scenario.
pub fn load_default() -> Result<Scenario, ConfigError> {
    from_document(default_document()?, Path::new("."), &[])
}

#[cfg(test)]
mod tests;
