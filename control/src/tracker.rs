//! Trackers behind one trait: each step a tracker gets the UAV's state and this step's target
//! measurement (or none — a gap) and returns the acceleration command.
//!
//! - [`LqrTracker`]: the dissertation's baseline, u = −K (x − [ȳ; 0]) on the latest measurement,
//!   held through gaps;
//! - [`KalmanTracker`]: a constant-velocity Kalman filter (predicting through gaps) and
//!   u = −K (x − [p̂; v̂]) — what practitioners use;
//! - [`DataGuidedTracker`]: the augmented LQR of Section 3.6 driven by an operator learned online
//!   from the measurements (DESIGN.md §5), with Algorithm 1 or 2 deciding when the feed-forward is
//!   re-solved, and the Stein feed-forward or Algorithm 2's line-8 servo law turning the model
//!   into a command. It behaves exactly as the LQR baseline until it has m snapshots.
//!
//! All of them share one [`LqrDesign`]: the model (2.1), the weights and the DARE solution.

use nalgebra::{DMatrix, DVector, Matrix2, Matrix4, Vector2, Vector4};

use crate::ControlError;
use crate::dmd::{DmdOptions, LearnedOperator, Observable, OnlineDmd, SharedModel, SnapshotPair};
use crate::measurement::Measurement;
use crate::riccati::{DareSolution, solve_dare};
use crate::stein::solve_stein;
use crate::uav::UavModel;

/// A tracking controller.
pub trait Tracker {
    /// Short name used in logs and tables.
    fn name(&self) -> &str;
    /// One control step. `uav` is the UAV's state x_k = [p, v]; `measurement` the target's
    /// measured planar position at t_k with its covariance, `None` in a gap. Returns u_k (m/s²),
    /// before the model's saturation. Trackers that have no use for the covariance ignore it.
    fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64>;
    /// Where the tracker believes the target is at the last step's time, if it has any idea.
    fn target_estimate(&self) -> Option<Vector2<f64>>;
    /// The input the UAV actually flew after the last [`Tracker::step`] (after saturation), and
    /// whether a limit cut the command. Trackers that learn from their own inputs use it.
    fn applied(&mut self, _input: &Vector2<f64>, _saturated: bool) {}
}

/// The UAV model, LQ weights and the DARE solution all trackers share.
#[derive(Debug, Clone)]
pub struct LqrDesign {
    /// The UAV model (2.1).
    pub model: UavModel,
    /// State-error weight Q (4×4).
    pub q: DMatrix<f64>,
    /// Input weight R (2×2).
    pub r: DMatrix<f64>,
    /// P, K and S of the UAV's DARE.
    pub dare: DareSolution,
    /// M = S Bᵀ (I − A_clᵀ)⁻¹ Q (2×4): the constant-reference servo feed-forward, u = −K x + M r
    /// (Algorithm 2's line 8 in discrete time).
    pub servo: DMatrix<f64>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
}

impl LqrDesign {
    /// Solves the DARE for the model and weights.
    pub fn new(model: UavModel, q: Matrix4<f64>, r: Matrix2<f64>) -> Result<Self, ControlError> {
        let q = DMatrix::from_column_slice(4, 4, q.as_slice());
        let r = DMatrix::from_column_slice(2, 2, r.as_slice());
        let (a, b) = (model.a(), model.b());
        let dare = solve_dare(&a, &b, &q, &r)?;
        let acl_t = (&a - &b * &dare.k).transpose();
        let servo = (DMatrix::<f64>::identity(4, 4) - acl_t)
            .try_inverse()
            .map(|inv| &dare.s * b.transpose() * inv * &q)
            .ok_or(ControlError::Singular("I − A_clᵀ"))?;
        Ok(Self {
            model,
            q,
            r,
            dare,
            servo,
            a,
            b,
        })
    }

    /// u = −K e for a state error e = x − x̃.
    pub fn feedback(&self, error: &Vector4<f64>) -> Vector2<f64> {
        let u = &self.dare.k * DVector::from_column_slice(error.as_slice());
        -Vector2::new(u[0], u[1])
    }
}

/// The position-feedback LQR baseline (the dissertation's "standard LQR").
#[derive(Debug, Clone)]
pub struct LqrTracker {
    design: LqrDesign,
    held: Option<Vector2<f64>>,
}

impl LqrTracker {
    /// A baseline with the shared design.
    pub fn new(design: LqrDesign) -> Self {
        Self { design, held: None }
    }
}

impl Tracker for LqrTracker {
    fn name(&self) -> &str {
        "lqr"
    }

    fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64> {
        if let Some(m) = measurement {
            self.held = Some(m.position_m());
        }
        match self.held {
            // u = −K (x − [ȳ; 0]); with nothing seen yet, no command.
            Some(y) => self
                .design
                .feedback(&(uav - Vector4::new(y[0], y[1], 0.0, 0.0))),
            None => Vector2::zeros(),
        }
    }

    fn target_estimate(&self) -> Option<Vector2<f64>> {
        self.held
    }
}

/// Tuning of the constant-velocity Kalman filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KalmanConfig {
    /// Spectral density q of the white-noise acceleration driving the target (m²/s³).
    pub process_noise_psd: f64,
    /// Standard deviation of the target's speed before any data (m/s), for the initial covariance.
    pub initial_speed_std: f64,
}

