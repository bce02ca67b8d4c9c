//! The quadratic basis v̄ of (4.11) and the packing Θ(H) of a symmetric H into its parameters.

use nalgebra::{DMatrix, DVector};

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
