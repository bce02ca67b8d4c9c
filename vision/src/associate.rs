//! Data association: which of several candidate detections is the target.
//!
//! [`TrackGate`] keeps a constant-velocity Kalman filter on the target's ground position (state
//! [p; v], white-noise acceleration of spectral density q). Before each frame it predicts where
//! the target should be, ẑ, with covariance P; a candidate z_i with covariance R_i is scored by
//! the squared Mahalanobis distance of its innovation, d_i² = (z_i − ẑ)ᵀ (P + R_i)⁻¹ (z_i − ẑ),
//! and the nearest candidate inside the gate d² ≤ γ is the target (nearest-neighbour
//! association; γ = 9.21 is the 99 % point of χ² with two degrees of freedom). Before the first
//! association — and after `max_coast` predictions without one, when the track is taken as lost
//! — there is no prediction to trust and the largest candidate is taken. A decoy closer to the
//! prediction than the target is chosen — the failure the gate cannot prevent.

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};

/// The 99 % point of χ² with two degrees of freedom.
pub const GATE_CHI2_99: f64 = 9.21;

/// What association decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Association {
    /// No prediction yet: the first candidate (the largest) was taken.
    Initial {
        /// The candidate's index.
        index: usize,
    },
    /// The nearest candidate inside the gate.
    Gated {
        /// The candidate's index.
        index: usize,
        /// Its squared Mahalanobis distance.
        distance2: f64,
    },
    /// Candidates, but none inside the gate (nearest distance²).
    OutsideGate {
        /// The nearest candidate's squared Mahalanobis distance.
        nearest_distance2: f64,
    },
    /// No candidates.
    Nothing,
}

impl Association {
    /// The chosen candidate, if any.
    pub fn index(&self) -> Option<usize> {
        match *self {
            Association::Initial { index } | Association::Gated { index, .. } => Some(index),
            _ => None,
        }
    }
}

/// A constant-velocity Kalman filter on the ground plane that gates candidate detections.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackGate {
    /// [p_east, p_north, v_east, v_north] and its covariance; `None` before the first update.
    state: Option<(Vector4<f64>, Matrix4<f64>)>,
    /// White-noise acceleration spectral density q (m²/s³).
    process_noise: f64,
    /// Gate γ on d².
    gate_chi2: f64,
    /// Prior velocity standard deviation at the first update (m/s).
    initial_speed_std_mps: f64,
    /// Predictions since the last update.
    coasted: usize,
    /// Predictions without an update after which the track is lost.
    max_coast: usize,
}

impl TrackGate {
    /// A gate with process noise `q` (m²/s³), gate `gate_chi2` on d², a prior speed
    /// uncertainty at the first update (m/s), and the predictions without an update after which
    /// the track counts as lost (`usize::MAX`: never).
    pub fn new(
        process_noise: f64,
        gate_chi2: f64,
        initial_speed_std_mps: f64,
        max_coast: usize,
    ) -> Self {
        Self {
            state: None,
            process_noise,
            gate_chi2,
            initial_speed_std_mps,
            coasted: 0,
            max_coast,
        }
    }

    /// Whether the track is lost: never associated, or coasted past `max_coast` predictions.
    pub fn is_lost(&self) -> bool {
        self.state.is_none() || self.coasted > self.max_coast
    }

    /// Advances the prediction by `dt_s`.
    pub fn predict(&mut self, dt_s: f64) {
        let q = self.process_noise;
        self.coasted = self.coasted.saturating_add(1);
        if let Some((x, p)) = &mut self.state {
            let mut f = Matrix4::identity();
            f[(0, 2)] = dt_s;
            f[(1, 3)] = dt_s;
            // Q of white-noise acceleration: q [dt³/3 I, dt²/2 I; dt²/2 I, dt I].
            let (a, b, c) = (dt_s.powi(3) / 3.0, dt_s.powi(2) / 2.0, dt_s);
            let mut qm = Matrix4::zeros();
            for k in 0..2 {
                qm[(k, k)] = a * q;
                qm[(k, k + 2)] = b * q;
                qm[(k + 2, k)] = b * q;
                qm[(k + 2, k + 2)] = c * q;
            }
            *x = f * *x;
            *p = f * *p * f.transpose() + qm;
        }
    }

    /// The predicted position and its covariance; `None` before the first update.
    pub fn prediction(&self) -> Option<(Vector2<f64>, Matrix2<f64>)> {
        self.state
            .as_ref()
            .map(|(x, p)| (x.xy(), p.fixed_view::<2, 2>(0, 0).into_owned()))
    }

    /// The squared Mahalanobis distance of candidate `z` (covariance `r`) from the prediction.
    pub fn distance2(&self, z: &Vector2<f64>, r: &Matrix2<f64>) -> Option<f64> {
        let (zp, p) = self.prediction()?;
        let e = z - zp;
        let s = (p + r).try_inverse()?;
        Some((e.transpose() * s * e)[(0, 0)])
    }

