//! How to run: the adapter, frames to save, the budget, progress and cancellation. Every part
//! is owned (shared through `Arc`), so a run can be held by whoever steps it.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use skytrack_render::AdapterChoice;

use super::budget::Budget;
use super::error::RunError;
use super::external::{ExternalDetector, TrackerChoice};
use super::frames::FrameRequest;
use crate::scenario::TrackerKind;

/// Called after each control step with (steps done, steps in all).
pub type ProgressFn = Arc<dyn Fn(usize, usize) + Send + Sync>;

/// How to run: the adapter, frames to save, the budget, progress and cancellation.
#[derive(Clone)]
pub struct RunOptions {
    /// The graphics adapter (used only when something is rendered).
    pub adapter: AdapterChoice,
    /// Frames to save (scenario runs).
    pub frames: Option<FrameRequest>,
    /// Limits checked before the run starts.
    pub budget: Budget,
    /// Called after each control step with (steps done, steps in all).
    pub progress: Option<ProgressFn>,
    /// When raised, the run stops before its next step with [`RunError::Interrupted`].
    pub cancel: Option<Arc<AtomicBool>>,
    /// The trackers to fly, in this order (`None`: the input's). Built-in ones must be among
    /// the input's validated trackers; external ones are added.
    pub trackers: Option<Vec<TrackerChoice>>,
    /// A detector that replaces the scenario's on every rendered copy.
    pub detector: Option<Arc<dyn ExternalDetector>>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            adapter: AdapterChoice::Auto,
            frames: None,
            budget: Budget::default(),
            progress: None,
            cancel: None,
            trackers: None,
            detector: None,
        }
    }
}

impl RunOptions {
    pub(super) fn check_cancel(&self, step: usize, steps: usize) -> Result<(), RunError> {
        match &self.cancel {
            Some(c) if c.load(Ordering::Relaxed) => Err(RunError::Interrupted { step, steps }),
            _ => Ok(()),
        }
    }

    /// The trackers to fly given the input's validated `builtin` ones: those asked for, or
    /// else the input's.
    pub(super) fn trackers(&self, builtin: &[TrackerKind]) -> Result<Vec<TrackerChoice>, RunError> {
        let Some(asked) = &self.trackers else {
            return Ok(builtin.iter().map(|&k| TrackerChoice::Builtin(k)).collect());
        };
        for (i, choice) in asked.iter().enumerate() {
            let id = choice.id();
            if let TrackerChoice::Builtin(kind) = choice
                && !builtin.contains(kind)
            {
                return Err(RunError::NotInInput {
                    name: kind.name().into(),
                });
            }
            let taken = asked[..i].iter().any(|c| c.id().name() == id.name())
                || (matches!(choice, TrackerChoice::External(_))
                    && TrackerKind::ALL
                        .iter()
                        .any(|k| k.name() == id.name() || k.spelling() == id.name()));
            if taken {
                return Err(RunError::NameTaken {
                    name: id.name().into(),
                });
            }
        }
        Ok(asked.clone())
    }

    pub(super) fn report(&self, step: usize, steps: usize) {
        if let Some(p) = &self.progress {
            p(step, steps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::external::{CopyInfo, ExternalFault, ExternalTracker, TrackerFactory};

    struct Named(&'static str);

    impl TrackerFactory for Named {
        fn name(&self) -> &str {
            self.0
        }
        fn build(&self, _: &CopyInfo) -> Result<Box<dyn ExternalTracker>, ExternalFault> {
            Err("not flown in this test".into())
        }
    }

    fn asking(trackers: Vec<TrackerChoice>) -> RunOptions {
        RunOptions {
            trackers: Some(trackers),
            ..RunOptions::default()
        }
    }

    fn external(name: &'static str) -> TrackerChoice {
        TrackerChoice::External(Arc::new(Named(name)))
    }

    #[test]
    fn the_input_trackers_unless_asked_and_only_those_the_input_validated() {
        let validated = [TrackerKind::Lqr, TrackerKind::Kf];
        let own = RunOptions::default().trackers(&validated).unwrap();
        assert_eq!(
            own.iter()
                .map(|c| c.id().name().to_string())
                .collect::<Vec<_>>(),
            ["lqr", "kf"]
        );
        let asked = asking(vec![
            TrackerChoice::Builtin(TrackerKind::Kf),
            external("mine"),
        ]);
        let flown = asked.trackers(&validated).unwrap();
        assert_eq!(flown.len(), 2);
        let imm = asking(vec![TrackerChoice::Builtin(TrackerKind::Imm)]);
        assert!(matches!(
            imm.trackers(&validated),
            Err(RunError::NotInInput { name }) if name == "imm"
        ));
    }

    #[test]
    fn an_external_name_is_its_own() {
        let validated = [TrackerKind::Lqr];
        for taken in ["lqr", "dg2", "dg-alg2"] {
            assert!(matches!(
                asking(vec![external(taken)]).trackers(&validated),
                Err(RunError::NameTaken { name }) if name == taken
            ));
        }
        let twice = asking(vec![external("a"), external("a")]);
        assert!(matches!(
            twice.trackers(&validated),
            Err(RunError::NameTaken { .. })
        ));
    }
}
