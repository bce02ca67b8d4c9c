//! What a closed-loop run records, and the files made from it — shared by the analytic loop and
//! the physics-backed scenario runs: `steps.csv`, the per-tracker summary, the printed table and
//! the two plots.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};
use serde::Serialize;
use skytrack_control::ControlError;
use skytrack_control::dmd::DmdOptions;
use skytrack_control::tracker::{
    DataGuidedConfig, DataGuidedStats, DataGuidedTracker, FeedforwardUpdate, KalmanConfig,
    KalmanTracker, LqrDesign, LqrTracker, Tracker,
};
use skytrack_sim::motion::TargetState;

use crate::metrics::{ErrorStats, GapStats, relative_performance};
use crate::output::write_atomic;
use crate::plot;

/// Which trackers a run compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize, clap::ValueEnum)]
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

/// Everything needed to build any of the trackers.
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
}

/// A tracker of any kind, with access to its diagnostics.
pub enum AnyTracker {
    /// LQR baseline.
    Lqr(Box<LqrTracker>),
    /// Kalman filter baseline.
    Kf(Box<KalmanTracker>),
    /// Data-guided tracker.
    Dg(Box<DataGuidedTracker>),
}

impl AnyTracker {
    /// Builds a tracker of `kind`.
    pub fn new(
        kind: TrackerKind,
        design: &LqrDesign,
        p: &TrackerParams,
    ) -> Result<Self, ControlError> {
        Ok(match kind {
            TrackerKind::Lqr => AnyTracker::Lqr(Box::new(LqrTracker::new(design.clone()))),
            TrackerKind::Kf => AnyTracker::Kf(Box::new(KalmanTracker::new(design.clone(), p.kf)?)),
            TrackerKind::Dg1 | TrackerKind::Dg2 => {
                let (name, update) = if kind == TrackerKind::Dg1 {
                    (
                        "dg-alg1",
                        FeedforwardUpdate::OnResidual {
                            threshold_m: p.residual_threshold_m,
                        },
                    )
                } else {
                    ("dg-alg2", FeedforwardUpdate::EveryStep)
                };
                let config = DataGuidedConfig {
                    snapshots: p.snapshots,
                    dmd: p.dmd,
                    update,
                };
                AnyTracker::Dg(Box::new(DataGuidedTracker::new(
                    name,
                    design.clone(),
                    config,
                )?))
            }
        })
    }

    /// The tracker behind the common trait.
    pub fn as_tracker(&mut self) -> &mut dyn Tracker {
        match self {
            AnyTracker::Lqr(t) => t.as_mut(),
            AnyTracker::Kf(t) => t.as_mut(),
            AnyTracker::Dg(t) => t.as_mut(),
        }
    }

    /// Diagnostics of a data-guided tracker; `None` for the baselines.
    pub fn report(&self) -> Option<DataGuidedReport> {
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

/// The LQ design from diagonal weights.
pub fn lqr_design(
    model: skytrack_control::uav::UavModel,
    q_diag: [f64; 4],
    r_diag: [f64; 2],
) -> Result<LqrDesign, ControlError> {
    LqrDesign::new(
        model,
        Matrix4::from_diagonal(&Vector4::from(q_diag)),
        Matrix2::from_diagonal(&Vector2::from(r_diag)),
    )
}

/// One step's realised LQ cost eᵀQe + uᵀRu with e = x − [p_t; v_t] against the truth.
pub fn stage_cost(
    design: &LqrDesign,
    x: &Vector4<f64>,
    target: &TargetState,
    applied: &Vector2<f64>,
) -> f64 {
    let e = x - Vector4::new(
        target.position[0],
        target.position[1],
        target.velocity[0],
        target.velocity[1],
    );
    (e.transpose() * &design.q * e)[0] + (applied.transpose() * &design.r * applied)[0]
}

/// Visibility of the target at one step, under each model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Visibility {
    /// The ideal-FOV disc test (2.5)–(2.6).
    pub ideal_fov: bool,
    /// Ray-traced line of sight (buildings and camera frustum).
    pub line_of_sight: bool,
    /// Share of the target's sample points visible.
    pub los_fraction: f64,
    /// Whether the target was detected in the rendered frame (rendered copies only).
    pub rendered: Option<bool>,
}

/// A visibility model's verdict read off a step's [`Visibility`].
type VisibilityTest = fn(&Visibility) -> bool;

/// What the vision found in a rendered frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectionRecord {
    /// Target pixels.
    pub pixels: usize,
    /// Centroid (px), before the injected pixel noise.
    pub centroid: Vector2<f64>,
    /// First-order covariance of the geolocated position (m²), if it reached the ground.
    pub covariance: Option<Matrix2<f64>>,
}

