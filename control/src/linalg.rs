//! Small linear-algebra helpers shared by the solvers: eigenvalues, spectral radius, checks.

use nalgebra::{Complex, DMatrix};

use crate::ControlError;

/// Eigenvalues of a square real matrix as complex numbers, via the real Schur form.
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, ControlError> {
    if !m.is_square() {
        return Err(ControlError::Dimension(format!(
            "eigenvalues of a {}x{} matrix",
            m.nrows(),
            m.ncols()
        )));
    }
    ensure_finite(m, "matrix whose eigenvalues are wanted")?;
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    let schur = m
        .clone()
        .try_schur(1e-15, 10_000)
        .ok_or(ControlError::Singular(
            "Schur decomposition did not converge",
        ))?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Spectral radius max |λ_i| of a square real matrix.
pub fn spectral_radius(m: &DMatrix<f64>) -> Result<f64, ControlError> {
    Ok(eigenvalues(m)?.iter().map(|l| l.norm()).fold(0.0, f64::max))
}

/// Errors with [`ControlError::NonFinite`] when any entry is NaN or infinite.
pub fn ensure_finite(m: &DMatrix<f64>, what: &'static str) -> Result<(), ControlError> {
    if m.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ControlError::NonFinite(what))
    }
}

/// Errors unless `m` has the given shape.
pub fn ensure_shape(
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
    what: &str,
) -> Result<(), ControlError> {
    if m.shape() == (rows, cols) {
        Ok(())
    } else {
        Err(ControlError::Dimension(format!(
            "{what} is {}x{}, expected {rows}x{cols}",
            m.nrows(),
            m.ncols()
        )))
    }
}

/// Column-major vectorisation vec(M), the convention of the Kronecker identities used here:
/// vec(M X N) = (Nᵀ ⊗ M) vec(X).
pub fn vec(m: &DMatrix<f64>) -> nalgebra::DVector<f64> {
    nalgebra::DVector::from_column_slice(m.as_slice())
}

/// (M + Mᵀ)/2.
pub fn symmetrize(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_has_unit_complex_eigenvalues() {
        let (s, c) = 0.3f64.sin_cos();
        let r = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
        let mut eig = eigenvalues(&r).unwrap();
        eig.sort_by(|a, b| a.im.total_cmp(&b.im));
        assert!((eig[0] - Complex::new(c, -s)).norm() < 1e-14);
        assert!((eig[1] - Complex::new(c, s)).norm() < 1e-14);
        assert!((spectral_radius(&(r * 0.9)).unwrap() - 0.9).abs() < 1e-14);
    }

    #[test]
    fn triangular_eigenvalues_are_the_diagonal() {
        let m = DMatrix::from_row_slice(3, 3, &[2.0, 5.0, 1.0, 0.0, -3.0, 4.0, 0.0, 0.0, 0.5]);
        let mut eig: Vec<f64> = eigenvalues(&m).unwrap().iter().map(|l| l.re).collect();
        eig.sort_by(f64::total_cmp);
        for (got, want) in eig.iter().zip([-3.0, 0.5, 2.0]) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn non_finite_input_is_an_error() {
        let m = DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, 0.0, 1.0]);
        assert!(matches!(
            spectral_radius(&m),
            Err(ControlError::NonFinite(_))
        ));
    }
}
