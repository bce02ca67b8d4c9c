//! The analytic closed loop: no physics, no rendering.
//!
//! A target from a motion class is integrated directly; each step it is measured as truth plus
//! Gaussian noise of variance σ² per axis, except on the steps of the gap mask. Every tracker
//! flies its own copy of one UAV from the same start and sees the *same* measurement stream, so
//! differences between trackers are the trackers' alone.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};
use serde::Serialize;
use skytrack_control::ControlError;
use skytrack_control::dmd::{DmdOptions, Observable};
use skytrack_control::tracker::{
    DataGuidedConfig, DataGuidedStats, DataGuidedTracker, FeedforwardUpdate, KalmanConfig,
    KalmanTracker, LqrDesign, LqrTracker, Tracker,
};
use skytrack_control::uav::UavModel;
use skytrack_sim::motion::{MotionClass, TargetMotion, TargetState};

use crate::metrics::{ErrorStats, GapStats, relative_performance};
use crate::output::write_atomic;
use crate::plot;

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

/// Which trackers a run compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TrackerKind {
    /// Position-feedback LQR baseline.
    Lqr,
    /// Constant-velocity Kalman filter + LQR.
    Kf,
    /// Data-guided augmented LQR, Algorithm 1 (re-solve when ℰ > β c(h)).
    Dg1,
    /// Data-guided augmented LQR, Algorithm 2 (re-solve every step).
    Dg2,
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
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Drawing a plot failed.
    #[error("plot {path}: {reason}")]
    Plot {
        /// The file.
        path: PathBuf,
        /// The cause.
        reason: String,
    },
}

fn invalid(field: &'static str, reason: impl Into<String>) -> RunError {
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
}

/// One logged step of one tracker's UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// The UAV state x_k at the start of the step.
    pub uav: Vector4<f64>,
    /// The tracker's command u_k.
    pub commanded: Vector2<f64>,
    /// The acceleration applied after saturation.
    pub applied: Vector2<f64>,
    /// Acceleration limit active.
    pub accel_saturated: bool,
    /// Speed limit active.
    pub speed_saturated: bool,
    /// Where the tracker believed the target was.
    pub estimate: Option<Vector2<f64>>,
    /// d_k = ‖p_a − p_t‖ against the truth (m).
    pub error_m: f64,
}

/// What one tracker did over the run.
#[derive(Debug, Clone)]
pub struct TrackerRun {
    /// Tracker name.
    pub name: String,
    /// One record per step.
    pub steps: Vec<StepRecord>,
    /// Realised cost J = Σ eᵀQe + uᵀRu, e = x − [p_t; v_t] (truth), u applied.
    pub cost: f64,
    /// Data-guided diagnostics (for dg trackers).
    pub data_guided: Option<DataGuidedReport>,
}

/// Diagnostics of a data-guided tracker at the end of a run.
#[derive(Debug, Clone, Serialize)]
pub struct DataGuidedReport {
    /// Feed-forward re-solves, failures, steps under the augmented law.
    pub feedforward_updates: usize,
    /// Fits or designs that failed.
    pub failures: usize,
    /// Steps the augmented law commanded.
    pub augmented_steps: usize,
    /// The operator in the loop at the end (row-major), if any.
    pub operator: Option<Vec<Vec<f64>>>,
    /// Its eigenvalues [re, im].
    pub eigenvalues: Option<Vec<[f64; 2]>>,
    /// Its spectral radius.
    pub spectral_radius: Option<f64>,
}

/// A finished analytic run.
#[derive(Debug, Clone)]
pub struct AnalyticRun {
    /// The configuration it ran.
    pub config: AnalyticConfig,
    /// True target state per step.
    pub truth: Vec<TargetState>,
    /// The measurement stream every tracker saw.
    pub measurements: Vec<Option<Vector2<f64>>>,
    /// One entry per tracker, in the configured order.
    pub trackers: Vec<TrackerRun>,
}