impl KalmanConfig {
    fn validate(&self) -> Result<(), ControlError> {
        for (name, v) in [
            ("kf_process_noise", self.process_noise_psd),
            ("kf_initial_speed_std", self.initial_speed_std),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::InvalidParameter {
                    name,
                    reason: format!("must be a positive finite number, got {v}"),
                });
            }
        }
        Ok(())
    }
}

/// The process covariance of a constant-velocity model driven by continuous white acceleration
/// noise of spectral density `q` (m²/s³) per axis, over a period `ts_s`: per axis
/// [[q T³/3, q T²/2], [q T²/2, q T]], in the state order [p_x, p_y, v_x, v_y].
pub(crate) fn white_noise_acceleration_cov(q: f64, ts_s: f64) -> Matrix4<f64> {
    let t = ts_s;
    let (q11, q12, q22) = (q * t.powi(3) / 3.0, q * t * t / 2.0, q * t);
    #[rustfmt::skip]
    let cov = Matrix4::new(
        q11, 0.0, q12, 0.0,
        0.0, q11, 0.0, q12,
        q12, 0.0, q22, 0.0,
        0.0, q12, 0.0, q22,
    );
    cov
}

/// The constant-velocity Kalman-filter baseline.
///
/// The filter's transition is the UAV's own A of (2.1), so a UAV on the estimate [p̂; v̂] with
/// u = 0 stays on the predicted path: the feed-forward that keeps a matched UAV there is zero,
/// and u = −K (x − [p̂; v̂]) is the whole law.
#[derive(Debug, Clone)]
pub struct KalmanTracker {
    design: LqrDesign,
    config: KalmanConfig,
    /// Transition F and process covariance of the white-noise-acceleration model.
    transition: Matrix4<f64>,
    process_cov: Matrix4<f64>,
    estimate: Option<(Vector4<f64>, Matrix4<f64>)>,
}

impl KalmanTracker {
    /// A filter with the shared design and the given tuning.
    pub fn new(design: LqrDesign, config: KalmanConfig) -> Result<Self, ControlError> {
        config.validate()?;
        let t = design.model.ts_s;
        let transition = Matrix4::from_column_slice(design.model.a().as_slice());
        let process_cov = white_noise_acceleration_cov(config.process_noise_psd, t);
        Ok(Self {
            design,
            config,
            transition,
            process_cov,
            estimate: None,
        })
    }

    /// The filtered state [p̂; v̂] after the last step.
    pub fn state_estimate(&self) -> Option<Vector4<f64>> {
        self.estimate.map(|(x, _)| x)
    }
}

impl Tracker for KalmanTracker {
    fn name(&self) -> &str {
        "kf"
    }

    /// R is the measurement's own covariance plus 10⁻⁴ m² per axis, which keeps the innovation
    /// covariance invertible for exact (zero-covariance) measurements.
    fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64> {
        // Predict one period (every step after the first measurement).
        if let Some((x, p)) = &mut self.estimate {
            *x = self.transition * *x;
            *p = self.transition * *p * self.transition.transpose() + self.process_cov;
        }
        if let Some(m) = measurement {
            let y = m.position_m();
            let r = m.covariance_m2() + Matrix2::identity() * 1e-4;
            match &mut self.estimate {
                None => {
                    let s2 = self.config.initial_speed_std.powi(2);
                    let mut p0 = Matrix4::from_diagonal(&Vector4::new(0.0, 0.0, s2, s2));
                    p0.fixed_view_mut::<2, 2>(0, 0).copy_from(&r);
                    self.estimate = Some((Vector4::new(y[0], y[1], 0.0, 0.0), p0));
                }
                Some((x, p)) => {
                    let h = nalgebra::Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
                    let s = h * *p * h.transpose() + r;
                    if let Some(s_inv) = s.try_inverse() {
                        let gain = *p * h.transpose() * s_inv;
                        *x += gain * (y - h * *x);
                        // Joseph form keeps P symmetric positive definite.
                        let i_kh = Matrix4::identity() - gain * h;
                        *p = i_kh * *p * i_kh.transpose() + gain * r * gain.transpose();
                    }
                }
            }
        }
        match self.estimate {
            Some((x, _)) => self.design.feedback(&(uav - x)),
            None => Vector2::zeros(),
        }
    }

    fn target_estimate(&self) -> Option<Vector2<f64>> {
        self.estimate.map(|(x, _)| Vector2::new(x[0], x[1]))
    }
}

/// The augmented-LQR quantities for one learned operator (DESIGN.md §5, eqs. (3.21)–(3.23)).
#[derive(Debug, Clone)]
pub struct AugmentedDesign {
    /// The operator 𝒜 the design was built for.
    pub operator: LearnedOperator,
    /// L = [C; (C𝒜 − C)/Ts] (4×d): the UAV reference x̃ = L z (position and the model's
    /// velocity).
    pub l: DMatrix<f64>,
    /// F = A L − L 𝒜 (4×d): how the reference fails to obey the UAV's own dynamics.
    pub f: DMatrix<f64>,
    /// P12 = A_clᵀ (P F + P12 𝒜) (4×d).
    pub p12: DMatrix<f64>,
    /// K_ff = S Bᵀ (P F + P12 𝒜) (2×d).
    pub k_ff: DMatrix<f64>,
}

