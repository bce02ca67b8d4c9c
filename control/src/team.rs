//! A team of data-guided trackers that agree on the target's model (Algorithm 5).
//!
//! Every N_h steps the members share what their online DMD learned and adopt the team's
//! agreement: on the operators (the regression 𝒜_j, the chapter's choice) or on the data sums
//! (C_j = Σρ x xᵀ, G_j = Σρ y xᵀ, then 𝒜 = G C⁻¹, which weighs each member by how much it saw).
//! Members are weighted by λ_j (1/σ_j² by default); every method works on λ_j X_j and on λ_j and
//! takes the ratio, so each tends to Σλ_j X_j / Σλ_j. The agreement is reached by
//! - `Average`: the exact weighted average (5.4), as if every member heard every other;
//! - `Static`: rounds of (I − εL) over the graph (5.5)–(5.6);
//! - `Dynamic`: one step of dynamic average consensus (5.9) per exchange;
//! - `Edge`: the per-edge running-sum variant, robust to drops and delays.
//!
//! With the average and static methods a member's learner restarts from the agreement, and the
//! member then either keeps refining it from its own measurements (`hold = false`, the default:
//! its law follows its learner) or holds the agreed law until the next exchange. The dynamic and
//! per-edge methods integrate their signals, which must be the members' own estimates: there the
//! learners are left alone and the law flies the agreement state until the next exchange. Message faults apply to the dynamic and per-edge methods, which exchange over
//! the graph step by step; `Average` and `Static` stand for an exchange that completes.

use nalgebra::DMatrix;

use crate::ControlError;
use crate::consensus::{
    Delivery, DynamicConsensus, EdgeConsensus, Graph, static_consensus_among, weighted_average,
};
use crate::dmd::SharedModel;
use crate::tracker::{Adoption, Agreed, DataGuidedTracker};

/// What the team agrees on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fusion {
    /// The regressions 𝒜_j.
    #[default]
    Operators,
    /// The data sums C_j and G_j; 𝒜 = G C⁻¹.
    Data,
}

/// How the team reaches agreement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// The exact weighted average (5.4).
    Average,
    /// `rounds` rounds of static consensus (5.5)–(5.6) per exchange.
    Static {
        /// Rounds per exchange.
        rounds: usize,
    },
    /// One step of dynamic average consensus (5.9) per exchange.
    Dynamic,
    /// One step of the per-edge running-sum consensus per exchange.
    Edge,
}

/// N_h of Algorithm 5: how often the team exchanges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Horizon {
    /// After every this many control steps (k + 1 a multiple of N_h).
    Steps(usize),
    /// Every `horizon_s` seconds of a loop sampled every `ts_s`: after the first step at or
    /// past each multiple of `horizon_s` (N_h = 5 s at T_s = 2 s exchanges at 6, 10, 16, 20 s…).
    Seconds {
        /// N_h (s).
        horizon_s: f64,
        /// T_s (s).
        ts_s: f64,
    },
}

impl Horizon {
    /// Whether the team exchanges after control step k (at t = (k + 1) T_s).
    pub fn exchanges_after(self, k: usize) -> bool {
        match self {
            Self::Steps(n) => (k + 1).is_multiple_of(n),
            Self::Seconds { horizon_s, ts_s } => {
                // (The 1e-9 keeps an exact multiple, 10 s at 2 s, from rounding down.)
                let periods = |j: usize| (j as f64 * ts_s / horizon_s + 1e-9).floor();
                periods(k + 1) > periods(k)
            }
        }
    }

    /// Refuses a horizon of no steps or of a time that is not positive and finite.
    fn check(self) -> Result<(), ControlError> {
        let ok = match self {
            Self::Steps(n) => n > 0,
            Self::Seconds { horizon_s, ts_s } => {
                horizon_s.is_finite() && horizon_s > 0.0 && ts_s.is_finite() && ts_s > 0.0
            }
        };
        if ok {
            Ok(())
        } else {
            Err(ControlError::InvalidParameter {
                name: "horizon",
                reason: format!("N_h must be at least one step or a positive time; got {self:?}"),
            })
        }
    }
}

