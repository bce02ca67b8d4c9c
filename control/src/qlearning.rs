//! Model-free policy iteration on Q-functions (Chapter 4, Algorithm 3; Bradtke's adaptive
//! policy iteration): learn the gain of u = K x̂ from observed transitions alone.
//!
//! For a linear plant and a quadratic one-step cost r = x̂ᵀQx̂ + uᵀRu, the discounted Q-function
//! of a policy K is quadratic, 𝒬_K(x̂, u) = vᵀ H_K v with v = [x̂; u] (4.10). Writing
//! vᵀHv = v̄ᵀΘ(H) with v̄ the quadratic basis (4.11), the Bellman equation becomes the linear
//! regression r_k = φ_kᵀ Θ(H_K), φ_k = v̄_k − γ v̄(x̂_{k+1}, K x̂_{k+1}), which recursive least
//! squares (4.12) solves over an estimation interval of N samples. Policy improvement is then
//! K_{j+1} = −H_uu⁻¹ H_ux (Algorithm 3, line 13).
//!
//! Conventions (DESIGN.md §12): the basis is the upper triangle of v vᵀ, row-major; Θ(H) holds
//! H_ii and H_ij + H_ji in the same order, so its off-diagonal entries are halved when unpacked.
//! Gains follow the chapter's sign, u = K x̂. The learner never sees A or B: its inputs are the
//! observed state, the input that was actually applied and the one-step cost. The exploration
//! draws come from the caller (a seeded stream of the run), so the crate stays free of I/O and
//! of random number generators. Where the text is loose:
//!
//! - the parameter count for a d-dimensional state and m inputs is p = (d+m)(d+m+1)/2; an
//!   estimation interval N < p is underdetermined and refused;
//! - samples in which the UAV's limits clipped the input violate the linear model and are
//!   dropped (and counted); N counts the samples that entered the regression;
//! - exploration stops, and the gain is kept, once ‖K_{j+1} − K_j‖_F < ε (Algorithm 3 as printed
//!   explores forever);
//! - an indefinite H_uu, a non-finite estimate or an exploding state is a typed
//!   [`QLearningStatus::Diverged`]; the policy then falls back to the initial, stabilising gain.
//!
//! [`QLearningTracker`] flies it on one of two learner states ([`LearnerState`]): the relative
//! state x̂ = x − [p̂; v̂] to a constant-velocity Kalman filter's estimate of the target (the
//! model-free variant of DESIGN.md §12, p = 21), or [e; z] with the target operator learned by
//! an online DMD (p = 36), where the optimal gain is unique. The cost weighs the UAV's error
//! with the design's Q and R; the exploration is a seeded stream of its own. Under sensor noise
//! the LSTD-Q estimator ([`QEstimator::Lstd`]) replaces the printed RLS, whose regression is
//! biased by noise in the next state.

use crate::ControlError;
use crate::measurement::Measurement;
use crate::riccati::solve_dare;
use crate::stein::solve_stein;
use crate::tracker::{
    DataGuidedConfig, DataGuidedTracker, KalmanConfig, KalmanTracker, LqrDesign, Tracker,
};
use nalgebra::{DMatrix, DVector, Vector2, Vector4};

/// p = (d+m)(d+m+1)/2: the parameters of a quadratic Q-function of a d-dimensional state and m
/// inputs.
pub fn parameter_count(state_dim: usize, input_dim: usize) -> usize {
    let n = state_dim + input_dim;
    n * (n + 1) / 2
}

/// The quadratic basis v̄: v_i v_j for i ≤ j, row-major over the upper triangle (4.11).
pub fn quadratic_basis(v: &DVector<f64>) -> DVector<f64> {
    let n = v.len();
    let mut out = Vec::with_capacity(n * (n + 1) / 2);
    for i in 0..n {
        for j in i..n {
            out.push(v[i] * v[j]);
        }
    }
    DVector::from_vec(out)
}

/// Θ(H): H_ii on the diagonal and H_ij + H_ji off it, in the order of [`quadratic_basis`], so
/// that vᵀHv = v̄ᵀΘ(H).
pub fn theta_of(h: &DMatrix<f64>) -> DVector<f64> {
    let n = h.nrows();
    let mut out = Vec::with_capacity(n * (n + 1) / 2);
    for i in 0..n {
        for j in i..n {
            out.push(if i == j {
                h[(i, i)]
            } else {
                h[(i, j)] + h[(j, i)]
            });
        }
    }
    DVector::from_vec(out)
}

/// The symmetric H with Θ(H) = `theta` (off-diagonal entries halved).
pub fn unpack_theta(theta: &DVector<f64>, n: usize) -> DMatrix<f64> {
    let mut h = DMatrix::zeros(n, n);
    let mut k = 0;
    for i in 0..n {
        for j in i..n {
            if i == j {
                h[(i, i)] = theta[k];
            } else {
                h[(i, j)] = theta[k] / 2.0;
                h[(j, i)] = theta[k] / 2.0;
            }
            k += 1;
        }
    }
    h
}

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
    /// The values under which Algorithm 3 converges in DESIGN.md §12's check: γ = 0.99,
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
    initial_gain: DMatrix<f64>,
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

