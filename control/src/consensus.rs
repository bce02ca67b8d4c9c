//! Agreement among a team of UAVs on what each learned about the target (Chapter 5).
//!
//! The team talks over an undirected communication [`Graph`] with Laplacian L = D − A. Each
//! agent holds a matrix (a learned operator 𝒜, or the DMD data sums G = Σρ y xᵀ and
//! C = Σρ x xᵀ) and the team fuses them by one of:
//!
//! - [`weighted_average`], (5.4): the centralised answer every method below approaches;
//! - [`static_consensus`], (5.5)–(5.6) with the misprint corrected: X ← (I − εL) X per round,
//!   converging to the average at the rate ‖I − εL − 11ᵀ/N‖₂ (Theorem 3);
//! - [`DynamicConsensus`], (5.9): p_{k+1} = p_k + k_I L 𝒜_k, 𝒜_k = U_k − p_k with Σ p_0 = 0,
//!   which tracks the time-varying average of the signals U_k (Theorem 4). (5.8a) as printed adds
//!   the signal rather than its increment each step, and its average drifts;
//! - [`EdgeConsensus`]: the same integrator kept per edge as differences of running sums, so
//!   that a dropped or delayed message loses nothing (its content arrives with the next one), and
//!   an agent that leaves takes its edges' shares with it.
//!
//! Step sizes must satisfy 0 < ε < 2/λ_N; the optimum 2/(λ₂ + λ_N) gives the rate
//! (λ_N − λ₂)/(λ_N + λ₂) (docs/design.md, "Consensus"). Unit weights, as (5.5) prints them,
//! diverge on the path
//! of three (rate 2). Messages are delivered or not by the caller (a seeded fault model lives with
//! the run, not here).

use nalgebra::DMatrix;

use crate::ControlError;

/// An undirected, connected communication graph on agents 0..n.
#[derive(Debug, Clone, PartialEq)]
pub struct Graph {
    n: usize,
    edges: Vec<(usize, usize)>,
    laplacian: DMatrix<f64>,
    /// Eigenvalues of L, ascending.
    spectrum: Vec<f64>,
}

impl Graph {
    /// The graph with these edges (each once, either order; i ≠ j; i, j < n). Refused when it is
    /// not connected: consensus would then agree on nothing.
    pub fn new(n: usize, edges: &[(usize, usize)]) -> Result<Self, ControlError> {
        let invalid = |reason: String| ControlError::InvalidParameter {
            name: "graph",
            reason,
        };
        if n == 0 {
            return Err(invalid("a team needs at least one agent".into()));
        }
        let mut list = Vec::new();
        for &(a, b) in edges {
            if a >= n || b >= n {
                return Err(invalid(format!(
                    "edge ({a}, {b}) names an agent beyond the {n} of the team"
                )));
            }
            if a == b {
                return Err(invalid(format!("edge ({a}, {b}) joins an agent to itself")));
            }
            let e = (a.min(b), a.max(b));
            if list.contains(&e) {
                return Err(invalid(format!("edge ({a}, {b}) is listed twice")));
            }
            list.push(e);
        }
        let mut laplacian = DMatrix::zeros(n, n);
        for &(a, b) in &list {
            laplacian[(a, b)] -= 1.0;
            laplacian[(b, a)] -= 1.0;
            laplacian[(a, a)] += 1.0;
            laplacian[(b, b)] += 1.0;
        }
        let mut spectrum: Vec<f64> = laplacian.symmetric_eigenvalues().iter().copied().collect();
        spectrum.sort_by(f64::total_cmp);
        let g = Self {
            n,
            edges: list,
            laplacian,
            spectrum,
        };
        if let Some(alone) = g.unreached() {
            return Err(invalid(format!(
                "the graph is not connected: agent {alone} cannot reach agent 0"
            )));
        }
        Ok(g)
    }

    /// 0 – 1 – … – (n−1), the chapter's default.
    pub fn path(n: usize) -> Result<Self, ControlError> {
        let edges: Vec<_> = (1..n).map(|i| (i - 1, i)).collect();
        Self::new(n, &edges)
    }

    /// The path closed into a ring (n ≥ 3).
    pub fn ring(n: usize) -> Result<Self, ControlError> {
        if n < 3 {
            return Err(ControlError::InvalidParameter {
                name: "graph",
                reason: format!("a ring needs at least 3 agents, got {n}"),
            });
        }
        let edges: Vec<_> = (0..n).map(|i| (i, (i + 1) % n)).collect();
        Self::new(n, &edges)
    }

