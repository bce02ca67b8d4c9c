//! The interacting multiple model (IMM) filter of Bar-Shalom, Li & Kirubarajan (*Estimation with
//! Applications to Tracking and Navigation*, 2001, §11.6): a constant-velocity model and two
//! coordinated-turn models of fixed turn rate ±ω, mixed by a Markov chain over the modes, and the
//! LQR of the other trackers fed with the combined estimate — what a practitioner would put
//! against a manoeuvring target.
//!
//! State [p_x, p_y, v_x, v_y] in every mode. The coordinated turn at rate ω over a period T
//! (§11.7.1) is
//!
//! ```text
//! F_ct(ω) = [1 0  s/ω      −(1−c)/ω]
//!           [0 1  (1−c)/ω   s/ω    ]      s = sin ωT, c = cos ωT,
//!           [0 0  c        −s      ]
//!           [0 0  s         c      ]
//! ```
//!
//! which carries a point on a circle of turn rate ω exactly along it; as ω → 0 it tends to the
//! constant-velocity F. Every mode uses the white-noise-acceleration process covariance of the
//! Kalman baseline.
//!
//! One cycle (§11.6.6): mixing probabilities μ_{i|j} = p_ij μ_i / c̄_j with c̄_j = Σ_i p_ij μ_i;
//! mixed initial conditions per mode; a Kalman predict and update per mode; the mode
//! probabilities μ_j ∝ Λ_j c̄_j with Λ_j the Gaussian likelihood of the innovation; and the
//! moment-matched combination x̂ = Σ μ_j x̂_j. Without a measurement the modes only predict and
//! μ_j = c̄_j.

use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector4};

use super::kalman::white_noise_acceleration_cov;
use super::{LqrDesign, Tracker};
use crate::ControlError;
use crate::measurement::Measurement;

/// The modes: constant velocity, turning left (+ω), turning right (−ω).
pub const MODES: usize = 3;

/// Tuning of the IMM filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImmConfig {
    /// Spectral density q of the white-noise acceleration in every mode (m²/s³).
    pub process_noise_psd: f64,
    /// |ω| of the two coordinated-turn modes (rad/s).
    pub turn_rate_rad_s: f64,
    /// Probability of leaving a mode from one period to the next (split evenly between the
    /// other two).
    pub switch_probability: f64,
    /// Standard deviation of the target's speed before any data (m/s).
    pub initial_speed_std: f64,
}

impl ImmConfig {
    fn validate(&self) -> Result<(), ControlError> {
        for (name, v) in [
            ("imm_process_noise", self.process_noise_psd),
            ("imm_turn_rate", self.turn_rate_rad_s),
            ("imm_initial_speed_std", self.initial_speed_std),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::InvalidParameter {
                    name,
                    reason: format!("must be a positive finite number, got {v}"),
                });
            }
        }
        if !(self.switch_probability > 0.0 && self.switch_probability < 1.0) {
            return Err(ControlError::InvalidParameter {
                name: "imm_switch_probability",
                reason: format!("must lie in (0, 1), got {}", self.switch_probability),
            });
        }
        Ok(())
    }
}

/// The coordinated-turn transition F_ct(ω) over `ts_s`; the constant-velocity F for ω = 0.
pub fn coordinated_turn(turn_rate_rad_s: f64, ts_s: f64) -> Matrix4<f64> {
    let w = turn_rate_rad_s;
    let (s, c) = (w * ts_s).sin_cos();
    // (sin ωT)/ω and (1 − cos ωT)/ω, with their limits T and 0 at ω = 0.
    let (a, b) = if w.abs() < 1e-12 {
        (ts_s, 0.0)
    } else {
        (s / w, (1.0 - c) / w)
    };
    #[rustfmt::skip]
    let f = Matrix4::new(
        1.0, 0.0, a,   -b,
        0.0, 1.0, b,    a,
        0.0, 0.0, c,   -s,
        0.0, 0.0, s,    c,
    );
    f
}

/// One mode's Gaussian estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ModeEstimate {
    x: Vector4<f64>,
    p: Matrix4<f64>,
}

