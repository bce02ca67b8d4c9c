//! The analytic loop's options: a target of one motion class measured as truth + Gaussian noise
//! with an optional gap mask, one UAV, the trackers to compare. Defaults are the dissertation's
//! Table 3.1 setting, with the data-guided tuning chosen on training seeds (see
//! `TrackingSpec`'s defaults). [`AnalyticConfig::setup`] validates every option (naming it as the CLI spells it)
//! and builds the domain types the loop takes.

use nalgebra::{Vector2, Vector4};
use serde::{Deserialize, Serialize};
use skytrack_control::ControlError;
use skytrack_control::tracker::LqrDesign;
use skytrack_control::uav::UavModel;
use skytrack_sim::motion::{MotionClass, TargetMotion};

use super::convert::Team;
use super::convert::{TrackerParams, lqr_design};
use super::format::{ConsensusSpec, QEstimatorSpec, TrackerKind, TrackingSpec};
use super::validate::MAX_DURATION_S;

/// Where every analytic target starts (m): away from the world origin, so that a tracker whose
/// result depends on where the origin is (raw-position DMD) is not flattered by it.
pub const TARGET_START_M: [f64; 2] = [500.0, 300.0];

/// The motion classes the analytic loop offers (Section 3.7), with the default parameters of
/// each. All start at [`TARGET_START_M`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TargetClass {
    /// Constant velocity (6, 3) m/s (Fig. 3.5).
    Cv,
    /// A controlled linear system (Fig. 3.6): the double integrator driven by a rotating input
    /// of 0.5 m/s², period 40 s, from (4, −1.2) m/s.
    Linear,
    /// A nonlinear system with time-varying input (Fig. 3.7): a unicycle with speed
    /// 6 + 1.5 sin(2πt/40) m/s and turn rate (4/15) sin(2πt/40) rad/s, peak acceleration 2 m/s².
    Nonlinear,
    /// Aggressive (Fig. 3.8): hard acceleration to v̄_t and hard braking along a heading, then
    /// cruise.
    Aggressive,
    /// The uncontrolled linear system: a spiral ×0.99 and 0.08 rad per 2 s about a centre
    /// (150, 20) m from the start — exactly representable by a 2×2 operator only when the centre
    /// is the world origin.
    Spiral,
}

impl TargetClass {
    /// Every class, in the order of Section 3.7.
    pub const ALL: [TargetClass; 5] = [
        TargetClass::Cv,
        TargetClass::Linear,
        TargetClass::Nonlinear,
        TargetClass::Aggressive,
        TargetClass::Spiral,
    ];

    /// The name used on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            TargetClass::Cv => "cv",
            TargetClass::Linear => "linear",
            TargetClass::Nonlinear => "nonlinear",
            TargetClass::Aggressive => "aggressive",
            TargetClass::Spiral => "spiral",
        }
    }

    /// The motion this class stands for, limited to `max_speed_mps`.
    pub fn motion(self, max_speed_mps: f64) -> TargetMotion {
        let start = Vector2::from(TARGET_START_M);
        let class = match self {
            TargetClass::Cv => MotionClass::ConstantVelocity {
                velocity: Vector2::new(6.0, 3.0),
            },
            TargetClass::Linear => MotionClass::ControlledLinear {
                initial_velocity: Vector2::new(4.0, -1.2),
                accel_mps2: 0.5,
                period_s: 40.0,
            },
            TargetClass::Nonlinear => MotionClass::Unicycle {
                heading_rad: 0.0,
                speed_mps: 6.0,
                speed_amplitude_mps: 1.5,
                turn_rate_amplitude_rad_s: 4.0 / 15.0,
                period_s: 40.0,
            },
            TargetClass::Aggressive => MotionClass::Aggressive {
                heading_rad: 30f64.to_radians(),
                initial_speed_mps: 2.0,
                phases: vec![
                    (6.0, 0.0),
                    (3.0, 2.0),
                    (10.0, 0.0),
                    (3.0, -2.0),
                    (8.0, 0.0),
                    (4.0, 1.0),
                ],
            },
            TargetClass::Spiral => MotionClass::Linear {
                centre: start - Vector2::new(150.0, 20.0),
                decay_per_s: -(0.99f64.ln()) / 2.0,
                turn_rate_rad_s: 0.04,
            },
        };
        TargetMotion {
            class,
            start,
            max_speed_mps,
        }
    }
}