enum AnyTracker {
    Lqr(Box<LqrTracker>),
    Kf(Box<KalmanTracker>),
    Dg(Box<DataGuidedTracker>),
}

impl AnyTracker {
    fn as_tracker(&mut self) -> &mut dyn Tracker {
        match self {
            AnyTracker::Lqr(t) => t.as_mut(),
            AnyTracker::Kf(t) => t.as_mut(),
            AnyTracker::Dg(t) => t.as_mut(),
        }
    }

    fn report(&self) -> Option<DataGuidedReport> {
        let AnyTracker::Dg(t) = self else { return None };
        let DataGuidedStats {
            feedforward_updates,
            failures,
            augmented_steps,
        } = t.stats();
        let op = t.augmented().map(|a| &a.operator);
        Some(DataGuidedReport {
            feedforward_updates,
            failures,
            augmented_steps,
            operator: op.map(|o| {
                o.matrix
                    .row_iter()
                    .map(|r| r.iter().copied().collect())
                    .collect()
            }),
            eigenvalues: op.map(|o| o.eigenvalues.iter().map(|l| [l.re, l.im]).collect()),
            spectral_radius: op.map(|o| o.spectral_radius),
        })
    }
}

/// Runs the analytic closed loop.
pub fn run_analytic(config: &AnalyticConfig) -> Result<AnalyticRun, RunError> {
    config.validate()?;
    let model = UavModel::new(config.ts_s, config.max_accel_mps2, config.max_speed_mps)?;
    let q = Matrix4::from_diagonal(&Vector4::from(config.q_diag));
    let r = Matrix2::from_diagonal(&Vector2::from(config.r_diag));
    let design = LqrDesign::new(model, q, r)?;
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

    let dmd = DmdOptions {
        rho: config.rho,
        observable: if config.affine {
            Observable::Affine
        } else {
            Observable::Position
        },
        noise_var: (config.noise_correction && config.noise_var_m2 > 0.0)
            .then_some(config.noise_var_m2),
        stable: config.stable,
    };
    let mut trackers = Vec::new();
    for kind in &config.trackers {
        let t = match kind {
            TrackerKind::Lqr => AnyTracker::Lqr(Box::new(LqrTracker::new(design.clone()))),
            TrackerKind::Kf => AnyTracker::Kf(Box::new(KalmanTracker::new(
                design.clone(),
                KalmanConfig {
                    process_noise_psd: config.kf_process_noise,
                    measurement_var: config.noise_var_m2.max(0.01),
                    initial_speed_std: config.target_max_speed_mps,
                },
            )?)),
            TrackerKind::Dg1 | TrackerKind::Dg2 => {
                let (name, update) = if *kind == TrackerKind::Dg1 {
                    let threshold_m = config.beta * config.footprint_radius_m();
                    ("dg-alg1", FeedforwardUpdate::OnResidual { threshold_m })
                } else {
                    ("dg-alg2", FeedforwardUpdate::EveryStep)
                };
                AnyTracker::Dg(Box::new(DataGuidedTracker::new(
                    name,
                    design.clone(),
                    DataGuidedConfig {
                        snapshots: config.snapshots,
                        dmd,
                        update,
                    },
                )?))
            }
        };
        trackers.push(t);
    }

    let runs = trackers
        .iter_mut()
        .map(|t| {
            let mut x = Vector4::from(config.uav_start);
            let mut records = Vec::with_capacity(steps);
            let mut cost = 0.0;
            for (s, m) in truth.iter().zip(&measurements) {
                let tracker = t.as_tracker();
                let commanded = tracker.step(&x, *m);
                let st = model.step(&x, &commanded);
                let e =
                    x - Vector4::new(s.position[0], s.position[1], s.velocity[0], s.velocity[1]);
                cost += (e.transpose() * q * e)[0]
                    + (st.applied_accel.transpose() * r * st.applied_accel)[0];
                records.push(StepRecord {
                    uav: x,
                    commanded,
                    applied: st.applied_accel,
                    accel_saturated: st.accel_saturated,
                    speed_saturated: st.speed_saturated,
                    estimate: tracker.target_estimate(),
                    error_m: (Vector2::new(x[0], x[1]) - s.position).norm(),
                });
                x = st.state;
            }
            TrackerRun {
                name: t.as_tracker().name().to_string(),
                steps: records,
                cost,
                data_guided: t.report(),
            }
        })
        .collect();
    Ok(AnalyticRun {
        config: config.clone(),
        truth,
        measurements,
        trackers: runs,
    })
}

