//! Adaptive policy iteration (Algorithm 3): estimation intervals of N samples, RLS (4.12) or
//! LSTD-Q, policy improvement K_{j+1} = −H_uu⁻¹ H_ux, the stopping rule and typed divergence.

use nalgebra::{DMatrix, DVector};

use super::basis::{parameter_count, quadratic_basis, unpack_theta};
use crate::ControlError;

/// Settings of the policy iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QLearningConfig {
    /// Discount factor γ in (0, 1].
    pub discount: f64,
    /// S_0 = β I of the recursive least squares (4.12), reset at each estimation interval.
    pub rls_scale: f64,
    /// N: samples per estimation interval (those that entered the regression).
    pub samples_per_interval: usize,
    /// σ_e: standard deviation of the exploration added to each input, divided by √j in
    /// interval j (m/s²).
    pub exploration_std: f64,
    /// ε: exploration stops once ‖K_{j+1} − K_j‖_F < ε.
    pub stop_tolerance: f64,
    /// Policy improvements at most; then exploration stops with the last gain.
    pub max_iterations: usize,
    /// A state of norm above this is taken as divergence.
    pub max_state_norm: f64,
    /// How each interval's Q-function is estimated.
    pub estimator: QEstimator,
    /// Run with N < p anyway (to show what happens; the estimate is then underdetermined and
    /// the policy diverges). Refused otherwise.
    pub allow_underdetermined: bool,
}

/// How an estimation interval's Q-function parameters are estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum QEstimator {
    /// Recursive least squares (4.12) on r_k = φ_kᵀθ, as Algorithm 3 prints it. With noise in
    /// x̂_{k+1} the regressor φ_k is correlated with the equation error and the estimate is
    /// biased.
    #[default]
    RecursiveLeastSquares,
    /// LSTD-Q: the same Bellman equation solved with the instrument v̄_k (uncorrelated with
    /// noise that enters after step k) and a constant feature that absorbs the noise's share
    /// of the Q-function, γ/(1 − γ)·E[wᵀP w]: Σ ψ_k (φ̃_kᵀ θ̃ − r_k) = 0 with ψ_k = [v̄_k; 1],
    /// φ̃_k = [φ_k; 1 − γ], regularised towards the previous estimate with weight 1/β as the
    /// reset RLS is.
    Lstd,
}

impl QEstimator {
    /// The name in scenario files and summaries.
    pub fn name(self) -> &'static str {
        match self {
            QEstimator::RecursiveLeastSquares => "rls",
            QEstimator::Lstd => "lstd",
        }
    }
}

impl Default for QLearningConfig {
    /// The values under which Algorithm 3 converges in the reference check (docs/design.md,
    /// "Reference numbers"): γ = 0.99,
    /// β = 1e6, σ_e = 1 m/s², ε = 1e-6.
    fn default() -> Self {
        Self {
            discount: 0.99,
            rls_scale: 1e6,
            samples_per_interval: 80,
            exploration_std: 1.0,
            stop_tolerance: 1e-6,
            max_iterations: 50,
            max_state_norm: 1e6,
            estimator: QEstimator::RecursiveLeastSquares,
            allow_underdetermined: false,
        }
    }
}

/// Why the learner gave up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DivergenceReason {
    /// The estimated H_uu is not positive definite: no policy minimises the estimated Q.
    IndefiniteInputBlock,
    /// The estimate holds NaN or infinity.
    NonFinite,
    /// The observed state exceeded the bound: the policy in the loop does not stabilise.
    StateUnbounded,
}

impl DivergenceReason {
    /// A short name for summaries.
    pub fn name(self) -> &'static str {
        match self {
            DivergenceReason::IndefiniteInputBlock => "indefinite_h_uu",
            DivergenceReason::NonFinite => "non_finite",
            DivergenceReason::StateUnbounded => "state_unbounded",
        }
    }
}

