//! A finished run's outputs for either loop: its title, `summary.json` and the folder of files
//! ([`write_run`]), made the same way whoever ran it (the CLI, the Python package).

use std::path::{Path, PathBuf};

use super::error::OutputError;
use super::folder::write_run;
use super::summary::{AnalyticSummary, ScenarioSummary};
use crate::run::RunRecord;
use crate::run::summary::{TrackerSummary, summaries};
use crate::scenario::{AnalyticSetup, Scenario};

/// What a record is a run of.
#[derive(Clone, Copy)]
pub enum RunOf<'a> {
    /// A scenario in the physics world.
    Scenario(&'a Scenario),
    /// The analytic loop.
    Analytic(&'a AnalyticSetup),
}

impl RunOf<'_> {
    /// The plots' title.
    pub fn title(&self) -> String {
        match self {
            RunOf::Scenario(s) => {
                let gating: Vec<&str> = s.models().iter().map(|m| m.name()).collect();
                format!(
                    "{} scene, {} measurements, seed {}",
                    s.scene.name,
                    gating.join(" / "),
                    s.seed()
                )
            }
            RunOf::Analytic(setup) => format!(
                "{} target, σ² = {} m², seed {}",
                setup.spec.class.name(),
                setup.spec.noise_var_m2,
                setup.spec.seed
            ),
        }
    }

    /// `summary.json` of `record`, whose copies `trackers` sums up.
    pub fn summary(
        &self,
        record: &RunRecord,
        trackers: &[TrackerSummary],
    ) -> Result<serde_json::Value, serde_json::Error> {
        match self {
            RunOf::Scenario(s) => serde_json::to_value(ScenarioSummary::new(s, record, trackers)),
            RunOf::Analytic(a) => serde_json::to_value(AnalyticSummary::new(a, record, trackers)),
        }
    }

    /// Writes the run's files into `dir` ([`write_run`]); returns its copies' metrics and the
    /// files written.
    pub fn write(
        &self,
        dir: &Path,
        record: &RunRecord,
    ) -> Result<(Vec<TrackerSummary>, Vec<PathBuf>), OutputError> {
        let trackers = summaries(record);
        let title = self.title();
        let files = match self {
            RunOf::Scenario(s) => {
                let summary = ScenarioSummary::new(s, record, &trackers);
                write_run(dir, record, &summary, &trackers, &title)?
            }
            RunOf::Analytic(a) => {
                let summary = AnalyticSummary::new(a, record, &trackers);
                write_run(dir, record, &summary, &trackers, &title)?
            }
        };
        Ok((trackers, files))
    }
}