/// Per-tracker metrics for the summary and the printed table.
#[derive(Debug, Clone, Serialize)]
pub struct TrackerSummary {
    /// Tracker name.
    pub name: String,
    /// d_k statistics over all steps.
    pub error: ErrorStats,
    /// Realised cost J.
    pub cost: f64,
    /// η = (J_LQR − J)/J_LQR (3.26), when an LQR baseline ran.
    pub eta_vs_lqr: Option<f64>,
    /// Steps with the acceleration limit active.
    pub accel_saturated_steps: usize,
    /// Steps with the speed limit active.
    pub speed_saturated_steps: usize,
    /// Data-guided diagnostics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub data_guided: Option<DataGuidedReport>,
}

/// The content of `summary.json`.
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
    /// Measurement availability (the same stream for every tracker).
    pub measurements: GapStats,
    /// One entry per tracker.
    pub trackers: Vec<TrackerSummary>,
}

impl AnalyticRun {
    /// The run's metrics.
    pub fn summary(&self) -> Summary {
        let lqr_cost = self
            .trackers
            .iter()
            .find(|t| t.name == "lqr")
            .map(|t| t.cost);
        let mask: Vec<bool> = self.measurements.iter().map(Option::is_some).collect();
        Summary {
            mode: "analytic",
            skytrack_version: env!("CARGO_PKG_VERSION"),
            config: self.config.clone(),
            steps: self.truth.len(),
            residual_threshold_m: self.config.beta * self.config.footprint_radius_m(),
            measurements: GapStats::of(&mask),
            trackers: self
                .trackers
                .iter()
                .map(|t| TrackerSummary {
                    name: t.name.clone(),
                    error: ErrorStats::of(&t.steps.iter().map(|s| s.error_m).collect::<Vec<_>>()),
                    cost: t.cost,
                    eta_vs_lqr: lqr_cost.and_then(|j| relative_performance(j, t.cost)),
                    accel_saturated_steps: t.steps.iter().filter(|s| s.accel_saturated).count(),
                    speed_saturated_steps: t.steps.iter().filter(|s| s.speed_saturated).count(),
                    data_guided: t.data_guided.clone(),
                })
                .collect(),
        }
    }

    /// `steps.csv`: one row per step per UAV (here: per tracker's UAV copy).
    pub fn steps_csv(&self) -> String {
        let mut out = String::from(
            "k,t_s,uav,tracker,target_x,target_y,target_vx,target_vy,measured,meas_x,meas_y,\
             uav_x,uav_y,uav_vx,uav_vy,cmd_ux,cmd_uy,ux,uy,accel_saturated,speed_saturated,\
             estimate_x,estimate_y,error_m\n",
        );
        let opt = |v: Option<f64>| v.map(|x| format!("{x:.6}")).unwrap_or_default();
        for (j, t) in self.trackers.iter().enumerate() {
            for (k, ((s, m), r)) in self
                .truth
                .iter()
                .zip(&self.measurements)
                .zip(&t.steps)
                .enumerate()
            {
                let _ = writeln!(
                    out,
                    "{k},{:.3},{j},{},{:.6},{:.6},{:.6},{:.6},{},{},{},{:.6},{:.6},{:.6},{:.6},\
                     {:.6},{:.6},{:.6},{:.6},{},{},{},{},{:.6}",
                    s.t_s,
                    t.name,
                    s.position[0],
                    s.position[1],
                    s.velocity[0],
                    s.velocity[1],
                    u8::from(m.is_some()),
                    opt(m.map(|p| p[0])),
                    opt(m.map(|p| p[1])),
                    r.uav[0],
                    r.uav[1],
                    r.uav[2],
                    r.uav[3],
                    r.commanded[0],
                    r.commanded[1],
                    r.applied[0],
                    r.applied[1],
                    u8::from(r.accel_saturated),
                    u8::from(r.speed_saturated),
                    opt(r.estimate.map(|p| p[0])),
                    opt(r.estimate.map(|p| p[1])),
                    r.error_m,
                );
            }
        }
        out
    }

