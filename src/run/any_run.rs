//! Either closed loop behind one type, for whoever steps a run without caring which loop it is
//! (the Python `Sim`, the learning tasks): a [`RunInput`] starts an [`AnyRun`].

use std::sync::Arc;

use skytrack_sim::motion::TargetState;

use super::analytic::AnalyticRun;
use super::copy::UavCopy;
use super::error::RunError;
use super::options::RunOptions;
use super::record::{RunRecord, SensedStep};
use super::scenario::ScenarioRun;
use crate::scenario::{AnalyticSetup, Scenario};

/// What a run is of: a scenario in the physics world, or the analytic loop.
#[derive(Debug, Clone)]
pub enum RunInput {
    /// A scenario in the physics world.
    Scenario(Arc<Scenario>),
    /// The analytic loop.
    Analytic(Arc<AnalyticSetup>),
}

impl RunInput {
    /// The same input with the run's seed `seed`.
    pub fn with_seed(&self, seed: u64) -> RunInput {
        match self {
            RunInput::Scenario(s) => RunInput::Scenario(Arc::new((**s).clone().with_seed(seed))),
            RunInput::Analytic(a) => RunInput::Analytic(Arc::new((**a).clone().with_seed(seed))),
        }
    }

    /// The seed it runs with.
    pub fn seed(&self) -> u64 {
        match self {
            RunInput::Scenario(s) => s.seed(),
            RunInput::Analytic(a) => a.streams.seed(),
        }
    }

    /// Steps in a run.
    pub fn steps(&self) -> usize {
        match self {
            RunInput::Scenario(s) => s.steps(),
            RunInput::Analytic(a) => a.steps,
        }
    }

    /// The control period T_s (s).
    pub fn ts_s(&self) -> f64 {
        match self {
            RunInput::Scenario(s) => s.ts_s(),
            RunInput::Analytic(a) => a.ts_s,
        }
    }

    /// The number of UAVs.
    pub fn uavs(&self) -> usize {
        match self {
            RunInput::Scenario(s) => s.uavs.len(),
            RunInput::Analytic(a) => a.uavs.len(),
        }
    }

    /// The number of targets.
    pub fn targets(&self) -> usize {
        match self {
            RunInput::Scenario(s) => s.targets.len(),
            RunInput::Analytic(_) => 1,
        }
    }
}

/// A run of either loop in progress.
pub enum AnyRun {
    /// The physics-backed loop.
    Scenario(Box<ScenarioRun<Arc<Scenario>>>),
    /// The analytic loop.
    Analytic(Box<AnalyticRun<Arc<AnalyticSetup>>>),
}

impl AnyRun {
    /// Starts a run of `input`.
    pub fn start(input: &RunInput, options: RunOptions) -> Result<Self, RunError> {
        Ok(match input {
            RunInput::Scenario(s) => {
                AnyRun::Scenario(Box::new(ScenarioRun::new(Arc::clone(s), options)?))
            }
            RunInput::Analytic(a) => {
                AnyRun::Analytic(Box::new(AnalyticRun::new(Arc::clone(a), options)?))
            }
        })
    }

    /// One control step.
    pub fn step(&mut self) -> Result<(), RunError> {
        match self {
            AnyRun::Scenario(r) => r.step(),
            AnyRun::Analytic(r) => r.step(),
        }
    }

    /// Senses the next step (once; see [`ScenarioRun::sense`]).
    pub fn sense(&mut self) -> Result<(), RunError> {
        match self {
            AnyRun::Scenario(r) => r.sense(),
            AnyRun::Analytic(r) => r.sense(),
        }
    }

    /// Acts on the sensed step (see [`ScenarioRun::act`]).
    pub fn act(&mut self) -> Result<(), RunError> {
        match self {
            AnyRun::Scenario(r) => r.act(),
            AnyRun::Analytic(r) => r.act(),
        }
    }

    /// What copy `index` sensed at the step sensed and not yet acted on.
    pub fn sensed(&self, index: usize) -> Option<SensedStep> {
        match self {
            AnyRun::Scenario(r) => r.sensed(index),
            AnyRun::Analytic(r) => r.sensed(index),
        }
    }

    /// Steps done (acted on).
    pub fn steps_done(&self) -> usize {
        match self {
            AnyRun::Scenario(r) => r.steps_done(),
            AnyRun::Analytic(r) => r.steps_done(),
        }
    }

    /// Copy `index` (record order).
    pub fn copy(&self, index: usize) -> Option<&UavCopy> {
        match self {
            AnyRun::Scenario(r) => r.copies().nth(index),
            AnyRun::Analytic(r) => r.copies().get(index),
        }
    }

    /// The copies, in record order.
    pub fn copies(&self) -> Vec<&UavCopy> {
        match self {
            AnyRun::Scenario(r) => r.copies().collect(),
            AnyRun::Analytic(r) => r.copies().iter().collect(),
        }
    }

    /// Target `target`'s true state at step `k` (once step k is sensed).
    pub fn truth(&self, target: usize, k: usize) -> Option<TargetState> {
        match self {
            AnyRun::Scenario(r) => r.truth(target, k).copied(),
            AnyRun::Analytic(r) => (target == 0).then(|| r.truth(k).copied()).flatten(),
        }
    }

    /// The physics-backed run, if it is one.
    pub fn scenario_run(&self) -> Option<&ScenarioRun<Arc<Scenario>>> {
        match self {
            AnyRun::Scenario(r) => Some(r),
            AnyRun::Analytic(_) => None,
        }
    }

    /// The record of the steps done.
    pub fn finish(self) -> RunRecord {
        match self {
            AnyRun::Scenario(r) => r.finish(),
            AnyRun::Analytic(r) => r.finish(),
        }
    }
}