/// Everything an analytic run depends on. Defaults: the dissertation's Table 3.1 setting. A study's
/// `[analytic]` table deserialises into it (unknown fields refused, missing ones defaulted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalyticConfig {
    /// Target motion class.
    pub class: TargetClass,
    /// Control / sampling period Ts (s).
    pub ts_s: f64,
    /// Simulated time (s); the run has round(duration / Ts) steps.
    pub duration_s: f64,
    /// UAV altitude h (m).
    pub altitude_m: f64,
    /// Camera FOV half-angle θ (deg), for c(h) = h tan θ (2.5).
    pub fov_half_angle_deg: f64,
    /// Measurement noise variance σ² per axis (m²).
    pub noise_var_m2: f64,
    /// Steps without measurement, as inclusive ranges of step indices.
    pub gaps: Vec<(usize, usize)>,
    /// Measure only while the target is inside the camera footprint, d_k < c(h) (2.5), as the
    /// dissertation's measurement phase assumes; off: truth + noise at every step.
    pub fov_gating: bool,
    /// Seed of the measurement-noise stream.
    pub seed: u64,
    /// m, the number of snapshots before the data-guided law is used.
    pub snapshots: usize,
    /// Forgetting factor ρ.
    pub rho: f64,
    /// Stability-constrained fit (3.9)–(3.13).
    pub stable: bool,
    /// Noise-bias correction (3.8) with σ² (only when σ² > 0).
    pub noise_correction: bool,
    /// Affine observable [p; 1] instead of p.
    pub affine: bool,
    /// β of Algorithm 1's threshold ε = β c(h).
    pub beta: f64,
    /// Acceleration limit ū per axis (m/s²).
    pub max_accel_mps2: f64,
    /// UAV speed limit v̄_a (m/s).
    pub max_speed_mps: f64,
    /// Target speed limit v̄_t (m/s).
    pub target_max_speed_mps: f64,
    /// Diagonal of Q (position x, y, velocity x, y).
    pub q_diag: [f64; 4],
    /// Diagonal of R.
    pub r_diag: [f64; 2],
    /// Kalman filter's white-noise acceleration spectral density (m²/s³).
    pub kf_process_noise: f64,
    /// IMM filter's white-noise acceleration spectral density (m²/s³).
    pub imm_process_noise: f64,
    /// |ω| of the IMM's coordinated-turn modes (rad/s).
    pub imm_turn_rate_rad_s: f64,
    /// Probability that the IMM's target leaves its mode per period.
    pub imm_switch_probability: f64,
    /// Q-learning: samples per estimation interval N.
    pub qlearning_samples: usize,
    /// Q-learning: run with N below the parameter count anyway.
    pub qlearning_allow_underdetermined: bool,
    /// Q-learning: the interval estimator.
    pub qlearning_estimator: QEstimatorSpec,
    /// Q-learning: β of S₀ = β I.
    pub qlearning_rls_scale: f64,
    /// Q-learning: exploration σ_e (m/s²).
    pub qlearning_exploration_std: f64,
    /// Q-learning: discount factor γ.
    pub qlearning_discount: f64,
    /// Q-learning: steps before the learner takes samples.
    pub qlearning_settle_steps: usize,
    /// Q-learning: the reference filter's acceleration noise spectral density (m²/s³).
    pub qlearning_reference_noise: f64,
    /// UAV start state relative to the target's start: [Δp_x, Δp_y, v_x, v_y] (m, m/s). The
    /// default, 15 m south at rest, puts the target inside the camera footprint c(h) at t = 0, as
    /// the dissertation's measurement phase assumes.
    pub uav_start: [f64; 4],
    /// Translation of the whole world, target and UAV alike (m): an experiment on a tracker's
    /// dependence on where the origin is.
    pub world_offset_m: [f64; 2],
    /// Trackers compared, in order.
    pub trackers: Vec<TrackerKind>,
    /// A team: one UAV per entry, each measuring with this σ² per axis (m²); empty: one UAV
    /// with `noise_var_m2`. Every UAV flies every tracker; `dg2-team`'s copies agree.
    pub team_noise_var_m2: Vec<f64>,
    /// Share of steps each team UAV has no measurement, drawn independently per UAV and step
    /// (occlusion stand-in); 0 for none.
    pub team_gap_share: f64,
    /// How `dg2-team`'s copies agree.
    pub consensus: ConsensusSpec,
}

