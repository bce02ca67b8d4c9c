//! The UAV's planar motion model: a double integrator at fixed altitude, eq. (2.1).
//!
//! State x = [p_x, p_y, v_x, v_y] (metres, m/s, ENU), input u = planar acceleration (m/s²):
//! x_{k+1} = A x_k + B u_k with A = [[I, Ts I], [0, I]], B = [[Ts²/2 I], [Ts I]].
//! Saturation: each acceleration component is limited to |u_i| ≤ ū, and the speed after the step
//! to ‖v_{k+1}‖ ≤ v̄_a. The applied input is always one that (2.1) maps to the returned state, so
//! logged inputs and states stay consistent.

use nalgebra::{DMatrix, Vector2, Vector4};

use crate::ControlError;

/// Parameters of the double integrator (2.1) and its limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavModel {
    /// Control period Ts in seconds.
    pub ts_s: f64,
    /// Maximum absolute acceleration per axis ū (m/s²); `f64::INFINITY` disables the limit.
    pub max_accel_mps2: f64,
    /// Maximum planar speed v̄_a (m/s); `f64::INFINITY` disables the limit.
    pub max_speed_mps: f64,
}

/// The result of one step of the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavStep {
    /// State after the step.
    pub state: Vector4<f64>,
    /// The acceleration actually applied (after saturation).
    pub applied_accel: Vector2<f64>,
    /// The per-axis acceleration limit cut the command.
    pub accel_saturated: bool,
    /// The speed limit cut the command.
    pub speed_saturated: bool,
}

impl UavModel {
    /// A model with period `ts_s` and the given limits (use `f64::INFINITY` for none).
    pub fn new(ts_s: f64, max_accel_mps2: f64, max_speed_mps: f64) -> Result<Self, ControlError> {
        if !(ts_s.is_finite() && ts_s > 0.0) {
            return Err(ControlError::InvalidParameter {
                name: "ts",
                reason: format!(
                    "the control period must be a positive number of seconds, got {ts_s}"
                ),
            });
        }
        for (name, v) in [("max_accel", max_accel_mps2), ("max_speed", max_speed_mps)] {
            if v.is_nan() || v <= 0.0 {
                return Err(ControlError::InvalidParameter {
                    name,
                    reason: format!("must be positive (or infinite for no limit), got {v}"),
                });
            }
        }
        Ok(Self {
            ts_s,
            max_accel_mps2,
            max_speed_mps,
        })
    }

    /// The state matrix A of (2.1), 4×4.
    pub fn a(&self) -> DMatrix<f64> {
        let t = self.ts_s;
        DMatrix::from_row_slice(
            4,
            4,
            &[
                1.0, 0.0, t, 0.0, //
                0.0, 1.0, 0.0, t, //
                0.0, 0.0, 1.0, 0.0, //
                0.0, 0.0, 0.0, 1.0,
            ],
        )
    }

    /// The input matrix B of (2.1), 4×2.
    pub fn b(&self) -> DMatrix<f64> {
        let t = self.ts_s;
        let h = t * t / 2.0;
        DMatrix::from_row_slice(4, 2, &[h, 0.0, 0.0, h, t, 0.0, 0.0, t])
    }

    /// Advances (2.1) by one period without any saturation.
    pub fn propagate(&self, x: &Vector4<f64>, u: &Vector2<f64>) -> Vector4<f64> {
        let t = self.ts_s;
        let p = Vector2::new(x[0], x[1]);
        let v = Vector2::new(x[2], x[3]);
        let p1 = p + v * t + u * (t * t / 2.0);
        let v1 = v + u * t;
        Vector4::new(p1[0], p1[1], v1[0], v1[1])
    }

