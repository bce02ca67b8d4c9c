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
pub mod setup;
pub mod spec;
pub mod target;
pub mod tracking;
pub mod traffic;
pub mod uav;

use std::path::Path;

pub use analytic::{AnalyticSetup, AnalyticSpec, TargetClass};
pub use build::ScenarioInput;
pub use consensus::{
    Consensus, ConsensusSpec, FusionSpec, GraphSpec, MethodSpec, Team, WeightsSpec,
};
pub use kinds::{MeasurementModel, TrackerKind};
pub use render::RenderSpec;
pub use setup::{Scenario, Timing};
pub use spec::ScenarioSpec;
pub use target::{MotionSpec, TargetSpec};
pub use tracking::{QEstimatorSpec, TrackerParams, TrackingSpec, Tuning, lqr_design};
pub use traffic::{Distractor, DistractorSpec, MAX_DISTRACTORS, TARGET_COLOUR};
pub use uav::{CameraSpec, DetectorKind, MAX_IMAGE_SIDE_PX, MIN_IMAGE_SIDE_PX, UavSetup, UavSpec};

use crate::config::{self, ConfigError, Document, Override};

/// The scenario `skytrack run` uses when given none.
pub const DEFAULT_SCENARIO: &str = include_str!("../../assets/scenarios/default.toml");
/// Name the embedded default scenario goes by in messages.
pub const DEFAULT_SCENARIO_NAME: &str = "<embedded default scenario>";

/// The scenario of `doc` with `overrides` applied; `dir` resolves a relative scene path. Every
/// error is located where its value came from.
pub fn from_document(
    doc: Document,
    dir: &Path,
    overrides: &[Override],
) -> Result<Scenario, ConfigError> {
    from_document_kept(doc, dir, overrides).map(|(s, _)| s)
}

/// [`from_document`], and the document with the overrides applied (to say where a value the
/// scenario was built with came from).
pub fn from_document_kept(
    mut doc: Document,
    dir: &Path,
    overrides: &[Override],
) -> Result<(Scenario, Document), ConfigError> {
    let spec: ScenarioSpec = doc.apply(overrides)?;
    let s = from_spec(&doc, spec, dir)?;
    Ok((s, doc))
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