impl Default for AnalyticConfig {
    fn default() -> Self {
        let t = TrackingSpec::default();
        Self {
            class: TargetClass::Cv,
            ts_s: 2.0,
            duration_s: 60.0,
            altitude_m: 50.0,
            fov_half_angle_deg: 30.0,
            noise_var_m2: 1.0,
            gaps: Vec::new(),
            fov_gating: false,
            seed: 1,
            snapshots: t.snapshots,
            rho: t.rho,
            stable: t.stable,
            noise_correction: t.noise_correction,
            affine: t.affine,
            beta: t.beta,
            max_accel_mps2: 5.0,
            max_speed_mps: 10.0,
            target_max_speed_mps: 8.0,
            q_diag: t.q_diag,
            r_diag: t.r_diag,
            kf_process_noise: t.kf_process_noise,
            imm_process_noise: t.imm_process_noise,
            imm_turn_rate_rad_s: t.imm_turn_rate_rad_s,
            imm_switch_probability: t.imm_switch_probability,
            qlearning_samples: t.qlearning_samples,
            qlearning_allow_underdetermined: t.qlearning_allow_underdetermined,
            qlearning_estimator: t.qlearning_estimator,
            qlearning_rls_scale: t.qlearning_rls_scale,
            qlearning_exploration_std: t.qlearning_exploration_std,
            qlearning_discount: t.qlearning_discount,
            qlearning_settle_steps: t.qlearning_settle_steps,
            qlearning_reference_noise: t.qlearning_reference_noise,
            uav_start: [0.0, -15.0, 0.0, 0.0],
            world_offset_m: [0.0, 0.0],
            trackers: super::format::defaults::trackers(),
            team_noise_var_m2: Vec::new(),
            team_gap_share: 0.0,
            consensus: ConsensusSpec::default(),
        }
    }
}

