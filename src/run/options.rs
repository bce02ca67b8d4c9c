//! How to run: the adapter, frames to save, the budget, progress and cancellation. Every part
//! is owned (shared through `Arc`), so a run can be held by whoever steps it.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use skytrack_render::AdapterChoice;

use super::budget::Budget;
use super::error::RunError;
use super::frames::FrameRequest;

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
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            adapter: AdapterChoice::Auto,
            frames: None,
            budget: Budget::default(),
            progress: None,
            cancel: None,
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

    pub(super) fn report(&self, step: usize, steps: usize) {
        if let Some(p) = &self.progress {
            p(step, steps);
        }
    }
}
