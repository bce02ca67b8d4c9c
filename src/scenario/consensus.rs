//! `[consensus]`: how the `dg2-team` copies of the UAVs tracking one target agree on its model
//! (chapter 5) — the spec ([`ConsensusSpec`]), its checks as it converts into [`Consensus`], and
//! the [`Team`] of one target, whose graph, weights and step are checked against the protocol.

use serde::{Deserialize, Serialize};
use skytrack_control::ControlError;
use skytrack_control::consensus::Graph;
use skytrack_control::team::{Fusion, Horizon, Method, TeamConfig, TeamConsensus};

use crate::config::Invalid;
use crate::config::check::{count, need};

/// How a team agrees on the target model (Chapter 5; the `dg2-team` tracker).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConsensusSpec {
    /// What is agreed on: `operators` (the learned 𝒜_j, the chapter's) or `data` (the DMD sums
    /// C_j, G_j; 𝒜 = G C⁻¹).
    pub fusion: FusionSpec,
    /// `average` (the exact weighted average (5.4)), `static` (rounds of (I − εL)), `dynamic`
    /// (5.9) or `edge` (per-edge running sums, robust to drops and delays).
    pub method: MethodSpec,
    /// Rounds per exchange of `static`.
    pub rounds: usize,
    /// The communication graph: `path`, `ring`, `complete` or `star` over the team's UAVs in
    /// order, unless `edges` lists them.
    pub graph: GraphSpec,
    /// An explicit edge list [[i, j], …] of UAV indices (overrides `graph`).
    pub edges: Option<Vec<[usize; 2]>>,
    /// ε or k_I; default 2/(λ₂ + λ_N), halved for `edge`. Must lie below 2/λ_N.
    pub step: Option<f64>,
    /// N_h: an exchange every this many control steps.
    pub horizon_steps: usize,
    /// N_h in seconds instead (Figs 5.7–5.8 use 5 s): an exchange at the first control step at
    /// or past each multiple of it. Give this or `horizon_steps`, not both.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub horizon_s: Option<f64>,
    /// Hold the agreed law until the next exchange (default: refine it from each UAV's own
    /// later measurements).
    pub hold: bool,
    /// Member weights: `inverse_variance` (1/σ_j², the default) or `equal`.
    pub weights: WeightsSpec,
    /// Probability that a directed message is dropped (`dynamic`, `edge`).
    pub drop_probability: f64,
    /// Exchanges a message arrives late by (`dynamic`, `edge`).
    pub delay_exchanges: usize,
    /// Drop a link's two directions together (one draw per edge and step) instead of each
    /// direction on its own.
    pub symmetric_drops: bool,
    /// Members that leave mid-run: [[uav, step], …] — from that control step on the UAV
    /// sends and adopts nothing and flies its own model.
    pub leave: Vec<[usize; 2]>,
}

impl Default for ConsensusSpec {
    fn default() -> Self {
        Self {
            fusion: FusionSpec::Operators,
            method: MethodSpec::Average,
            rounds: 1,
            graph: GraphSpec::Path,
            edges: None,
            step: None,
            horizon_steps: 1,
            horizon_s: None,
            hold: false,
            weights: WeightsSpec::InverseVariance,
            drop_probability: 0.0,
            delay_exchanges: 0,
            symmetric_drops: false,
            leave: Vec::new(),
        }
    }
}

/// [`ConsensusSpec::fusion`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FusionSpec {
    /// The learned operators.
    #[default]
    Operators,
    /// The DMD data sums.
    Data,
}

/// [`ConsensusSpec::method`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MethodSpec {
    /// The exact weighted average (5.4).
    #[default]
    Average,
    /// Static consensus (5.5)–(5.6).
    Static,
    /// Dynamic average consensus (5.9).
    Dynamic,
    /// Per-edge running sums.
    Edge,
}

/// [`ConsensusSpec::graph`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraphSpec {
    /// 0 – 1 – … – (n−1).
    #[default]
    Path,
    /// The path closed into a ring.
    Ring,
    /// Every pair joined.
    Complete,
    /// UAV 0 joined to every other.
    Star,
}

/// [`ConsensusSpec::weights`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WeightsSpec {
    /// λ_j = 1/σ_j².
    #[default]
    InverseVariance,
    /// λ_j = 1.
    Equal,
}

impl std::str::FromStr for MethodSpec {
    type Err = String;
    /// `average`, `static`, `dynamic` or `edge`.
    fn from_str(s: &str) -> Result<Self, String> {
        crate::config::parse_name(s)
    }
}

/// The consensus settings, checked: the protocol's configuration, how a team's graph and
/// weights are made, and the faults of the exchanges.
#[derive(Debug, Clone, PartialEq)]
pub struct Consensus {
    /// The protocol settings every team shares.
    pub config: TeamConfig,
    /// Edges given explicitly, else the named graph over a team's UAVs.
    graph: Result<Vec<(usize, usize)>, GraphSpec>,
    weights: WeightsSpec,
    /// Probability that a directed message is dropped.
    pub drop_probability: f64,
    /// One drop draw per link and step instead of per direction.
    pub symmetric_drops: bool,
    /// (UAV, control step) of every departure.
    pub leave: Vec<(usize, usize)>,
}