    /// Every pair joined.
    pub fn complete(n: usize) -> Result<Self, ControlError> {
        let edges: Vec<_> = (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .collect();
        Self::new(n, &edges)
    }

    /// Agent 0 joined to every other.
    pub fn star(n: usize) -> Result<Self, ControlError> {
        let edges: Vec<_> = (1..n).map(|i| (0, i)).collect();
        Self::new(n, &edges)
    }

    fn unreached(&self) -> Option<usize> {
        let mut seen = vec![false; self.n];
        let mut stack = vec![0];
        seen[0] = true;
        while let Some(i) = stack.pop() {
            for j in self.neighbours(i) {
                if !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        seen.iter().position(|s| !s)
    }

    /// Number of agents.
    pub fn agents(&self) -> usize {
        self.n
    }

    /// The edges (i < j).
    pub fn edges(&self) -> &[(usize, usize)] {
        &self.edges
    }

    /// The neighbours of agent `i`.
    pub fn neighbours(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        self.edges.iter().filter_map(move |&(a, b)| {
            if a == i {
                Some(b)
            } else if b == i {
                Some(a)
            } else {
                None
            }
        })
    }

    /// The eigenvalues of L, ascending.
    pub fn spectrum(&self) -> &[f64] {
        &self.spectrum
    }

    /// L = D − A.
    pub fn laplacian(&self) -> &DMatrix<f64> {
        &self.laplacian
    }

    /// λ₂, the algebraic connectivity (0 for a single agent).
    pub fn lambda2(&self) -> f64 {
        self.spectrum.get(1).copied().unwrap_or(0.0)
    }

    /// λ_N, the largest eigenvalue of L.
    pub fn lambda_max(&self) -> f64 {
        self.spectrum.last().copied().unwrap_or(0.0)
    }

    /// The step 2/(λ₂ + λ_N) with the fastest rate (0 for a single agent: nothing to agree).
    pub fn optimal_step(&self) -> f64 {
        if self.n < 2 {
            0.0
        } else {
            2.0 / (self.lambda2() + self.lambda_max())
        }
    }

    /// ‖I − εL − 11ᵀ/N‖₂ = max(|1 − ελ₂|, |1 − ελ_N|): the factor by which the disagreement
    /// shrinks per round (Theorems 3 and 4).
    pub fn rate(&self, step: f64) -> f64 {
        if self.n < 2 {
            return 0.0;
        }
        (1.0 - step * self.lambda2())
            .abs()
            .max((1.0 - step * self.lambda_max()).abs())
    }

    /// Refuses a step outside (0, 2/λ_N), where the iteration diverges.
    pub fn check_step(&self, step: f64) -> Result<(), ControlError> {
        let limit = 2.0 / self.lambda_max();
        // (A relative 1e-12 keeps 2/λ_N itself out whatever the eigen-solver's last bit.)
        if self.n < 2 || (step.is_finite() && step > 0.0 && step < limit * (1.0 - 1e-12)) {
            Ok(())
        } else {
            Err(ControlError::InvalidParameter {
                name: "consensus step",
                reason: format!(
                    "must lie in (0, 2/λ_N) = (0, {limit:.4}) for this graph (λ_N = {:.4}); got {step}",
                    self.lambda_max()
                ),
            })
        }
    }

    /// Spectral radius, off the consensus mode, of (5.9) when the exchanged differences are
    /// `delay` steps old: the lifted system p_{k+1} = p_k − ε L p_{k−d}. Per eigenvalue λ of L
    /// with d = 1 the roots of z² − z + ελ have |z|² = ελ, so the iteration is stable only while
    /// ε λ_N < 1 — not at the optimal step (P3: √1.5 = 1.225).
    pub fn delayed_radius(&self, step: f64, delay: usize) -> Result<f64, ControlError> {
        let n = self.n;
        let size = n * (delay + 1);
        let mut lifted = DMatrix::zeros(size, size);
        let coupling = &self.laplacian * (-step);
        if delay == 0 {
            lifted.copy_from(&(DMatrix::identity(n, n) + coupling));
        } else {
            lifted
                .view_mut((0, 0), (n, n))
                .copy_from(&DMatrix::identity(n, n));
            lifted.view_mut((0, delay * n), (n, n)).copy_from(&coupling);
            for b in 1..=delay {
                lifted
                    .view_mut((b * n, (b - 1) * n), (n, n))
                    .copy_from(&DMatrix::identity(n, n));
            }
        }
        // The consensus mode (every p equal, eigenvalue 1) is left out: drop the one eigenvalue
        // closest to 1.
        let mut eig: Vec<_> = crate::linalg::eigenvalues(&lifted)?;
        if let Some(at) = eig
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - 1.0).norm().total_cmp(&(b.1 - 1.0).norm()))
            .map(|(i, _)| i)
        {
            eig.remove(at);
        }
        Ok(eig.iter().map(|l| l.norm()).fold(0.0, f64::max))
    }
}

fn same_shape(values: &[DMatrix<f64>]) -> Result<(usize, usize), ControlError> {
    let first = values
        .first()
        .ok_or_else(|| ControlError::Dimension("no values to agree on".into()))?;
    let shape = first.shape();
    for (i, v) in values.iter().enumerate() {
        if v.shape() != shape {
            return Err(ControlError::Dimension(format!(
                "agent {i} holds a {}×{} matrix, agent 0 a {}×{}",
                v.nrows(),
                v.ncols(),
                shape.0,
                shape.1
            )));
        }
        crate::linalg::ensure_finite(v, "a value to agree on")?;
    }
    Ok(shape)
}

/// (5.4): Σ λ_i X_i / Σ λ_i, with weights λ_i > 0 (1/σ_i² weighs each sensor by its noise).
pub fn weighted_average(
    values: &[DMatrix<f64>],
    weights: &[f64],
) -> Result<DMatrix<f64>, ControlError> {
    let (r, c) = same_shape(values)?;
    if weights.len() != values.len() || !weights.iter().all(|w| w.is_finite() && *w > 0.0) {
        return Err(ControlError::InvalidParameter {
            name: "consensus weights",
            reason: format!(
                "expected {} positive finite weights, got {weights:?}",
                values.len()
            ),
        });
    }
    let total: f64 = weights.iter().sum();
    let mut out = DMatrix::zeros(r, c);
    for (v, w) in values.iter().zip(weights) {
        out += v * (*w / total);
    }
    Ok(out)
}

/// (5.5)–(5.6) corrected: `rounds` rounds of X_i ← X_i − ε Σ_j a_ij (X_i − X_j), i.e.
/// X ← (I − εL) X. The sum of the values is preserved exactly in exact arithmetic.
pub fn static_consensus(
    graph: &Graph,
    step: f64,
    values: &[DMatrix<f64>],
    rounds: usize,
) -> Result<Vec<DMatrix<f64>>, ControlError> {
    static_consensus_among(graph, step, values, rounds, &vec![true; graph.agents()])
}

/// [`static_consensus`] over the edges whose both ends are `present`: each connected group of
/// the agents present agrees on its own average; an absent agent keeps its value.
pub fn static_consensus_among(
    graph: &Graph,
    step: f64,
    values: &[DMatrix<f64>],
    rounds: usize,
    present: &[bool],
) -> Result<Vec<DMatrix<f64>>, ControlError> {
    same_shape(values)?;
    if values.len() != graph.agents() {
        return Err(ControlError::Dimension(format!(
            "{} values for a team of {}",
            values.len(),
            graph.agents()
        )));
    }
    graph.check_step(step)?;
    let mut x = values.to_vec();
    for _ in 0..rounds {
        let mut next = x.clone();
        for &(a, b) in graph.edges() {
            if !(present.get(a) == Some(&true) && present.get(b) == Some(&true)) {
                continue;
            }
            let flow = (&x[a] - &x[b]) * step;
            next[a] -= &flow;
            next[b] += &flow;
        }
        x = next;
    }
    Ok(x)
}

/// Static consensus on the weighted average: the ratio of consensus on λ_i X_i and on λ_i
/// (both preserved in sum, so the ratio tends to Σλ_i X_i / Σλ_i).
pub fn weighted_static_consensus(
    graph: &Graph,
    step: f64,
    values: &[DMatrix<f64>],
    weights: &[f64],
    rounds: usize,
) -> Result<Vec<DMatrix<f64>>, ControlError> {
    weighted_average(values, weights)?;
    let scaled: Vec<_> = values.iter().zip(weights).map(|(v, w)| v * *w).collect();
    let w: Vec<_> = weights
        .iter()
        .map(|w| DMatrix::from_element(1, 1, *w))
        .collect();
    let num = static_consensus(graph, step, &scaled, rounds)?;
    let den = static_consensus(graph, step, &w, rounds)?;
    num.into_iter()
        .zip(den)
        .map(|(x, d)| {
            let d = d[(0, 0)];
            if d > 0.0 {
                Ok(x / d)
            } else {
                Err(ControlError::Singular(
                    "weighted consensus: weight mass at 0",
                ))
            }
        })
        .collect()
}

/// Which directed messages arrive this step: `delivered(from, to)` is false for a dropped one.
pub type Delivery<'a> = &'a dyn Fn(usize, usize) -> bool;

/// Dynamic average consensus (5.9), with p_0 = 0 so that Σ p = 0 and the agreement states'
/// average is the signals' average at every step. Agent i adds k_I (𝒜^i − 𝒜^j) for each
/// neighbour j whose message arrived, both values as exchanged `delay` steps ago: with every
/// message on time and no delay that is (5.9) itself; a dropped message skips that edge's term
/// on the receiving side only, and Σ p drifts (a random walk under random drops) — the failure
/// [`EdgeConsensus`] removes.
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicConsensus {
    graph: Graph,
    step: f64,
    delay: usize,
    p: Vec<DMatrix<f64>>,
    /// Agreement states sent, newest last, `delay` + 1 of them per agent.
    sent: Vec<Vec<DMatrix<f64>>>,
}

impl DynamicConsensus {
    /// Consensus on r×c signals with gain k_I = `step`, neighbours' values arriving `delay`
    /// steps late. Refused when the (delayed) iteration diverges.
    pub fn new(
        graph: Graph,
        step: f64,
        shape: (usize, usize),
        delay: usize,
    ) -> Result<Self, ControlError> {
        graph.check_step(step)?;
        if delay > 0 && graph.agents() > 1 {
            let radius = graph.delayed_radius(step, delay)?;
            if radius >= 1.0 {
                return Err(ControlError::InvalidParameter {
                    name: "consensus step",
                    reason: format!(
                        "with a {delay}-step delay the iteration diverges (lifted spectral \
                         radius {radius:.3} ≥ 1); lower the step or use the per-edge variant"
                    ),
                });
            }
        }
        let n = graph.agents();
        Ok(Self {
            p: vec![DMatrix::zeros(shape.0, shape.1); n],
            sent: vec![Vec::new(); n],
            graph,
            step,
            delay,
        })
    }

