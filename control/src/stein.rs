//! The Stein equation X = M X N + C (a discrete Sylvester equation).
//!
//! The data-guided tracker's feed-forward block solves P12 = A_clᵀ (P F + P12 𝒜), i.e.
//! M = A_clᵀ, N = 𝒜, C = A_clᵀ P F (docs/design.md, "Trackers"). In vec form
//! (I − Nᵀ ⊗ M) vec X = vec C, uniquely solvable iff λ_i(M) λ_j(N) ≠ 1 for all i, j — in
//! particular whenever ρ(M) ρ(N) < 1.

use nalgebra::DMatrix;

use crate::ControlError;
use crate::linalg::{ensure_finite, ensure_shape, vec};

/// Solves X = M X N + C for X (n×p), with M n×n and N p×p.
pub fn solve_stein(
    m: &DMatrix<f64>,
    n: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let (rows, cols) = c.shape();
    ensure_shape(m, rows, rows, "M")?;
    ensure_shape(n, cols, cols, "N")?;
    for (mat, what) in [(m, "M"), (n, "N"), (c, "C")] {
        ensure_finite(mat, what)?;
    }
    let lhs = DMatrix::<f64>::identity(rows * cols, rows * cols) - n.transpose().kronecker(m);
    let x = lhs.lu().solve(&vec(c)).ok_or(ControlError::Singular(
        "Stein equation (some λ(M) λ(N) = 1)",
    ))?;
    let x = DMatrix::from_column_slice(rows, cols, x.as_slice());
    ensure_finite(&x, "Stein solution")?;
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_case_is_the_geometric_series() {
        // x = m x n + c  =>  x = c / (1 − m n).
        let x = solve_stein(
            &DMatrix::from_element(1, 1, 0.5),
            &DMatrix::from_element(1, 1, 0.8),
            &DMatrix::from_element(1, 1, 3.0),
        )
        .unwrap();
        assert!((x[(0, 0)] - 3.0 / (1.0 - 0.4)).abs() < 1e-14);
    }

    #[test]
    fn rectangular_case_matches_the_series_sum() {
        // X = Σ_k M^k C N^k converges when ρ(M) ρ(N) < 1; compare with a long partial sum.
        let m = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.3, 0.1, 0.0, 0.2, -0.1, 0.2, 0.1, 0.0, 0.0, 0.05, 0.1, 0.1, 0.2, 0.0, -0.1, 0.3,
            ],
        );
        let (s, co) = 0.08f64.sin_cos();
        let n = DMatrix::from_row_slice(2, 2, &[0.99 * co, -0.99 * s, 0.99 * s, 0.99 * co]);
        let c = DMatrix::from_row_slice(4, 2, &[1.0, 2.0, -1.0, 0.5, 0.0, 3.0, 4.0, -2.0]);
        let x = solve_stein(&m, &n, &c).unwrap();
        let mut sum = DMatrix::zeros(4, 2);
        let mut term = c.clone();
        for _ in 0..400 {
            sum += &term;
            term = &m * term * &n;
        }
        assert!((&x - &sum).norm() < 1e-12 * sum.norm());
        // And the equation itself.
        assert!((&x - (&m * &x * &n + &c)).norm() < 1e-12);
    }

    #[test]
    fn resonant_case_is_singular() {
        let one = DMatrix::from_element(1, 1, 1.0);
        assert!(matches!(
            solve_stein(&one, &one, &one),
            Err(ControlError::Singular(_))
        ));
    }
}