impl AugmentedDesign {
    /// Builds L, F, P12 and K_ff for `operator`.
    pub fn new(design: &LqrDesign, operator: LearnedOperator) -> Result<Self, ControlError> {
        let obs = operator.observable;
        let op = &operator.matrix;
        let c = obs.position_map();
        let ts = design.model.ts_s;
        let mut l = DMatrix::zeros(4, obs.dim());
        l.rows_mut(0, 2).copy_from(&c);
        l.rows_mut(2, 2).copy_from(&((&c * op - &c) / ts));
        let f = &design.a * &l - &l * op;
        let p = &design.dare.p;
        let acl_t = (&design.a - &design.b * &design.dare.k).transpose();
        let p12 = solve_stein(&acl_t, op, &(&acl_t * p * &f))?;
        let k_ff = &design.dare.s * design.b.transpose() * (p * &f + &p12 * op);
        crate::linalg::ensure_finite(&k_ff, "feed-forward gain")?;
        Ok(Self {
            operator,
            l,
            f,
            p12,
            k_ff,
        })
    }

    /// u = −K (x − L z) − K_ff z.
    pub fn control(
        &self,
        design: &LqrDesign,
        uav: &Vector4<f64>,
        z: &DVector<f64>,
    ) -> Vector2<f64> {
        let x = DVector::from_column_slice(uav.as_slice());
        let u = -(&design.dare.k * (x - &self.l * z)) - &self.k_ff * z;
        Vector2::new(u[0], u[1])
    }

    /// Algorithm 2's line 8 in discrete time: u = −K x + M x̃_{k+1}, x̃_{k+1} = L 𝒜 z_k, with the
    /// servo gain M of [`LqrDesign::servo`] — the optimal law if the reference stood still at
    /// the model's one-step prediction. (The printed line 8, −R⁻¹Bᵀ(A + BK)⁻¹Q x̃, is the
    /// continuous-time servo formula with its transpose dropped; added to the error feedback
    /// of (3.23) it would count the reference twice.)
    pub fn servo_control(
        &self,
        design: &LqrDesign,
        uav: &Vector4<f64>,
        z: &DVector<f64>,
    ) -> Vector2<f64> {
        let x = DVector::from_column_slice(uav.as_slice());
        let next_reference = &self.l * self.operator.predict(z);
        let u = -(&design.dare.k * x) + &design.servo * next_reference;
        Vector2::new(u[0], u[1])
    }
}

/// How the data-guided tracker turns its learned model into a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FeedforwardLaw {
    /// The exact augmented-LQR optimum (3.23): u = −K (x − L z) − K_ff z, K_ff from the Stein
    /// equation (DESIGN.md §5).
    #[default]
    Stein,
    /// Algorithm 2's line 8: the constant-reference servo law on the model's one-step
    /// prediction, u = −K x + M L 𝒜 z ([`AugmentedDesign::servo_control`]).
    OneStepServo,
}

/// When the data-guided tracker re-solves its feed-forward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FeedforwardUpdate {
    /// Algorithm 2: with every new snapshot pair.
    EveryStep,
    /// Algorithm 1: only when the residual ℰ = ‖ȳ_k − C 𝒜 z(ȳ_{k−1})‖ of the latest fit on the
    /// latest snapshot pair, before the pair is folded in (lines 7–9), exceeds the threshold
    /// ε = β c(h) (metres). Before the fit exists, the first fit is always used.
    OnResidual {
        /// ε in metres.
        threshold_m: f64,
    },
}

/// Configuration of the data-guided tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DataGuidedConfig {
    /// m: the number of snapshots before the learned model is used (m − 1 pairs, as X and Y
    /// of (3.1)–(3.2) hold m − 1 columns).
    pub snapshots: usize,
    /// How the operator is learned.
    pub dmd: DmdOptions,
    /// Algorithm 1 or 2.
    pub update: FeedforwardUpdate,
    /// The Stein feed-forward or Algorithm 2's line 8.
    pub law: FeedforwardLaw,
}

/// Counters describing what the data-guided tracker did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DataGuidedStats {
    /// Times the feed-forward was (re)computed with a new operator.
    pub feedforward_updates: usize,
    /// Times a fit or a design failed (degenerate data, unsolvable Stein equation); the tracker
    /// then kept its previous law (the LQR baseline before the first success).
    pub failures: usize,
    /// Steps on which the augmented law (not the warm-up LQR) gave the command.
    pub augmented_steps: usize,
}

/// The data-guided augmented LQR.
#[derive(Debug, Clone)]
pub struct DataGuidedTracker {
    name: String,
    design: LqrDesign,
    config: DataGuidedConfig,
    learner: OnlineDmd,
    warm_up: LqrTracker,
    /// Measurements are learned from as y − c: c is the first measurement for the affine
    /// observable (so the fit's numbers do not grow with the distance to the origin and the
    /// tracker is origin-free in floating point too), the origin for the position observable
    /// (whose 2×2 operator is defined about the world origin).
    centre: Option<Vector2<f64>>,
    previous_measurement: Option<Vector2<f64>>,
    control: Option<AugmentedDesign>,
    z: Option<DVector<f64>>,
    last_residual_m: Option<f64>,
    stats: DataGuidedStats,
    /// Keeping a team's agreed law until the next agreement (no re-solves in between).
    holding: bool,
}

