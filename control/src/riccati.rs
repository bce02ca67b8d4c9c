//! The discrete algebraic Riccati equation (DARE) and the LQR gain.
//!
//! P = Q + AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA,  K = (R + BᵀPB)⁻¹ BᵀPA,  u = −K x.
//!
//! Solved by the structure-preserving doubling algorithm (quadratic convergence), then polished
//! with Newton–Kleinman (Hewer) steps until the relative residual is at rounding level.

use nalgebra::DMatrix;

use crate::ControlError;
use crate::linalg::{ensure_finite, ensure_shape, spectral_radius, symmetrize, vec};

/// The stabilising solution of the DARE and the gain it gives.
#[derive(Debug, Clone, PartialEq)]
pub struct DareSolution {
    /// The cost-to-go matrix P (symmetric, positive semi-definite).
    pub p: DMatrix<f64>,
    /// The LQR gain K = S BᵀPA, for u = −K x.
    pub k: DMatrix<f64>,
    /// S = (R + BᵀPB)⁻¹, reused by the feed-forward gain (docs/design.md, "Trackers").
    pub s: DMatrix<f64>,
    /// Spectral radius of A − BK (< 1).
    pub closed_loop_radius: f64,
    /// Relative residual ‖P − (Q + AᵀPA − AᵀPB S BᵀPA)‖_F / ‖P‖_F.
    pub relative_residual: f64,
}

/// Relative residual of a candidate P for the DARE.
pub fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let btp = b.transpose() * p;
    let rhs = match (r + &btp * b).try_inverse() {
        Some(s) => q + a.transpose() * p * a - a.transpose() * btp.transpose() * s * &btp * a,
        None => return f64::INFINITY,
    };
    (p - rhs).norm() / p.norm().max(f64::MIN_POSITIVE)
}

/// Solves the DARE for the stabilising P and returns the LQR gain.
///
/// Errors on shape mismatch, non-finite input, R not positive definite, Q not symmetric positive
/// semi-definite, or when no stabilising solution exists ((A, B) not stabilisable or (A, Q) not
/// detectable).
pub fn solve_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DareSolution, ControlError> {
    let n = a.nrows();
    let m = b.ncols();
    ensure_shape(a, n, n, "A")?;
    ensure_shape(b, n, m, "B")?;
    ensure_shape(q, n, n, "Q")?;
    ensure_shape(r, m, m, "R")?;
    for (mat, what) in [(a, "A"), (b, "B"), (q, "Q"), (r, "R")] {
        ensure_finite(mat, what)?;
    }
    let scale = q.norm().max(r.norm()).max(1.0);
    if (q - q.transpose()).norm() > 1e-12 * scale || (r - r.transpose()).norm() > 1e-12 * scale {
        return Err(ControlError::InvalidParameter {
            name: "Q, R",
            reason: "weights must be symmetric".into(),
        });
    }
    let r_inv = r
        .clone()
        .cholesky()
        .ok_or_else(|| ControlError::InvalidParameter {
            name: "R",
            reason: "must be positive definite".into(),
        })?
        .inverse();
    if q.symmetric_eigenvalues().min() < -1e-12 * scale {
        return Err(ControlError::InvalidParameter {
            name: "Q",
            reason: "must be positive semi-definite".into(),
        });
    }

    let g = symmetrize(&(b * &r_inv * b.transpose()));
    let mut p = doubling(a, &g, q)?;
    if !is_stabilising(a, b, r, &p)? {
        // Doubling finds the stabilising solution when (A, Q) is detectable. Otherwise (e.g.
        // Q = 0 with an unstable A) start Newton–Kleinman from the stabilising gain of a
        // slightly heavier Q; Newton then converges to the stabilising solution for the true Q.
        let eps = 1e-6 * scale;
        p = doubling(a, &g, &(q + DMatrix::<f64>::identity(n, n) * eps))?;
    }
    // Newton–Kleinman (Hewer) steps: with K from P, solve P' = A_clᵀ P' A_cl + Q + KᵀRK.
    for _ in 0..50 {
        let residual = dare_residual(a, b, q, r, &p);
        if residual <= 1e-14 {
            break;
        }
        let (_, k) = gain(a, b, r, &p)?;
        let acl = a - b * &k;
        let p_new = solve_discrete_lyapunov(&acl, &(q + k.transpose() * r * &k))?;
        if dare_residual(a, b, q, r, &p_new) >= residual {
            break;
        }
        p = p_new;
    }
    let (s, k) = gain(a, b, r, &p)?;
    let closed_loop_radius = spectral_radius(&(a - b * &k))?;
    if closed_loop_radius >= 1.0 {
        return Err(ControlError::Riccati(format!(
            "solution is not stabilising (closed-loop spectral radius {closed_loop_radius})"
        )));
    }
    let relative_residual = dare_residual(a, b, q, r, &p);
    Ok(DareSolution {
        p,
        k,
        s,
        closed_loop_radius,
        relative_residual,
    })
}