/// One logged step of one UAV copy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// The UAV state x_k at the start of the step.
    pub uav: Vector4<f64>,
    /// The measurement the tracker got, if any.
    pub measurement: Option<Vector2<f64>>,
    /// The visibility models (absent in the analytic loop, which has no world).
    pub visibility: Option<Visibility>,
    /// The detection in the rendered frame (rendered copies only).
    pub detection: Option<DetectionRecord>,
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

/// What one tracker's UAV copy did over the run.
#[derive(Debug, Clone)]
pub struct TrackerRun {
    /// Tracker name.
    pub name: String,
    /// Index of the UAV this is a copy of.
    pub uav: usize,
    /// Index of the target it tracks.
    pub target: usize,
    /// The measurement model of this copy (scenario runs).
    pub gating: Option<&'static str>,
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
    /// Feed-forward re-solves.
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

/// Shares of steps by visibility model, for one UAV copy.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VisibilitySummary {
    /// Share of steps visible under the ideal FOV.
    pub ideal_fov_share: f64,
    /// Share of steps visible by line of sight.
    pub line_of_sight_share: f64,
    /// Share of steps where the ideal FOV says visible but line of sight is blocked.
    pub fov_visible_los_blocked_share: f64,
    /// Share of steps where line of sight sees the target outside the ideal FOV.
    pub los_visible_fov_outside_share: f64,
    /// Share of steps with a detection in the rendered frame (rendered copies).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rendered_share: Option<f64>,
    /// Every pair of the models present: both visible, only the first, only the second, neither.
    pub agreement: Vec<Agreement>,
}

/// How two visibility models agree over a run (shares of steps).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Agreement {
    /// First model.
    pub a: &'static str,
    /// Second model.
    pub b: &'static str,
    /// Both say visible.
    pub both: f64,
    /// Only the first.
    pub only_a: f64,
    /// Only the second.
    pub only_b: f64,
    /// Neither.
    pub neither: f64,
}

/// Per-tracker metrics for the summary and the printed table.
#[derive(Debug, Clone, Serialize)]
pub struct TrackerSummary {
    /// Tracker name.
    pub name: String,
    /// UAV index.
    pub uav: usize,
    /// Target index.
    pub target: usize,
    /// Measurement model (scenario runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gating: Option<&'static str>,
    /// d_k statistics over all steps.
    pub error: ErrorStats,
    /// Realised cost J.
    pub cost: f64,
    /// η = (J_LQR − J)/J_LQR (3.26) against the LQR copy of the same UAV, when one ran.
    pub eta_vs_lqr: Option<f64>,
    /// Steps with the acceleration limit active.
    pub accel_saturated_steps: usize,
    /// Steps with the speed limit active.
    pub speed_saturated_steps: usize,
    /// Measurement availability for this copy.
    pub measurements: GapStats,
    /// ‖ȳ_k − p_t‖ over the steps with a measurement: the error of the measurements themselves.
    pub measurement_error: ErrorStats,
    /// Visibility by model (scenario runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub visibility: Option<VisibilitySummary>,
    /// Data-guided diagnostics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub data_guided: Option<DataGuidedReport>,
}

/// A finished run: the targets' truth and every UAV copy's log.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// True state of each target at each step.
    pub truth: Vec<Vec<TargetState>>,
    /// One entry per (UAV, tracker) copy.
    pub trackers: Vec<TrackerRun>,
}

/// Why writing a run's files failed.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// A file could not be written.
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A plot could not be drawn.
    #[error("plot {path}: {reason}")]
    Plot {
        /// The file.
        path: PathBuf,
        /// The cause.
        reason: String,
    },
}