/// The exploration stream: SplitMix64 (Steele, Lea & Flood 2014) and the Box–Muller transform,
/// so that a tracker is a plain value (cloned with its stream) and the crate needs no random
/// number library.
#[derive(Debug, Clone)]
struct Exploration {
    state: u64,
}

impl Exploration {
    fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1]: the top 53 bits, shifted off zero.
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// One standard-normal draw (the cosine half of Box–Muller).
    fn standard_normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// What the Q-learner sees as its state (DESIGN.md §12).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LearnerState {
    /// The 4-D relative state x̂ = x − [p̂; v̂] to a constant-velocity Kalman filter's estimate
    /// of the target: the model-free variant (p = 21).
    Relative,
    /// s = [e; z] with e = x − L z, L = [I; (𝒜 − I)/Ts]: the target's observable z and the
    /// operator 𝒜 come from an online DMD as in the data-guided tracker (p = 36 for the position
    /// observable), fed with the reference filter's position estimates rather than the raw
    /// measurements (with noise-free measurements the two are the same). Raw noisy z in the
    /// learner state is an errors-in-variables regression that neither RLS nor LSTD-Q can
    /// undo. Here the optimal gain is unique and equals the discounted augmented LQR's.
    ErrorAndTarget {
        /// How 𝒜 is learned (the data-guided tracker's settings; its command is not used, and
        /// its noise correction is off: the filtered positions carry no white noise to undo).
        model: DataGuidedConfig,
    },
}

/// The Q-learning tracker's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QLearningTrackerConfig {
    /// The policy iteration.
    pub learning: QLearningConfig,
    /// K₁ = −[k_p I, k_v I] on the UAV's part of the state (zero on z): the stabilising gain it
    /// starts from and falls back to.
    pub initial_gain: [f64; 2],
    /// The learner's state.
    pub state: LearnerState,
    /// The reference filter: the relative state's reference, or the filter whose position
    /// estimates the target model of [`LearnerState::ErrorAndTarget`] learns from.
    pub reference: KalmanConfig,
    /// Seed of the exploration stream.
    pub exploration_seed: u64,
    /// Steps with a reference before the learner takes samples, while the filter (or the
    /// target model) settles: its transient is not the UAV's dynamics.
    pub settle_steps: usize,
}

/// Where the learner's reference comes from.
#[derive(Debug, Clone)]
enum Reference {
    Kalman(Box<KalmanTracker>),
    /// The target model learned from the filter's position estimates.
    Model {
        filter: Box<KalmanTracker>,
        model: Box<DataGuidedTracker>,
    },
}

/// The UAV state and the target's observable at one step, in the model's coordinates (the
/// learner state is formed from them with the newest L, so that both ends of a transition use
/// the same coordinates).
#[derive(Debug, Clone)]
struct Snapshot {
    uav: DVector<f64>,
    z: Option<DVector<f64>>,
}

/// Algorithm 3 in the loop: on the relative state to a Kalman-filtered reference, or on
/// [e; z] with a learned target operator.
#[derive(Debug, Clone)]
pub struct QLearningTracker {
    name: &'static str,
    design: LqrDesign,
    reference: Reference,
    learner: PolicyIteration,
    exploration: Exploration,
    /// The step's snapshot, waiting for the input the UAV flew.
    pending: Option<Snapshot>,
    /// Steps flown with a reference so far.
    referenced_steps: usize,
    settle_steps: usize,
    /// (snapshot k, u_k applied, saturated) of the last step, waiting for step k + 1.
    previous: Option<(Snapshot, DVector<f64>, bool)>,
    /// The last measured position, for the warm-up before a target model exists.
    last_measurement: Option<Vector2<f64>>,
}

impl QLearningTracker {
    /// A tracker with the shared design (its weights make the cost; its model is used only
    /// for the reference gain K* that the report compares with, never by the learner).
    pub fn new(design: LqrDesign, config: QLearningTrackerConfig) -> Result<Self, ControlError> {
        let [kp, kv] = config.initial_gain;
        let (name, reference, z_dim) = match config.state {
            LearnerState::Relative => (
                "qlearning",
                Reference::Kalman(Box::new(KalmanTracker::new(
                    design.clone(),
                    config.reference,
                )?)),
                0,
            ),
            LearnerState::ErrorAndTarget { model } => {
                let mut model = model;
                model.dmd.noise_var = None;
                (
                    "qlearning-ez",
                    Reference::Model {
                        filter: Box::new(KalmanTracker::new(design.clone(), config.reference)?),
                        model: Box::new(DataGuidedTracker::new(
                            "qlearning-ez model",
                            design.clone(),
                            model,
                        )?),
                    },
                    model.dmd.observable.dim(),
                )
            }
        };
        let mut initial = DMatrix::zeros(2, 4 + z_dim);
        initial
            .view_mut((0, 0), (2, 4))
            .copy_from_slice(&[-kp, 0.0, 0.0, -kp, -kv, 0.0, 0.0, -kv]);
        Ok(Self {
            name,
            learner: PolicyIteration::new(config.learning, initial)?.monitoring_leading(4),
            reference,
            design,
            exploration: Exploration::new(config.exploration_seed),
            pending: None,
            referenced_steps: 0,
            settle_steps: config.settle_steps,
            previous: None,
            last_measurement: None,
        })
    }

    /// The learner.
    pub fn learner(&self) -> &PolicyIteration {
        &self.learner
    }