/// An analytic option out of range, named as the command line spells it.
#[derive(Debug, thiserror::Error)]
pub enum AnalyticError {
    /// A value outside its range.
    #[error("--{option}: {expected}")]
    Invalid {
        /// The option, without the dashes.
        option: String,
        /// What was expected.
        expected: String,
    },
    /// The LQ design has no solution for these options.
    #[error("--ts, --max-accel, --max-speed: the LQ design has no solution")]
    Design(#[source] ControlError),
}

fn invalid(option: &'static str, expected: String) -> AnalyticError {
    AnalyticError::Invalid {
        option: option.into(),
        expected,
    }
}

fn check_range(
    option: &'static str,
    v: f64,
    lo: f64,
    hi: f64,
    what: &str,
) -> Result<(), AnalyticError> {
    if super::validate::within(v, [lo, hi]) {
        Ok(())
    } else {
        Err(invalid(
            option,
            format!("expected {what} in [{lo}, {hi}], got {v}"),
        ))
    }
}

/// A limit in (0, hi] or infinite (no limit).
fn check_limit(option: &'static str, v: f64, hi: f64) -> Result<(), AnalyticError> {
    if v == f64::INFINITY || (v.is_finite() && v > 0.0 && v <= hi) {
        Ok(())
    } else {
        Err(invalid(
            option,
            format!("expected a limit in (0, {hi}] (or --unsaturated for none), got {v}"),
        ))
    }
}

/// A validated analytic run: the options and what the loop is built from.
#[derive(Debug, Clone)]
pub struct AnalyticSetup {
    /// The options (echoed in `summary.json`).
    pub config: AnalyticConfig,
    /// Number of control steps.
    pub steps: usize,
    /// The target's motion (world offset applied).
    pub motion: TargetMotion,
    /// The UAV's absolute start state [p_x, p_y, v_x, v_y].
    pub uav_start: Vector4<f64>,
    /// The UAV's LQ design.
    pub design: LqrDesign,
    /// The trackers' parameters.
    pub params: TrackerParams,
    /// The team of `dg2-team` (all the UAVs), when it flies.
    pub team: Option<Team>,
}

impl AnalyticConfig {
    /// Number of control steps, round(duration / Ts).
    pub fn steps(&self) -> usize {
        (self.duration_s / self.ts_s + 1e-9).round() as usize
    }

    /// σ² of each UAV: the team's, or the one UAV's.
    pub fn uav_noise_vars(&self) -> Vec<f64> {
        if self.team_noise_var_m2.is_empty() {
            vec![self.noise_var_m2]
        } else {
            self.team_noise_var_m2.clone()
        }
    }

    /// c(h) = h tan θ (2.5).
    pub fn footprint_radius_m(&self) -> f64 {
        self.altitude_m * self.fov_half_angle_deg.to_radians().tan()
    }

    /// The tracker tuning these options stand for.
    pub fn tracking(&self) -> TrackingSpec {
        TrackingSpec {
            snapshots: self.snapshots,
            rho: self.rho,
            stable: self.stable,
            affine: self.affine,
            noise_correction: self.noise_correction,
            beta: self.beta,
            q_diag: self.q_diag,
            r_diag: self.r_diag,
            kf_process_noise: self.kf_process_noise,
            imm_process_noise: self.imm_process_noise,
            imm_turn_rate_rad_s: self.imm_turn_rate_rad_s,
            imm_switch_probability: self.imm_switch_probability,
            qlearning_samples: self.qlearning_samples,
            qlearning_allow_underdetermined: self.qlearning_allow_underdetermined,
            qlearning_estimator: self.qlearning_estimator,
            qlearning_rls_scale: self.qlearning_rls_scale,
            qlearning_exploration_std: self.qlearning_exploration_std,
            qlearning_discount: self.qlearning_discount,
            qlearning_settle_steps: self.qlearning_settle_steps,
            qlearning_reference_noise: self.qlearning_reference_noise,
        }
    }