/// How a team member takes on an agreement ([`DataGuidedTracker::adopt`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Adoption {
    /// The learner restarts from the agreement; `hold` keeps the agreed law until the next.
    Restart {
        /// Keep the agreed law between agreements.
        hold: bool,
    },
    /// Only the law flies the agreement (until the next); the learner keeps its own.
    LawOnly,
}

/// What a team agreed on ([`DataGuidedTracker::adopt`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Agreed {
    /// A regression 𝒜 (2×d): consensus on operators.
    Regression(DMatrix<f64>),
    /// The data sums: consensus on the data, 𝒜 = G C⁻¹.
    Sums {
        /// C (d×d).
        gram: DMatrix<f64>,
        /// G (2×d).
        cross: DMatrix<f64>,
    },
}

impl DataGuidedTracker {
    /// A tracker named `name` (e.g. "dg-alg2").
    pub fn new(
        name: impl Into<String>,
        design: LqrDesign,
        config: DataGuidedConfig,
    ) -> Result<Self, ControlError> {
        let min = config.dmd.observable.dim() + 1;
        if config.snapshots < min {
            return Err(ControlError::InvalidParameter {
                name: "snapshots",
                reason: format!(
                    "m must be at least {min} for a {}-dimensional observable, got {}",
                    config.dmd.observable.dim(),
                    config.snapshots
                ),
            });
        }
        if let FeedforwardUpdate::OnResidual { threshold_m } = config.update
            && !(threshold_m.is_finite() && threshold_m >= 0.0)
        {
            return Err(ControlError::InvalidParameter {
                name: "residual threshold",
                reason: format!("must be a finite distance ≥ 0 m, got {threshold_m}"),
            });
        }
        Ok(Self {
            name: name.into(),
            learner: OnlineDmd::new(config.dmd)?,
            warm_up: LqrTracker::new(design.clone()),
            design,
            config,
            centre: None,
            previous_measurement: None,
            control: None,
            z: None,
            last_residual_m: None,
            stats: DataGuidedStats::default(),
            holding: false,
        })
    }

    /// The design currently in the loop, if past the warm-up.
    pub fn augmented(&self) -> Option<&AugmentedDesign> {
        self.control.as_ref()
    }

    /// The design in the loop, the target's observable z (predicted through gaps) and the
    /// centre the learner's coordinates are taken about (the UAV's position is `x − [c; 0]` in
    /// them), once past the warm-up.
    pub fn model_state(&self) -> Option<(&AugmentedDesign, &DVector<f64>, Vector2<f64>)> {
        match (&self.control, &self.z) {
            (Some(c), Some(z)) => Some((c, z, self.centre.unwrap_or_default())),
            _ => None,
        }
    }

    /// What this tracker shares with its team: its learner's regression and data sums (in its
    /// learning coordinates; the position observable's are the world's). `None` before the
    /// learner is initialised.
    pub fn shared(&self) -> Option<SharedModel> {
        self.learner.shared()
    }

    /// Takes on what the team agreed. `Restart`: the learner continues from the agreement
    /// (later pairs refine it) and, with `hold`, the law stays the agreed one until the next
    /// agreement. `LawOnly`: the law flies the agreement until the next one while the learner
    /// keeps its own estimate — what dynamic consensus needs, whose signals must be the
    /// members' own estimates, not its own output fed back.
    pub fn adopt(&mut self, agreed: &Agreed, adoption: Adoption) -> Result<(), ControlError> {
        let mut learner = self.learner.clone();
        match agreed {
            Agreed::Regression(r) => learner.adopt_regression(r)?,
            Agreed::Sums { gram, cross } => learner.adopt_sums(gram, cross)?,
        }
        let law = AugmentedDesign::new(&self.design, learner.operator()?)?;
        self.control = Some(law);
        self.stats.feedforward_updates += 1;
        self.holding = match adoption {
            Adoption::Restart { hold } => {
                self.learner = learner;
                hold
            }
            Adoption::LawOnly => true,
        };
        Ok(())
    }

    /// Leaves the team: the law follows this tracker's own learner again from the next fit.
    pub fn release(&mut self) {
        self.holding = false;
    }

    /// Counters.
    pub fn stats(&self) -> DataGuidedStats {
        self.stats
    }

    /// ℰ of the latest fit on the latest snapshot pair (before the pair updated it), at the last
    /// step that made a pair after the initialisation (metres).
    pub fn last_residual_m(&self) -> Option<f64> {
        self.last_residual_m
    }

    fn refresh(&mut self) {
        match self
            .learner
            .operator()
            .and_then(|op| AugmentedDesign::new(&self.design, op))
        {
            Ok(d) => {
                self.control = Some(d);
                self.stats.feedforward_updates += 1;
            }
            Err(_) => self.stats.failures += 1,
        }
    }
}

impl Tracker for DataGuidedTracker {
    fn name(&self) -> &str {
        &self.name
    }

    fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64> {
        let obs = self.config.dmd.observable;
        let mut new_pair = false;
        self.last_residual_m = None;
        let centre = match (self.centre, measurement) {
            (Some(c), _) => c,
            (None, Some(m)) => *self.centre.insert(match obs {
                Observable::Affine => m.position_m(),
                Observable::Position => Vector2::zeros(),
            }),
            (None, None) => Vector2::zeros(),
        };
        match measurement.map(|m| m.position_m() - centre) {
            Some(y) => {
                if let Some(x) = self.previous_measurement {
                    let pair = SnapshotPair { x, y };
                    // Line 8 of Algorithm 1: the residual of the latest fit on the latest pair,
                    // taken before the rank-1 update of line 7 folds the pair in. (After the
                    // update it is the same residual times γ = 1/(1 + zᵀP̂z) < 1 of (3.19b),
                    // which forgetting drives toward 0: Algorithm 1 would then never re-solve.)
                    self.last_residual_m = self.learner.residual_m(&pair);
                    new_pair = self.learner.push(&pair).is_ok();
                }
                self.z = Some(obs.lift(&y));
                self.previous_measurement = Some(y);
            }
            None => {
                // Through a gap the learned model carries the target on.
                if let (Some(c), Some(z)) = (&self.control, &self.z) {
                    self.z = Some(c.operator.predict(z));
                }
                self.previous_measurement = None;
            }
        }
        if !self.learner.is_initialized()
            && new_pair
            && self.learner.pairs() + 1 >= self.config.snapshots
            && self.learner.initialize().is_err()
        {
            self.stats.failures += 1;
        }
        if new_pair && self.learner.is_initialized() {
            let due = match self.config.update {
                FeedforwardUpdate::EveryStep => true,
                FeedforwardUpdate::OnResidual { threshold_m } => {
                    self.control.is_none() || self.last_residual_m.is_some_and(|e| e > threshold_m)
                }
            };
            if due && !self.holding {
                self.refresh();
            }
        }
        let u_warm_up = self.warm_up.step(uav, measurement);
        match (&self.control, &self.z) {
            (Some(c), Some(z)) => {
                self.stats.augmented_steps += 1;
                // The UAV in the same centred coordinates (A [c; 0] = [c; 0]).
                let uav = uav - Vector4::new(centre[0], centre[1], 0.0, 0.0);
                match self.config.law {
                    FeedforwardLaw::Stein => c.control(&self.design, &uav, z),
                    FeedforwardLaw::OneStepServo => c.servo_control(&self.design, &uav, z),
                }
            }
            _ => u_warm_up,
        }
    }