/// A team's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TeamConfig {
    /// What is agreed on.
    pub fusion: Fusion,
    /// How.
    pub method: Method,
    /// ε or k_I; `None`: 2/(λ₂ + λ_N), halved for the per-edge method.
    pub step: Option<f64>,
    /// N_h: when the team exchanges.
    pub horizon: Horizon,
    /// Hold the agreed law until the next exchange instead of refining.
    pub hold: bool,
    /// Exchanges a message is late by (dynamic and per-edge methods).
    pub delay_exchanges: usize,
}

/// What the team did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TeamStats {
    /// Exchanges held.
    pub exchanges: usize,
    /// Exchanges skipped: fewer than two members with a model, or (dynamic and per-edge
    /// methods) a member without one.
    pub skipped: usize,
    /// Directed messages sent (dynamic and per-edge methods).
    pub messages_sent: usize,
    /// Of those, dropped.
    pub messages_dropped: usize,
    /// Adoptions a member refused (the agreed sums singular, a law not solvable); it then
    /// kept its own.
    pub adoption_failures: usize,
}

enum Runner {
    None,
    Dynamic(Box<[DynamicConsensus; 2]>),
    Edge(Box<[EdgeConsensus; 2]>),
}

/// Each member's fused payload and fused weight, when it has one.
type Fused = Vec<Option<(DMatrix<f64>, f64)>>;

/// The team's agreement protocol.
pub struct TeamConsensus {
    config: TeamConfig,
    graph: Graph,
    weights: Vec<f64>,
    step: f64,
    runner: Runner,
    stats: TeamStats,
    /// Members still in the team.
    present: Vec<bool>,
}

impl std::fmt::Debug for TeamConsensus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TeamConsensus")
            .field("config", &self.config)
            .field("graph", &self.graph)
            .field("weights", &self.weights)
            .field("step", &self.step)
            .field("stats", &self.stats)
            .finish()
    }
}