    /// The agreement states 𝒜_k = U_k − p_k for this step's signals, then p advanced by one
    /// step with what arrived.
    pub fn step(
        &mut self,
        signals: &[DMatrix<f64>],
        delivered: Delivery,
    ) -> Result<Vec<DMatrix<f64>>, ControlError> {
        same_shape(signals)?;
        let n = self.graph.agents();
        if signals.len() != n || signals[0].shape() != self.p[0].shape() {
            return Err(ControlError::Dimension(
                "signals do not match the team".into(),
            ));
        }
        let agreement: Vec<_> = signals.iter().zip(&self.p).map(|(u, p)| u - p).collect();
        for (i, a) in agreement.iter().enumerate() {
            self.sent[i].push(a.clone());
            if self.sent[i].len() > self.delay + 1 {
                self.sent[i].remove(0);
            }
        }
        for i in 0..n {
            for j in self.graph.neighbours(i).collect::<Vec<_>>() {
                // The values exchanged `delay` steps ago (the oldest until the pipe is full).
                if delivered(j, i) {
                    self.p[i] += (&self.sent[i][0] - &self.sent[j][0]) * self.step;
                }
            }
        }
        Ok(agreement)
    }

    /// Σ_i p_i: zero while every message arrives.
    pub fn integrator_sum(&self) -> DMatrix<f64> {
        self.p.iter().skip(1).fold(self.p[0].clone(), |s, p| s + p)
    }
}

/// One directed edge's memory in [`EdgeConsensus`].
#[derive(Debug, Clone, PartialEq)]
struct EdgeState {
    neighbour: usize,
    /// R_τ: this agent's agreement states summed since the edge began, for each τ so far.
    own_sums: Vec<DMatrix<f64>>,
    /// The neighbour's latest running sum received and its τ.
    theirs: Option<(usize, DMatrix<f64>)>,
}

/// Dynamic average consensus kept per edge: agent i's integrator is p_i = Σ_j p_ij with
/// p_ij = k (R^i_τ − R^j_τ), R the running sums of agreement states since the edge began and τ
/// the newest step whose sum arrived from j. Because a message carries a running sum, a dropped
/// one loses nothing, and both ends of an edge evaluate it at the same τ: p_ij = −p_ji whenever
/// the two are up to date, so Σp returns to 0 after every fault. An agent that leaves takes its
/// edges with it and the rest agree on their own average. The effective delay makes the loop
/// slower to stay stable: use about half the optimal step.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeConsensus {
    step: f64,
    delay: usize,
    agents: Vec<Option<Vec<EdgeState>>>,
    k: usize,
    shape: (usize, usize),
    /// Messages in flight: (due step, to, from, τ, running sum).
    in_flight: Vec<(usize, usize, usize, usize, DMatrix<f64>)>,
}