    /// Chooses among `candidates` (position, covariance), largest first.
    pub fn associate(&self, candidates: &[(Vector2<f64>, Matrix2<f64>)]) -> Association {
        if candidates.is_empty() {
            return Association::Nothing;
        }
        if self.is_lost() {
            return Association::Initial { index: 0 };
        }
        let nearest = candidates
            .iter()
            .enumerate()
            .filter_map(|(i, (z, r))| Some((i, self.distance2(z, r)?)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match nearest {
            Some((index, distance2)) if distance2 <= self.gate_chi2 => {
                Association::Gated { index, distance2 }
            }
            Some((_, d2)) => Association::OutsideGate {
                nearest_distance2: d2,
            },
            None => Association::OutsideGate {
                nearest_distance2: f64::INFINITY,
            },
        }
    }

    /// Updates with the associated measurement `z` (covariance `r`).
    pub fn update(&mut self, z: &Vector2<f64>, r: &Matrix2<f64>) {
        let lost = self.is_lost();
        self.coasted = 0;
        if lost {
            self.state = None;
        }
        let Some((x, p)) = &mut self.state else {
            let mut p = Matrix4::zeros();
            p.fixed_view_mut::<2, 2>(0, 0).copy_from(r);
            let sv = self.initial_speed_std_mps.powi(2);
            p[(2, 2)] = sv;
            p[(3, 3)] = sv;
            self.state = Some((Vector4::new(z[0], z[1], 0.0, 0.0), p));
            return;
        };
        let mut h = nalgebra::Matrix2x4::zeros();
        h[(0, 0)] = 1.0;
        h[(1, 1)] = 1.0;
        let s = h * *p * h.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            return;
        };
        let k = *p * h.transpose() * s_inv;
        *x += k * (z - h * *x);
        // Joseph form keeps P symmetric positive semi-definite.
        let i_kh = Matrix4::identity() - k * h;
        *p = i_kh * *p * i_kh.transpose() + k * r * k.transpose();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mahalanobis_distance_by_hand() {
        let mut g = TrackGate::new(0.0, GATE_CHI2_99, 1.0, usize::MAX);
        // First update: P = diag(4, 1, 1, 1) around (10, 0), at rest.
        g.update(&Vector2::new(10.0, 0.0), &Matrix2::new(4.0, 0.0, 0.0, 1.0));
        // Candidate (13, 1) with R = I: S = diag(5, 2), d² = 9/5 + 1/2 = 2.3.
        let d2 = g
            .distance2(&Vector2::new(13.0, 1.0), &Matrix2::identity())
            .unwrap();
        assert!((d2 - 2.3).abs() < 1e-12, "{d2}");
        // After 2 s without noise the position variance along each axis is 4 + 2² · 1 = 8 and
        // 1 + 4 = 5: the same candidate scores 9/9 + 1/6.
        g.predict(2.0);
        let d2 = g
            .distance2(&Vector2::new(13.0, 1.0), &Matrix2::identity())
            .unwrap();
        assert!((d2 - (1.0 + 1.0 / 6.0)).abs() < 1e-12, "{d2}");
    }

    #[test]
    fn the_gate_follows_the_target_past_a_decoy_and_is_fooled_when_the_target_is_hidden() {
        // The target drives east at 5 m/s along y = 0; a decoy drives north across its path.
        let mut g = TrackGate::new(0.5, GATE_CHI2_99, 10.0, 3);
        let r = Matrix2::identity();
        let mut wrong = 0;
        for k in 0..30 {
            let t = k as f64;
            g.predict(1.0);
            let target = Vector2::new(5.0 * t, 0.0);
            let decoy = Vector2::new(60.0, -45.0 + 3.0 * t);
            // The decoy is listed first (it looks bigger): only the gate tells them apart.
            let a = g.associate(&[(decoy, r), (target, r)]);
            let chosen = match (k, a) {
                (0, Association::Initial { index }) => {
                    // Nothing to predict from: take the largest, which is wrong here; start
                    // again from the target's true position instead, as a hand-off would.
                    assert_eq!(index, 0);
                    g = TrackGate::new(0.5, GATE_CHI2_99, 10.0, 3);
                    g.update(&target, &r);
                    continue;
                }
                (_, a) => a.index().expect("a candidate in the gate"),
            };
            if chosen != 1 {
                wrong += 1;
            }
            g.update(&[decoy, target][chosen], &r);
        }
        assert_eq!(wrong, 0, "the decoy crossed the path at t = 12…15 s");
        // Far away, nothing is in the gate.
        let far = g.associate(&[(Vector2::new(500.0, 500.0), r)]);
        assert!(
            matches!(far, Association::OutsideGate { nearest_distance2 } if nearest_distance2 > 100.0),
            "{far:?}"
        );
        // Hidden target, a decoy of its colour 2 m from where it should be: it is taken.
        g.predict(1.0);
        let (zp, _) = g.prediction().unwrap();
        let fooled = g.associate(&[(zp + Vector2::new(2.0, 0.0), r)]);
        assert!(
            matches!(fooled, Association::Gated { index: 0, .. }),
            "{fooled:?}"
        );
        assert_eq!(g.associate(&[]), Association::Nothing);
        // Three more predictions without an update: the track is lost, and the largest
        // candidate is taken wherever it is.
        for _ in 0..3 {
            g.predict(1.0);
        }
        assert!(g.is_lost());
        assert_eq!(
            g.associate(&[(Vector2::new(500.0, 500.0), r)]),
            Association::Initial { index: 0 }
        );
        g.update(&Vector2::new(500.0, 500.0), &r);
        assert!(!g.is_lost());
        assert_eq!(g.prediction().unwrap().0, Vector2::new(500.0, 500.0));
    }
}