impl TeamConsensus {
    /// A protocol for the members of `graph` (one per agent) with weights λ_j > 0.
    pub fn new(graph: Graph, weights: Vec<f64>, config: TeamConfig) -> Result<Self, ControlError> {
        if weights.len() != graph.agents() || !weights.iter().all(|w| w.is_finite() && *w > 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "team weights",
                reason: format!(
                    "expected {} positive finite weights, got {weights:?}",
                    graph.agents()
                ),
            });
        }
        config.horizon.check()?;
        if let Method::Static { rounds: 0 } = config.method {
            return Err(ControlError::InvalidParameter {
                name: "rounds",
                reason: "static consensus needs at least one round".into(),
            });
        }
        let optimal = graph.optimal_step();
        let step = config.step.unwrap_or(match config.method {
            Method::Edge => optimal / 2.0,
            _ => optimal,
        });
        if !matches!(config.method, Method::Average) {
            graph.check_step(step)?;
        }
        if config.method == Method::Dynamic && config.delay_exchanges > 0 {
            // Refused now, not at the first exchange: the delayed iteration diverges.
            DynamicConsensus::new(graph.clone(), step, (1, 1), config.delay_exchanges)?;
        }
        Ok(Self {
            present: vec![true; graph.agents()],
            config,
            graph,
            weights,
            step,
            runner: Runner::None,
            stats: TeamStats::default(),
        })
    }

    /// Member `i` leaves: it sends and adopts nothing from now on and flies its own model. The
    /// average and static methods agree among the rest; the per-edge method drops its edges
    /// (the rest then agree on their own average); plain dynamic consensus keeps its share of
    /// the integrators forever — the chapter's algorithm has no way to return it.
    pub fn leave(&mut self, i: usize) {
        if let Some(p) = self.present.get_mut(i) {
            *p = false;
        }
        if let Runner::Edge(r) = &mut self.runner {
            r[0].leave(i);
            r[1].leave(i);
        }
    }

    /// Whether member `i` is still in the team.
    pub fn present(&self, i: usize) -> bool {
        self.present.get(i).copied().unwrap_or(false)
    }

    /// The step in use.
    pub fn step(&self) -> f64 {
        self.step
    }

    /// The graph.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// What happened so far.
    pub fn stats(&self) -> TeamStats {
        self.stats
    }

    fn payload(&self, shared: &SharedModel) -> DMatrix<f64> {
        match self.config.fusion {
            Fusion::Operators => shared.regression.clone(),
            Fusion::Data => {
                let d = shared.gram.ncols();
                let mut m = DMatrix::zeros(2 + d, d);
                m.rows_mut(0, 2).copy_from(&shared.cross);
                m.rows_mut(2, d).copy_from(&shared.gram);
                m
            }
        }
    }

    fn agreed(&self, x: &DMatrix<f64>) -> Agreed {
        match self.config.fusion {
            Fusion::Operators => Agreed::Regression(x.clone()),
            Fusion::Data => {
                let d = x.ncols();
                Agreed::Sums {
                    cross: x.rows(0, 2).into_owned(),
                    gram: x.rows(2, d).into_owned(),
                }
            }
        }
    }

    /// After step `k` (0-based) of every member: on every N_h-th step, the members share,
    /// agree and adopt. `delivered(from, to)` says which messages arrive (dynamic and per-edge
    /// methods).
    pub fn after_step(
        &mut self,
        k: usize,
        members: &mut [&mut DataGuidedTracker],
        delivered: Delivery,
    ) -> Result<(), ControlError> {
        if members.len() != self.graph.agents() {
            return Err(ControlError::Dimension(format!(
                "{} members for a team of {}",
                members.len(),
                self.graph.agents()
            )));
        }
        // A member that left flies its own model again.
        for (i, m) in members.iter_mut().enumerate() {
            if !self.present[i] {
                m.release();
            }
        }
        if !self.config.horizon.exchanges_after(k) {
            return Ok(());
        }
        // Members with a model take part; with the average and static methods the others sit
        // this exchange out, with dynamic and per-edge consensus (whose integrators need every
        // member's signal) the exchange waits for them.
        let n = members.len();
        let shared: Vec<Option<SharedModel>> = members.iter().map(|m| m.shared()).collect();
        let ready: Vec<bool> = (0..n)
            .map(|i| self.present[i] && shared[i].is_some())
            .collect();
        let waiting = (0..n).any(|i| self.present[i] && !ready[i]);
        let too_few = ready.iter().filter(|r| **r).count() < 2;
        if too_few || (waiting && matches!(self.config.method, Method::Dynamic | Method::Edge)) {
            self.stats.skipped += 1;
            return Ok(());
        }
        let Some(shape) = shared
            .iter()
            .flatten()
            .next()
            .map(|s| self.payload(s).shape())
        else {
            self.stats.skipped += 1;
            return Ok(());
        };
        let scaled: Vec<DMatrix<f64>> = shared
            .iter()
            .zip(&self.weights)
            .map(|(s, w)| match s {
                Some(s) => self.payload(s) * *w,
                None => DMatrix::zeros(shape.0, shape.1),
            })
            .collect();
        let weights: Vec<DMatrix<f64>> = self
            .weights
            .iter()
            .zip(&ready)
            .map(|(w, r)| DMatrix::from_element(1, 1, if *r { *w } else { 0.0 }))
            .collect();
        let fused = match self.config.method {
            Method::Average => self.fuse_average(&scaled, &ready)?,
            Method::Static { rounds } => {
                let (g, p) = (&self.graph, &ready);
                let x = static_consensus_among(g, self.step, &scaled, rounds, p)?;
                let w = static_consensus_among(g, self.step, &weights, rounds, p)?;
                x.into_iter()
                    .zip(w)
                    .map(|(x, w)| Some((x, w[(0, 0)])))
                    .collect()
            }
            Method::Dynamic | Method::Edge => self.fuse_running(&scaled, &weights, delivered)?,
        };
        self.stats.exchanges += 1;
        self.adopt_all(members, fused, &ready);
        Ok(())
    }

    /// (5.4): every member gets the weighted average of the ready members' payloads.
    fn fuse_average(&self, scaled: &[DMatrix<f64>], ready: &[bool]) -> Result<Fused, ControlError> {
        let n = scaled.len();
        let (with, w): (Vec<_>, Vec<_>) = (0..n)
            .filter(|&i| ready[i])
            .map(|i| (scaled[i].clone(), self.weights[i]))
            .unzip();
        if with.is_empty() {
            return Ok(vec![None; n]);
        }
        let avg = weighted_average(&with, &vec![1.0; with.len()])?;
        let w = w.iter().sum::<f64>() / w.len() as f64;
        Ok(vec![Some((avg, w)); n])
    }

    /// The running consensus of the dynamic (5.9) or per-edge method, started at the first
    /// exchange (members that left before it take their edges with them).
    fn start_runner(&mut self, shape: (usize, usize)) -> Result<(), ControlError> {
        let (g, step, delay) = (&self.graph, self.step, self.config.delay_exchanges);
        self.runner = match self.config.method {
            Method::Dynamic => Runner::Dynamic(Box::new([
                DynamicConsensus::new(g.clone(), step, shape, delay)?,
                DynamicConsensus::new(g.clone(), step, (1, 1), delay)?,
            ])),
            _ => Runner::Edge(Box::new([
                EdgeConsensus::new(g, step, shape, delay)?,
                EdgeConsensus::new(g, step, (1, 1), delay)?,
            ])),
        };
        if let Runner::Edge(r) = &mut self.runner {
            for i in (0..self.present.len()).filter(|&i| !self.present[i]) {
                r[0].leave(i);
                r[1].leave(i);
            }
        }
        Ok(())
    }

    /// One exchange of the dynamic or per-edge consensus over the messages that arrive.
    fn fuse_running(
        &mut self,
        scaled: &[DMatrix<f64>],
        weights: &[DMatrix<f64>],
        delivered: Delivery,
    ) -> Result<Fused, ControlError> {
        if matches!(self.runner, Runner::None) {
            self.start_runner(scaled[0].shape())?;
        }
        // One draw per directed message, shared by the payload and its weight.
        let edges: Vec<(usize, usize)> = self
            .graph
            .edges()
            .iter()
            .flat_map(|&(a, b)| [(a, b), (b, a)])
            .collect();
        // A member that left sends and receives nothing.
        let arrived: Vec<bool> = edges
            .iter()
            .map(|&(a, b)| self.present[a] && self.present[b] && delivered(a, b))
            .collect();
        self.stats.messages_sent += edges.len();
        self.stats.messages_dropped += arrived.iter().filter(|a| !**a).count();
        let lookup = |from: usize, to: usize| {
            edges
                .iter()
                .position(|&e| e == (from, to))
                .is_some_and(|i| arrived[i])
        };
        Ok(match &mut self.runner {
            Runner::Dynamic(r) => {
                let x = r[0].step(scaled, &lookup)?;
                let w = r[1].step(weights, &lookup)?;
                x.into_iter()
                    .zip(w)
                    .map(|(x, w)| Some((x, w[(0, 0)])))
                    .collect()
            }
            Runner::Edge(r) => {
                let x = r[0].step(scaled, &lookup)?;
                let w = r[1].step(weights, &lookup)?;
                x.into_iter()
                    .zip(w)
                    .map(|(x, w)| x.zip(w).map(|(x, w)| (x, w[(0, 0)])))
                    .collect()
            }
            Runner::None => vec![None; scaled.len()],
        })
    }

    /// Each ready member adopts its fused payload divided by its fused weight.
    fn adopt_all(&mut self, members: &mut [&mut DataGuidedTracker], fused: Fused, ready: &[bool]) {
        for (i, (member, f)) in members.iter_mut().zip(fused).enumerate() {
            let Some((x, w)) = f else { continue };
            if !ready[i] {
                continue;
            }
            if !(w.is_finite() && w > 0.0) {
                self.stats.adoption_failures += 1;
                continue;
            }
            // Average and static consensus restart each learner from the agreement (a
            // projection: feeding it back is harmless); dynamic and per-edge consensus integrate
            // their signals, which must stay the members' own estimates.
            let adoption = match self.config.method {
                Method::Average | Method::Static { .. } => Adoption::Restart {
                    hold: self.config.hold,
                },
                Method::Dynamic | Method::Edge => Adoption::LawOnly,
            };
            if member.adopt(&self.agreed(&(x / w)), adoption).is_err() {
                self.stats.adoption_failures += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dmd::DmdOptions;
    use crate::measurement::Measurement;
    use crate::tracker::{DataGuidedConfig, FeedforwardLaw, FeedforwardUpdate, LqrDesign, Tracker};
    use crate::uav::UavModel;
    use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

    fn member() -> DataGuidedTracker {
        let model = UavModel::new(2.0, f64::INFINITY, f64::INFINITY).unwrap();
        let q = Matrix4::from_diagonal(&Vector4::new(1.0, 1.0, 0.1, 0.1));
        let design = LqrDesign::new(model, q, Matrix2::identity() * 0.5).unwrap();
        let config = DataGuidedConfig {
            snapshots: 3,
            dmd: DmdOptions {
                rho: 0.3,
                ..DmdOptions::default()
            },
            update: FeedforwardUpdate::EveryStep,
            law: FeedforwardLaw::Stein,
        };
        DataGuidedTracker::new("dg-alg2", design, config).unwrap()
    }

    /// Three members fed the same CV track, each with its own offset "noise".
    fn fed(steps: usize) -> Vec<DataGuidedTracker> {
        let mut team: Vec<_> = (0..3).map(|_| member()).collect();
        let x = Vector4::new(480.0, 290.0, 0.0, 0.0);
        for k in 0..steps {
            for (j, t) in team.iter_mut().enumerate() {
                let p = Vector2::new(500.0, 300.0) + Vector2::new(12.0, 6.0) * k as f64;
                let w = Vector2::new(((k * 3 + j * 7) % 5) as f64 - 2.0, (j as f64) - 1.0) * 0.3;
                t.step(&x, Some(Measurement::with_variance(p + w, 1.0).unwrap()));
            }
        }
        team
    }

    fn always(_: usize, _: usize) -> bool {
        true
    }

    /// An exchange every step, refining, the default step, no delay.
    fn every_step(fusion: Fusion, method: Method) -> TeamConfig {
        TeamConfig {
            fusion,
            method,
            step: None,
            horizon: Horizon::Steps(1),
            hold: false,
            delay_exchanges: 0,
        }
    }

    #[test]
    fn every_member_adopts_the_weighted_average_of_the_operators_or_of_the_data() {
        let weights = vec![1.0, 0.25, 1.0 / 9.0];
        for fusion in [Fusion::Operators, Fusion::Data] {
            let shared: Vec<SharedModel> = fed(8).iter().map(|t| t.shared().unwrap()).collect();
            // By hand: Σλ𝒜/Σλ, or (ΣλG)(ΣλC)⁻¹.
            let total: f64 = weights.iter().sum();
            let want = match fusion {
                Fusion::Operators => shared
                    .iter()
                    .zip(&weights)
                    .fold(DMatrix::zeros(2, 2), |s, (m, w)| {
                        s + &m.regression * (*w / total)
                    }),
                Fusion::Data => {
                    let g = shared
                        .iter()
                        .zip(&weights)
                        .fold(DMatrix::zeros(2, 2), |s, (m, w)| s + &m.cross * *w);
                    let c = shared
                        .iter()
                        .zip(&weights)
                        .fold(DMatrix::zeros(2, 2), |s, (m, w)| s + &m.gram * *w);
                    g * c.try_inverse().unwrap()
                }
            };
            for method in [Method::Average, Method::Static { rounds: 60 }] {
                let mut t = fed(8);
                let config = every_step(fusion, method);
                let mut protocol =
                    TeamConsensus::new(Graph::path(3).unwrap(), weights.clone(), config).unwrap();
                let mut refs: Vec<&mut DataGuidedTracker> = t.iter_mut().collect();
                protocol.after_step(7, &mut refs, &always).unwrap();
                for m in &t {
                    let got = m.shared().unwrap().regression;
                    assert!(
                        (&got - &want).norm() < 1e-9 * want.norm(),
                        "{fusion:?} {method:?}: {got} vs {want}"
                    );
                }
                assert_eq!(protocol.stats().exchanges, 1);
            }
        }
    }

    #[test]
    fn a_member_that_left_is_left_out_of_the_average() {
        let weights = vec![1.0, 0.25, 1.0 / 9.0];
        let mut t = fed(8);
        let shared: Vec<SharedModel> = t.iter().map(|m| m.shared().unwrap()).collect();
        let want = (&shared[0].regression * 1.0 + &shared[1].regression * 0.25) / 1.25;
        let own = shared[2].regression.clone();
        let config = every_step(Fusion::Operators, Method::Average);
        let mut protocol = TeamConsensus::new(Graph::path(3).unwrap(), weights, config).unwrap();
        protocol.leave(2);
        assert!(!protocol.present(2) && protocol.present(0));
        let mut refs: Vec<&mut DataGuidedTracker> = t.iter_mut().collect();
        protocol.after_step(7, &mut refs, &always).unwrap();
        for m in &t[..2] {
            assert!((&m.shared().unwrap().regression - &want).norm() < 1e-9 * want.norm());
        }
        assert_eq!(
            t[2].shared().unwrap().regression,
            own,
            "it flies its own model"
        );
    }

    #[test]
    fn members_without_a_model_sit_an_average_out() {
        let mut t = fed(8);
        t[2] = member();
        let shared: Vec<SharedModel> = t[..2].iter().map(|m| m.shared().unwrap()).collect();
        let want = (&shared[0].regression + &shared[1].regression) / 2.0;
        let config = every_step(Fusion::Operators, Method::Average);
        let mut protocol =
            TeamConsensus::new(Graph::path(3).unwrap(), vec![1.0; 3], config).unwrap();
        let mut refs: Vec<&mut DataGuidedTracker> = t.iter_mut().collect();
        protocol.after_step(7, &mut refs, &always).unwrap();
        assert_eq!(protocol.stats().exchanges, 1);
        for m in &t[..2] {
            assert!((&m.shared().unwrap().regression - &want).norm() < 1e-9 * want.norm());
        }
        assert!(t[2].shared().is_none());
    }

    #[test]
    fn a_horizon_in_seconds_exchanges_at_the_first_step_past_each_multiple() {
        // N_h = 5 s at T_s = 2 s: after steps 2, 4, 7, 9, 12, 14 (t = 6, 10, 16, 20, 26, 30 s).
        let five = Horizon::Seconds {
            horizon_s: 5.0,
            ts_s: 2.0,
        };
        let after: Vec<usize> = (0..15).filter(|&k| five.exchanges_after(k)).collect();
        assert_eq!(after, [2, 4, 7, 9, 12, 14]);
        // A whole number of periods is the same schedule as that many steps.
        let six = Horizon::Seconds {
            horizon_s: 6.0,
            ts_s: 2.0,
        };
        for k in 0..100 {
            assert_eq!(six.exchanges_after(k), Horizon::Steps(3).exchanges_after(k));
        }
        assert!(Horizon::Steps(0).check().is_err());
        assert!(
            Horizon::Seconds {
                horizon_s: 0.0,
                ts_s: 2.0
            }
            .check()
            .is_err()
        );
    }

    #[test]
    fn exchanges_come_every_horizon_and_wait_for_every_model() {
        let config = TeamConfig {
            horizon: Horizon::Steps(3),
            hold: true,
            ..every_step(Fusion::Operators, Method::Average)
        };
        let mut protocol =
            TeamConsensus::new(Graph::path(3).unwrap(), vec![1.0; 3], config).unwrap();
        let mut young = fed(2);
        let mut refs: Vec<&mut DataGuidedTracker> = young.iter_mut().collect();
        protocol.after_step(1, &mut refs, &always).unwrap();
        assert_eq!(
            protocol.stats(),
            TeamStats::default(),
            "not an exchange step"
        );
        protocol.after_step(2, &mut refs, &always).unwrap();
        assert_eq!(protocol.stats().skipped, 1, "no models yet");
        // A one-step delay at the optimal gain is refused; the per-edge method at half of it
        // is not.
        let delayed = TeamConfig {
            method: Method::Dynamic,
            horizon: Horizon::Steps(1),
            delay_exchanges: 1,
            ..config
        };
        let err = TeamConsensus::new(Graph::path(3).unwrap(), vec![1.0; 3], delayed).unwrap_err();
        assert!(err.to_string().contains("diverges"), "{err}");
        let edge = TeamConfig {
            method: Method::Edge,
            ..delayed
        };
        assert!(TeamConsensus::new(Graph::path(3).unwrap(), vec![1.0; 3], edge).is_ok());
        assert!(TeamConsensus::new(Graph::path(3).unwrap(), vec![1.0, 0.0, 1.0], config).is_err());
    }
}
