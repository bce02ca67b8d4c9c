//! `[tracking]`: the tuning every tracker of a run shares — its fields with their defaults
//! ([`TrackingSpec`]), their ranges, checked as the spec converts into [`Tuning`], and the
//! parameters one UAV's trackers are built from ([`TrackerParams`]). A new tuning knob is one
//! field here, its range in [`Tuning::try_from`] and its use in [`Tuning::for_uav`].

use nalgebra::{Vector2, Vector4};
use serde::{Deserialize, Serialize};
use skytrack_control::ControlError;
use skytrack_control::dmd::{DmdOptions, Observable};
use skytrack_control::qlearning::{
    LearnerState, QEstimator, QLearningConfig, QLearningTrackerConfig, parameter_count,
};
use skytrack_control::tracker::{ImmConfig, KalmanConfig, LqrDesign};
use skytrack_control::uav::UavModel;
use skytrack_sim::fixed_array::exact;

use super::kinds::TrackerKind;
use crate::config::Invalid;
use crate::config::check::{Check, above, count, each, need, range};

/// Tracker tuning, shared by scenarios and the analytic loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingSpec {
    /// m, snapshots before the data-guided law.
    pub snapshots: usize,
    /// Forgetting factor ρ.
    pub rho: f64,
    /// Stability-constrained fit.
    pub stable: bool,
    /// Affine observable.
    pub affine: bool,
    /// Noise-bias correction (3.8) with each UAV's σ².
    pub noise_correction: bool,
    /// β of Algorithm 1.
    pub beta: f64,
    /// Diagonal of Q.
    #[serde(deserialize_with = "exact")]
    pub q_diag: [f64; 4],
    /// Diagonal of R.
    #[serde(deserialize_with = "exact")]
    pub r_diag: [f64; 2],
    /// Kalman filter's acceleration noise spectral density (m²/s³).
    pub kf_process_noise: f64,
    /// The Kalman filters' prior standard deviation of the target's speed before its first
    /// measurement (m/s), for the tracking filter, the IMM's modes and the Q-learner's
    /// reference; unset: the target's top speed v̄_t.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kf_initial_speed_std_mps: Option<f64>,
    /// IMM filter's acceleration noise spectral density, every mode (m²/s³).
    pub imm_process_noise: f64,
    /// |ω| of the IMM's two coordinated-turn modes (rad/s).
    pub imm_turn_rate_rad_s: f64,
    /// Probability that the IMM's target leaves its mode from one period to the next.
    pub imm_switch_probability: f64,
    /// Q-learning: N, samples per estimation interval (at least the Q-function's parameters:
    /// 21 for `qlearning`, 36 for `qlearning-ez`, 45 with the affine observable).
    pub qlearning_samples: usize,
    /// Q-learning: run with N below the parameter count anyway, to show the failure.
    pub qlearning_allow_underdetermined: bool,
    /// Q-learning: how each interval is estimated, `rls` (4.12) or `lstd` (LSTD-Q with a
    /// constant feature, unbiased under noise).
    pub qlearning_estimator: QEstimatorSpec,
    /// Q-learning: β of S₀ = β I (4.12).
    pub qlearning_rls_scale: f64,
    /// Q-learning: σ_e, exploration per input, divided by √j (m/s²).
    pub qlearning_exploration_std: f64,
    /// Q-learning: discount factor γ.
    pub qlearning_discount: f64,
    /// Q-learning: steps with a reference before the learner takes samples.
    pub qlearning_settle_steps: usize,
    /// Q-learning: ε, exploration stops once ‖K_{j+1} − K_j‖_F < ε (Table 4.1 prints 10⁻⁴).
    /// Written out only when it is not the default 10⁻⁶, so that files of runs without it keep
    /// their bytes.
    #[serde(skip_serializing_if = "is_default_stop_tolerance")]
    pub qlearning_stop_tolerance: f64,
    /// Q-learning: the acceleration noise spectral density of the `qlearning` tracker's
    /// reference Kalman filter (m²/s³). Its innovations are process noise to the learner, so it
    /// is far smoother than the tracking filter's: the default suits a constant-velocity target
    /// (chapter 4's) and lags a manoeuvring one.
    pub qlearning_reference_noise: f64,
}

