//! The analytic closed loop: no physics, no rendering.
//!
//! A target from a motion class is integrated directly; each step it is measured as truth plus
//! Gaussian noise of variance σ² per axis, except on the steps of the gap mask. Every tracker
//! flies its own copy of one UAV from the same start and sees the *same* measurement stream, so
//! differences between trackers are the trackers' alone.

use std::path::{Path, PathBuf};

use nalgebra::{Vector2, Vector4};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};
use serde::Serialize;
use skytrack_control::ControlError;
use skytrack_control::dmd::{DmdOptions, Observable};
use skytrack_control::tracker::KalmanConfig;
use skytrack_control::uav::UavModel;
use skytrack_sim::motion::{MotionClass, TargetMotion};

pub use crate::record::TrackerKind;
use crate::record::{
    AnyTracker, RunRecord, StepRecord, TrackerParams, TrackerRun, TrackerSummary, WriteError,
    lqr_design, stage_cost,
};

/// The motion classes the analytic loop offers, with the default parameters of each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TargetClass {
    /// Constant velocity (6, 3) m/s from (100, 40) m.
    Cv,
    /// Linear system: a spiral about the origin from (150, 20) m, ×0.99 and 0.08 rad per 2 s.
    Linear,
    /// Nonlinear with time-varying input: a 200 × 100 m figure-eight, period 120 s.
    Nonlinear,
    /// Aggressive: hard acceleration to v̄_t and hard braking along a heading, then cruise.
    Aggressive,
}

impl TargetClass {
    /// The name used on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            TargetClass::Cv => "cv",
            TargetClass::Linear => "linear",
            TargetClass::Nonlinear => "nonlinear",
            TargetClass::Aggressive => "aggressive",
        }
    }

    /// The motion this class stands for, limited to `max_speed_mps`.
    pub fn motion(self, max_speed_mps: f64) -> TargetMotion {
        let (class, start) = match self {
            TargetClass::Cv => (
                MotionClass::ConstantVelocity {
                    velocity: Vector2::new(6.0, 3.0),
                },
                Vector2::new(100.0, 40.0),
            ),
            TargetClass::Linear => (
                MotionClass::Linear {
                    centre: Vector2::zeros(),
                    decay_per_s: -(0.99f64.ln()) / 2.0,
                    turn_rate_rad_s: 0.04,
                },
                Vector2::new(150.0, 20.0),
            ),
            TargetClass::Nonlinear => (
                MotionClass::FigureEight {
                    half_width_m: 100.0,
                    half_height_m: 50.0,
                    period_s: 120.0,
                },
                Vector2::new(60.0, 20.0),
            ),
            TargetClass::Aggressive => (
                MotionClass::Aggressive {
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
                Vector2::new(60.0, 20.0),
            ),
        };
        TargetMotion {
            class,
            start,
            max_speed_mps,
        }
    }
}

/// Everything an analytic run depends on. Defaults: the dissertation's Table 3.1.
#[derive(Debug, Clone, PartialEq, Serialize)]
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
    /// UAV start state [p_x, p_y, v_x, v_y].
    pub uav_start: [f64; 4],
    /// Trackers compared, in order.
    pub trackers: Vec<TrackerKind>,
}

impl Default for AnalyticConfig {
    fn default() -> Self {
        Self {
            class: TargetClass::Cv,
            ts_s: 2.0,
            duration_s: 60.0,
            altitude_m: 50.0,
            fov_half_angle_deg: 30.0,
            noise_var_m2: 1.0,
            gaps: Vec::new(),
            seed: 1,
            snapshots: 10,
            rho: 1.0,
            stable: false,
            noise_correction: true,
            affine: false,
            beta: 0.2,
            max_accel_mps2: 5.0,
            max_speed_mps: 10.0,
            target_max_speed_mps: 8.0,
            q_diag: [1.0, 1.0, 0.1, 0.1],
            r_diag: [0.5, 0.5],
            kf_process_noise: 0.5,
            uav_start: [0.0, -30.0, 0.0, 0.0],
            trackers: vec![
                TrackerKind::Lqr,
                TrackerKind::Kf,
                TrackerKind::Dg1,
                TrackerKind::Dg2,
            ],
        }
    }
}

