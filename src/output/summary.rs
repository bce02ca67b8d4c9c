//! The content of `summary.json`: the input echoed (with its seed), what the run used, and the
//! metrics of every UAV copy. Nothing here depends on the wall clock or the host but the
//! adapter's name, so equivalent runs give identical files.

use serde::Serialize;

use crate::run::RunRecord;
use crate::run::summary::TrackerSummary;
use crate::scenario::analytic::AnalyticEcho;
use crate::scenario::{AnalyticSetup, Scenario, ScenarioSpec};

/// `summary.json` of a scenario run.
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioSummary<'a> {
    /// "scenario".
    pub mode: &'static str,
    /// The skytrack version that wrote it.
    pub skytrack_version: &'static str,
    /// Where the scenario came from.
    pub scenario_file: &'a str,
    /// Echo of the scenario (includes the seed).
    pub scenario: &'a ScenarioSpec,
    /// Scene name.
    pub scene: &'a str,
    /// Number of buildings in the scene.
    pub buildings: usize,
    /// Number of control steps.
    pub steps: usize,
    /// The adapter that rendered (absent when nothing was rendered).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub renderer: Option<RendererSummary<'a>>,
    /// Camera images rendered (measurements and saved frames).
    pub images_rendered: usize,
    /// Image files written under `frames/`.
    pub frames_written: usize,
    /// One entry per (measurement model, UAV, tracker) copy, with its visibility shares.
    pub trackers: &'a [TrackerSummary],
    /// Each `dg2-team` team's graph and exchanges, when they flew.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    pub teams: &'a [crate::run::record::TeamReport],
}

/// The adapter in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RendererSummary<'a> {
    /// Adapter name.
    pub adapter: &'a str,
    /// Backend.
    pub backend: &'a str,
    /// Device type.
    pub device_type: &'a str,
    /// Driver.
    pub driver: &'a str,
}

impl<'a> ScenarioSummary<'a> {
    /// The summary of `record`, a run of `s` whose copies `trackers` sums up.
    pub fn new(s: &'a Scenario, record: &'a RunRecord, trackers: &'a [TrackerSummary]) -> Self {
        Self {
            mode: "scenario",
            skytrack_version: env!("CARGO_PKG_VERSION"),
            scenario_file: &s.source_name,
            scenario: s.echo(),
            scene: &s.scene.name,
            buildings: record.buildings.len(),
            steps: record.steps(),
            renderer: record.adapter.as_ref().map(|a| RendererSummary {
                adapter: &a.name,
                backend: &a.backend,
                device_type: &a.device_type,
                driver: &a.driver,
            }),
            images_rendered: record.images_rendered,
            frames_written: record.frame_images,
            teams: &record.teams,
            trackers,
        }
    }
}

/// `summary.json` of an analytic run.
#[derive(Debug, Clone, Serialize)]
pub struct AnalyticSummary<'a> {
    /// "analytic".
    pub mode: &'static str,
    /// The skytrack version that wrote it.
    pub skytrack_version: &'static str,
    /// Echo of the configuration (includes the seed).
    pub config: AnalyticEcho<'a>,
    /// Number of steps.
    pub steps: usize,
    /// ε = β c(h) used by Algorithm 1 (m).
    pub residual_threshold_m: f64,
    /// One entry per tracker.
    pub trackers: &'a [TrackerSummary],
    /// The `dg2-team` copies' graph and exchanges, when they flew.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    pub teams: &'a [crate::run::record::TeamReport],
}

impl<'a> AnalyticSummary<'a> {
    /// The summary of `record`, a run of `setup` whose copies `trackers` sums up.
    pub fn new(
        setup: &'a AnalyticSetup,
        record: &'a RunRecord,
        trackers: &'a [TrackerSummary],
    ) -> Self {
        Self {
            mode: "analytic",
            skytrack_version: env!("CARGO_PKG_VERSION"),
            config: AnalyticEcho(&setup.spec),
            steps: record.steps(),
            residual_threshold_m: setup.residual_threshold_m(),
            trackers,
            teams: &record.teams,
        }
    }
}
