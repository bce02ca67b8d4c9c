//! The constant-velocity Kalman-filter baseline: a white-noise-acceleration model predicting
//! through gaps, and the shared LQR on the filtered state.

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

use super::{LqrDesign, Tracker};
use crate::ControlError;
use crate::measurement::Measurement;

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