/// Mixing (§11.6.6 step 1): the predicted mode probabilities c̄_j = Σ_i p_ij μ_i and the
/// mixing probabilities μ_{i|j} = p_ij μ_i / c̄_j (row i, column j).
pub fn mixing_probabilities(
    transition: &[[f64; MODES]; MODES],
    mode_probabilities: &[f64; MODES],
) -> ([f64; MODES], [[f64; MODES]; MODES]) {
    let mut c_bar = [0.0; MODES];
    for (j, c) in c_bar.iter_mut().enumerate() {
        *c = (0..MODES)
            .map(|i| transition[i][j] * mode_probabilities[i])
            .sum();
    }
    let mut mix = [[0.0; MODES]; MODES];
    for (i, row) in mix.iter_mut().enumerate() {
        for (j, m) in row.iter_mut().enumerate() {
            *m = transition[i][j] * mode_probabilities[i] / c_bar[j];
        }
    }
    (c_bar, mix)
}

/// The IMM filter + LQR tracker.
#[derive(Debug, Clone)]
pub struct ImmTracker {
    design: LqrDesign,
    config: ImmConfig,
    /// F per mode: CV, CT(+ω), CT(−ω).
    transitions: [Matrix4<f64>; MODES],
    process_cov: Matrix4<f64>,
    /// p_ij: probability of mode j at k+1 given mode i at k.
    markov: [[f64; MODES]; MODES],
    modes: Option<[ModeEstimate; MODES]>,
    mode_probabilities: [f64; MODES],
}

impl ImmTracker {
    /// An IMM tracker with the shared design and the given tuning.
    pub fn new(design: LqrDesign, config: ImmConfig) -> Result<Self, ControlError> {
        config.validate()?;
        let t = design.model.ts_s;
        let w = config.turn_rate_rad_s;
        let stay = 1.0 - config.switch_probability;
        let other = config.switch_probability / (MODES - 1) as f64;
        let mut markov = [[other; MODES]; MODES];
        for (i, row) in markov.iter_mut().enumerate() {
            row[i] = stay;
        }
        Ok(Self {
            transitions: [
                coordinated_turn(0.0, t),
                coordinated_turn(w, t),
                coordinated_turn(-w, t),
            ],
            process_cov: white_noise_acceleration_cov(config.process_noise_psd, t),
            design,
            config,
            markov,
            modes: None,
            mode_probabilities: [1.0 / MODES as f64; MODES],
        })
    }

    /// The probabilities of the modes (CV, left turn, right turn) after the last step.
    pub fn mode_probabilities(&self) -> [f64; MODES] {
        self.mode_probabilities
    }

    /// The combined estimate x̂ = Σ μ_j x̂_j after the last step.
    pub fn state_estimate(&self) -> Option<Vector4<f64>> {
        let modes = self.modes.as_ref()?;
        Some(
            modes
                .iter()
                .zip(self.mode_probabilities)
                .map(|(m, mu)| m.x * mu)
                .sum(),
        )
    }

    fn cycle(&mut self, modes: [ModeEstimate; MODES], measurement: Option<Measurement>) {
        let (c_bar, mix) = mixing_probabilities(&self.markov, &self.mode_probabilities);
        let h = Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
        let mut next = modes;
        let mut likelihood = [1.0; MODES];
        for j in 0..MODES {
            // Mixed initial condition for mode j.
            let x0: Vector4<f64> = (0..MODES).map(|i| modes[i].x * mix[i][j]).sum();
            let p0: Matrix4<f64> = (0..MODES)
                .map(|i| {
                    let d = modes[i].x - x0;
                    (modes[i].p + d * d.transpose()) * mix[i][j]
                })
                .sum();
            let f = &self.transitions[j];
            let mut x = f * x0;
            let mut p = f * p0 * f.transpose() + self.process_cov;
            if let Some(m) = measurement {
                let r = m.covariance_m2() + Matrix2::identity() * 1e-4;
                let s = h * p * h.transpose() + r;
                if let Some(s_inv) = s.try_inverse() {
                    let nu = m.position_m() - h * x;
                    let gain = p * h.transpose() * s_inv;
                    x += gain * nu;
                    let i_kh = Matrix4::identity() - gain * h;
                    p = i_kh * p * i_kh.transpose() + gain * r * gain.transpose();
                    let q = (nu.transpose() * s_inv * nu)[0];
                    likelihood[j] =
                        (-0.5 * q).exp() / (std::f64::consts::TAU * s.determinant().sqrt());
                }
            }
            next[j] = ModeEstimate { x, p };
        }
        let weights: Vec<f64> = (0..MODES).map(|j| likelihood[j] * c_bar[j]).collect();
        let total: f64 = weights.iter().sum();
        // A measurement so far off that every likelihood underflows: keep the prior weights.
        if total.is_finite() && total > 0.0 {
            for (mu, w) in self.mode_probabilities.iter_mut().zip(&weights) {
                *mu = w / total;
            }
        } else {
            self.mode_probabilities = c_bar;
        }
        self.modes = Some(next);
    }
}

