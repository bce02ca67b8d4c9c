//! The optimal gains K* the learner is compared with: the discounted DARE gain, and on [e; z]
//! the discounted augmented-LQR gain (docs/design.md, "Q-learning").

use nalgebra::DMatrix;

use crate::ControlError;
use crate::riccati::solve_dare;
use crate::stein::solve_stein;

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

/// K* = −[K, K_ff] on s = [e; z] (u = K* s) for the augmented system (docs/design.md, "Trackers")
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
