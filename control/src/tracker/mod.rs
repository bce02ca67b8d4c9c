//! Trackers behind one trait: each step a tracker gets the UAV's state and this step's target
//! measurement (or none — a gap) and returns the acceleration command. One file per tracker:
//!
//! - [`lqr`]: [`LqrTracker`], the dissertation's baseline, u = −K (x − [ȳ; 0]) on the latest
//!   measurement, held through gaps;
//! - [`kalman`]: [`KalmanTracker`], a constant-velocity Kalman filter (predicting through gaps)
//!   and u = −K (x − [p̂; v̂]) — what practitioners use;
//! - [`imm`]: [`ImmTracker`], the interacting-multiple-model filter (constant velocity and
//!   coordinated turns) with the same LQR;
//! - [`augmented`]: [`AugmentedDesign`], the augmented LQR of Section 3.6 for one learned
//!   operator (L, F, P12, K_ff) and its two feed-forward laws;
//! - [`data_guided`]: [`DataGuidedTracker`], that design driven by an operator learned online
//!   from the measurements (docs/design.md, "Trackers"), with Algorithm 1 or 2 deciding when the
//!   feed-forward is re-solved. It behaves exactly as the LQR baseline until it has m snapshots.
//!
//! All of them share one [`LqrDesign`]: the model (2.1), the weights and the DARE solution.

pub mod augmented;
pub mod data_guided;
pub mod imm;
pub mod kalman;
pub mod lqr;

use nalgebra::{DMatrix, DVector, Matrix2, Matrix4, Vector2, Vector4};

pub use augmented::{AugmentedDesign, FeedforwardLaw};
pub use data_guided::{
    Adoption, Agreed, DataGuidedConfig, DataGuidedStats, DataGuidedTracker, FeedforwardUpdate,
};
pub use imm::{ImmConfig, ImmTracker};
pub use kalman::{KalmanConfig, KalmanTracker};
pub use lqr::LqrTracker;

use crate::ControlError;
use crate::measurement::Measurement;
use crate::riccati::{DareSolution, solve_dare};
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

#[cfg(test)]
mod tests;
