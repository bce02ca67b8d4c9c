//! How to run: the adapter, frames to save, the budget, progress and cancellation.

use std::sync::atomic::{AtomicBool, Ordering};

use skytrack_render::AdapterChoice;

use super::budget::Budget;
use super::error::RunError;
use super::frames::FrameRequest;

/// How to run: the adapter, frames to save, the budget, progress and cancellation.
#[derive(Clone)]
pub struct RunOptions<'a> {
    /// The graphics adapter (used only when something is rendered).
    pub adapter: AdapterChoice,
    /// Frames to save (scenario runs).
    pub frames: Option<FrameRequest<'a>>,
    /// Limits checked before the run starts.
    pub budget: Budget,
    /// Called after each control step with (steps done, steps in all).
    pub progress: Option<&'a dyn Fn(usize, usize)>,
    /// When raised, the run stops before its next step with [`RunError::Interrupted`].
    pub cancel: Option<&'a AtomicBool>,
}

impl Default for RunOptions<'_> {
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

impl RunOptions<'_> {
    pub(super) fn check_cancel(&self, step: usize, steps: usize) -> Result<(), RunError> {
        match self.cancel {
            Some(c) if c.load(Ordering::Relaxed) => Err(RunError::Interrupted { step, steps }),
            _ => Ok(()),
        }
    }

    pub(super) fn report(&self, step: usize, steps: usize) {
        if let Some(p) = self.progress {
            p(step, steps);
        }
    }
}
