//! What a learning task observes and rewards, and when its episode ends.

use skytrack_render::RenderError;

use crate::run::RunError;

/// What the observation holds besides the state part (UAV state, measurement, gap timer).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Observe {
    /// The state part only.
    State,
    /// The camera image only.
    Image,
    /// Both.
    Both,
}

impl Observe {
    /// Its name in arguments.
    pub fn name(self) -> &'static str {
        match self {
            Observe::State => "state",
            Observe::Image => "image",
            Observe::Both => "both",
        }
    }

    /// The kind named `name`.
    pub fn parse(name: &str) -> Option<Self> {
        [Observe::State, Observe::Image, Observe::Both]
            .into_iter()
            .find(|k| k.name() == name)
    }

    /// Whether an image is observed.
    pub fn image(self) -> bool {
        self != Observe::State
    }
}

/// The reward of a transition k → k + 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RewardKind {
    /// −(e_{k+1}ᵀ Q e_{k+1} + u_kᵀ R u_k), e = x − [p_t; v_t] against the truth: the realised
    /// stage cost of the LQ objective (2.2), with the UAV's own Q and R.
    Lq,
    /// −d_{k+1}, the planar UAV–target distance (m).
    Distance,
}

impl RewardKind {
    /// Its name in arguments.
    pub fn name(self) -> &'static str {
        match self {
            RewardKind::Lq => "lq",
            RewardKind::Distance => "distance",
        }
    }

    /// The kind named `name`.
    pub fn parse(name: &str) -> Option<Self> {
        [RewardKind::Lq, RewardKind::Distance]
            .into_iter()
            .find(|k| k.name() == name)
    }
}

/// A learning task over a run: which UAVs the agents fly and what they get back.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskSpec {
    /// The UAVs the agents fly, one agent each (the run's other UAVs hold still).
    pub agents: Vec<usize>,
    /// What is observed.
    pub observe: Observe,
    /// The observed image's size (height, width in px), the camera's vertical field of view kept.
    pub image_size: (u32, u32),
    /// The reward.
    pub reward: RewardKind,
    /// The reward is multiplied by this.
    pub reward_scale: f64,
    /// An agent is terminated (the target lost) once d_k exceeds this (m); `None`: three times
    /// its UAV's footprint radius c(h) (2.5).
    pub lost_distance_m: Option<f64>,
}

impl Default for TaskSpec {
    fn default() -> Self {
        Self {
            agents: vec![0],
            observe: Observe::State,
            image_size: (48, 64),
            reward: RewardKind::Lq,
            reward_scale: 1.0,
            lost_distance_m: None,
        }
    }
}

/// The lost distance, as a multiple of the footprint radius, when none is given.
pub const LOST_FOOTPRINTS: f64 = 3.0;

/// Why a task cannot start or step.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    /// The run failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// An agent's UAV is not in the run.
    #[error("agent UAV {uav}: the run has {uavs} UAV(s)")]
    NoUav {
        /// The UAV asked for.
        uav: usize,
        /// UAVs in the run.
        uavs: usize,
    },
    /// No agents, or one UAV twice.
    #[error("agents: give each UAV at most once, and at least one ({given:?} given)")]
    Agents {
        /// The UAVs given.
        given: Vec<usize>,
    },
    /// The scenario measures under several models.
    #[error(
        "measurement: a learning task flies one measurement model; the scenario has {count} — \
         set `measurement` to one of them"
    )]
    Models {
        /// How many.
        count: usize,
    },
    /// An image observation of the analytic loop.
    #[error("observation: the analytic loop has no cameras; observe \"state\" or use a scenario")]
    NoCamera,
    /// A bad image size.
    #[error("image_size: expected (height, width) of 1 to 4096 px each, got ({height}, {width})")]
    ImageSize {
        /// Height asked for.
        height: u32,
        /// Width asked for.
        width: u32,
    },
    /// A bad lost distance or reward scale.
    #[error("{key}: expected a finite number > 0, got {value}")]
    NotPositive {
        /// The argument.
        key: &'static str,
        /// Its value.
        value: f64,
    },
    /// An action that is not finite.
    #[error("action of agent {agent} (UAV {uav}): expected finite numbers, got [{x}, {y}]")]
    Action {
        /// The agent.
        agent: usize,
        /// Its UAV.
        uav: usize,
        /// The components.
        x: f64,
        /// The components.
        y: f64,
    },
    /// Wrong number of actions.
    #[error("actions: expected {expected} (one per agent), got {got}")]
    ActionCount {
        /// Agents.
        expected: usize,
        /// Given.
        got: usize,
    },
    /// A step after the episode ended.
    #[error("the episode has ended (terminated or truncated); call reset() first")]
    Ended,
    /// The observation's image could not be rendered.
    #[error("rendering the observation: {0}")]
    Render(#[source] RenderError),
}