    /// A plain-text table of the per-tracker results.
    pub fn table(&self) -> String {
        let s = self.summary();
        let mut out = format!(
            "{:<9} {:>10} {:>10} {:>10} {:>9} {:>10}\n",
            "tracker", "mean d [m]", "rms d [m]", "max d [m]", "η vs lqr", "saturated"
        );
        for t in &s.trackers {
            let _ = writeln!(
                out,
                "{:<9} {:>10.2} {:>10.2} {:>10.2} {:>9} {:>10}",
                t.name,
                t.error.mean_m,
                t.error.rms_m,
                t.error.max_m,
                t.eta_vs_lqr
                    .map(|e| format!("{e:+.3}"))
                    .unwrap_or_else(|| "-".into()),
                t.accel_saturated_steps.max(t.speed_saturated_steps),
            );
        }
        let _ = write!(
            out,
            "measured {}/{} steps, {} gap(s)",
            s.measurements.measured_steps, s.steps, s.measurements.count
        );
        out
    }

    /// Writes steps.csv, summary.json, trajectories.png and error.png into `dir`.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, RunError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| RunError::Io { path, source }
        };
        let csv = dir.join("steps.csv");
        write_atomic(&csv, self.steps_csv().as_bytes()).map_err(io(&csv))?;
        let json = dir.join("summary.json");
        let text = serde_json::to_string_pretty(&self.summary()).map_err(|e| RunError::Io {
            path: json.clone(),
            source: e.into(),
        })?;
        write_atomic(&json, text.as_bytes()).map_err(io(&json))?;

        let measured_mask: Vec<bool> = self.measurements.iter().map(Option::is_some).collect();
        let target: Vec<Vector2<f64>> = self.truth.iter().map(|s| s.position).collect();
        let uav_paths: Vec<(String, Vec<Vector2<f64>>)> = self
            .trackers
            .iter()
            .map(|t| {
                (
                    t.name.clone(),
                    t.steps
                        .iter()
                        .map(|s| Vector2::new(s.uav[0], s.uav[1]))
                        .collect(),
                )
            })
            .collect();
        let title = format!(
            "{} target, σ² = {} m², seed {}",
            self.config.class.name(),
            self.config.noise_var_m2,
            self.config.seed
        );
        let traj = dir.join("trajectories.png");
        plot::trajectories(&traj, &title, &target, &self.measurements, &uav_paths).map_err(
            |reason| RunError::Plot {
                path: traj.clone(),
                reason,
            },
        )?;
        let times: Vec<f64> = self.truth.iter().map(|s| s.t_s).collect();
        let errors: Vec<(String, Vec<f64>)> = self
            .trackers
            .iter()
            .map(|t| (t.name.clone(), t.steps.iter().map(|s| s.error_m).collect()))
            .collect();
        let err = dir.join("error.png");
        plot::errors(&err, &title, &times, &errors, &measured_mask).map_err(|reason| {
            RunError::Plot {
                path: err.clone(),
                reason,
            }
        })?;
        Ok(vec![csv, json, traj, err])
    }
}