impl RunRecord {
    /// Per-copy metrics.
    pub fn summaries(&self) -> Vec<TrackerSummary> {
        self.trackers
            .iter()
            .map(|t| {
                let lqr_cost = self
                    .trackers
                    .iter()
                    .find(|o| o.name == "lqr" && o.uav == t.uav && o.gating == t.gating)
                    .map(|o| o.cost);
                let mask: Vec<bool> = t.steps.iter().map(|s| s.measurement.is_some()).collect();
                let truth = &self.truth[t.target];
                let measurement_errors: Vec<f64> = t
                    .steps
                    .iter()
                    .zip(truth)
                    .filter_map(|(s, tr)| s.measurement.map(|m| (m - tr.position).norm()))
                    .collect();
                let vis: Vec<Visibility> = t.steps.iter().filter_map(|s| s.visibility).collect();
                let share = |f: &dyn Fn(&Visibility) -> bool| {
                    vis.iter().filter(|v| f(v)).count() as f64 / vis.len().max(1) as f64
                };
                let rendered = vis.iter().all(|v| v.rendered.is_some());
                let mut models: Vec<(&'static str, VisibilityTest)> = vec![
                    ("ideal_fov", |v| v.ideal_fov),
                    ("line_of_sight", |v| v.line_of_sight),
                ];
                if rendered {
                    models.push(("rendered", |v| v.rendered == Some(true)));
                }
                let mut agreement = Vec::new();
                for i in 0..models.len() {
                    for j in i + 1..models.len() {
                        let ((a, fa), (b, fb)) = (models[i], models[j]);
                        agreement.push(Agreement {
                            a,
                            b,
                            both: share(&|v| fa(v) && fb(v)),
                            only_a: share(&|v| fa(v) && !fb(v)),
                            only_b: share(&|v| !fa(v) && fb(v)),
                            neither: share(&|v| !fa(v) && !fb(v)),
                        });
                    }
                }
                TrackerSummary {
                    name: t.name.clone(),
                    uav: t.uav,
                    target: t.target,
                    gating: t.gating,
                    error: ErrorStats::of(&t.steps.iter().map(|s| s.error_m).collect::<Vec<_>>()),
                    cost: t.cost,
                    eta_vs_lqr: lqr_cost.and_then(|j| relative_performance(j, t.cost)),
                    accel_saturated_steps: t.steps.iter().filter(|s| s.accel_saturated).count(),
                    speed_saturated_steps: t.steps.iter().filter(|s| s.speed_saturated).count(),
                    measurements: GapStats::of(&mask),
                    measurement_error: ErrorStats::of(&measurement_errors),
                    visibility: (!vis.is_empty()).then(|| VisibilitySummary {
                        ideal_fov_share: share(&|v| v.ideal_fov),
                        line_of_sight_share: share(&|v| v.line_of_sight),
                        fov_visible_los_blocked_share: share(&|v| v.ideal_fov && !v.line_of_sight),
                        los_visible_fov_outside_share: share(&|v| v.line_of_sight && !v.ideal_fov),
                        rendered_share: rendered.then(|| share(&|v| v.rendered == Some(true))),
                        agreement,
                    }),
                    data_guided: t.data_guided.clone(),
                }
            })
            .collect()
    }

    /// `steps.csv`: one row per step per UAV copy.
    pub fn steps_csv(&self) -> String {
        let mut out = String::from(
            "k,t_s,uav,tracker,gating,target,target_x,target_y,target_vx,target_vy,measured,meas_x,\
             meas_y,uav_x,uav_y,uav_vx,uav_vy,cmd_ux,cmd_uy,ux,uy,accel_saturated,speed_saturated,\
             estimate_x,estimate_y,error_m,ideal_fov,line_of_sight,rendered,los_fraction,\
             target_pixels,centroid_u,centroid_v,cov_xx,cov_xy,cov_yy\n",
        );
        let opt = |v: Option<f64>| v.map(|x| format!("{x:.6}")).unwrap_or_default();
        let flag = |v: Option<bool>| v.map(|b| u8::from(b).to_string()).unwrap_or_default();
        for t in &self.trackers {
            for (k, (s, r)) in self.truth[t.target].iter().zip(&t.steps).enumerate() {
                let m = r.measurement;
                let v = r.visibility;
                let d = r.detection;
                let cov = d.and_then(|d| d.covariance);
                let _ = writeln!(
                    out,
                    "{k},{:.3},{},{},{},{},{:.6},{:.6},{:.6},{:.6},{},{},{},{:.6},{:.6},{:.6},{:.6},\
                     {:.6},{:.6},{:.6},{:.6},{},{},{},{},{:.6},{},{},{},{},{},{},{},{},{},{}",
                    s.t_s,
                    t.uav,
                    t.name,
                    t.gating.unwrap_or(""),
                    t.target,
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
                    flag(v.map(|v| v.ideal_fov)),
                    flag(v.map(|v| v.line_of_sight)),
                    flag(v.and_then(|v| v.rendered)),
                    opt(v.map(|v| v.los_fraction)),
                    d.map(|d| d.pixels.to_string()).unwrap_or_default(),
                    opt(d.map(|d| d.centroid[0])),
                    opt(d.map(|d| d.centroid[1])),
                    opt(cov.map(|c| c[(0, 0)])),
                    opt(cov.map(|c| c[(0, 1)])),
                    opt(cov.map(|c| c[(1, 1)])),
                );
            }
        }
        out
    }