impl Tracker for ImmTracker {
    fn name(&self) -> &str {
        "imm"
    }

    fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64> {
        match (self.modes, measurement) {
            (Some(modes), m) => self.cycle(modes, m),
            (None, Some(m)) => {
                let s2 = self.config.initial_speed_std.powi(2);
                let mut p0 = Matrix4::from_diagonal(&Vector4::new(0.0, 0.0, s2, s2));
                p0.fixed_view_mut::<2, 2>(0, 0)
                    .copy_from(&(m.covariance_m2() + Matrix2::identity() * 1e-4));
                let y = m.position_m();
                let x0 = Vector4::new(y[0], y[1], 0.0, 0.0);
                self.modes = Some([ModeEstimate { x: x0, p: p0 }; MODES]);
            }
            (None, None) => {}
        }
        match self.state_estimate() {
            Some(x) => self.design.feedback(&(uav - x)),
            None => Vector2::zeros(),
        }
    }

    fn target_estimate(&self) -> Option<Vector2<f64>> {
        self.state_estimate().map(|x| Vector2::new(x[0], x[1]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::uav::UavModel;

    fn design() -> LqrDesign {
        let model = UavModel::new(2.0, f64::INFINITY, f64::INFINITY).unwrap();
        let q = Matrix4::from_diagonal(&Vector4::new(1.0, 1.0, 0.1, 0.1));
        LqrDesign::new(model, q, Matrix2::identity() * 0.5).unwrap()
    }

    fn config(turn_rate: f64) -> ImmConfig {
        ImmConfig {
            process_noise_psd: 0.05,
            turn_rate_rad_s: turn_rate,
            switch_probability: 0.1,
            initial_speed_std: 8.0,
        }
    }

    /// A coordinated turn at rate ω and speed v about the centre (500, 300), radius v/|ω|, in
    /// closed form: p(t) = c + (v/ω)[sin(ωt), −cos(ωt)], v(t) = v [cos(ωt), sin(ωt)].
    fn turn(w: f64, v: f64, t: f64) -> Vector4<f64> {
        let r = v / w;
        let (s, c) = (w * t).sin_cos();
        Vector4::new(500.0 + r * s, 300.0 - r * c, v * c, v * s)
    }

    #[test]
    fn coordinated_turn_transition_follows_the_circle_exactly() {
        for w in [0.2, -0.05, 1e-13] {
            let f = coordinated_turn(w, 2.0);
            for k in 0..10 {
                let t = 2.0 * k as f64;
                let (x, want) = if w.abs() > 1e-9 {
                    (turn(w, 6.0, t), turn(w, 6.0, t + 2.0))
                } else {
                    // ω → 0: the constant-velocity F.
                    let x = Vector4::new(1.0, 2.0, 3.0, 4.0);
                    (x, Vector4::new(7.0, 10.0, 3.0, 4.0))
                };
                assert!((f * x - want).norm() < 1e-9, "ω = {w}, k = {k}");
            }
        }
    }

    #[test]
    fn mixing_probabilities_match_the_hand_computation() {
        // p = [[0.8, 0.1, 0.1], [0.1, 0.8, 0.1], [0.1, 0.1, 0.8]], μ = (0.5, 0.3, 0.2):
        // c̄_0 = 0.8·0.5 + 0.1·0.3 + 0.1·0.2 = 0.45, c̄_1 = 0.05 + 0.24 + 0.02 = 0.31,
        // c̄_2 = 0.05 + 0.03 + 0.16 = 0.24; μ_{0|0} = 0.4/0.45, μ_{1|2} = 0.03/0.24.
        let p = [[0.8, 0.1, 0.1], [0.1, 0.8, 0.1], [0.1, 0.1, 0.8]];
        let (c_bar, mix) = mixing_probabilities(&p, &[0.5, 0.3, 0.2]);
        for (got, want) in c_bar.iter().zip([0.45, 0.31, 0.24]) {
            assert!((got - want).abs() < 1e-15);
        }
        assert!((mix[0][0] - 0.4 / 0.45).abs() < 1e-15);
        assert!((mix[1][2] - 0.03 / 0.24).abs() < 1e-15);
        for j in 0..MODES {
            let column: f64 = mix.iter().map(|row| row[j]).sum();
            assert!((column - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn a_turning_target_is_identified_and_tracked_exactly() {
        // Exact measurements of a left turn at the filter's own rate: the left-turn mode's
        // model is the truth, so its probability goes to (nearly) one and the combined
        // one-step prediction lands on the circle.
        let w = 0.15;
        let mut imm = ImmTracker::new(design(), config(w)).unwrap();
        let uav = Vector4::zeros();
        for k in 0..40 {
            let truth = turn(w, 6.0, 2.0 * k as f64);
            let m = Measurement::with_variance(Vector2::new(truth[0], truth[1]), 0.0).unwrap();
            imm.step(&uav, Some(m));
        }
        let mu = imm.mode_probabilities();
        assert!(mu[1] > 0.99, "left-turn probability {mu:?}");
        let est = imm.state_estimate().unwrap();
        let truth = turn(w, 6.0, 78.0);
        assert!((est - truth).norm() < 1e-2, "{est} vs {truth}");
        // The right turn mirrored: the right-turn mode wins.
        let mut imm = ImmTracker::new(design(), config(w)).unwrap();
        for k in 0..40 {
            let t = turn(-w, 6.0, 2.0 * k as f64);
            let m = Measurement::with_variance(Vector2::new(t[0], t[1]), 0.0).unwrap();
            imm.step(&uav, Some(m));
        }
        assert!(imm.mode_probabilities()[2] > 0.99);
    }

    #[test]
    fn a_straight_track_favours_constant_velocity_and_gaps_only_predict() {
        let mut imm = ImmTracker::new(design(), config(0.15)).unwrap();
        let uav = Vector4::zeros();
        let at = |k: usize| Vector2::new(500.0, 300.0) + Vector2::new(6.0, 3.0) * (2.0 * k as f64);
        for k in 0..30 {
            let m = Measurement::with_variance(at(k), 0.0).unwrap();
            imm.step(&uav, Some(m));
        }
        assert!(
            imm.mode_probabilities()[0] > 0.9,
            "{:?}",
            imm.mode_probabilities()
        );
        // Through a gap the probabilities relax toward the chain's prior: c̄ = pᵀ μ.
        let before = imm.mode_probabilities();
        imm.step(&uav, None);
        let after = imm.mode_probabilities();
        let stay = 0.9;
        let want0 = stay * before[0] + 0.05 * (before[1] + before[2]);
        assert!((after[0] - want0).abs() < 1e-12);
        // And the estimate moved on by (nearly) one CV period.
        let est = imm.target_estimate().unwrap();
        assert!((est - at(30)).norm() < 0.5, "{est}");
    }

    #[test]
    fn bad_tuning_is_refused() {
        let bad = [
            ImmConfig {
                switch_probability: 1.0,
                ..config(0.1)
            },
            ImmConfig {
                turn_rate_rad_s: 0.0,
                ..config(0.1)
            },
            ImmConfig {
                process_noise_psd: f64::NAN,
                ..config(0.1)
            },
        ];
        for c in bad {
            assert!(ImmTracker::new(design(), c).is_err(), "{c:?}");
        }
    }
}
