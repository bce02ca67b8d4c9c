//! The resource budget: what a run will cost, computed from its input before it starts, and the
//! limits it may not exceed. A run over budget is refused with the number, the limit and the
//! option that raises it — rather than running for hours or exhausting memory.

use crate::scenario::analytic::AnalyticSetup;
use crate::scenario::{MeasurementModel, Scenario};

use super::frames::{FrameKinds, MAX_FRAME_RATE_HZ};

/// The limits of one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Logged copy-steps: control steps × UAV copies (each is a row of `steps.csv` held in
    /// memory).
    pub copy_steps: u64,
    /// Physics steps of the world.
    pub physics_steps: u64,
    /// Camera images rendered (measurements and saved frames).
    pub images: u64,
    /// Image files saved under `frames/`.
    pub frame_files: u64,
}

impl Default for Budget {
    /// About 10 GiB of records at most, minutes of physics, an hour of CPU rendering.
    fn default() -> Self {
        Self {
            copy_steps: 2_000_000,
            physics_steps: 20_000_000,
            images: 200_000,
            frame_files: 200_000,
        }
    }
}

/// What a run will cost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Cost {
    /// Control steps × UAV copies.
    pub copy_steps: u64,
    /// Physics steps.
    pub physics_steps: u64,
    /// Camera images rendered.
    pub images: u64,
    /// Frame files written.
    pub frame_files: u64,
}

/// A run that would exceed its budget.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "this run needs {needed} {what}; the limit is {limit} (raise it with --{option} if you mean it)"
)]
pub struct BudgetError {
    /// What is counted.
    pub what: &'static str,
    /// What the run needs.
    pub needed: u64,
    /// The limit.
    pub limit: u64,
    /// The option that raises the limit.
    pub option: &'static str,
}

impl Budget {
    /// Refuses a cost above any limit.
    pub fn check(&self, cost: &Cost) -> Result<(), BudgetError> {
        for (what, needed, limit, option) in [
            (
                "logged copy-steps (control steps × UAV copies)",
                cost.copy_steps,
                self.copy_steps,
                "max-copy-steps",
            ),
            (
                "physics steps",
                cost.physics_steps,
                self.physics_steps,
                "max-physics-steps",
            ),
            ("rendered images", cost.images, self.images, "max-images"),
            (
                "frame files",
                cost.frame_files,
                self.frame_files,
                "max-frame-files",
            ),
        ] {
            if needed > limit {
                return Err(BudgetError {
                    what,
                    needed,
                    limit,
                    option,
                });
            }
        }
        Ok(())
    }
}

/// `--frame-rate` outside (0, [`MAX_FRAME_RATE_HZ`]].
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("--frame-rate: expected frames per second in (0, {MAX_FRAME_RATE_HZ}], got {0}")]
pub struct FrameRateError(pub f64);

/// Frames saved per UAV over `duration_s` at `rate_hz` (default one per period `ts_s`).
pub(crate) fn frames_per_uav(duration_s: f64, ts_s: f64, rate_hz: Option<f64>) -> u64 {
    let period = 1.0 / rate_hz.unwrap_or(1.0 / ts_s);
    ((duration_s - 1e-9) / period).ceil().max(0.0) as u64
}

impl Cost {
    /// The cost of a scenario run, saving `frames` (kinds and rate) if asked. Checks the frame
    /// rate's range too, since the cost depends on it.
    pub fn of_scenario(
        s: &Scenario,
        frames: Option<(FrameKinds, Option<f64>)>,
    ) -> Result<Self, FrameRateError> {
        Self::of_scenario_flying(s, s.trackers().len(), frames)
    }

    /// [`Cost::of_scenario`] with `trackers` trackers flown (the input's and any external).
    pub fn of_scenario_flying(
        s: &Scenario,
        trackers: usize,
        frames: Option<(FrameKinds, Option<f64>)>,
    ) -> Result<Self, FrameRateError> {
        let steps = s.steps() as u64;
        let copies = (s.models().len() * s.uavs.len() * trackers) as u64;
        let rendered_copies = if s.models().contains(&MeasurementModel::Rendered) {
            (s.uavs.len() * trackers) as u64
        } else {
            0
        };
        let mut cost = Cost {
            copy_steps: steps.saturating_mul(copies),
            physics_steps: steps.saturating_mul(s.physics_steps_per_period()),
            images: steps.saturating_mul(rendered_copies),
            frame_files: 0,
        };
        if let Some((kinds, rate)) = frames {
            if let Some(r) = rate
                && !(r.is_finite() && r > 0.0 && r <= MAX_FRAME_RATE_HZ)
            {
                return Err(FrameRateError(r));
            }
            let per_uav = frames_per_uav(s.duration_s(), s.ts_s(), rate);
            let images = per_uav.saturating_mul(s.uavs.len() as u64);
            let files_per_image = kinds.files_per_image() as u64;
            cost.images = cost.images.saturating_add(images);
            cost.frame_files = images.saturating_mul(files_per_image);
        }
        Ok(cost)
    }

    /// The cost of an analytic run.
    pub fn of_analytic(setup: &AnalyticSetup) -> Self {
        Self::of_analytic_flying(setup, setup.trackers.len())
    }

    /// [`Cost::of_analytic`] with `trackers` trackers flown.
    pub fn of_analytic_flying(setup: &AnalyticSetup, trackers: usize) -> Self {
        Cost {
            copy_steps: (setup.steps as u64).saturating_mul((setup.uavs.len() * trackers) as u64),
            ..Cost::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_exceeded_limit_is_named_with_its_option() {
        let b = Budget {
            copy_steps: 10,
            physics_steps: 100,
            images: 5,
            frame_files: 5,
        };
        let ok = Cost {
            copy_steps: 10,
            physics_steps: 100,
            images: 5,
            frame_files: 5,
        };
        assert_eq!(b.check(&ok), Ok(()));
        let e = b
            .check(&Cost {
                physics_steps: 101,
                ..ok
            })
            .unwrap_err();
        assert_eq!(
            (e.needed, e.limit, e.option),
            (101, 100, "max-physics-steps")
        );
        assert!(
            e.to_string()
                .contains("101 physics steps; the limit is 100"),
            "{e}"
        );
    }

    #[test]
    fn frames_are_counted_like_the_loop_films_them() {
        // 4 s at 5 frames/s: frames at 0, 0.2, …, 3.8 s.
        assert_eq!(frames_per_uav(4.0, 2.0, Some(5.0)), 20);
        // One per period: 90 s at Ts = 2 s.
        assert_eq!(frames_per_uav(90.0, 2.0, None), 45);
        assert_eq!(frames_per_uav(3.0, 2.0, None), 2);
    }
}
