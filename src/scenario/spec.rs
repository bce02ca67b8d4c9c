//! The scenario file (`assets/scenarios/*.toml`): its top-level table ([`ScenarioSpec`]) with
//! the default of every field, and the checks of what that table itself holds (the timing, the
//! lists of models and trackers). Unknown fields are refused; fixed-length arrays must have
//! exactly their length. The tables it holds have files of their own (`tracking`, `consensus`,
//! `render`, `traffic`, `target`, `uav`); [`crate::scenario::Scenario`] is what they become.
//!
//! The same structs serialise the scenario echo in `summary.json`.

use serde::{Deserialize, Serialize};

use super::consensus::ConsensusSpec;
use super::kinds::{MeasurementModel, TrackerKind};
use super::render::RenderSpec;
use super::target::TargetSpec;
use super::tracking::TrackingSpec;
use super::traffic::DistractorSpec;
use super::uav::UavSpec;
use crate::config::check::{Check, distinct, need, range};

/// Control period range (s).
pub const TS_RANGE_S: [f64; 2] = [0.01, 600.0];
/// Physics step range (s).
pub const PHYSICS_DT_RANGE_S: [f64; 2] = [1e-4, 0.1];
/// Longest simulated time (s); the run budget usually binds first.
pub const MAX_DURATION_S: f64 = 1e7;
/// Most targets, and most UAVs, in one scenario.
pub const MAX_BODIES: usize = 64;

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
pub struct ScenarioSpec {
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// `open`, `city` or `district` (the shipped scenes), or a scene file path relative to this file.
    pub scene: String,
    /// Control period Ts (s).
    #[serde(default = "default_ts_s")]
    pub ts_s: f64,
    /// Simulated time (s).
    #[serde(default = "default_duration_s")]
    pub duration_s: f64,
    /// Fixed physics step (s); Ts must be a whole number of them.
    #[serde(default = "default_physics_dt_s")]
    pub physics_dt_s: f64,
    /// Seed of the run's random streams (a run's `--seed` or a study's seeds replace it).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Where measurements come from; several models are compared side by side.
    #[serde(default = "default_measurement", deserialize_with = "one_or_many")]
    pub measurement: Vec<MeasurementModel>,
    /// Trackers compared; each flies its own copy of every UAV.
    #[serde(default = "TrackerKind::defaults")]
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

fn default_ts_s() -> f64 {
    2.0
}
fn default_duration_s() -> f64 {
    60.0
}
fn default_physics_dt_s() -> f64 {
    1.0 / 60.0
}
fn default_seed() -> u64 {
    1
}
fn default_measurement() -> Vec<MeasurementModel> {
    vec![MeasurementModel::default()]
}

/// A control period and a simulated time of at least two periods.
pub fn check_period_and_duration(ts_s: f64, duration_s: f64) -> Check {
    range("ts_s", ts_s, TS_RANGE_S, "a control period (s)")?;
    range(
        "duration_s",
        duration_s,
        [2.0 * ts_s, MAX_DURATION_S],
        "a simulated time of at least two periods (s)",
    )
}

/// One to nine trackers, none twice.
pub fn check_trackers(trackers: &[TrackerKind]) -> Check {
    need(
        (1..=TrackerKind::ALL.len()).contains(&trackers.len()),
        "trackers",
        format!(
            "name one to {} trackers (lqr, kf, imm, dg1, dg2, dg2-line8, qlearning, qlearning-ez, \
             dg2-team)",
            TrackerKind::ALL.len()
        ),
    )?;
    distinct("trackers", trackers, "tracker")
}

impl ScenarioSpec {
    /// The checks of the top-level table: the description's length, the period, the physics
    /// step (Ts a whole number of them), the duration, the models and trackers compared, and
    /// how many targets and UAVs.
    pub fn check(&self) -> Check {
        need(
            self.description.chars().count() <= 4096,
            "description",
            "expected at most 4096 characters",
        )?;
        range("ts_s", self.ts_s, TS_RANGE_S, "a control period (s)")?;
        range(
            "physics_dt_s",
            self.physics_dt_s,
            PHYSICS_DT_RANGE_S,
            "a physics step (s)",
        )?;
        let ratio = self.ts_s / self.physics_dt_s;
        need(
            ratio.round() >= 1.0 && (ratio - ratio.round()).abs() < 1e-6,
            "ts_s",
            format!(
                "must be a whole number (≥ 1) of physics steps (physics_dt_s = {} s); got {ratio} steps",
                self.physics_dt_s
            ),
        )?;
        check_period_and_duration(self.ts_s, self.duration_s)?;
        need(
            (1..=4).contains(&self.measurement.len()),
            "measurement",
            "name one to four measurement models (ideal_fov, line_of_sight, always, rendered)",
        )?;
        distinct("measurement", &self.measurement, "measurement model")?;
        check_trackers(&self.trackers)?;
        need(
            (1..=MAX_BODIES).contains(&self.targets.len()),
            "targets",
            format!("a scenario needs 1 to {MAX_BODIES} targets"),
        )?;
        need(
            (1..=MAX_BODIES).contains(&self.uavs.len()),
            "uavs",
            format!("a scenario needs 1 to {MAX_BODIES} UAVs"),
        )
    }
}