/// Where the learner is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QLearningStatus {
    /// Estimating the Q-function of policy `iteration` (1-based), exploring.
    Learning {
        /// j of Algorithm 3.
        iteration: usize,
    },
    /// ‖K_{j+1} − K_j‖ < ε after `iteration` improvements: exploration has stopped.
    Converged {
        /// Improvements made.
        iteration: usize,
    },
    /// The iteration limit was reached: exploration has stopped with the last gain.
    IterationLimit {
        /// Improvements made.
        iteration: usize,
    },
    /// The learner gave up in interval `iteration`; the initial gain is back in the loop.
    Diverged {
        /// j of the interval that failed.
        iteration: usize,
        /// Why.
        reason: DivergenceReason,
    },
}

/// Adaptive policy iteration (Algorithm 3) for a d-dimensional state and m inputs.
#[derive(Debug, Clone)]
pub struct PolicyIteration {
    config: QLearningConfig,
    state_dim: usize,
    input_dim: usize,
    pub(super) initial_gain: DMatrix<f64>,
    gain: DMatrix<f64>,
    theta: DVector<f64>,
    s: DMatrix<f64>,
    /// LSTD-Q's sums over the interval, Σ ψ φ̃ᵀ and Σ ψ r, and its constant's estimate.
    lstd: Option<(DMatrix<f64>, DVector<f64>, f64)>,
    in_interval: usize,
    status: QLearningStatus,
    /// K_1, K_2, …: the gain of every interval so far.
    gains: Vec<DMatrix<f64>>,
    dropped_saturated: usize,
    samples_used: usize,
    /// The leading entries of the state whose norm is held to `max_state_norm`.
    monitored: usize,
}

