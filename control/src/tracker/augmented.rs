//! The augmented LQR for one learned operator (docs/design.md, "Trackers"; eqs. (3.21)–(3.23)):
//! the reference map L, the mismatch F = A L − L 𝒜, the Stein block P12 and the feed-forward
//! gain K_ff, and the two laws that turn them into a command.

use nalgebra::{DMatrix, DVector, Vector2, Vector4};

use super::LqrDesign;
use crate::ControlError;
use crate::dmd::LearnedOperator;
use crate::stein::solve_stein;

/// The augmented-LQR quantities for one learned operator (docs/design.md, "Trackers"; eqs.
/// (3.21)–(3.23)).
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
    /// equation (docs/design.md, "Trackers").
    #[default]
    Stein,
    /// Algorithm 2's line 8: the constant-reference servo law on the model's one-step
    /// prediction, u = −K x + M L 𝒜 z ([`AugmentedDesign::servo_control`]).
    OneStepServo,
}
