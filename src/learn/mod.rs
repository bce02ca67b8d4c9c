//! Learning tasks: UAVs of a run flown by an agent's actions one control period at a time, with
//! what a reinforcement-learning interface (gymnasium, PettingZoo) hands back each step — the
//! observation, the reward, whether the episode ended and why, and the ground truth beside it.
//!
//! - [`spec`]: what a task observes and rewards, and when it ends ([`TaskSpec`]);
//! - [`task`]: one episode at a time of one run ([`Task`]): reset, step, observe;
//! - [`batch`]: n tasks stepped together on threads, their cameras through one renderer
//!   ([`TaskBatch`]).
//!
//! Timing: after `reset` the run has sensed step 0, so the first observation holds the
//! measurement m_0 taken at x_0. Each `step` acts on step k with the agent's u_k (the
//! commanded copies of [`crate::run::commanded`]) and senses step k + 1: the observation holds
//! x_{k+1} and m_{k+1}, the reward is of the transition. The last step of the run is observed and
//! never acted on, so an episode has at most `steps − 1` actions.

pub mod batch;
pub mod spec;
pub mod task;

pub use batch::{BatchOutcome, TaskBatch};
pub use spec::{Observe, RewardKind, TaskError, TaskSpec};
pub use task::{AgentInfo, AgentObservation, AgentStep, Task};