    fn target_estimate(&self) -> Option<Vector2<f64>> {
        match &self.z {
            Some(z) if self.control.is_some() => {
                Some(self.config.dmd.observable.position(z) + self.centre.unwrap_or_default())
            }
            _ => self.warm_up.target_estimate(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STEPS: usize = 30;

    fn design(saturated: bool) -> LqrDesign {
        let model = if saturated {
            UavModel::new(2.0, 5.0, 10.0).unwrap()
        } else {
            UavModel::new(2.0, f64::INFINITY, f64::INFINITY).unwrap()
        };
        let q = Matrix4::from_diagonal(&Vector4::new(1.0, 1.0, 0.1, 0.1));
        LqrDesign::new(model, q, Matrix2::identity() * 0.5).unwrap()
    }

    /// Closed loop from the UAV at rest at (0, −30); returns d_k = ‖p_a − p_t‖ for each step.
    fn closed_loop(
        tracker: &mut dyn Tracker,
        model: &UavModel,
        target: &[Vector2<f64>],
        visible: impl Fn(usize) -> bool,
    ) -> Vec<f64> {
        let mut x = Vector4::new(0.0, -30.0, 0.0, 0.0);
        let mut errors = Vec::new();
        for (k, t) in target.iter().enumerate() {
            errors.push((Vector2::new(x[0], x[1]) - t).norm());
            let u = tracker.step(&x, visible(k).then(|| exact(*t)));
            x = model.step(&x, &u).state;
        }
        errors
    }

    /// A noise-free measurement of `p`.
    fn exact(p: Vector2<f64>) -> Measurement {
        Measurement::with_variance(p, 0.0).unwrap()
    }

    fn constant_velocity(n: usize) -> Vec<Vector2<f64>> {
        (0..n)
            .map(|k| Vector2::new(100.0, 40.0) + Vector2::new(6.0, 3.0) * (2.0 * k as f64))
            .collect()
    }

    fn spiral_operator() -> DMatrix<f64> {
        let (s, c) = 0.08f64.sin_cos();
        DMatrix::from_row_slice(2, 2, &[c, -s, s, c]) * 0.99
    }

    fn spiral(n: usize) -> Vec<Vector2<f64>> {
        let a = spiral_operator();
        let mut p = DVector::from_column_slice(&[150.0, 20.0]);
        (0..n)
            .map(|_| {
                let out = Vector2::new(p[0], p[1]);
                p = &a * &p;
                out
            })
            .collect()
    }

    /// A tracker that applies a fixed, known operator from the first step.
    struct KnownModel {
        design: LqrDesign,
        aug: AugmentedDesign,
    }

    impl Tracker for KnownModel {
        fn name(&self) -> &str {
            "known"
        }
        fn step(&mut self, uav: &Vector4<f64>, m: Option<Measurement>) -> Vector2<f64> {
            let y = m.expect("always measured in these tests").position_m();
            let z = self.aug.operator.observable.lift(&y);
            self.aug.control(&self.design, uav, &z)
        }
        fn target_estimate(&self) -> Option<Vector2<f64>> {
            None
        }
    }

    fn jordan_cv_operator() -> DMatrix<f64> {
        // A d = d, A p0 = p0 + d for d = (12, 6), p0 = (100, 40).
        let basis = DMatrix::from_row_slice(2, 2, &[12.0, 100.0, 6.0, 40.0]);
        let image = DMatrix::from_row_slice(2, 2, &[12.0, 112.0, 6.0, 46.0]);
        image * basis.try_inverse().unwrap()
    }

    #[test]
    fn lqr_baseline_lags_by_the_closed_form_amount() {
        // Steady state on a constant-velocity target: K [δ; v] = 0 ⇒ δ = −K_p⁻¹ K_v v.
        let d = design(false);
        let k = &d.dare.k;
        let kp = k.columns(0, 2).into_owned();
        let kv = k.columns(2, 2).into_owned();
        let v = DVector::from_column_slice(&[6.0, 3.0]);
        let lag = (kp.try_inverse().unwrap() * kv * v).norm();
        let mut lqr = LqrTracker::new(d.clone());
        let errors = closed_loop(&mut lqr, &d.model, &constant_velocity(200), |_| true);
        let settled = *errors.last().unwrap();
        assert!((settled - lag).abs() < 1e-9, "{settled} vs {lag}");
        // The same closed form from scipy's DARE (DESIGN.md §10 rounds it to 17.6 m).
        assert!((lag - 17.626_706_587_705_05).abs() < 1e-9, "{lag}");
    }

    #[test]
    fn exact_constant_velocity_operator_tracks_perfectly() {
        let d = design(false);
        let op = LearnedOperator::from_matrix(Observable::Position, jordan_cv_operator()).unwrap();
        let aug = AugmentedDesign::new(&d, op).unwrap();
        assert!(aug.f.norm() < 1e-12, "‖F‖ = {}", aug.f.norm());
        // A UAV exactly on the reference gets zero control.
        let z = DVector::from_column_slice(&[130.0, 55.0]);
        let matched = &aug.l * &z;
        let matched = Vector4::new(matched[0], matched[1], matched[2], matched[3]);
        assert!(aug.control(&d, &matched, &z).norm() < 1e-12);
        let mut t = KnownModel {
            design: d.clone(),
            aug,
        };
        let errors = closed_loop(&mut t, &d.model, &constant_velocity(STEPS), |_| true);
        assert!(*errors.last().unwrap() < 1e-9, "{:?}", errors.last());
    }

    #[test]
    fn exact_spiral_operator_beats_the_baseline_as_computed_in_design() {
        let d = design(false);
        let op = LearnedOperator::from_matrix(Observable::Position, spiral_operator()).unwrap();
        let mut known = KnownModel {
            design: d.clone(),
            aug: AugmentedDesign::new(&d, op).unwrap(),
        };
        let mut lqr = LqrTracker::new(d.clone());
        let mean = |e: Vec<f64>| e.iter().sum::<f64>() / e.len() as f64;
        let dg = mean(closed_loop(&mut known, &d.model, &spiral(STEPS), |_| true));
        let base = mean(closed_loop(&mut lqr, &d.model, &spiral(STEPS), |_| true));
        // An independent numpy/scipy replica of the same closed loops (DESIGN.md §10 rounds these
        // to 8.0 m and 20.7 m); the two agree to solver precision.
        assert!(
            (dg - 8.022_393_732_910_265).abs() < 1e-8,
            "data-guided mean error {dg}"
        );
        assert!(
            (base - 20.668_286_425_126_333).abs() < 1e-8,
            "LQR mean error {base}"
        );
    }

    fn dg_config(m: usize, update: FeedforwardUpdate) -> DataGuidedConfig {
        DataGuidedConfig {
            snapshots: m,
            dmd: DmdOptions::default(),
            update,
            law: FeedforwardLaw::Stein,
        }
    }

    /// The LQR gain of the UAV model (Ts = 2 s, Q = diag(1, 1, 0.1, 0.1), R = 0.5 I), from scipy's
    /// `solve_discrete_are`, independently of this crate's solver: K = [k_p I, k_v I].
    const SCIPY_K_P: f64 = 0.293_924_785_209_386_64;
    const SCIPY_K_V: f64 = 0.772_326_840_369_290_7;

    #[test]
    fn data_guided_is_the_baseline_during_warm_up() {
        let d = design(true);
        let m = 6;
        let mut dg =
            DataGuidedTracker::new("dg", d.clone(), dg_config(m, FeedforwardUpdate::EveryStep))
                .unwrap();
        let target = spiral(STEPS);
        let mut x = Vector4::new(0.0, -30.0, 0.0, 0.0);
        for (k, t) in target.iter().enumerate() {
            let u_dg = dg.step(&x, Some(exact(*t)));
            if k + 1 < m {
                // u = −K (x − [ȳ; 0]) with scipy's K, written out.
                let want = -(Vector2::new(x[0] - t[0], x[1] - t[1]) * SCIPY_K_P
                    + Vector2::new(x[2], x[3]) * SCIPY_K_V);
                assert!((u_dg - want).norm() < 1e-9, "step {k}: {u_dg} vs {want}");
                assert!(dg.augmented().is_none());
            } else {
                assert!(dg.augmented().is_some(), "step {k}: m = {m} snapshots seen");
            }
            x = d.model.step(&x, &u_dg).state;
        }
    }

    #[test]
    fn learned_constant_velocity_model_removes_the_lag() {
        let d = design(true);
        let mut dg =
            DataGuidedTracker::new("dg", d.clone(), dg_config(10, FeedforwardUpdate::EveryStep))
                .unwrap();
        let mut lqr = LqrTracker::new(d.clone());
        let target = constant_velocity(60);
        let e_dg = closed_loop(&mut dg, &d.model, &target, |_| true);
        let e_lqr = closed_loop(&mut lqr, &d.model, &target, |_| true);
        assert!(e_dg.last().unwrap() < &1e-3, "{:?}", e_dg.last());
        assert!(e_lqr.last().unwrap() > &17.0);
        assert_eq!(dg.stats().failures, 0);
    }

    #[test]
    fn learned_model_carries_the_target_through_a_gap() {
        let d = design(true);
        let mut dg =
            DataGuidedTracker::new("dg", d.clone(), dg_config(8, FeedforwardUpdate::EveryStep))
                .unwrap();
        let target = constant_velocity(40);
        let mut x = Vector4::new(0.0, -30.0, 0.0, 0.0);
        for (k, t) in target.iter().enumerate() {
            let visible = !(15..25).contains(&k);
            let u = dg.step(&x, visible.then(|| exact(*t)));
            if k >= 15 {
                // Exact data ⇒ exact model ⇒ the estimate through the gap is the truth.
                let est = dg.target_estimate().unwrap();
                assert!((est - t).norm() < 1e-6, "step {k}: {est} vs {t}");
            }
            x = d.model.step(&x, &u).state;
        }
    }

    #[test]
    fn algorithm_1_resolves_less_often_than_algorithm_2() {
        let d = design(true);
        let target = spiral(STEPS);
        let mut alg1 = DataGuidedTracker::new(
            "dg-alg1",
            d.clone(),
            dg_config(8, FeedforwardUpdate::OnResidual { threshold_m: 5.0 }),
        )
        .unwrap();
        let mut alg2 = DataGuidedTracker::new(
            "dg-alg2",
            d.clone(),
            dg_config(8, FeedforwardUpdate::EveryStep),
        )
        .unwrap();
        closed_loop(&mut alg1, &d.model, &target, |_| true);
        closed_loop(&mut alg2, &d.model, &target, |_| true);
        // Exact linear data: after the first fit the residual is ~0, so Algorithm 1 never
        // re-solves; Algorithm 2 re-solves at each of the remaining pairs.
        assert_eq!(alg1.stats().feedforward_updates, 1);
        assert_eq!(alg2.stats().feedforward_updates, STEPS - 8 + 1);
    }

    #[test]
    fn algorithm_1_residual_is_the_latest_fit_predicting_the_new_pair() {
        // Exact constant-velocity data (12, 6) m per step: the fit is the Jordan operator and
        // predicts p + d exactly, so ℰ ≈ 0 and Algorithm 1 keeps its first law. When the
        // target turns to (−6, 12) m per step, the latest fit predicts the old step: ℰ is
        // ‖d' − d‖ = ‖(−18, 6)‖, above ε = 5 m, and the law is re-solved on that very step.
        let d = design(true);
        let mut alg1 = DataGuidedTracker::new(
            "dg-alg1",
            d.clone(),
            DataGuidedConfig {
                dmd: DmdOptions {
                    rho: 0.3,
                    ..DmdOptions::default()
                },
                ..dg_config(4, FeedforwardUpdate::OnResidual { threshold_m: 5.0 })
            },
        )
        .unwrap();
        let mut p = Vector2::new(100.0, 40.0);
        let x = Vector4::new(90.0, 30.0, 0.0, 0.0);
        for k in 0..12 {
            alg1.step(&x, Some(exact(p)));
            if (4..10).contains(&k) {
                assert!(alg1.last_residual_m().unwrap() < 1e-6, "step {k}");
                assert_eq!(alg1.stats().feedforward_updates, 1, "step {k}");
            }
            if k == 10 {
                let want: f64 = Vector2::new(-18.0, 6.0).norm();
                let got = alg1.last_residual_m().unwrap();
                assert!((got - want).abs() < 1e-6, "ℰ = {got}, want {want}");
                assert_eq!(alg1.stats().feedforward_updates, 2);
            }
            p += if k < 9 {
                Vector2::new(12.0, 6.0)
            } else {
                Vector2::new(-6.0, 12.0)
            };
        }
    }

    #[test]
    fn kalman_baseline_converges_on_a_constant_velocity_target() {
        let d = design(true);
        let cfg = KalmanConfig {
            process_noise_psd: 0.01,
            initial_speed_std: 8.0,
        };
        let mut kf = KalmanTracker::new(d.clone(), cfg).unwrap();
        let target = constant_velocity(60);
        let errors = closed_loop(&mut kf, &d.model, &target, |_| true);
        assert!(*errors.last().unwrap() < 0.05, "{:?}", errors.last());
        let v = kf.state_estimate().unwrap();
        assert!((Vector2::new(v[2], v[3]) - Vector2::new(6.0, 3.0)).norm() < 1e-3);
        let bad = KalmanConfig {
            process_noise_psd: 0.0,
            ..cfg
        };
        assert!(KalmanTracker::new(d, bad).is_err());
    }

    #[test]
    fn kalman_weighs_a_measurement_by_its_covariance() {
        // After one prediction from a known state, an update with covariance c moves the
        // position estimate by P⁻(P⁻ + c)⁻¹ times the innovation: less for a larger c.
        let d = design(false);
        let cfg = KalmanConfig {
            process_noise_psd: 0.5,
            initial_speed_std: 8.0,
        };
        let x = Vector4::zeros();
        let moved = |var: f64| {
            let mut kf = KalmanTracker::new(d.clone(), cfg).unwrap();
            kf.step(
                &x,
                Some(Measurement::with_variance(Vector2::zeros(), 1.0).unwrap()),
            );
            kf.step(
                &x,
                Some(Measurement::with_variance(Vector2::new(10.0, 0.0), var).unwrap()),
            );
            kf.target_estimate().unwrap()[0]
        };
        let (tight, loose) = (moved(0.01), moved(100.0));
        assert!(tight > loose, "{tight} {loose}");
        // Closed form for the x axis: P⁻_pp = (1 + 10⁻⁴) + Ts²·64 + q Ts³/3 (the first update's
        // R, the initial speed variance carried one period, the process noise);
        // gain = P⁻_pp / (P⁻_pp + c + 10⁻⁴).
        let (t, q): (f64, f64) = (2.0, 0.5);
        let p_pp = 1.0 + 1e-4 + t * t * 64.0 + q * t.powi(3) / 3.0;
        for (c, got) in [(0.01 + 1e-4, tight), (100.0 + 1e-4, loose)] {
            assert!((got - 10.0 * p_pp / (p_pp + c)).abs() < 1e-9, "{got}");
        }
    }

    #[test]
    fn one_step_servo_is_the_error_feedback_for_a_parked_target() {
        // For an equilibrium reference r = [p; 0] (A r = r) the DARE gives P r = Q r + A_clᵀ P r,
        // so M r = S Bᵀ (I − A_clᵀ)⁻¹ Q r = S Bᵀ P A r = K r: the servo law is u = −K (x − r).
        let d = design(false);
        let r = DVector::from_column_slice(&[120.0, -40.0, 0.0, 0.0]);
        assert!((&d.servo * &r - &d.dare.k * &r).norm() < 1e-9);
        // And through the augmented design with the parked target's operator 𝒜 = I.
        let op =
            LearnedOperator::from_matrix(Observable::Position, DMatrix::identity(2, 2)).unwrap();
        let aug = AugmentedDesign::new(&d, op).unwrap();
        let z = DVector::from_column_slice(&[120.0, -40.0]);
        let x = Vector4::new(100.0, -10.0, 2.0, -1.0);
        let lqr = d.feedback(&(x - Vector4::new(120.0, -40.0, 0.0, 0.0)));
        assert!((aug.servo_control(&d, &x, &z) - lqr).norm() < 1e-9);
        assert!((aug.control(&d, &x, &z) - lqr).norm() < 1e-9);
    }

    #[test]
    fn one_step_servo_lags_a_moving_target_by_the_closed_form_amount() {
        // On a constant-velocity target (velocity v per period Ts) with its exact operator the
        // Stein law tracks perfectly. The constant-reference law of line 8 does not: with
        // r = x − [p_k; v] and M [p; 0] = K [p; 0], r_{k+1} = A_cl r_k + B (M [vTs; v] − K [0; v]),
        // so it settles at r̄ = (I − A_cl)⁻¹ B (M [vTs; v] − K [0; v]).
        let d = design(false);
        let op = LearnedOperator::from_matrix(Observable::Position, jordan_cv_operator()).unwrap();
        let aug = AugmentedDesign::new(&d, op).unwrap();
        let target = constant_velocity(60);
        let mut x = Vector4::new(0.0, -30.0, 0.0, 0.0);
        let mut last = Vector2::zeros();
        for t in &target {
            last = Vector2::new(x[0], x[1]) - t;
            let z = DVector::from_column_slice(t.as_slice());
            x = d.model.step(&x, &aug.servo_control(&d, &x, &z)).state;
        }
        let (a, b) = (d.model.a(), d.model.b());
        let a_cl = &a - &b * &d.dare.k;
        let v = DVector::from_column_slice(&[6.0, 3.0]);
        let vt = DVector::from_column_slice(&[12.0, 6.0, 6.0, 3.0]);
        let zero_v = DVector::from_column_slice(&[0.0, 0.0, v[0], v[1]]);
        let r_bar = (DMatrix::<f64>::identity(4, 4) - a_cl)
            .try_inverse()
            .unwrap()
            * (&b * (&d.servo * vt - &d.dare.k * zero_v));
        let want = Vector2::new(r_bar[0], r_bar[1]);
        assert!((last - want).norm() < 1e-9, "{last} vs {want}");
        // Between perfect tracking and the LQR's 17.6 m lag.
        assert!(want.norm() > 1.0 && want.norm() < 17.0, "{}", want.norm());
    }

    #[test]
    fn too_few_snapshots_are_rejected() {
        assert!(
            DataGuidedTracker::new(
                "dg",
                design(false),
                dg_config(2, FeedforwardUpdate::EveryStep)
            )
            .is_err()
        );
    }
}