impl Default for TrackingSpec {
    fn default() -> Self {
        // The data-guided, Kalman and IMM defaults were chosen on training seeds, each by the
        // same rule (assets/studies/ch3-tuning-*.toml; docs/results.md, "Tuning"), the
        // data-guided grid inside the text's domain m ≥ n = 4 (§3.2.1). The dissertation's
        // Table 3.1 has m = 10 and 15 and leaves ρ open (ρ = 1 is no forgetting). The
        // Q-learning estimator and reference filter were chosen the same way on the chapter-4
        // setting (assets/studies/ch4-tuning-noise.toml; docs/results-ch4.md); N, σ_e, β and γ
        // are the text's.
        Self {
            snapshots: 4,
            rho: 0.3,
            stable: false,
            affine: false,
            noise_correction: true,
            beta: 0.2,
            q_diag: [1.0, 1.0, 0.1, 0.1],
            r_diag: [0.5, 0.5],
            kf_process_noise: 2.0,
            kf_initial_speed_std_mps: None,
            imm_process_noise: 0.5,
            imm_turn_rate_rad_s: 0.25,
            imm_switch_probability: 0.1,
            qlearning_samples: 80,
            qlearning_allow_underdetermined: false,
            qlearning_estimator: QEstimatorSpec::Lstd,
            qlearning_rls_scale: 1e6,
            qlearning_exploration_std: 1.0,
            qlearning_discount: 0.99,
            qlearning_settle_steps: 10,
            qlearning_reference_noise: 1e-8,
            qlearning_stop_tolerance: QLearningConfig::default().stop_tolerance,
        }
    }
}

/// Whether ε is the learner's own default (then the echo leaves it out).
#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
fn is_default_stop_tolerance(e: &f64) -> bool {
    *e == QLearningConfig::default().stop_tolerance
}

/// The Q-learner's estimator, as files name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QEstimatorSpec {
    /// Recursive least squares (4.12), as Algorithm 3 prints it.
    Rls,
    /// LSTD-Q with a constant feature.
    #[default]
    Lstd,
}

impl QEstimatorSpec {
    fn estimator(self) -> QEstimator {
        match self {
            QEstimatorSpec::Rls => QEstimator::RecursiveLeastSquares,
            QEstimatorSpec::Lstd => QEstimator::Lstd,
        }
    }
}

/// The tuning, checked: what every UAV's trackers and LQ design are made from.
#[derive(Debug, Clone, PartialEq)]
pub struct Tuning {
    spec: TrackingSpec,
}

impl TryFrom<&TrackingSpec> for Tuning {
    type Error = Invalid;

    /// Every value against its documented range (keys relative to the table).
    fn try_from(t: &TrackingSpec) -> Result<Self, Invalid> {
        let min_m = 3 + usize::from(t.affine);
        need(
            (min_m..=1000).contains(&t.snapshots),
            "snapshots",
            format!(
                "expected m in [{min_m}, 1000] ({min_m} is the least for the {} observable), got {}",
                if t.affine { "affine" } else { "position" },
                t.snapshots
            ),
        )?;
        above("rho", t.rho, 0.0, 1.0, "a forgetting factor ρ")?;
        range("beta", t.beta, [0.0, 100.0], "β")?;
        each("q_diag", &t.q_diag, [0.0, 1e6], "weights")?;
        each("r_diag", &t.r_diag, [1e-6, 1e6], "weights")?;
        let density = "a spectral density (m²/s³)";
        range("kf_process_noise", t.kf_process_noise, [1e-8, 1e4], density)?;
        if let Some(v) = t.kf_initial_speed_std_mps {
            let speed = "a standard deviation of the speed (m/s)";
            above("kf_initial_speed_std_mps", v, 0.0, 100.0, speed)?;
        }
        range(
            "imm_process_noise",
            t.imm_process_noise,
            [1e-6, 1e4],
            density,
        )?;
        range(
            "imm_turn_rate_rad_s",
            t.imm_turn_rate_rad_s,
            [1e-4, 3.0],
            "a turn rate (rad/s)",
        )?;
        range(
            "imm_switch_probability",
            t.imm_switch_probability,
            [1e-6, 0.5],
            "a probability",
        )?;
        Self::check_qlearning(t)?;
        Ok(Self { spec: t.clone() })
    }
}