impl PolicyIteration {
    /// A learner starting from the stabilising gain `initial_gain` (m×d, u = K x̂).
    pub fn new(config: QLearningConfig, initial_gain: DMatrix<f64>) -> Result<Self, ControlError> {
        let (m, d) = initial_gain.shape();
        let p = parameter_count(d, m);
        let unknowns = p + usize::from(config.estimator == QEstimator::Lstd);
        let invalid = |name, reason: String| Err(ControlError::InvalidParameter { name, reason });
        if d == 0 || m == 0 {
            return invalid("initial_gain", "expected an m×d gain with m, d ≥ 1".into());
        }
        crate::linalg::ensure_finite(&initial_gain, "initial gain")?;
        if !(config.discount > 0.0 && config.discount <= 1.0) {
            return invalid(
                "discount",
                format!("γ must lie in (0, 1], got {}", config.discount),
            );
        }
        for (name, v) in [
            ("rls_scale", config.rls_scale),
            ("exploration_std", config.exploration_std),
            ("stop_tolerance", config.stop_tolerance),
            ("max_state_norm", config.max_state_norm),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return invalid(name, format!("must be a positive finite number, got {v}"));
            }
        }
        if config.samples_per_interval == 0 {
            return invalid("samples_per_interval", "expected N ≥ 1".into());
        }
        if config.samples_per_interval < unknowns && !config.allow_underdetermined {
            return invalid(
                "samples_per_interval",
                format!(
                    "N = {} is fewer than the {unknowns} unknowns of the regression (the {p} \
                     parameters of a quadratic Q-function of a {d}-dimensional state and {m} \
                     inputs{}): it is underdetermined (allow_underdetermined runs it anyway, \
                     to show the failure)",
                    config.samples_per_interval,
                    if unknowns > p {
                        ", and LSTD-Q's constant"
                    } else {
                        ""
                    }
                ),
            );
        }
        if config.max_iterations == 0 {
            return invalid("max_iterations", "expected at least one improvement".into());
        }
        Ok(Self {
            theta: DVector::zeros(p),
            s: DMatrix::identity(p, p) * config.rls_scale,
            lstd: (config.estimator == QEstimator::Lstd)
                .then(|| (DMatrix::zeros(p + 1, p + 1), DVector::zeros(p + 1), 0.0)),
            gain: initial_gain.clone(),
            gains: vec![initial_gain.clone()],
            initial_gain,
            config,
            state_dim: d,
            input_dim: m,
            in_interval: 0,
            status: QLearningStatus::Learning { iteration: 1 },
            dropped_saturated: 0,
            samples_used: 0,
            monitored: d,
        })
    }

    /// Holds only the leading `n` entries of the state to `max_state_norm` (the UAV's error in
    /// [e; z], whose target part grows with the distance travelled).
    pub fn monitoring_leading(mut self, n: usize) -> Self {
        self.monitored = n.clamp(1, self.state_dim);
        self
    }

    /// p, the parameters estimated per interval.
    pub fn parameters(&self) -> usize {
        parameter_count(self.state_dim, self.input_dim)
    }

    /// The unknowns of each interval's regression: p, and LSTD-Q's constant.
    pub fn unknowns(&self) -> usize {
        self.parameters() + usize::from(self.lstd.is_some())
    }

    /// Whether N is below the unknowns: each interval's regression is underdetermined.
    pub fn underdetermined(&self) -> bool {
        self.config.samples_per_interval < self.unknowns()
    }

    /// Whether N is below twice the unknowns, where estimates are still poor with any noise.
    pub fn few_samples(&self) -> bool {
        self.config.samples_per_interval < 2 * self.unknowns()
    }

    /// The gain in the loop now.
    pub fn gain(&self) -> &DMatrix<f64> {
        &self.gain
    }

    /// The gains K_1, K_2, … of the intervals so far (the last is the one in the loop, unless
    /// the learner diverged and fell back to K_1).
    pub fn gains(&self) -> &[DMatrix<f64>] {
        &self.gains
    }

    /// Where the learner is.
    pub fn status(&self) -> QLearningStatus {
        self.status
    }

    /// The settings.
    pub fn config(&self) -> &QLearningConfig {
        &self.config
    }

    /// N, the samples per estimation interval.
    pub fn samples_per_interval(&self) -> usize {
        self.config.samples_per_interval
    }

    /// Samples that entered the regression.
    pub fn samples_used(&self) -> usize {
        self.samples_used
    }

    /// Samples dropped because the input was clipped by the UAV's limits.
    pub fn dropped_saturated(&self) -> usize {
        self.dropped_saturated
    }

    /// The current parameter estimate θ̂ (Θ of the estimated H).
    pub fn theta(&self) -> &DVector<f64> {
        &self.theta
    }

    /// The input for state `x`: u = K x̂ + e (Algorithm 3, lines 6–7), with e = σ_e ξ / √j for
    /// the caller's standard-normal draws ξ (one per input) while learning, e = 0 after.
    pub fn action(&self, x: &DVector<f64>, unit_noise: &DVector<f64>) -> DVector<f64> {
        let u = &self.gain * x;
        match self.status {
            QLearningStatus::Learning { iteration } => {
                u + unit_noise * (self.config.exploration_std / (iteration as f64).sqrt())
            }
            _ => u,
        }
    }

    /// One observed transition: state x̂_k, the input u_k actually applied, the one-step cost
    /// r_k, the next state x̂_{k+1}; `saturated` when the UAV's limits clipped the command (the
    /// sample is then dropped). Updates θ̂ by (4.12) and, after N samples, improves the policy.
    pub fn observe(
        &mut self,
        x: &DVector<f64>,
        u: &DVector<f64>,
        cost: f64,
        x_next: &DVector<f64>,
        saturated: bool,
    ) {
        let QLearningStatus::Learning { iteration } = self.status else {
            return;
        };
        let size = x_next.rows(0, self.monitored).norm();
        if size > self.config.max_state_norm || !x_next.iter().all(|v| v.is_finite()) {
            self.diverge(iteration, DivergenceReason::StateUnbounded);
            return;
        }
        if saturated {
            self.dropped_saturated += 1;
            return;
        }
        let v = DVector::from_iterator(
            self.state_dim + self.input_dim,
            x.iter().chain(u.iter()).copied(),
        );
        let u_next = &self.gain * x_next;
        let v_next = DVector::from_iterator(
            self.state_dim + self.input_dim,
            x_next.iter().chain(u_next.iter()).copied(),
        );
        let basis = quadratic_basis(&v);
        let phi = &basis - quadratic_basis(&v_next) * self.config.discount;
        if let Some((g, b, _)) = &mut self.lstd {
            let p = phi.len();
            let psi = basis.push(1.0);
            let phi = phi.push(1.0 - self.config.discount);
            *g += &psi * phi.transpose();
            *b += psi * cost;
            debug_assert_eq!(g.nrows(), p + 1);
        } else {
            // (4.12): θ ← θ + S φ (r − φᵀθ) / (1 + φᵀSφ), S ← S − S φ φᵀ S / (1 + φᵀSφ).
            let s_phi = &self.s * &phi;
            let denom = 1.0 + phi.dot(&s_phi);
            self.theta += &s_phi * ((cost - phi.dot(&self.theta)) / denom);
            self.s -= &s_phi * s_phi.transpose() / denom;
        }
        self.samples_used += 1;
        self.in_interval += 1;
        if self.in_interval >= self.config.samples_per_interval {
            self.improve(iteration);
        }
    }

    /// Policy improvement K_{j+1} = −H_uu⁻¹ H_ux from the interval's estimate (line 13).
    fn improve(&mut self, iteration: usize) {
        let (d, m) = (self.state_dim, self.input_dim);
        let p = self.parameters();
        if let Some((g, b, constant)) = &mut self.lstd {
            // (Σ ψ φ̃ᵀ + I/β) θ̃ = Σ ψ r + θ̃_prev/β: the interval's equations, pulled towards the
            // previous estimate as the reset RLS prior S_0 = βI pulls.
            let ridge = 1.0 / self.config.rls_scale;
            let previous = self.theta.clone().push(*constant);
            let lhs = &*g + DMatrix::identity(p + 1, p + 1) * ridge;
            let rhs = &*b + previous * ridge;
            match lhs.lu().solve(&rhs) {
                Some(t) => {
                    self.theta = t.rows(0, p).into_owned();
                    *constant = t[p];
                }
                None => self.theta.fill(f64::NAN),
            }
            g.fill(0.0);
            b.fill(0.0);
        }
        if !self.theta.iter().all(|v| v.is_finite()) {
            self.diverge(iteration, DivergenceReason::NonFinite);
            return;
        }
        let h = unpack_theta(&self.theta, d + m);
        let h_uu = h.view((d, d), (m, m)).into_owned();
        let h_ux = h.view((d, 0), (m, d)).into_owned();
        let Some(chol) = h_uu.cholesky() else {
            self.diverge(iteration, DivergenceReason::IndefiniteInputBlock);
            return;
        };
        let next = -chol.solve(&h_ux);
        if !next.iter().all(|v| v.is_finite()) {
            self.diverge(iteration, DivergenceReason::NonFinite);
            return;
        }
        let step = (&next - &self.gain).norm();
        self.gain = next.clone();
        self.gains.push(next);
        // Lines 4 and 14: S reset, θ̂ carried over.
        self.s = DMatrix::identity(p, p) * self.config.rls_scale;
        self.in_interval = 0;
        self.status = if step < self.config.stop_tolerance {
            QLearningStatus::Converged { iteration }
        } else if iteration >= self.config.max_iterations {
            QLearningStatus::IterationLimit { iteration }
        } else {
            QLearningStatus::Learning {
                iteration: iteration + 1,
            }
        };
    }

    fn diverge(&mut self, iteration: usize, reason: DivergenceReason) {
        self.gain = self.initial_gain.clone();
        self.status = QLearningStatus::Diverged { iteration, reason };
    }
}
