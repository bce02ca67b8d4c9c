//! The named choices a scenario makes for every copy it flies: which tracker ([`TrackerKind`])
//! and where its measurements come from ([`MeasurementModel`]). Files, `--trackers` and Python
//! spell them alike (`FromStr` reads the files' spelling).

use serde::{Deserialize, Serialize};

/// Which tracker a copy of a UAV flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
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
    #[serde(rename = "dg2-line8")]
    Dg2Line8,
    /// Model-free Q-learning policy iteration (Algorithm 3) on the relative state to a Kalman
    /// reference.
    Qlearning,
    /// Q-learning on [e; z]: the UAV's error to the reference L z and the target's observable
    /// z, with the target operator learned online as the data-guided tracker learns it.
    #[serde(rename = "qlearning-ez")]
    QlearningEz,
    /// Algorithm 2 flown by a team: the copies of every UAV agree on the target model every
    /// N_h steps (Algorithm 5, the `consensus` settings).
    #[serde(rename = "dg2-team")]
    Dg2Team,
}

impl TrackerKind {
    /// The name used in tables, `steps.csv` and `summary.json` (files select trackers by their
    /// serde spelling: `dg1` is `dg-alg1`).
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

    /// The spelling files, `--trackers` and Python select it by (its serde name: `dg1`).
    pub fn spelling(self) -> &'static str {
        match self {
            TrackerKind::Dg1 => "dg1",
            TrackerKind::Dg2 => "dg2",
            TrackerKind::Dg2Line8 => "dg2-line8",
            TrackerKind::Dg2Team => "dg2-team",
            other => other.name(),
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

    /// The trackers a scenario or analytic run compares unless told otherwise.
    pub fn defaults() -> Vec<TrackerKind> {
        vec![
            TrackerKind::Lqr,
            TrackerKind::Kf,
            TrackerKind::Imm,
            TrackerKind::Dg1,
            TrackerKind::Dg2,
        ]
    }
}

impl std::str::FromStr for TrackerKind {
    type Err = String;
    /// `lqr`, `kf`, `imm`, `dg1`, `dg2`, `dg2-line8`, `qlearning`, `qlearning-ez`, `dg2-team`.
    fn from_str(s: &str) -> Result<Self, String> {
        crate::config::parse_name(s)
    }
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

impl std::str::FromStr for MeasurementModel {
    type Err = String;
    /// `ideal_fov`, `line_of_sight`, `always` or `rendered`.
    fn from_str(s: &str) -> Result<Self, String> {
        crate::config::parse_name(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_spelling_parses_back_to_its_kind() {
        for kind in TrackerKind::ALL {
            assert_eq!(kind.spelling().parse::<TrackerKind>(), Ok(kind));
        }
    }

    #[test]
    fn names_parse_as_files_spell_them() {
        assert_eq!(
            "dg2-line8".parse::<TrackerKind>(),
            Ok(TrackerKind::Dg2Line8)
        );
        assert_eq!(" kf ".parse::<TrackerKind>(), Ok(TrackerKind::Kf));
        let e = "kff".parse::<TrackerKind>().unwrap_err();
        assert!(
            e.contains("did you mean `kf`?") && e.contains("dg2-team"),
            "{e}"
        );
        assert_eq!(
            "rendered".parse::<MeasurementModel>(),
            Ok(MeasurementModel::Rendered)
        );
        for k in TrackerKind::ALL {
            let spelled = serde_json::to_value(k).unwrap();
            assert_eq!(spelled.as_str().unwrap().parse::<TrackerKind>(), Ok(k));
        }
    }
}