    /// K* in the learner's coordinates, from the UAV model (for reports; never used by the
    /// learner): the discounted DARE gain on the relative state, or on [e; z] the discounted
    /// augmented-LQR gain −[K, K_ff] of the target operator in the loop now (`None` before
    /// there is one).
    pub fn optimal_gain(&self) -> Result<Option<DMatrix<f64>>, ControlError> {
        let (a, b) = (self.design.model.a(), self.design.model.b());
        let gamma = self.learner.config.discount;
        match &self.reference {
            Reference::Kalman(_) => Ok(Some(
                -discounted_lqr(&a, &b, &self.design.q, &self.design.r, gamma)?.k,
            )),
            Reference::Model { model: m, .. } => match m.model_state() {
                Some((aug, _, _)) => discounted_augmented_gain(
                    &a,
                    &b,
                    &self.design.q,
                    &self.design.r,
                    gamma,
                    &aug.f,
                    &aug.operator.matrix,
                )
                .map(Some),
                None => Ok(None),
            },
        }
    }

    /// The learner state for `snap` with the current model: x̂ = x − [p̂; v̂] (already formed),
    /// or [x − L z; z]; and the error part that the cost weighs.
    fn learner_state(&self, snap: &Snapshot) -> Option<(DVector<f64>, DVector<f64>)> {
        match (&self.reference, &snap.z) {
            (Reference::Kalman(_), _) => Some((snap.uav.clone(), snap.uav.clone())),
            (Reference::Model { model: m, .. }, Some(z)) => {
                let (aug, _, _) = m.model_state()?;
                let e = &snap.uav - &aug.l * z;
                let s =
                    DVector::from_iterator(e.len() + z.len(), e.iter().chain(z.iter()).copied());
                Some((s, e))
            }
            (Reference::Model { .. }, None) => None,
        }
    }

    /// This step's snapshot, once the reference exists.
    fn snapshot(
        &mut self,
        uav: &Vector4<f64>,
        measurement: Option<Measurement>,
    ) -> Option<Snapshot> {
        match &mut self.reference {
            Reference::Kalman(kf) => {
                // The filter's own command is not used: only its estimate [p̂; v̂].
                kf.step(uav, measurement);
                let reference = kf.state_estimate()?;
                Some(Snapshot {
                    uav: DVector::from_column_slice((uav - reference).as_slice()),
                    z: None,
                })
            }
            Reference::Model { filter, model: m } => {
                filter.step(uav, measurement);
                // The model learns from the filtered position on measured steps and predicts
                // through gaps, as it would on raw measurements.
                let filtered = measurement
                    .and(filter.state_estimate())
                    .and_then(|r| Measurement::with_variance(Vector2::new(r[0], r[1]), 0.0).ok());
                m.step(uav, filtered);
                let (_, z, centre) = m.model_state()?;
                let x = uav - Vector4::new(centre[0], centre[1], 0.0, 0.0);
                Some(Snapshot {
                    uav: DVector::from_column_slice(x.as_slice()),
                    z: Some(z.clone()),
                })
            }
        }
    }
}

/// The discounted DARE solution: that of (√γ A, √γ B), with u = −K x.
pub fn discounted_lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    gamma: f64,
) -> Result<crate::riccati::DareSolution, ControlError> {
    let g = gamma.sqrt();
    solve_dare(&(a * g), &(b * g), q, r)
}

/// K* = −[K, K_ff] on s = [e; z] (u = K* s) for the augmented system of DESIGN.md §5
/// discounted by γ: K and P from the discounted DARE, P12 = γ A_clᵀ (P F + P12 𝒜) with
/// A_cl = A − B K, K_ff = γ S Bᵀ (P F + P12 𝒜), S = (R + γ BᵀPB)⁻¹ — the §5 formulas for
/// (√γ A, √γ B, √γ F, √γ 𝒜).
pub fn discounted_augmented_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    gamma: f64,
    f: &DMatrix<f64>,
    operator: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let dare = discounted_lqr(a, b, q, r, gamma)?;
    let acl_t = (a - b * &dare.k).transpose();
    let p12 = solve_stein(
        &(&acl_t * gamma.sqrt()),
        &(operator * gamma.sqrt()),
        &(&acl_t * &dare.p * f * gamma),
    )?;
    let k_ff = &dare.s * b.transpose() * (&dare.p * f + &p12 * operator) * gamma;
    let (n, d) = (a.nrows(), operator.nrows());
    let mut k = DMatrix::zeros(b.ncols(), n + d);
    k.view_mut((0, 0), (b.ncols(), n)).copy_from(&(-&dare.k));
    k.view_mut((0, n), (b.ncols(), d)).copy_from(&(-k_ff));
    Ok(k)
}

impl Tracker for QLearningTracker {
    fn name(&self) -> &str {
        self.name
    }

    fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64> {
        if let Some(m) = measurement {
            self.last_measurement = Some(m.position_m());
        }
        let Some(snap) = self.snapshot(uav, measurement) else {
            // Before a reference exists: K₁ on the position error to the last measurement.
            self.previous = None;
            let Some(y) = self.last_measurement else {
                return Vector2::zeros();
            };
            let e = uav - Vector4::new(y[0], y[1], 0.0, 0.0);
            let u = self.learner.initial_gain.view((0, 0), (2, 4)) * e;
            return Vector2::new(u[0], u[1]);
        };
        self.referenced_steps += 1;
        if let Some((snap_prev, u_prev, saturated)) = self.previous.take()
            && self.referenced_steps > self.settle_steps
            && let (Some((s_prev, e_prev)), Some((s, _))) =
                (self.learner_state(&snap_prev), self.learner_state(&snap))
        {
            let cost = (e_prev.transpose() * &self.design.q * &e_prev)[0]
                + (u_prev.transpose() * &self.design.r * &u_prev)[0];
            self.learner.observe(&s_prev, &u_prev, cost, &s, saturated);
        }
        let Some((s, _)) = self.learner_state(&snap) else {
            return Vector2::zeros();
        };
        let xi = DVector::from_fn(2, |_, _| self.exploration.standard_normal());
        let u = self.learner.action(&s, &xi);
        self.pending = Some(snap);
        Vector2::new(u[0], u[1])
    }

    fn target_estimate(&self) -> Option<Vector2<f64>> {
        match &self.reference {
            Reference::Kalman(kf) => kf.target_estimate(),
            Reference::Model { model: m, .. } => m.target_estimate(),
        }
    }