impl Consensus {
    /// The checked settings of `spec` for a loop sampled every `ts_s` (an N_h given in seconds
    /// becomes its schedule of control steps).
    pub fn of(spec: &ConsensusSpec, ts_s: f64) -> Result<Self, Invalid> {
        need(
            (0.0..1.0).contains(&spec.drop_probability),
            "drop_probability",
            format!(
                "expected a probability in [0, 1), got {}",
                spec.drop_probability
            ),
        )?;
        count(
            "delay_exchanges",
            spec.delay_exchanges,
            [0, 100],
            "exchanges",
        )?;
        count("rounds", spec.rounds, [1, 1000], "rounds per exchange")?;
        count("horizon_steps", spec.horizon_steps, [1, 100_000], "steps")?;
        if let Some(h) = spec.horizon_s {
            need(
                h.is_finite() && h > 0.0 && h <= 1e6,
                "horizon_s",
                format!("expected a time in (0, 1000000] s, got {h}"),
            )?;
            need(
                spec.horizon_steps == 1,
                "horizon_s",
                format!(
                    "give N_h once: horizon_s = {h} and horizon_steps = {} both set it",
                    spec.horizon_steps
                ),
            )?;
        }
        Ok(Self {
            config: TeamConfig {
                fusion: match spec.fusion {
                    FusionSpec::Operators => Fusion::Operators,
                    FusionSpec::Data => Fusion::Data,
                },
                method: match spec.method {
                    MethodSpec::Average => Method::Average,
                    MethodSpec::Static => Method::Static {
                        rounds: spec.rounds,
                    },
                    MethodSpec::Dynamic => Method::Dynamic,
                    MethodSpec::Edge => Method::Edge,
                },
                step: spec.step,
                horizon: match spec.horizon_s {
                    Some(horizon_s) => Horizon::Seconds { horizon_s, ts_s },
                    None => Horizon::Steps(spec.horizon_steps),
                },
                hold: spec.hold,
                delay_exchanges: spec.delay_exchanges,
            },
            graph: match &spec.edges {
                Some(edges) => Ok(edges.iter().map(|e| (e[0], e[1])).collect()),
                None => Err(spec.graph),
            },
            weights: spec.weights,
            drop_probability: spec.drop_probability,
            symmetric_drops: spec.symmetric_drops,
            leave: spec.leave.iter().map(|&[uav, step]| (uav, step)).collect(),
        })
    }

    /// Refuses a departure of a UAV that is not one of the `uavs` UAVs.
    pub fn check_leave(&self, uavs: usize) -> Result<(), Invalid> {
        match self.leave.iter().find(|(uav, _)| *uav >= uavs) {
            Some((uav, _)) => Err(Invalid::at(
                "leave",
                format!("UAV {uav} is not one of the {uavs} UAVs"),
            )),
            None => Ok(()),
        }
    }

    /// The team of `target` flown by the UAVs `members` (graph node i is UAV `members[i]`)
    /// with noise variances σ² `noise_vars` (for 1/σ² weights): its graph, weights and the
    /// protocol's own checks (the step below 2/λ_N, a delay the method survives). `affine`:
    /// the learners use the affine observable, which a team cannot share.
    pub fn team(
        &self,
        target: usize,
        members: Vec<usize>,
        noise_vars: &[f64],
        affine: bool,
    ) -> Result<Team, Invalid> {
        need(
            !affine,
            "fusion",
            "a team agrees on the position observable's operators, which share the world's \
             origin; the affine observable's are centred on each UAV's first measurement",
        )?;
        let n = noise_vars.len();
        let graph = match &self.graph {
            Ok(edges) => Graph::new(n, edges).map_err(|e| graph_refused("edges", e))?,
            Err(named) => match named {
                GraphSpec::Path => Graph::path(n),
                GraphSpec::Ring => Graph::ring(n),
                GraphSpec::Complete => Graph::complete(n),
                GraphSpec::Star => Graph::star(n),
            }
            .map_err(|e| graph_refused("graph", e))?,
        };
        let weights = match self.weights {
            WeightsSpec::InverseVariance => {
                if let Some(j) = noise_vars.iter().position(|v| *v <= 0.0) {
                    return Err(Invalid::at(
                        "weights",
                        format!(
                            "inverse_variance needs σ² > 0 for every UAV; UAV {j} has σ² = {} \
                             (use `equal`)",
                            noise_vars[j]
                        ),
                    ));
                }
                noise_vars.iter().map(|v| 1.0 / v).collect()
            }
            WeightsSpec::Equal => vec![1.0; n],
        };
        let team = Team {
            target,
            members,
            graph,
            weights,
            config: self.config,
        };
        team.protocol().map_err(|e| {
            let key = if self.config.step.is_some() {
                "step"
            } else {
                "delay_exchanges"
            };
            Invalid::at(key, "the protocol refuses it").caused_by(e)
        })?;
        Ok(team)
    }
}

fn graph_refused(key: &str, e: ControlError) -> Invalid {
    Invalid::at(key, "not a connected graph over the team").caused_by(e)
}

/// The UAVs tracking one target that agree on its model, and how.
#[derive(Debug, Clone)]
pub struct Team {
    /// The target.
    pub target: usize,
    /// The UAVs, in order (graph node i is UAV `members[i]`).
    pub members: Vec<usize>,
    /// The communication graph.
    pub graph: Graph,
    /// λ_i.
    pub weights: Vec<f64>,
    /// The protocol.
    pub config: TeamConfig,
}

impl Team {
    /// A fresh protocol for a run.
    pub fn protocol(&self) -> Result<TeamConsensus, ControlError> {
        TeamConsensus::new(self.graph.clone(), self.weights.clone(), self.config)
    }
}