    /// A plain-text table of the per-copy results.
    pub fn table(&self) -> String {
        let summaries = self.summaries();
        let mut out = format!(
            "{:<4} {:<14} {:<9} {:>10} {:>10} {:>10} {:>9} {:>9}\n",
            "uav",
            "measurement",
            "tracker",
            "mean d [m]",
            "rms d [m]",
            "max d [m]",
            "η vs lqr",
            "measured"
        );
        for t in &summaries {
            let _ = writeln!(
                out,
                "{:<4} {:<14} {:<9} {:>10.2} {:>10.2} {:>10.2} {:>9} {:>8.0}%",
                t.uav,
                t.gating.unwrap_or("analytic"),
                t.name,
                t.error.mean_m,
                t.error.rms_m,
                t.error.max_m,
                t.eta_vs_lqr
                    .map(|e| format!("{e:+.3}"))
                    .unwrap_or_else(|| "-".into()),
                t.measurements.measured_share * 100.0,
            );
        }
        out.pop();
        out
    }

    /// Writes `steps.csv`, `summary.json` (the given value), `trajectories.png` and `error.png`.
    pub fn write(
        &self,
        dir: &Path,
        summary: &impl Serialize,
        title: &str,
        buildings: &[[Vector2<f64>; 4]],
    ) -> Result<Vec<PathBuf>, WriteError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| WriteError::Io { path, source }
        };
        let csv = dir.join("steps.csv");
        write_atomic(&csv, self.steps_csv().as_bytes()).map_err(io(&csv))?;
        let json = dir.join("summary.json");
        let text = serde_json::to_string_pretty(summary).map_err(|e| WriteError::Io {
            path: json.clone(),
            source: e.into(),
        })?;
        write_atomic(&json, text.as_bytes()).map_err(io(&json))?;

        let target = self.trackers.first().map(|t| t.target).unwrap_or(0);
        let truth: Vec<Vector2<f64>> = self.truth[target].iter().map(|s| s.position).collect();
        let series: Vec<plot::UavSeries> = self
            .trackers
            .iter()
            .map(|t| plot::UavSeries {
                label: {
                    let mut l = t.name.clone();
                    if self.trackers.iter().any(|o| o.uav != 0) {
                        l = format!("uav{} · {l}", t.uav);
                    }
                    if let Some(g) = t
                        .gating
                        .filter(|_| self.trackers.iter().any(|o| o.gating != t.gating))
                    {
                        l = format!("{l} · {g}");
                    }
                    l
                },
                path: t
                    .steps
                    .iter()
                    .map(|s| Vector2::new(s.uav[0], s.uav[1]))
                    .collect(),
                measured: t.steps.iter().map(|s| s.measurement.is_some()).collect(),
                measurements: t.steps.iter().filter_map(|s| s.measurement).collect(),
                errors: t.steps.iter().map(|s| s.error_m).collect(),
            })
            .collect();
        let traj = dir.join("trajectories.png");
        plot::trajectories(&traj, title, &truth, &series, buildings).map_err(|reason| {
            WriteError::Plot {
                path: traj.clone(),
                reason,
            }
        })?;
        let times: Vec<f64> = self.truth[target].iter().map(|s| s.t_s).collect();
        let err = dir.join("error.png");
        plot::errors(&err, title, &times, &series).map_err(|reason| WriteError::Plot {
            path: err.clone(),
            reason,
        })?;
        Ok(vec![csv, json, traj, err])
    }
}