/// Why an analytic run could not start.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A parameter is out of range; names the option.
    #[error("--{field}: {reason}")]
    Invalid {
        /// Option name.
        field: &'static str,
        /// What was expected.
        reason: String,
    },
    /// The controller design failed.
    #[error("controller design: {0}")]
    Control(#[from] ControlError),
    /// Writing an output failed.
    #[error(transparent)]
    Write(#[from] WriteError),
}

pub(crate) fn invalid(field: &'static str, reason: impl Into<String>) -> RunError {
    RunError::Invalid {
        field,
        reason: reason.into(),
    }
}

impl AnalyticConfig {
    /// Number of control steps.
    pub fn steps(&self) -> usize {
        (self.duration_s / self.ts_s + 1e-9).round() as usize
    }

    /// c(h) = h tan θ (2.5) within the altitude band the run uses.
    pub fn footprint_radius_m(&self) -> f64 {
        self.altitude_m * self.fov_half_angle_deg.to_radians().tan()
    }

    /// Checks every parameter, naming the offending option.
    pub fn validate(&self) -> Result<(), RunError> {
        let positive = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(
                    field,
                    format!("expected a positive number, got {v}"),
                ))
            }
        };
        positive("ts", self.ts_s)?;
        positive("duration", self.duration_s)?;
        positive("altitude", self.altitude_m)?;
        for (field, v) in [
            ("max-accel", self.max_accel_mps2),
            ("max-speed", self.max_speed_mps),
        ] {
            if v.is_nan() || v <= 0.0 {
                return Err(invalid(
                    field,
                    format!("expected a positive limit (inf: none), got {v}"),
                ));
            }
        }
        positive("target-max-speed", self.target_max_speed_mps)?;
        positive("kf-process-noise", self.kf_process_noise)?;
        if self.steps() < 2 {
            return Err(invalid(
                "duration",
                "the run must last at least two periods",
            ));
        }
        if !(self.fov_half_angle_deg > 0.0 && self.fov_half_angle_deg < 90.0) {
            return Err(invalid(
                "fov-half-angle-deg",
                format!(
                    "expected an angle in (0, 90) degrees, got {}",
                    self.fov_half_angle_deg
                ),
            ));
        }
        if !(self.noise_var_m2.is_finite() && self.noise_var_m2 >= 0.0) {
            return Err(invalid(
                "noise-var",
                format!("expected σ² ≥ 0 m², got {}", self.noise_var_m2),
            ));
        }
        if !(self.beta.is_finite() && self.beta >= 0.0) {
            return Err(invalid(
                "beta",
                format!("expected β ≥ 0, got {}", self.beta),
            ));
        }
        if !(self.rho > 0.0 && self.rho <= 1.0) {
            return Err(invalid(
                "rho",
                format!("expected 0 < ρ ≤ 1, got {}", self.rho),
            ));
        }
        for &(a, b) in &self.gaps {
            if a > b || b >= self.steps() {
                return Err(invalid(
                    "gaps",
                    format!("gap {a}-{b} is not within steps 0-{}", self.steps() - 1),
                ));
            }
        }
        let v = Vector2::new(self.uav_start[2], self.uav_start[3]).norm();
        if self.uav_start.iter().any(|c| !c.is_finite()) || v > self.max_speed_mps {
            return Err(invalid(
                "uav-start",
                "start state must be finite and within the speed limit",
            ));
        }
        if self.trackers.is_empty() {
            return Err(invalid("trackers", "name at least one tracker"));
        }
        Ok(())
    }

    /// The trackers' parameters.
    pub fn tracker_params(&self) -> TrackerParams {
        TrackerParams {
            snapshots: self.snapshots,
            dmd: DmdOptions {
                rho: self.rho,
                observable: if self.affine {
                    Observable::Affine
                } else {
                    Observable::Position
                },
                noise_var: (self.noise_correction && self.noise_var_m2 > 0.0)
                    .then_some(self.noise_var_m2),
                stable: self.stable,
            },
            residual_threshold_m: self.beta * self.footprint_radius_m(),
            kf: KalmanConfig {
                process_noise_psd: self.kf_process_noise,
                measurement_var: self.noise_var_m2.max(0.01),
                initial_speed_std: self.target_max_speed_mps,
            },
        }
    }
}