/// Structure-preserving doubling: A_{k+1} = A_k W⁻¹ A_k, G_{k+1} = G_k + A_k W⁻¹ G_k A_kᵀ,
/// H_{k+1} = H_k + A_kᵀ H_k W⁻¹ A_k with W = I + G_k H_k, G_0 = B R⁻¹ Bᵀ, H_0 = Q; H_k → P.
fn doubling(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let eye = DMatrix::<f64>::identity(a.nrows(), a.nrows());
    let (mut ak, mut gk, mut hk) = (a.clone(), g.clone(), q.clone());
    for _ in 0..100 {
        let w_inv = (&eye + &gk * &hk)
            .try_inverse()
            .ok_or(ControlError::Riccati(
                "doubling step hit a singular matrix".into(),
            ))?;
        let a_next = &ak * &w_inv * &ak;
        let g_next = symmetrize(&(&gk + &ak * &w_inv * &gk * ak.transpose()));
        let h_next = symmetrize(&(&hk + ak.transpose() * &hk * &w_inv * &ak));
        let change = (&h_next - &hk).norm();
        (ak, gk, hk) = (a_next, g_next, h_next);
        ensure_finite(&hk, "Riccati iterate").map_err(|_| {
            ControlError::Riccati("iteration diverged: (A, B) not stabilisable?".into())
        })?;
        if change <= 1e-15 * hk.norm().max(1.0) {
            return Ok(hk);
        }
    }
    Err(ControlError::Riccati(
        "doubling did not converge: (A, B) not stabilisable or (A, Q) not detectable".into(),
    ))
}

fn is_stabilising(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<bool, ControlError> {
    let (_, k) = gain(a, b, r, p)?;
    Ok(spectral_radius(&(a - b * k))? < 1.0)
}

/// S = (R + BᵀPB)⁻¹ and K = S BᵀPA.
fn gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), ControlError> {
    let btp = b.transpose() * p;
    let s = symmetrize(
        &(r + &btp * b)
            .try_inverse()
            .ok_or(ControlError::Singular("R + BᵀPB"))?,
    );
    let k = &s * btp * a;
    Ok((s, k))
}