impl Tuning {
    fn check_qlearning(t: &TrackingSpec) -> Check {
        need(
            (1..=100_000).contains(&t.qlearning_samples),
            "qlearning_samples",
            format!("expected N in [1, 100000], got {}", t.qlearning_samples),
        )?;
        range(
            "qlearning_rls_scale",
            t.qlearning_rls_scale,
            [1.0, 1e14],
            "β",
        )?;
        range(
            "qlearning_exploration_std",
            t.qlearning_exploration_std,
            [1e-6, 100.0],
            "an acceleration (m/s²)",
        )?;
        above(
            "qlearning_discount",
            t.qlearning_discount,
            0.0,
            1.0,
            "a discount factor γ",
        )?;
        range(
            "qlearning_reference_noise",
            t.qlearning_reference_noise,
            [1e-8, 1e4],
            "a spectral density (m²/s³)",
        )?;
        range(
            "qlearning_stop_tolerance",
            t.qlearning_stop_tolerance,
            [1e-12, 10.0],
            "a gain change ε",
        )?;
        count(
            "qlearning_settle_steps",
            t.qlearning_settle_steps,
            [0, 100_000],
            "steps",
        )
    }

    /// The spec it was made from (for the echo).
    pub fn spec(&self) -> &TrackingSpec {
        &self.spec
    }

    /// m, the snapshots before the data-guided law acts (the transient of every tracker).
    pub fn snapshots(&self) -> usize {
        self.spec.snapshots
    }

    /// Whether the learners use the affine observable.
    pub fn affine(&self) -> bool {
        self.spec.affine
    }

    /// N below the regression's unknowns leaves each interval underdetermined: refused for
    /// every Q-learning tracker among `trackers` unless asked for (to show the failure).
    pub fn check_samples(&self, trackers: &[TrackerKind]) -> Check {
        let t = &self.spec;
        let lstd = t.qlearning_estimator == QEstimatorSpec::Lstd;
        for &kind in trackers {
            let Some(n) = qlearning_unknowns(kind, t) else {
                continue;
            };
            need(
                t.qlearning_samples >= n || t.qlearning_allow_underdetermined,
                "qlearning_samples",
                format!(
                    "{} estimates {n} unknowns per interval ({} Q-function parameters{}), so N \
                     must be at least {n}, got {} (set qlearning_allow_underdetermined to run it \
                     anyway and see it fail)",
                    kind.name(),
                    n - usize::from(lstd),
                    if lstd { " and LSTD-Q's constant" } else { "" },
                    t.qlearning_samples
                ),
            )?;
        }
        Ok(())
    }

    /// The LQ design of a UAV with `model` under these weights.
    pub fn design(&self, model: UavModel) -> Result<LqrDesign, ControlError> {
        lqr_design(model, self.spec.q_diag, self.spec.r_diag)
    }

    /// The parameters of one UAV's trackers: its noise variance σ² (for the correction (3.8)),
    /// its footprint radius c(h) (for Algorithm 1's threshold) and the top speed of its target
    /// (the Kalman filters' prior on the target's velocity unless `kf_initial_speed_std_mps`).
    pub fn for_uav(
        &self,
        noise_var_m2: f64,
        footprint_radius_m: f64,
        target_max_speed_mps: f64,
    ) -> TrackerParams {
        let t = &self.spec;
        let prior = t.kf_initial_speed_std_mps.unwrap_or(target_max_speed_mps);
        TrackerParams {
            snapshots: t.snapshots,
            dmd: DmdOptions {
                rho: t.rho,
                observable: if t.affine {
                    Observable::Affine
                } else {
                    Observable::Position
                },
                noise_var: (t.noise_correction && noise_var_m2 > 0.0).then_some(noise_var_m2),
                stable: t.stable,
            },
            residual_threshold_m: t.beta * footprint_radius_m,
            kf: KalmanConfig {
                process_noise_psd: t.kf_process_noise,
                initial_speed_std: prior,
            },
            imm: ImmConfig {
                process_noise_psd: t.imm_process_noise,
                turn_rate_rad_s: t.imm_turn_rate_rad_s,
                switch_probability: t.imm_switch_probability,
                initial_speed_std: prior,
            },
            qlearning: self.qlearning(prior),
        }
    }