    /// Checks every option against its range and builds the run's domain types.
    pub fn setup(self) -> Result<AnalyticSetup, AnalyticError> {
        check_range("ts", self.ts_s, 0.01, 600.0, "a control period (s)")?;
        check_range(
            "duration",
            self.duration_s,
            2.0 * self.ts_s,
            MAX_DURATION_S,
            "a simulated time of at least two periods (s)",
        )?;
        check_range(
            "altitude",
            self.altitude_m,
            1.0,
            10_000.0,
            "an altitude (m)",
        )?;
        check_range(
            "fov-half-angle-deg",
            self.fov_half_angle_deg,
            0.1,
            89.9,
            "an angle (deg)",
        )?;
        check_range(
            "noise-var",
            self.noise_var_m2,
            0.0,
            1e4,
            "a variance σ² (m²)",
        )?;
        check_limit("max-accel", self.max_accel_mps2, 100.0)?;
        check_limit(
            "max-speed",
            self.max_speed_mps,
            super::validate::MAX_SPEED_MPS,
        )?;
        check_range(
            "target-max-speed",
            self.target_max_speed_mps,
            0.01,
            100.0,
            "a speed (m/s)",
        )?;
        // The tracker tuning: the scenario file's ranges, named as the options are.
        let tracking = self.tracking();
        super::validate::tracking(&tracking, &self.trackers, |k| k.replace('_', "-")).map_err(
            |e| AnalyticError::Invalid {
                option: e.key,
                expected: e.expected,
            },
        )?;
        let steps = self.steps();
        if self.gaps.len() > 10_000 {
            return Err(invalid("gaps", "expected at most 10000 ranges".into()));
        }
        for &(a, b) in &self.gaps {
            if a > b || b >= steps {
                return Err(invalid(
                    "gaps",
                    format!("gap {a}-{b} is not within steps 0-{}", steps - 1),
                ));
            }
        }
        let v = Vector2::new(self.uav_start[2], self.uav_start[3]).norm();
        if self.uav_start.iter().any(|c| !c.is_finite()) || v > self.max_speed_mps {
            return Err(invalid(
                "uav-start",
                "the start state must be finite and within the speed limit".into(),
            ));
        }
        if !self
            .world_offset_m
            .iter()
            .all(|c| c.is_finite() && c.abs() <= 1e6)
        {
            return Err(invalid(
                "world-offset",
                format!(
                    "expected a translation within ±1e6 m per axis, got {:?}",
                    self.world_offset_m
                ),
            ));
        }
        if self.team_noise_var_m2.len() > 64
            || !self
                .team_noise_var_m2
                .iter()
                .all(|v| super::validate::within(*v, [0.0, 1e4]))
        {
            return Err(invalid(
                "team-noise-var",
                format!(
                    "expected at most 64 variances σ² in [0, 10000] m², got {:?}",
                    self.team_noise_var_m2
                ),
            ));
        }
        check_range(
            "team-gap-share",
            self.team_gap_share,
            0.0,
            0.95,
            "a share of steps",
        )?;
        let members = self.uav_noise_vars().len();
        if let Some([uav, _]) = self.consensus.leave.iter().find(|l| l[0] >= members) {
            return Err(invalid(
                "consensus.leave",
                format!("UAV {uav} is not in the team of {members}"),
            ));
        }
        let vars = self.uav_noise_vars();
        let team = self
            .trackers
            .contains(&TrackerKind::Dg2Team)
            .then(|| {
                super::convert::team_protocol(
                    0,
                    (0..members).collect(),
                    &self.consensus,
                    &vars,
                    self.affine,
                )
                .map_err(|e| AnalyticError::Invalid {
                    option: format!("consensus.{}", e.key),
                    expected: e.expected,
                })
            })
            .transpose()?;
        if !(1..=TrackerKind::ALL.len()).contains(&self.trackers.len()) {
            return Err(invalid(
                "trackers",
                format!("name one to {} trackers", TrackerKind::ALL.len()),
            ));
        }
        if (1..self.trackers.len()).any(|i| self.trackers[..i].contains(&self.trackers[i])) {
            return Err(invalid("trackers", "each tracker may appear once".into()));
        }
        let design = UavModel::new(self.ts_s, self.max_accel_mps2, self.max_speed_mps)
            .and_then(|model| lqr_design(model, self.q_diag, self.r_diag))
            .map_err(AnalyticError::Design)?;

        let params = TrackerParams::new(
            &tracking,
            self.noise_var_m2,
            self.footprint_radius_m(),
            self.target_max_speed_mps,
        );
        let motion = self
            .class
            .motion(self.target_max_speed_mps)
            .translated(Vector2::from(self.world_offset_m));
        let uav_start = Vector4::from(self.uav_start)
            + Vector4::new(motion.start[0], motion.start[1], 0.0, 0.0);
        Ok(AnalyticSetup {
            motion,
            uav_start,
            steps,
            design,
            params,
            team,
            config: self,
        })
    }
}