/// Solves X = Mᵀ X M + C for symmetric X (discrete Lyapunov), via vec: (I − Mᵀ⊗Mᵀ) vec X = vec C.
fn solve_discrete_lyapunov(
    m: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let n = m.nrows();
    let mt = m.transpose();
    let lhs = DMatrix::<f64>::identity(n * n, n * n) - mt.kronecker(&mt);
    let x = lhs
        .lu()
        .solve(&vec(c))
        .ok_or(ControlError::Singular("discrete Lyapunov equation"))?;
    Ok(symmetrize(&DMatrix::from_column_slice(n, n, x.as_slice())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::uav::UavModel;

    fn m(rows: usize, cols: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(rows, cols, v)
    }

    /// Scalar DARE: b²p² + (r(1 − a²) − q b²) p − q r = 0, positive root.
    fn scalar_dare(a: f64, b: f64, q: f64, r: f64) -> f64 {
        let lin = r * (1.0 - a * a) - q * b * b;
        (-lin + (lin * lin + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b)
    }

    #[test]
    fn scalar_unit_case_is_the_golden_ratio() {
        let sol = solve_dare(
            &m(1, 1, &[1.0]),
            &m(1, 1, &[1.0]),
            &m(1, 1, &[1.0]),
            &m(1, 1, &[1.0]),
        )
        .unwrap();
        let phi = (1.0 + 5f64.sqrt()) / 2.0;
        assert!((sol.p[(0, 0)] - phi).abs() < 1e-13);
        // K = p/(1 + p) = 1/φ; closed loop 1 − K = 1/φ².
        assert!((sol.k[(0, 0)] - 1.0 / phi).abs() < 1e-13);
        assert!((sol.closed_loop_radius - 1.0 / (phi * phi)).abs() < 1e-13);
    }

    #[test]
    fn unstable_scalar_with_zero_state_weight_needs_minimum_energy() {
        // q = 0, a > 1: P = r (a² − 1)/b², the minimum-energy stabilising solution.
        let (a, b, r) = (1.5, 0.7, 2.0);
        let sol = solve_dare(
            &m(1, 1, &[a]),
            &m(1, 1, &[b]),
            &m(1, 1, &[0.0]),
            &m(1, 1, &[r]),
        )
        .unwrap();
        assert!((sol.p[(0, 0)] - r * (a * a - 1.0) / (b * b)).abs() < 1e-12);
        // Closed loop mirrors the unstable pole: 1/a.
        assert!((sol.closed_loop_radius - 1.0 / a).abs() < 1e-12);
    }

    #[test]
    fn decoupled_system_is_solved_channel_by_channel() {
        let (a1, a2, b1, b2, q1, q2, r1, r2) = (0.9, 1.2, 1.0, 0.5, 2.0, 1.0, 0.3, 4.0);
        let sol = solve_dare(
            &m(2, 2, &[a1, 0.0, 0.0, a2]),
            &m(2, 2, &[b1, 0.0, 0.0, b2]),
            &m(2, 2, &[q1, 0.0, 0.0, q2]),
            &m(2, 2, &[r1, 0.0, 0.0, r2]),
        )
        .unwrap();
        assert!((sol.p[(0, 0)] - scalar_dare(a1, b1, q1, r1)).abs() < 1e-12);
        assert!((sol.p[(1, 1)] - scalar_dare(a2, b2, q2, r2)).abs() < 1e-12);
        assert!(sol.p[(0, 1)].abs() < 1e-14);
        assert!(sol.relative_residual <= 1e-10);
    }

    #[test]
    fn coupled_textbook_case_matches_scipy() {
        // MATLAB's dare() documentation example; reference from
        // scipy.linalg.solve_discrete_are (SciPy 1.x, computed outside this code base).
        let a = m(2, 2, &[-0.9, -0.3, 0.7, 0.1]);
        let b = m(2, 1, &[1.0, 1.0]);
        let q = m(2, 2, &[1.0, 0.0, 0.0, 3.0]);
        let r = m(1, 1, &[0.1]);
        let sol = solve_dare(&a, &b, &q, &r).unwrap();
        let want = m(2, 2, &SCIPY_MATLAB_EXAMPLE_P);
        assert!((&sol.p - &want).norm() < 1e-9, "P = {}", sol.p);
        assert!(sol.relative_residual <= 1e-10);
        assert!(sol.closed_loop_radius < 1.0);
    }

    #[test]
    fn uav_model_gain_is_stabilising_and_matches_scipy() {
        // The dissertation's model: Ts = 2 s, Q = diag(1, 1, 0.1, 0.1), R = 0.5 I.
        let uav = UavModel::new(2.0, f64::INFINITY, f64::INFINITY).unwrap();
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[1.0, 1.0, 0.1, 0.1]));
        let r = DMatrix::identity(2, 2) * 0.5;
        let sol = solve_dare(&uav.a(), &uav.b(), &q, &r).unwrap();
        assert!(sol.relative_residual <= 1e-10, "{}", sol.relative_residual);
        // ρ(A − BK) from scipy's gain (docs/design.md, "Reference numbers", rounds it to 0.21).
        assert!(
            (sol.closed_loop_radius - 0.207_836_208_780_356_63).abs() < 1e-9,
            "{}",
            sol.closed_loop_radius
        );
        // Axes decouple: P is the 2×2 solution of one axis replicated.
        let want = m(2, 2, &SCIPY_UAV_AXIS_P);
        for (i, j) in [(0, 0), (0, 2), (2, 0), (2, 2)] {
            assert!((sol.p[(i, j)] - want[(i / 2, j / 2)]).abs() < 1e-9);
            assert!((sol.p[(i + 1, j + 1)] - want[(i / 2, j / 2)]).abs() < 1e-9);
        }
    }

    #[test]
    fn unstabilisable_pair_is_an_error() {
        // An unstable mode that B cannot reach.
        let err = solve_dare(
            &m(2, 2, &[2.0, 0.0, 0.0, 0.5]),
            &m(2, 1, &[0.0, 1.0]),
            &DMatrix::identity(2, 2),
            &m(1, 1, &[1.0]),
        );
        assert!(matches!(err, Err(ControlError::Riccati(_))), "{err:?}");
    }

    #[test]
    fn bad_weights_are_errors() {
        let a = DMatrix::identity(1, 1);
        assert!(solve_dare(&a, &a, &a, &m(1, 1, &[0.0])).is_err());
        assert!(solve_dare(&a, &a, &m(1, 1, &[-1.0]), &a).is_err());
        assert!(solve_dare(&a, &a, &m(1, 1, &[f64::NAN]), &a).is_err());
        assert!(solve_dare(&a, &m(2, 1, &[1.0, 1.0]), &a, &a).is_err());
    }

    /// scipy.linalg.solve_discrete_are for A = [[-0.9, -0.3], [0.7, 0.1]], B = [1; 1],
    /// Q = diag(1, 3), R = 0.1 (row-major).
    const SCIPY_MATLAB_EXAMPLE_P: [f64; 4] = [
        4.768663094705029,
        0.9438279297536298,
        0.9438279297536298,
        3.2369293926573794,
    ];

    /// scipy.linalg.solve_discrete_are for one axis of (2.1): A = [[1, 2], [0, 1]], B = [2; 2],
    /// Q = diag(1, 0.1), R = 0.5 (row-major).
    const SCIPY_UAV_AXIS_P: [f64; 4] = [
        1.3138171383183952,
        0.3872983346207427,
        0.3872983346207427,
        0.6803800447130652,
    ];
}