    fn qlearning(&self, initial_speed_std_mps: f64) -> QLearningTrackerConfig {
        let t = &self.spec;
        QLearningTrackerConfig {
            learning: QLearningConfig {
                discount: t.qlearning_discount,
                rls_scale: t.qlearning_rls_scale,
                samples_per_interval: t.qlearning_samples,
                exploration_std: t.qlearning_exploration_std,
                estimator: t.qlearning_estimator.estimator(),
                allow_underdetermined: t.qlearning_allow_underdetermined,
                // A relative state of 1 km (position and velocity error together) means the
                // learned policy has lost the target: diverged, back to K₁.
                max_state_norm: 1000.0,
                stop_tolerance: t.qlearning_stop_tolerance,
                ..QLearningConfig::default()
            },
            // K₁ = −[0.05 I, 0.3 I], stabilising for the UAV model at Ts up to 2 s.
            initial_gain: [0.05, 0.3],
            // The tracker kind picks the learner state (`AnyTracker::new`).
            state: LearnerState::Relative,
            reference: KalmanConfig {
                process_noise_psd: t.qlearning_reference_noise,
                initial_speed_std: initial_speed_std_mps,
            },
            // Each copy's own stream is set when the copy is made (`Streams`).
            exploration_seed: 0,
            settle_steps: t.qlearning_settle_steps,
        }
    }
}

/// Everything needed to build any of the trackers for one UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerParams {
    /// m, snapshots before the data-guided law.
    pub snapshots: usize,
    /// How the operator is learned.
    pub dmd: DmdOptions,
    /// Algorithm 1's ε = β c(h) (m).
    pub residual_threshold_m: f64,
    /// Kalman filter tuning.
    pub kf: KalmanConfig,
    /// IMM filter tuning.
    pub imm: ImmConfig,
    /// Q-learning settings (the exploration seed is the run's, set when a copy is made).
    pub qlearning: QLearningTrackerConfig,
}

/// The unknowns a Q-learning tracker of `kind` estimates per interval (`None` for the other
/// trackers): p = (d + 2)(d + 3)/2 for its d-dimensional learner state — the 4-D relative
/// state, or [e; z] with z the position (2-D) or the affine observable (3-D) — and one more for
/// LSTD-Q's constant.
pub fn qlearning_unknowns(kind: TrackerKind, t: &TrackingSpec) -> Option<usize> {
    let z = if t.affine { 3 } else { 2 };
    let p = match kind {
        TrackerKind::Qlearning => parameter_count(4, 2),
        TrackerKind::QlearningEz => parameter_count(4 + z, 2),
        _ => return None,
    };
    Some(p + usize::from(t.qlearning_estimator == QEstimatorSpec::Lstd))
}

/// The LQ design from diagonal weights.
pub fn lqr_design(
    model: UavModel,
    q_diag: [f64; 4],
    r_diag: [f64; 2],
) -> Result<LqrDesign, ControlError> {
    LqrDesign::new(
        model,
        nalgebra::Matrix4::from_diagonal(&Vector4::from(q_diag)),
        nalgebra::Matrix2::from_diagonal(&Vector2::from(r_diag)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filters_prior_speed_is_the_targets_top_speed_unless_given() {
        let tuning = |prior: Option<f64>| {
            Tuning::try_from(&TrackingSpec {
                kf_initial_speed_std_mps: prior,
                ..TrackingSpec::default()
            })
        };
        let p = tuning(None).unwrap().for_uav(1.0, 28.9, 8.0);
        assert_eq!(p.kf.initial_speed_std, 8.0);
        let p = tuning(Some(2.5)).unwrap().for_uav(1.0, 28.9, 8.0);
        let priors = [
            p.kf.initial_speed_std,
            p.imm.initial_speed_std,
            p.qlearning.reference.initial_speed_std,
        ];
        assert_eq!(priors, [2.5; 3]);
        let e = tuning(Some(0.0)).unwrap_err();
        assert_eq!(e.key.to_string(), "kf_initial_speed_std_mps");
        assert!(tuning(Some(f64::NAN)).is_err());
    }
}
