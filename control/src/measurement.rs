//! What a tracker consumes each step: a measured planar target position with its covariance, or
//! nothing (a gap).
//!
//! A [`Measurement`] can only be made through [`Measurement::new`], which refuses non-finite
//! values and covariances that are not symmetric positive semi-definite. So a tracker never sees
//! a NaN: whoever produces measurements turns a refusal into a gap (and says why).

use nalgebra::{Matrix2, Vector2};

/// Why a would-be measurement was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
pub enum InvalidMeasurement {
    /// The position holds NaN or infinity.
    #[error("the measured position is not finite")]
    NonFinitePosition,
    /// The covariance holds NaN or infinity.
    #[error("the measurement covariance is not finite")]
    NonFiniteCovariance,
    /// The covariance is not symmetric positive semi-definite.
    #[error("the measurement covariance is not symmetric positive semi-definite")]
    NotPositiveSemidefinite,
}

impl InvalidMeasurement {
    /// A short snake_case name for logs and CSV columns.
    pub fn name(self) -> &'static str {
        match self {
            InvalidMeasurement::NonFinitePosition => "non_finite_position",
            InvalidMeasurement::NonFiniteCovariance => "non_finite_covariance",
            InvalidMeasurement::NotPositiveSemidefinite => "bad_covariance",
        }
    }
}

/// A measured target position [east, north] (m) and its covariance (m²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    position_m: Vector2<f64>,
    covariance_m2: Matrix2<f64>,
}

impl Measurement {
    /// A measurement, if `position_m` is finite and `covariance_m2` is a finite, symmetric,
    /// positive semi-definite matrix (symmetry and definiteness to a relative 1e-9).
    pub fn new(
        position_m: Vector2<f64>,
        covariance_m2: Matrix2<f64>,
    ) -> Result<Self, InvalidMeasurement> {
        if !position_m.iter().all(|v| v.is_finite()) {
            return Err(InvalidMeasurement::NonFinitePosition);
        }
        if !covariance_m2.iter().all(|v| v.is_finite()) {
            return Err(InvalidMeasurement::NonFiniteCovariance);
        }
        let c = &covariance_m2;
        let scale = c.abs().max().max(f64::MIN_POSITIVE);
        let tol = 1e-9 * scale;
        let symmetric = (c[(0, 1)] - c[(1, 0)]).abs() <= tol;
        // A symmetric 2×2 matrix is PSD iff both diagonal entries and the determinant are ≥ 0.
        let det = c[(0, 0)] * c[(1, 1)] - c[(0, 1)] * c[(1, 0)];
        if !symmetric || c[(0, 0)] < -tol || c[(1, 1)] < -tol || det < -tol * scale {
            return Err(InvalidMeasurement::NotPositiveSemidefinite);
        }
        Ok(Self {
            position_m,
            covariance_m2,
        })
    }

    /// A measurement with covariance σ² I, `variance_m2` = σ² per axis.
    pub fn with_variance(
        position_m: Vector2<f64>,
        variance_m2: f64,
    ) -> Result<Self, InvalidMeasurement> {
        Self::new(position_m, Matrix2::identity() * variance_m2)
    }

    /// The measured planar position [east, north] (m).
    pub fn position_m(&self) -> Vector2<f64> {
        self.position_m
    }

    /// The covariance of [`Measurement::position_m`] (m²).
    pub fn covariance_m2(&self) -> Matrix2<f64> {
        self.covariance_m2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_finite_positions_and_psd_covariances_make_measurements() {
        let p = Vector2::new(3.0, -4.0);
        let m = Measurement::with_variance(p, 2.0).unwrap();
        assert_eq!(m.position_m(), p);
        assert_eq!(m.covariance_m2(), Matrix2::identity() * 2.0);
        assert!(
            Measurement::with_variance(p, 0.0).is_ok(),
            "exact is allowed"
        );
        assert_eq!(
            Measurement::with_variance(Vector2::new(f64::NAN, 0.0), 1.0),
            Err(InvalidMeasurement::NonFinitePosition)
        );
        assert_eq!(
            Measurement::with_variance(Vector2::new(0.0, f64::INFINITY), 1.0),
            Err(InvalidMeasurement::NonFinitePosition)
        );
        assert_eq!(
            Measurement::with_variance(p, f64::NAN),
            Err(InvalidMeasurement::NonFiniteCovariance)
        );
        assert_eq!(
            Measurement::with_variance(p, -1.0),
            Err(InvalidMeasurement::NotPositiveSemidefinite)
        );
        // Symmetric with positive diagonal but det = 1·1 − 2·2 < 0: indefinite.
        let indefinite = Matrix2::new(1.0, 2.0, 2.0, 1.0);
        assert_eq!(
            Measurement::new(p, indefinite),
            Err(InvalidMeasurement::NotPositiveSemidefinite)
        );
        let asymmetric = Matrix2::new(1.0, 0.5, 0.0, 1.0);
        assert_eq!(
            Measurement::new(p, asymmetric),
            Err(InvalidMeasurement::NotPositiveSemidefinite)
        );
        // Rank one (a line of uncertainty) is PSD.
        assert!(Measurement::new(p, Matrix2::new(1.0, 1.0, 1.0, 1.0)).is_ok());
    }
}