    /// Advances (2.1) by one period with the command saturated.
    ///
    /// The acceleration is first clipped per axis. If the resulting velocity is too fast, it is
    /// projected onto the speed disc (so the UAV can still turn at full speed) and the input that
    /// reaches it is used, clipped per axis again; in the rare case that this second clip leaves
    /// the speed above the limit, the input is scaled back along itself until the speed is at the
    /// limit. Assumes the current speed is within the limit (the caller's start states are).
    pub fn step(&self, x: &Vector4<f64>, u_cmd: &Vector2<f64>) -> UavStep {
        let t = self.ts_s;
        let v = Vector2::new(x[2], x[3]);
        let clip = |u: Vector2<f64>| u.map(|c| c.clamp(-self.max_accel_mps2, self.max_accel_mps2));
        let mut u = clip(*u_cmd);
        let accel_saturated = u != *u_cmd;
        let mut speed_saturated = false;
        let vmax = self.max_speed_mps;
        if (v + u * t).norm() > vmax {
            speed_saturated = true;
            let v1 = v + u * t;
            let v_proj = v1 * (vmax / v1.norm());
            u = clip((v_proj - v) / t);
            if (v + u * t).norm() > vmax {
                // Largest α in [0, 1] with ‖v + α t u‖ = vmax: a quadratic in α.
                let d = u * t;
                let (qa, qb, qc) = (d.dot(&d), 2.0 * v.dot(&d), v.dot(&v) - vmax * vmax);
                let disc = (qb * qb - 4.0 * qa * qc).max(0.0);
                let alpha = ((-qb + disc.sqrt()) / (2.0 * qa)).clamp(0.0, 1.0);
                u *= alpha;
            }
        }
        UavStep {
            state: self.propagate(x, &u),
            applied_accel: u,
            accel_saturated,
            speed_saturated,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrices_match_the_closed_form_propagation() {
        let m = UavModel::new(2.0, f64::INFINITY, f64::INFINITY).unwrap();
        let x = Vector4::new(1.0, -2.0, 3.0, 0.5);
        let u = Vector2::new(0.25, -1.0);
        let via_matrices = m.a() * nalgebra::DVector::from_column_slice(x.as_slice())
            + m.b() * nalgebra::DVector::from_column_slice(u.as_slice());
        // By hand: p + v t + u t²/2, v + u t with t = 2.
        let by_hand = [1.0 + 6.0 + 0.5, -2.0 + 1.0 - 2.0, 3.0 + 0.5, 0.5 - 2.0];
        for i in 0..4 {
            assert!((via_matrices[i] - by_hand[i]).abs() < 1e-15);
            assert!((m.propagate(&x, &u)[i] - by_hand[i]).abs() < 1e-15);
        }
    }

    #[test]
    fn acceleration_is_clipped_per_axis() {
        let m = UavModel::new(1.0, 2.0, f64::INFINITY).unwrap();
        let s = m.step(&Vector4::zeros(), &Vector2::new(5.0, -0.5));
        assert_eq!(s.applied_accel, Vector2::new(2.0, -0.5));
        assert!(s.accel_saturated && !s.speed_saturated);
    }

    #[test]
    fn speed_limit_holds_and_allows_turning() {
        let m = UavModel::new(2.0, 3.0, 10.0).unwrap();
        // Flying east at full speed, commanded north: must turn, not freeze.
        let s = m.step(&Vector4::new(0.0, 0.0, 10.0, 0.0), &Vector2::new(0.0, 3.0));
        let v1 = Vector2::new(s.state[2], s.state[3]);
        assert!(s.speed_saturated);
        assert!(v1.norm() <= 10.0 + 1e-12);
        assert!(v1[1] > 4.0, "the UAV turned north: {v1}");
        // A grid of states and commands never breaks either limit.
        for i in 0..20 {
            for j in 0..20 {
                let ang = i as f64 * 0.314;
                let speed = j as f64 * 0.5;
                let x = Vector4::new(0.0, 0.0, speed * ang.cos(), speed * ang.sin());
                let u = Vector2::new(50.0 * (ang * 3.0).cos(), -40.0 * (ang * 2.0).sin());
                let s = m.step(&x, &u);
                assert!(Vector2::new(s.state[2], s.state[3]).norm() <= 10.0 + 1e-9);
                assert!(s.applied_accel.amax() <= 3.0 + 1e-12);
                // The applied input reproduces the state exactly through (2.1).
                assert!((m.propagate(&x, &s.applied_accel) - s.state).norm() < 1e-12);
            }
        }
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        assert!(UavModel::new(0.0, 1.0, 1.0).is_err());
        assert!(UavModel::new(f64::NAN, 1.0, 1.0).is_err());
        assert!(UavModel::new(1.0, -1.0, 1.0).is_err());
        assert!(UavModel::new(1.0, 1.0, f64::NAN).is_err());
    }
}
