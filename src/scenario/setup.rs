//! [`Scenario`]: a scenario as the run takes it — every table converted into its domain type
//! (`build`), with its clock ([`Timing`]) and its random streams; the spec it came from is kept
//! only to be echoed.

use skytrack_render::Look;
use skytrack_sim::motion::TargetMotion;
use skytrack_sim::scene::Scene;

use super::consensus::{Consensus, Team};
use super::kinds::{MeasurementModel, TrackerKind};
use super::spec::ScenarioSpec;
use super::traffic::Distractor;
use super::uav::UavSetup;
use crate::streams::Streams;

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
    pub(super) streams: Streams,
    /// The measurement models compared.
    pub models: Vec<MeasurementModel>,
    /// The trackers compared.
    pub trackers: Vec<TrackerKind>,
    pub(super) look: Look,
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
    pub(super) echo: ScenarioSpec,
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