/// A finished analytic run.
#[derive(Debug, Clone)]
pub struct AnalyticRun {
    /// The configuration it ran.
    pub config: AnalyticConfig,
    /// What happened.
    pub record: RunRecord,
}

/// Runs the analytic closed loop.
pub fn run_analytic(config: &AnalyticConfig) -> Result<AnalyticRun, RunError> {
    config.validate()?;
    let model = UavModel::new(config.ts_s, config.max_accel_mps2, config.max_speed_mps)?;
    let design = lqr_design(model, config.q_diag, config.r_diag)?;
    let params = config.tracker_params();
    let steps = config.steps();
    let truth = config
        .class
        .motion(config.target_max_speed_mps)
        .sample(config.ts_s, steps);

    // Noise is drawn for every step, so a gap mask never shifts the noise of other steps.
    let mut rng = StdRng::seed_from_u64(config.seed);
    let noise = Normal::new(0.0, config.noise_var_m2.sqrt())
        .map_err(|e| invalid("noise-var", e.to_string()))?;
    let measurements: Vec<Option<Vector2<f64>>> = truth
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let w = Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
            let in_gap = config.gaps.iter().any(|&(a, b)| (a..=b).contains(&k));
            (!in_gap).then_some(s.position + w)
        })
        .collect();

    let mut runs = Vec::new();
    for kind in &config.trackers {
        let mut tracker = AnyTracker::new(*kind, &design, &params)?;
        let mut x = Vector4::from(config.uav_start);
        let mut records = Vec::with_capacity(steps);
        let mut cost = 0.0;
        for (s, m) in truth.iter().zip(&measurements) {
            let t = tracker.as_tracker();
            let commanded = t.step(&x, *m);
            let st = model.step(&x, &commanded);
            cost += stage_cost(&design, &x, s, &st.applied_accel);
            records.push(StepRecord {
                uav: x,
                measurement: *m,
                visibility: None,
                detection: None,
                commanded,
                applied: st.applied_accel,
                accel_saturated: st.accel_saturated,
                speed_saturated: st.speed_saturated,
                estimate: t.target_estimate(),
                error_m: (Vector2::new(x[0], x[1]) - s.position).norm(),
            });
            x = st.state;
        }
        runs.push(TrackerRun {
            name: tracker.as_tracker().name().to_string(),
            uav: 0,
            target: 0,
            gating: None,
            steps: records,
            cost,
            data_guided: tracker.report(),
        });
    }
    Ok(AnalyticRun {
        config: config.clone(),
        record: RunRecord {
            truth: vec![truth],
            trackers: runs,
        },
    })
}

/// The content of `summary.json` for an analytic run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// "analytic".
    pub mode: &'static str,
    /// The skytrack version that wrote it.
    pub skytrack_version: &'static str,
    /// Echo of the configuration (includes the seed).
    pub config: AnalyticConfig,
    /// Number of steps.
    pub steps: usize,
    /// ε = β c(h) used by Algorithm 1 (m).
    pub residual_threshold_m: f64,
    /// One entry per tracker.
    pub trackers: Vec<TrackerSummary>,
}

impl AnalyticRun {
    /// The run's metrics.
    pub fn summary(&self) -> Summary {
        Summary {
            mode: "analytic",
            skytrack_version: env!("CARGO_PKG_VERSION"),
            config: self.config.clone(),
            steps: self.record.truth[0].len(),
            residual_threshold_m: self.config.tracker_params().residual_threshold_m,
            trackers: self.record.summaries(),
        }
    }

    /// Writes steps.csv, summary.json, trajectories.png and error.png into `dir`.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, RunError> {
        let title = format!(
            "{} target, σ² = {} m², seed {}",
            self.config.class.name(),
            self.config.noise_var_m2,
            self.config.seed
        );
        Ok(self.record.write(dir, &self.summary(), &title, &[])?)
    }
}