impl EdgeConsensus {
    /// Consensus on r×c signals over `graph` with per-edge gain `step`, every message arriving
    /// `delay` steps after the next step (0: in time for the next step).
    pub fn new(
        graph: &Graph,
        step: f64,
        shape: (usize, usize),
        delay: usize,
    ) -> Result<Self, ControlError> {
        graph.check_step(step)?;
        let agents = (0..graph.agents())
            .map(|i| {
                Some(
                    graph
                        .neighbours(i)
                        .map(|j| EdgeState {
                            neighbour: j,
                            own_sums: Vec::new(),
                            theirs: None,
                        })
                        .collect(),
                )
            })
            .collect();
        Ok(Self {
            step,
            delay,
            agents,
            k: 0,
            shape,
            in_flight: Vec::new(),
        })
    }

    /// Agent `i` leaves: its edges are gone at both ends.
    pub fn leave(&mut self, i: usize) {
        if let Some(slot) = self.agents.get_mut(i) {
            *slot = None;
        }
        for edges in self.agents.iter_mut().flatten() {
            edges.retain(|e| e.neighbour != i);
        }
    }

    /// Whether agent `i` is still in the team.
    pub fn present(&self, i: usize) -> bool {
        self.agents.get(i).is_some_and(Option::is_some)
    }

