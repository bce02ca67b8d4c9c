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
//! Conventions (docs/design.md, "Q-learning"): the basis is the upper triangle of v vᵀ, row-major; Θ(H) holds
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
//! model-free variant of docs/design.md, "Q-learning", p = 21), or [e; z] with the target operator learned by
//! an online DMD (p = 36), where the optimal gain is unique. The cost weighs the UAV's error
//! with the design's Q and R; the exploration is a seeded stream of its own. Under sensor noise
//! the LSTD-Q estimator ([`QEstimator::Lstd`]) replaces the printed RLS, whose regression is
//! biased by noise in the next state.
//!
//! Files: [`basis`] (the quadratic basis and Θ), [`learner`] (the policy iteration itself),
//! `exploration` (the seeded exploration stream), [`tracker`] (Algorithm 3 in the loop) and
//! [`reference`] (the optimal gains K* the learner is measured against).

pub mod basis;
mod exploration;
pub mod learner;
pub mod reference;
pub mod tracker;

pub use basis::{parameter_count, quadratic_basis, theta_of, unpack_theta};
use exploration::Exploration;
pub use learner::{
    DivergenceReason, PolicyIteration, QEstimator, QLearningConfig, QLearningStatus,
};
pub use reference::{discounted_augmented_gain, discounted_lqr};
pub use tracker::{LearnerState, QLearningTracker, QLearningTrackerConfig};

#[cfg(test)]
mod tests;