    fn applied(&mut self, input: &Vector2<f64>, saturated: bool) {
        if let Some(snap) = self.pending.take() {
            let u = DVector::from_column_slice(input.as_slice());
            self.previous = Some((snap, u, saturated));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::riccati::solve_dare;
    use crate::uav::UavModel;
    use rand::{SeedableRng, rngs::StdRng};
    use rand_distr::{Distribution, StandardNormal};

    const GAMMA: f64 = 0.99;

    /// The UAV's double integrator at Ts = 1 s (Table 4.1), Q = diag(1, 1, 0.1, 0.1), R = 0.5 I.
    fn plant() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let m = UavModel::new(1.0, f64::INFINITY, f64::INFINITY).unwrap();
        let q = DMatrix::from_diagonal(&DVector::from_column_slice(&[1.0, 1.0, 0.1, 0.1]));
        (m.a(), m.b(), q, DMatrix::identity(2, 2) * 0.5)
    }

    /// K_1 = −[0.05 I, 0.3 I].
    fn initial_gain() -> DMatrix<f64> {
        DMatrix::from_row_slice(2, 4, &[-0.05, 0.0, -0.3, 0.0, 0.0, -0.05, 0.0, -0.3])
    }

    /// H_K of (4.10) from the model, with P_K of (4.6) by fixed-point iteration.
    fn model_h(k: &DMatrix<f64>) -> DMatrix<f64> {
        let (a, b, q, r) = plant();
        let a_k = &a + &b * k;
        let mut p = DMatrix::zeros(4, 4);
        for _ in 0..20_000 {
            p = (a_k.transpose() * &p * &a_k) * GAMMA + &q + k.transpose() * &r * k;
        }
        let mut h = DMatrix::zeros(6, 6);
        h.view_mut((0, 0), (4, 4))
            .copy_from(&(&q + a.transpose() * &p * &a * GAMMA));
        h.view_mut((0, 4), (4, 2))
            .copy_from(&(a.transpose() * &p * &b * GAMMA));
        h.view_mut((4, 0), (2, 4))
            .copy_from(&(b.transpose() * &p * &a * GAMMA));
        h.view_mut((4, 4), (2, 2))
            .copy_from(&(&r + b.transpose() * &p * &b * GAMMA));
        h
    }

    /// One step of model-based policy iteration (Hewer): −H_uu⁻¹ H_ux of the model's H_K.
    fn model_improvement(k: &DMatrix<f64>) -> DMatrix<f64> {
        let h = model_h(k);
        -h.view((4, 4), (2, 2)).into_owned().try_inverse().unwrap() * h.view((4, 0), (2, 4))
    }

    /// Flies the regulator x_{k+1} = A x + B u under the learner for `steps` steps from
    /// `x0`, with exploration from `seed`.
    fn fly(learner: &mut PolicyIteration, steps: usize, seed: u64) -> DVector<f64> {
        let (a, b, q, r) = plant();
        let mut rng = StdRng::seed_from_u64(seed);
        let mut x = DVector::from_column_slice(&[20.0, -10.0, 1.0, 2.0]);
        for _ in 0..steps {
            let xi = DVector::from_fn(2, |_, _| StandardNormal.sample(&mut rng));
            let u = learner.action(&x, &xi);
            let cost = (x.transpose() * &q * &x)[0] + (u.transpose() * &r * &u)[0];
            let next = &a * &x + &b * &u;
            learner.observe(&x, &u, cost, &next, false);
            x = next;
        }
        x
    }

    /// The regulator's learner: N = 42 (twice its 21 parameters), β = 1e10, from K_1.
    fn regulator_learner() -> PolicyIteration {
        let config = QLearningConfig {
            discount: GAMMA,
            rls_scale: 1e10,
            samples_per_interval: 42,
            ..QLearningConfig::default()
        };
        PolicyIteration::new(config, initial_gain()).unwrap()
    }

    #[test]
    fn the_basis_and_theta_reproduce_the_quadratic_form() {
        let n = 6;
        let h = DMatrix::from_fn(n, n, |i, j| {
            ((i * 7 + j * 3) % 5) as f64 - 1.5 + 0.1 * i as f64
        });
        let v = DVector::from_fn(n, |i, _| 0.3 * i as f64 - 0.7);
        let direct = (v.transpose() * &h * &v)[0];
        let via_basis = quadratic_basis(&v).dot(&theta_of(&h));
        assert!(
            (direct - via_basis).abs() < 1e-12,
            "{direct} vs {via_basis}"
        );
        // Unpacking gives the symmetric part back.
        let sym = (&h + h.transpose()) / 2.0;
        assert!((unpack_theta(&theta_of(&h), n) - sym).norm() < 1e-12);
        assert_eq!(parameter_count(4, 2), 21);
        assert_eq!(parameter_count(6, 2), 36);
        assert_eq!(quadratic_basis(&v).len(), 21);
    }

    #[test]
    fn the_first_interval_recovers_the_q_function_of_the_initial_policy() {
        let mut learner = regulator_learner();
        fly(&mut learner, 42, 7);
        let want = theta_of(&model_h(&initial_gain()));
        let got = learner.theta();
        let rel = (got - &want).norm() / want.norm();
        assert!(rel < 1e-7, "relative error {rel}");
        assert_eq!(learner.gains().len(), 2, "one improvement after N samples");
    }

    #[test]
    fn learning_follows_model_based_policy_iteration_to_the_discounted_dare_gain() {
        let mut learner = regulator_learner();
        fly(&mut learner, 42 * 8, 11);
        // Model-based policy iteration (Hewer) from the same K_1: K_{j+1} = −H_uu⁻¹ H_ux of H_{K_j}.
        let mut k = initial_gain();
        for (j, learned) in learner.gains().iter().enumerate().skip(1) {
            k = model_improvement(&k);
            assert!(
                (learned - &k).norm() < 1e-6 * k.norm(),
                "iteration {j}: {learned} vs {k}"
            );
        }
        // The discounted DARE gain: the undiscounted one of (√γ A, √γ B), with u = −K x.
        let (a, b, q, r) = plant();
        let dare = solve_dare(&(&a * GAMMA.sqrt()), &(&b * GAMMA.sqrt()), &q, &r).unwrap();
        let k_star = -&dare.k;
        let QLearningStatus::Converged { iteration } = learner.status() else {
            panic!("{:?}", learner.status());
        };
        assert!(iteration <= 6, "{iteration} improvements");
        let err = (learner.gain() - &k_star).norm() / k_star.norm();
        assert!(err < 1e-6, "‖K − K*‖/‖K*‖ = {err}");
        // Five improvements reach K* (the sixth sees a step below ε and stops exploring).
        let after_five = (&learner.gains()[5] - &k_star).norm() / k_star.norm();
        assert!(after_five < 1e-6, "after five improvements {after_five}");
    }

    #[test]
    fn an_underdetermined_interval_is_refused_and_bad_settings_too() {
        let with = |f: &dyn Fn(&mut QLearningConfig)| {
            let mut c = QLearningConfig::default();
            f(&mut c);
            PolicyIteration::new(c, initial_gain())
        };
        let err = with(&|c| c.samples_per_interval = 15).unwrap_err();
        assert!(err.to_string().contains("21 unknowns"), "{err}");
        assert!(with(&|c| c.samples_per_interval = 21).is_ok());
        // LSTD-Q also estimates the constant: 22 unknowns.
        let err = with(&|c| {
            c.samples_per_interval = 21;
            c.estimator = QEstimator::Lstd;
        })
        .unwrap_err();
        assert!(err.to_string().contains("22 unknowns"), "{err}");
        assert!(
            with(&|c| c.samples_per_interval = 30)
                .unwrap()
                .few_samples()
        );
        assert!(with(&|c| c.discount = 0.0).is_err());
        assert!(with(&|c| c.rls_scale = f64::NAN).is_err());
        assert!(with(&|c| c.max_iterations = 0).is_err());
    }

    #[test]
    fn a_bad_estimate_is_a_typed_divergence_with_the_initial_gain_back() {
        // Costs of the wrong sign make the estimated H negative definite: no minimising input.
        let config = QLearningConfig {
            samples_per_interval: 21,
            ..QLearningConfig::default()
        };
        let mut learner = PolicyIteration::new(config, initial_gain()).unwrap();
        let mut x = DVector::from_column_slice(&[1.0, 2.0, -1.0, 0.5]);
        let (a, b, _, _) = plant();
        for i in 0..21 {
            let xi = DVector::from_column_slice(&[(i as f64).sin(), (i as f64 * 1.7).cos()]);
            let u = learner.action(&x, &xi);
            let next = &a * &x + &b * &u;
            let cost = -(x.norm_squared() + u.norm_squared());
            learner.observe(&x, &u, cost, &next, false);
            x = next;
        }
        assert_eq!(
            learner.status(),
            QLearningStatus::Diverged {
                iteration: 1,
                reason: DivergenceReason::IndefiniteInputBlock
            }
        );
        assert_eq!(learner.gain(), &initial_gain());
        // An exploding state is caught before it becomes NaN.
        let mut learner = PolicyIteration::new(config, initial_gain()).unwrap();
        let big = DVector::from_element(4, 1e7);
        learner.observe(&x, &DVector::zeros(2), 1.0, &big, false);
        assert!(matches!(
            learner.status(),
            QLearningStatus::Diverged {
                reason: DivergenceReason::StateUnbounded,
                ..
            }
        ));
        // Once stopped, the learner adds no exploration.
        let xi = DVector::from_element(2, 5.0);
        assert_eq!(learner.action(&x, &xi), learner.gain() * &x);
    }

    #[test]
    fn saturated_samples_are_dropped_and_counted() {
        let mut learner = PolicyIteration::new(QLearningConfig::default(), initial_gain()).unwrap();
        let x = DVector::from_column_slice(&[1.0, 0.0, 0.0, 0.0]);
        learner.observe(&x, &DVector::zeros(2), 1.0, &x, true);
        assert_eq!(
            (learner.dropped_saturated(), learner.samples_used()),
            (1, 0)
        );
    }

    #[test]
    fn reruns_are_identical() {
        let run = || {
            let mut l = PolicyIteration::new(QLearningConfig::default(), initial_gain()).unwrap();
            fly(&mut l, 400, 3);
            (l.gains().to_vec(), l.status())
        };
        assert_eq!(run(), run());
    }

    /// The constant-velocity target of DESIGN.md §12 in [e; z] coordinates: its exact (Jordan)
    /// position operator 𝒜 (𝒜 d = d, 𝒜 p0 = p0 + d for d = v Ts) and L = [I; (𝒜 − I)/Ts].
    fn cv_target() -> (DVector<f64>, DMatrix<f64>, DMatrix<f64>) {
        let ts = 1.0;
        let (p0, v) = (
            DVector::from_column_slice(&[100.0, 40.0]),
            DVector::from_column_slice(&[6.0, 3.0]),
        );
        let basis = DMatrix::from_columns(&[v.clone() * ts, p0.clone()]);
        let image = DMatrix::from_columns(&[v.clone() * ts, &p0 + &v * ts]);
        let op = image * basis.try_inverse().unwrap();
        let mut l = DMatrix::zeros(4, 2);
        l.view_mut((0, 0), (2, 2))
            .copy_from(&DMatrix::identity(2, 2));
        l.view_mut((2, 0), (2, 2))
            .copy_from(&((&op - DMatrix::identity(2, 2)) / ts));
        (p0, op, l)
    }

    /// Learns on s = [e; z] with N samples per interval while tracking the CV target, from the
    /// UAV at rest near it; stops 100 steps after exploration stops (or after 2000 steps).
    /// Returns the learner, the UAV state and the target position at the end.
    fn fly_cv_on_error_and_target(
        samples: usize,
        seed: u64,
    ) -> (PolicyIteration, DVector<f64>, DVector<f64>) {
        let (a, b, q, r) = plant();
        let (p0, op, l) = cv_target();
        let mut k1 = DMatrix::zeros(2, 6);
        k1.view_mut((0, 0), (2, 4)).copy_from(&initial_gain());
        let config = QLearningConfig {
            samples_per_interval: samples,
            allow_underdetermined: true,
            ..QLearningConfig::default()
        };
        let mut learner = PolicyIteration::new(config, k1).unwrap();
        let mut rng = StdRng::seed_from_u64(seed);
        let mut x = DVector::from_column_slice(&[90.0, 30.0, 0.0, 0.0]);
        let mut z = p0;
        let state = |x: &DVector<f64>, z: &DVector<f64>| {
            let e = x - &l * z;
            DVector::from_iterator(6, e.iter().chain(z.iter()).copied())
        };
        let mut after_stop = None;
        for k in 0..2000 {
            let s_k = state(&x, &z);
            let xi = DVector::from_fn(2, |_, _| StandardNormal.sample(&mut rng));
            let u = learner.action(&s_k, &xi);
            let e = s_k.rows(0, 4).into_owned();
            let cost = (e.transpose() * &q * &e)[0] + (u.transpose() * &r * &u)[0];
            x = &a * &x + &b * &u;
            z = &op * &z;
            learner.observe(&s_k, &u, cost, &state(&x, &z), false);
            if after_stop.is_none() && !matches!(learner.status(), QLearningStatus::Learning { .. })
            {
                after_stop = Some(k);
            }
            if after_stop.is_some_and(|s| k == s + 100) {
                break;
            }
        }
        (learner, x, z)
    }

    #[test]
    fn cv_tracking_on_the_error_and_target_state_converges_and_tracks() {
        // For the exact operator F = A L − L 𝒜 = 0, so the optimal gain is the discounted DARE
        // gain on e and zero on z. Noise-free, N = 80, five seeds.
        let (a, b, q, r) = plant();
        let (_, op, l) = cv_target();
        assert!(
            (&a * &l - &l * &op).norm() < 1e-9,
            "F = 0 for the exact operator"
        );
        let dare = solve_dare(&(&a * GAMMA.sqrt()), &(&b * GAMMA.sqrt()), &q, &r).unwrap();
        let mut k_star = DMatrix::zeros(2, 6);
        k_star.view_mut((0, 0), (2, 4)).copy_from(&(-&dare.k));
        // The library's K* agrees: its feed-forward block vanishes for F = 0.
        let f = &a * &l - &l * &op;
        let lib = discounted_augmented_gain(&a, &b, &q, &r, GAMMA, &f, &op).unwrap();
        assert!((&lib - &k_star).norm() < 1e-9 * k_star.norm());
        for seed in 1..=5 {
            let (learner, x, z) = fly_cv_on_error_and_target(80, seed);
            assert_eq!(learner.parameters(), 36);
            // Five improvements reach K*; the sixth sees a step below ε and stops exploring.
            let QLearningStatus::Converged { iteration } = learner.status() else {
                panic!("seed {seed}: {:?}", learner.status());
            };
            assert!(iteration <= 6, "seed {seed}: {iteration} improvements");
            let after_five = (&learner.gains()[5] - &k_star).norm() / k_star.norm();
            assert!(after_five < 1e-6, "seed {seed}: after five {after_five}");
            let err = (learner.gain() - &k_star).norm() / k_star.norm();
            assert!(err < 1e-6, "seed {seed}: ‖K − K*‖/‖K*‖ = {err}");
            // 100 steps after exploration stopped the UAV sits on the target.
            let tracking = (x.rows(0, 2) - &z).norm();
            assert!(tracking < 1e-6, "seed {seed}: tracking error {tracking} m");
        }
    }

    #[test]
    fn underdetermined_intervals_never_converge_and_are_reported_as_diverged() {
        // Run anyway (allow_underdetermined): the regulator with N = 15 < 21 and [e; z] with
        // N = 25 < 36. Every seed ends diverged with the initial gain back and no NaN in sight.
        for seed in 1..=5 {
            let config = QLearningConfig {
                samples_per_interval: 15,
                allow_underdetermined: true,
                ..QLearningConfig::default()
            };
            let mut regulator = PolicyIteration::new(config, initial_gain()).unwrap();
            fly(&mut regulator, 2000, seed);
            let (on_ez, _, _) = fly_cv_on_error_and_target(25, seed);
            for (what, l) in [("regulator", &regulator), ("[e; z]", &on_ez)] {
                assert!(
                    matches!(l.status(), QLearningStatus::Diverged { .. }),
                    "{what}, seed {seed}: {:?}",
                    l.status()
                );
                assert_eq!(&l.gain().view((0, 0), (2, 4)), &initial_gain());
                assert!(l.gains().iter().all(|k| k.iter().all(|v| v.is_finite())));
            }
        }
    }

    #[test]
    fn lstd_recovers_the_q_function_and_its_noise_constant() {
        // Noise-free, β = 1e10: the first interval gives Θ(H_K1) as RLS does, constant 0.
        let config = QLearningConfig {
            discount: GAMMA,
            rls_scale: 1e10,
            samples_per_interval: 42,
            estimator: QEstimator::Lstd,
            ..QLearningConfig::default()
        };
        let mut learner = PolicyIteration::new(config, initial_gain()).unwrap();
        fly(&mut learner, 42, 7);
        let want = theta_of(&model_h(&initial_gain()));
        let rel = (learner.theta() - &want).norm() / want.norm();
        assert!(rel < 1e-7, "relative error {rel}");
        // With process noise w ~ N(0, σ² I) entering after each step, LSTD-Q stays unbiased:
        // over a long interval (N = 80 000, so its sampling error is ~1 %) H_K1 comes back
        // within 5 % on every seed, where the printed RLS is off by ~40 %: biased by the noise
        // in x̂_{k+1}, whatever N.
        let (a, b, q, r) = plant();
        let n = 80_000;
        let run = |estimator, seed| {
            let config = QLearningConfig {
                discount: GAMMA,
                samples_per_interval: n,
                estimator,
                ..QLearningConfig::default()
            };
            let mut l = PolicyIteration::new(config, initial_gain()).unwrap();
            let mut rng = StdRng::seed_from_u64(seed);
            let mut x = DVector::from_column_slice(&[5.0, -5.0, 0.0, 0.0]);
            for _ in 0..n {
                let xi = DVector::from_fn(2, |_, _| StandardNormal.sample(&mut rng));
                let u = l.action(&x, &xi);
                let cost = (x.transpose() * &q * &x)[0] + (u.transpose() * &r * &u)[0];
                let w = DVector::from_fn(4, |_, _| {
                    let w: f64 = StandardNormal.sample(&mut rng);
                    w * 0.5
                });
                let next = &a * &x + &b * &u + w;
                l.observe(&x, &u, cost, &next, false);
                x = next;
            }
            (l.theta() - &want).norm() / want.norm()
        };
        for seed in 1..=4 {
            let lstd = run(QEstimator::Lstd, seed);
            let rls = run(QEstimator::RecursiveLeastSquares, seed);
            assert!(lstd < 0.05, "seed {seed}: LSTD-Q relative error {lstd}");
            assert!(rls > 5.0 * lstd, "seed {seed}: RLS {rls} vs LSTD-Q {lstd}");
        }
    }

    #[test]
    fn the_discounted_augmented_gain_is_the_fixed_point_of_model_based_policy_iteration() {
        // A rotating target (𝒜 a scaled rotation, F ≠ 0): Hewer's policy iteration on the
        // augmented system [[A, F], [0, 𝒜]], B̂ = [B; 0], Q̂ = blkdiag(Q, 0), discounted,
        // converges to the same K* as the DARE + Stein formula.
        let (a, b, q, r) = plant();
        let (s, c) = 0.08f64.sin_cos();
        let op = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]) * 0.99;
        let mut l = DMatrix::zeros(4, 2);
        l.view_mut((0, 0), (2, 2))
            .copy_from(&DMatrix::identity(2, 2));
        l.view_mut((2, 0), (2, 2))
            .copy_from(&(&op - DMatrix::identity(2, 2)));
        let f = &a * &l - &l * &op;
        let formula = discounted_augmented_gain(&a, &b, &q, &r, GAMMA, &f, &op).unwrap();
        let mut ah = DMatrix::zeros(6, 6);
        ah.view_mut((0, 0), (4, 4)).copy_from(&a);
        ah.view_mut((0, 4), (4, 2)).copy_from(&f);
        ah.view_mut((4, 4), (2, 2)).copy_from(&op);
        let mut bh = DMatrix::zeros(6, 2);
        bh.view_mut((0, 0), (4, 2)).copy_from(&b);
        let mut qh = DMatrix::zeros(6, 6);
        qh.view_mut((0, 0), (4, 4)).copy_from(&q);
        let mut k = DMatrix::zeros(2, 6);
        k.view_mut((0, 0), (2, 4)).copy_from(&initial_gain());
        for _ in 0..40 {
            let acl = &ah + &bh * &k;
            let mut p = DMatrix::zeros(6, 6);
            for _ in 0..5000 {
                p = (acl.transpose() * &p * &acl) * GAMMA + &qh + k.transpose() * &r * &k;
            }
            let h_uu = &r + bh.transpose() * &p * &bh * GAMMA;
            let h_ux = bh.transpose() * &p * &ah * GAMMA;
            k = -h_uu.try_inverse().unwrap() * h_ux;
        }
        assert!((&formula - &k).norm() < 1e-8 * k.norm(), "{formula} vs {k}");
        assert!(
            formula.view((0, 4), (2, 2)).norm() > 1e-3,
            "F ≠ 0 needs a feed-forward"
        );
    }

    #[test]
    fn the_exploration_stream_is_standard_normal() {
        // 40 000 draws: mean within 4 standard errors of 0 (4/√n = 0.02), variance within 4
        // standard errors of a variance (4·√(2/n) = 0.028) of 1; the same seed repeats.
        let mut e = Exploration::new(42);
        let xs: Vec<f64> = (0..40_000).map(|_| e.standard_normal()).collect();
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        assert!(mean.abs() < 0.02, "{mean}");
        assert!((var - 1.0).abs() < 0.028, "{var}");
        let mut again = Exploration::new(42);
        assert_eq!(again.standard_normal(), xs[0]);
    }

    #[test]
    fn the_tracker_learns_the_discounted_lqr_gain_on_a_constant_velocity_target() {
        // Noise-free measurements of a CV target, an unsaturated UAV, Ts = 1 s: the Kalman
        // reference converges, the relative state then obeys the UAV's own dynamics, and the
        // learner reaches K* (computed here from the model, never by the learner).
        use crate::tracker::KalmanConfig;
        let (_, _, q, r) = plant();
        let model = UavModel::new(1.0, f64::INFINITY, f64::INFINITY).unwrap();
        let q4 = nalgebra::Matrix4::from_diagonal(&Vector4::new(
            q[(0, 0)],
            q[(1, 1)],
            q[(2, 2)],
            q[(3, 3)],
        ));
        let design = LqrDesign::new(model, q4, nalgebra::Matrix2::identity() * r[(0, 0)]).unwrap();
        let config = QLearningTrackerConfig {
            learning: QLearningConfig::default(),
            initial_gain: [0.05, 0.3],
            reference: KalmanConfig {
                process_noise_psd: 2.0,
                initial_speed_std: 8.0,
            },
            state: LearnerState::Relative,
            exploration_seed: 9,
            settle_steps: 20,
        };
        let mut t = QLearningTracker::new(design.clone(), config).unwrap();
        let mut x = Vector4::new(490.0, 290.0, 0.0, 0.0);
        let mut error = f64::INFINITY;
        for k in 0..1500 {
            let p = Vector2::new(500.0, 300.0) + Vector2::new(6.0, 3.0) * k as f64;
            error = (Vector2::new(x[0], x[1]) - p).norm();
            let m = Measurement::with_variance(p, 0.0).unwrap();
            let u = t.step(&x, Some(m));
            let st = model.step(&x, &u);
            t.applied(&st.applied_accel, st.accel_saturated || st.speed_saturated);
            x = st.state;
        }
        let QLearningStatus::Converged { iteration } = t.learner().status() else {
            panic!("{:?}", t.learner().status());
        };
        assert!(iteration <= 10, "{iteration} improvements");
        // K* independently of the tracker: model-based policy iteration (Hewer) to its fixed
        // point, which the tracker's DARE-based report must agree with too.
        let mut k_star = initial_gain();
        for _ in 0..30 {
            k_star = model_improvement(&k_star);
        }
        let reported = t.optimal_gain().unwrap().unwrap();
        assert!((reported - &k_star).norm() < 1e-9 * k_star.norm());
        let err = (t.learner().gain() - &k_star).norm() / k_star.norm();
        assert!(err < 1e-3, "‖K − K*‖/‖K*‖ = {err}");
        assert!(error < 1e-3, "tracking error {error} m");
    }
}