    fn integrator(&self, i: usize) -> DMatrix<f64> {
        let mut p = DMatrix::zeros(self.shape.0, self.shape.1);
        if let Some(edges) = &self.agents[i] {
            for e in edges {
                if let Some((tau, theirs)) = &e.theirs
                    && let Some(own) = e.own_sums.get(*tau)
                {
                    p += (own - theirs) * self.step;
                }
            }
        }
        p
    }

    /// The agreement states 𝒜_k = U_k − p_k of the agents present (`None` for those gone),
    /// then each sends its running sums; `delivered(from, to)` says which messages arrive
    /// (one that does is in time for step k + 1 + delay).
    pub fn step(
        &mut self,
        signals: &[DMatrix<f64>],
        delivered: Delivery,
    ) -> Result<Vec<Option<DMatrix<f64>>>, ControlError> {
        same_shape(signals)?;
        if signals.len() != self.agents.len() || signals[0].shape() != self.shape {
            return Err(ControlError::Dimension(
                "signals do not match the team".into(),
            ));
        }
        // Deliver what is due; a newer running sum replaces an older one.
        let k = self.k;
        let (due, later): (Vec<_>, Vec<_>) = std::mem::take(&mut self.in_flight)
            .into_iter()
            .partition(|m| m.0 <= k);
        self.in_flight = later;
        for (_, i, j, tau, sum) in due {
            if let Some(edges) = &mut self.agents[i]
                && let Some(e) = edges.iter_mut().find(|e| e.neighbour == j)
                && e.theirs.as_ref().is_none_or(|(t, _)| *t < tau)
            {
                e.theirs = Some((tau, sum));
            }
        }
        let agreement: Vec<Option<DMatrix<f64>>> = (0..self.agents.len())
            .map(|i| self.present(i).then(|| &signals[i] - self.integrator(i)))
            .collect();
        // Each agent extends its running sum on every edge.
        for (i, edges) in self.agents.iter_mut().enumerate() {
            let (Some(edges), Some(a)) = (edges, &agreement[i]) else {
                continue;
            };
            for e in edges.iter_mut() {
                let next = match e.own_sums.last() {
                    Some(s) => s + a,
                    None => a.clone(),
                };
                e.own_sums.push(next);
            }
        }
        // Messages: agent j's running sum on edge (j, i) at this step, to i.
        for (j, edges) in self.agents.iter().enumerate() {
            for e in edges.iter().flatten() {
                if delivered(j, e.neighbour)
                    && let Some(sum) = e.own_sums.get(k)
                {
                    self.in_flight
                        .push((k + 1 + self.delay, e.neighbour, j, k, sum.clone()));
                }
            }
        }
        self.k += 1;
        Ok(agreement)
    }

    /// Σ_i p_i over the agents present.
    pub fn integrator_sum(&self) -> DMatrix<f64> {
        (0..self.agents.len())
            .filter(|&i| self.present(i))
            .fold(DMatrix::zeros(self.shape.0, self.shape.1), |s, i| {
                s + self.integrator(i)
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng, rngs::StdRng};

    fn scalars(xs: &[f64]) -> Vec<DMatrix<f64>> {
        xs.iter().map(|x| DMatrix::from_element(1, 1, *x)).collect()
    }

    fn disagreement(xs: &[DMatrix<f64>]) -> f64 {
        let mean = xs.iter().fold(DMatrix::zeros(1, 1), |s, x| s + x) / xs.len() as f64;
        xs.iter()
            .map(|x| (x - &mean).norm_squared())
            .sum::<f64>()
            .sqrt()
    }

    #[test]
    fn laplacian_spectra_of_small_graphs_are_the_closed_forms() {
        // P3: 0, 1, 3. K3: 0, 3, 3. C6: 2 − 2cos(2πk/6) = 0, 1, 1, 3, 3, 4.
        let close = |g: &Graph, want: &[f64]| {
            assert_eq!(g.spectrum.len(), want.len());
            for (a, b) in g.spectrum.iter().zip(want) {
                assert!((a - b).abs() < 1e-12, "{:?} vs {want:?}", g.spectrum);
            }
        };
        close(&Graph::path(3).unwrap(), &[0.0, 1.0, 3.0]);
        close(&Graph::complete(3).unwrap(), &[0.0, 3.0, 3.0]);
        close(&Graph::ring(6).unwrap(), &[0.0, 1.0, 1.0, 3.0, 3.0, 4.0]);
        let p3 = Graph::path(3).unwrap();
        assert!((p3.optimal_step() - 0.5).abs() < 1e-12);
        assert!((p3.rate(0.5) - 0.5).abs() < 1e-12);
        let p6 = Graph::path(6).unwrap();
        let (l2, ln) = (
            2.0 - 2.0 * (std::f64::consts::PI / 6.0).cos(),
            2.0 + 2.0 * (std::f64::consts::PI / 6.0).cos(),
        );
        assert!((p6.lambda2() - l2).abs() < 1e-12 && (p6.lambda_max() - ln).abs() < 1e-12);
        assert!((p6.rate(p6.optimal_step()) - (ln - l2) / (ln + l2)).abs() < 1e-12);
        assert!((Graph::ring(6).unwrap().optimal_step() - 0.4).abs() < 1e-12);
        // Refusals: disconnected, bad edges, steps at or beyond 2/λ_N (unit weights on P3).
        assert!(
            Graph::new(3, &[(0, 1)])
                .unwrap_err()
                .to_string()
                .contains("not connected")
        );
        assert!(Graph::new(3, &[(0, 3), (1, 2)]).is_err());
        assert!(Graph::new(3, &[(0, 1), (1, 0), (1, 2)]).is_err());
        assert!(p3.check_step(1.0).is_err(), "unit weights on P3 diverge");
        assert!(p3.check_step(2.0 / 3.0).is_err());
        assert!(p3.check_step(0.6).is_ok());
        assert!(
            (p3.rate(1.0) - 2.0).abs() < 1e-12,
            "rate 2 with unit weights"
        );
    }

    #[test]
    fn static_consensus_shrinks_the_disagreement_at_the_predicted_rate() {
        let mut rng = StdRng::seed_from_u64(1);
        for (g, step) in [
            (Graph::path(3).unwrap(), 0.5),
            (
                Graph::path(6).unwrap(),
                Graph::path(6).unwrap().optimal_step(),
            ),
            (Graph::ring(6).unwrap(), 0.4),
        ] {
            let x0: Vec<f64> = (0..g.agents())
                .map(|_| rng.random_range(-5.0..5.0))
                .collect();
            let values = scalars(&x0);
            let a = static_consensus(&g, step, &values, 40).unwrap();
            let b = static_consensus(&g, step, &values, 41).unwrap();
            let measured = disagreement(&b) / disagreement(&a);
            assert!(
                (measured - g.rate(step)).abs() < 1e-6,
                "{measured} vs {}",
                g.rate(step)
            );
            // The average is preserved.
            let mean0 = x0.iter().sum::<f64>() / x0.len() as f64;
            let mean = b.iter().map(|m| m[(0, 0)]).sum::<f64>() / b.len() as f64;
            assert!((mean - mean0).abs() < 1e-12);
        }
        // K3 with ε = 1/3 reaches the average in one round.
        let k3 = Graph::complete(3).unwrap();
        let one = static_consensus(&k3, 1.0 / 3.0, &scalars(&[1.0, 2.0, 6.0]), 1).unwrap();
        for v in &one {
            assert!((v[(0, 0)] - 3.0).abs() < 1e-12);
        }
        // Weighted: the ratio form reaches (5.4).
        let w = [1.0, 0.25, 1.0 / 9.0];
        let vals = scalars(&[1.0, 2.0, 6.0]);
        let want = weighted_average(&vals, &w).unwrap()[(0, 0)];
        let got = weighted_static_consensus(&Graph::path(3).unwrap(), 0.5, &vals, &w, 60).unwrap();
        for v in &got {
            assert!((v[(0, 0)] - want).abs() < 1e-12, "{} vs {want}", v[(0, 0)]);
        }
    }

    fn always(_: usize, _: usize) -> bool {
        true
    }

    #[test]
    fn dynamic_consensus_preserves_the_average_and_tracks_a_ramp_with_the_predicted_error() {
        // U^i_k = b_i + c_i k. The agreement states' average equals the signals' to 1e-12 at
        // every step; the disagreement settles at (k_I L)⁺ Π c (derived in the module doc's
        // terms: e_{k+1} = (I − k_I L) e_k + Π c).
        let g = Graph::path(3).unwrap();
        let step = g.optimal_step();
        let (b, c) = ([1.0, -2.0, 4.0], [0.3, -0.1, 0.05]);
        let mut dc = DynamicConsensus::new(g.clone(), step, (1, 1), 0).unwrap();
        let mut last = Vec::new();
        for k in 0..200 {
            let u: Vec<f64> = (0..3).map(|i| b[i] + c[i] * k as f64).collect();
            let a = dc.step(&scalars(&u), &always).unwrap();
            let mean_u = u.iter().sum::<f64>() / 3.0;
            let mean_a = a.iter().map(|m| m[(0, 0)]).sum::<f64>() / 3.0;
            assert!(
                (mean_a - mean_u).abs() < 1e-12,
                "step {k}: {mean_a} vs {mean_u}"
            );
            last = a.iter().map(|m| m[(0, 0)] - mean_u).collect();
        }
        let pi = DMatrix::identity(3, 3) - DMatrix::from_element(3, 3, 1.0 / 3.0);
        let cvec = nalgebra::DVector::from_column_slice(&c);
        let pinv = (g.laplacian() * step).pseudo_inverse(1e-12).unwrap();
        let want = pinv * (&pi * cvec);
        for i in 0..3 {
            assert!((last[i] - want[i]).abs() < 1e-9, "{last:?} vs {want}");
        }
        // (5.8a) as printed — adding U_k itself each step — drifts: its average after 50 steps
        // of constant signals is 50× theirs. (Checked here to pin down the misprint.)
        let lap = g.laplacian();
        let u = nalgebra::DVector::from_column_slice(&b);
        let mut a = u.clone();
        for _ in 0..50 {
            a = &a - (lap * &a) * step + &u;
        }
        assert!((a.sum() / 3.0 - 51.0 * u.sum() / 3.0).abs() < 1e-9);
    }

    #[test]
    fn dynamic_consensus_converges_at_the_predicted_rate() {
        // Constant signals: the disagreement of the agreement states shrinks by ρ per step.
        for g in [
            Graph::path(3).unwrap(),
            Graph::ring(6).unwrap(),
            Graph::path(6).unwrap(),
        ] {
            let step = g.optimal_step();
            let u: Vec<f64> = (0..g.agents())
                .map(|i| (i as f64 * 1.7).sin() * 3.0)
                .collect();
            let mut dc = DynamicConsensus::new(g.clone(), step, (1, 1), 0).unwrap();
            // Measured where the disagreement is ~1e-4 of its start: the slowest modes dominate
            // and rounding does not.
            let k = (1e-4f64.ln() / g.rate(step).ln()).ceil() as usize;
            let mut d = Vec::new();
            for _ in 0..=k {
                d.push(disagreement(&dc.step(&scalars(&u), &always).unwrap()));
            }
            let measured = d[k] / d[k - 1];
            assert!(
                (measured - g.rate(step)).abs() < 1e-6,
                "{measured} vs {}",
                g.rate(step)
            );
        }
    }

    #[test]
    fn a_delay_at_the_optimal_gain_is_refused_and_half_the_gain_survives_it() {
        // P3, ε = 0.5, one step late: |z| = √(ελ_N) = √1.5 = 1.2247.
        let g = Graph::path(3).unwrap();
        let radius = g.delayed_radius(0.5, 1).unwrap();
        assert!(
            (radius - 1.5f64.sqrt()).abs() < 1e-9,
            "lifted radius {radius}"
        );
        let err = DynamicConsensus::new(g.clone(), 0.5, (1, 1), 1).unwrap_err();
        assert!(err.to_string().contains("diverges"), "{err}");
        // Without the delay the lifted radius is the rate; half the optimal step survives it.
        assert!((g.delayed_radius(0.5, 0).unwrap() - 0.5).abs() < 1e-9);
        assert!(g.delayed_radius(0.25, 1).unwrap() < 1.0);
        assert!(DynamicConsensus::new(g.clone(), 0.25, (1, 1), 1).is_ok());
        // The per-edge variant with half the gain, every message a step late, reaches the
        // exact average.
        let u = scalars(&[1.0, -3.0, 8.0]);
        let mut edge = EdgeConsensus::new(&g, 0.25, (1, 1), 1).unwrap();
        let mut out = Vec::new();
        for _ in 0..300 {
            out = edge.step(&u, &always).unwrap();
        }
        for a in out.iter().flatten() {
            assert!((a[(0, 0)] - 2.0).abs() < 1e-9, "{}", a[(0, 0)]);
        }
    }

    #[test]
    fn the_per_edge_variant_reaches_the_exact_average_under_drops_and_after_a_departure() {
        // Constant signals, 30 % of messages dropped one way at random: Σp returns to 0 and
        // every agent ends at the exact average. Plain (5.9) under the same drops drifts.
        let g = Graph::ring(6).unwrap();
        let u: Vec<f64> = (0..6).map(|i| i as f64 * 1.5 - 2.0).collect();
        let mean: f64 = u.iter().sum::<f64>() / 6.0;
        let step = g.optimal_step() / 2.0;
        let mut edge = EdgeConsensus::new(&g, step, (1, 1), 0).unwrap();
        let mut plain = DynamicConsensus::new(g.clone(), g.optimal_step(), (1, 1), 0).unwrap();
        let mut rng = StdRng::seed_from_u64(7);
        let signals = scalars(&u);
        for _ in 0..400 {
            let drops: Vec<bool> = (0..36).map(|_| rng.random::<f64>() < 0.3).collect();
            let arrives = |from: usize, to: usize| !drops[from * 6 + to];
            edge.step(&signals, &arrives).unwrap();
            plain.step(&signals, &arrives).unwrap();
        }
        // A last exchange with every message on time settles the running sums.
        let mut out = Vec::new();
        for _ in 0..200 {
            out = edge.step(&signals, &always).unwrap();
        }
        for a in out.iter().flatten() {
            assert!((a[(0, 0)] - mean).abs() < 1e-9, "{} vs {mean}", a[(0, 0)]);
        }
        assert!(edge.integrator_sum().norm() < 1e-9);
        assert!(
            plain.integrator_sum().norm() > 1e-3,
            "plain (5.9) keeps what the drops lost"
        );
        // Agent 2 leaves: the others agree on their own average.
        edge.leave(2);
        for _ in 0..400 {
            out = edge.step(&signals, &always).unwrap();
        }
        let rest: f64 = (0..6).filter(|&i| i != 2).map(|i| u[i]).sum::<f64>() / 5.0;
        assert!(out[2].is_none());
        for a in out.iter().flatten() {
            assert!((a[(0, 0)] - rest).abs() < 1e-9, "{} vs {rest}", a[(0, 0)]);
        }
    }

    #[test]
    fn bad_input_is_refused() {
        let g = Graph::path(3).unwrap();
        assert!(weighted_average(&scalars(&[1.0, 2.0]), &[1.0, 0.0]).is_err());
        assert!(weighted_average(&scalars(&[1.0, 2.0]), &[1.0]).is_err());
        assert!(static_consensus(&g, 0.5, &scalars(&[1.0, 2.0]), 1).is_err());
        let mixed = vec![
            DMatrix::zeros(1, 1),
            DMatrix::zeros(2, 2),
            DMatrix::zeros(1, 1),
        ];
        assert!(static_consensus(&g, 0.5, &mixed, 1).is_err());
        let nan = scalars(&[1.0, f64::NAN, 2.0]);
        assert!(static_consensus(&g, 0.5, &nan, 1).is_err());
    }
}
