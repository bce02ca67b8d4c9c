//! What a run records: the targets' truth and, per UAV copy, one [`StepRecord`] per control step
//! — the same for the analytic and the scenario loop. Output writers take a [`RunRecord`] and
//! nothing else from the run.

use nalgebra::{Matrix2, Vector2, Vector4};
use serde::Serialize;
use skytrack_control::InvalidMeasurement;
use skytrack_render::AdapterReport;
use skytrack_sim::motion::TargetState;

use super::contact_sheet::ContactSheet;
use super::external::TrackerId;
use crate::scenario::{MeasurementModel, QEstimatorSpec};

/// What a copy sensed at a step it has not yet acted on: the measurement its tracker will get
/// (or the gap's reason) and, in the physics world, the target's visibility.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensedStep {
    /// The measurement, or why there is none.
    pub measurement: Result<skytrack_control::Measurement, GapReason>,
    /// The visibility under each model (`None` in the analytic loop).
    pub visibility: Option<Visibility>,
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

/// What the blob the colour detector associated is, by the id image under its pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Associated {
    /// Mostly the target's pixels: a right association.
    Target,
    /// Mostly distractor i's pixels: a wrong association.
    Distractor(usize),
    /// Mostly something else (a building, the ground): a false detection.
    Clutter,
}

impl Associated {
    /// How `steps.csv` writes it: `target`, `distractor:i` or `clutter`.
    pub fn label(self) -> String {
        match self {
            Associated::Target => "target".into(),
            Associated::Distractor(i) => format!("distractor:{i}"),
            Associated::Clutter => "clutter".into(),
        }
    }
}

/// The colour detector at one rendered step, scored against the id image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourOutcome {
    /// The target's pixels in the id image (the truth).
    pub truth_pixels: usize,
    /// Whether that is enough to count as visible (the UAV's `min_target_pixels`).
    pub truth_visible: bool,
    /// Blobs of the target's colour found (the candidates).
    pub candidates: usize,
    /// What the chosen blob is; `None` when none was chosen.
    pub associated: Option<Associated>,
    /// Squared Mahalanobis distance of the chosen blob from the gate's prediction (`None`:
    /// nothing chosen, or the first association, which has no prediction).
    pub distance2: Option<f64>,
}

/// Why a step has no measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GapReason {
    /// The analytic loop's gap mask (`--gaps`).
    GapMask,
    /// The copy's gating model (ideal FOV, line of sight) said the target is not visible.
    NotVisible,
    /// Rendered: the target was not found in the frame.
    NotDetected,
    /// Rendered: the line of sight through the centroid does not reach the ground plane.
    MissesGround,
    /// Rendered, colour detector: blobs of the target's colour, none inside the association
    /// gate.
    OutsideGate,
    /// The measurement was refused at the chokepoint (non-finite, bad covariance).
    Refused(InvalidMeasurement),
}

impl GapReason {
    /// The name used in `steps.csv` and the summary.
    pub fn name(self) -> &'static str {
        match self {
            GapReason::GapMask => "gap_mask",
            GapReason::NotVisible => "not_visible",
            GapReason::NotDetected => "not_detected",
            GapReason::MissesGround => "misses_ground",
            GapReason::OutsideGate => "outside_gate",
            GapReason::Refused(r) => r.name(),
        }
    }
}

/// One logged step of one UAV copy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// The UAV state x_k at the start of the step.
    pub uav: Vector4<f64>,
    /// The measured position the tracker got, if any.
    pub measurement: Option<Vector2<f64>>,
    /// Its covariance (m²).
    pub measurement_covariance: Option<nalgebra::Matrix2<f64>>,
    /// Why there was none.
    pub gap: Option<GapReason>,
    /// The visibility models (absent in the analytic loop, which has no world).
    pub visibility: Option<Visibility>,
    /// The detection in the rendered frame (rendered copies only).
    pub detection: Option<DetectionRecord>,
    /// The colour detector's association, scored (rendered copies with the colour detector).
    pub colour: Option<ColourOutcome>,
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

/// Diagnostics of a data-guided tracker at the end of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DataGuidedReport {
    /// Feed-forward re-solves.
    pub feedforward_updates: usize,
    /// Fits or designs that failed.
    pub failures: usize,
    /// Steps the augmented law commanded.
    pub augmented_steps: usize,
    /// Of the feed-forward updates, those whose operator carried the noise-bias correction
    /// (3.8): 0 where it is off, or skipped on every fit.
    pub noise_corrected_updates: usize,
    /// The operator in the loop at the end (row-major), if any.
    pub operator: Option<Vec<Vec<f64>>>,
    /// Its eigenvalues [re, im].
    pub eigenvalues: Option<Vec<[f64; 2]>>,
    /// Its spectral radius.
    pub spectral_radius: Option<f64>,
    /// ‖𝒜̂ − 𝒜‖_F of that operator against the target's exact one, where the target has one
    /// (the spiral about the origin, position observable): the bias (3.8) corrects.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub operator_error: Option<f64>,
}

/// Where a Q-learner ended, as `summary.json` names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LearnerOutcome {
    /// Still in an estimation interval.
    Learning,
    /// The gain stopped changing (‖K_{j+1} − K_j‖ below the tolerance).
    Converged,
    /// The most intervals allowed were used.
    IterationLimit,
    /// It gave up and fell back to the initial gain.
    Diverged,
}

/// Why a Q-learner gave up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Divergence {
    /// The estimated H_uu is not positive definite.
    #[serde(rename = "indefinite_h_uu")]
    IndefiniteInputBlock,
    /// The estimate held NaN or infinity.
    #[serde(rename = "non_finite")]
    NonFinite,
    /// The state left its bound.
    #[serde(rename = "state_unbounded")]
    StateUnbounded,
}

impl From<skytrack_control::qlearning::DivergenceReason> for Divergence {
    fn from(r: skytrack_control::qlearning::DivergenceReason) -> Self {
        use skytrack_control::qlearning::DivergenceReason as R;
        match r {
            R::IndefiniteInputBlock => Divergence::IndefiniteInputBlock,
            R::NonFinite => Divergence::NonFinite,
            R::StateUnbounded => Divergence::StateUnbounded,
        }
    }
}

impl std::fmt::Display for Divergence {
    /// The name `summary.json` gives it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Divergence::IndefiniteInputBlock => "indefinite_h_uu",
            Divergence::NonFinite => "non_finite",
            Divergence::StateUnbounded => "state_unbounded",
        })
    }
}

impl std::fmt::Display for LearnerOutcome {
    /// The name `summary.json` gives it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            LearnerOutcome::Learning => "learning",
            LearnerOutcome::Converged => "converged",
            LearnerOutcome::IterationLimit => "iteration_limit",
            LearnerOutcome::Diverged => "diverged",
        })
    }
}

/// Diagnostics of the Q-learning tracker at the end of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QLearningReport {
    /// p, parameters of the Q-function.
    pub parameters: usize,
    /// Unknowns of each interval's regression: p, and LSTD-Q's constant.
    pub unknowns: usize,
    /// N, samples per estimation interval.
    pub samples_per_interval: usize,
    /// N below twice the regression's unknowns (p, and LSTD-Q's constant): estimates are poor
    /// with any noise.
    pub few_samples: bool,
    /// N below the unknowns: each interval's regression is underdetermined (run only when
    /// allowed).
    pub underdetermined: bool,
    /// The interval estimator, `rls` or `lstd`.
    pub estimator: QEstimatorSpec,
    /// Where the learner ended.
    pub status: LearnerOutcome,
    /// The interval it is in, or the improvements made.
    pub iteration: usize,
    /// Why it diverged.
    pub divergence: Option<Divergence>,
    /// ‖K_j − K*‖ / ‖K*‖ for K_1, K_2, … in the learner's coordinates. K* is the discounted
    /// LQR gain of the UAV model on the relative state (`qlearning`), or on [e; z] the
    /// discounted augmented-LQR gain of the target operator in the loop at the end
    /// (`qlearning-ez`); empty when there is none.
    pub gain_errors: Vec<f64>,
    /// Samples that entered the regression.
    pub samples_used: usize,
    /// Samples dropped because a limit clipped the input.
    pub dropped_saturated: usize,
    /// Policy improvements made.
    pub improvements: usize,
}

impl QLearningReport {
    /// ‖K − K*‖/‖K*‖ of the gain in the loop after j estimation intervals: K_{j+1} while
    /// learning went on, the last gain once it stopped, K_1 again once it diverged.
    pub fn gain_error_after(&self, j: usize) -> Option<f64> {
        let errors = &self.gain_errors;
        if errors.is_empty() {
            return None;
        }
        if self.status == LearnerOutcome::Diverged && j >= self.iteration {
            return errors.first().copied();
        }
        errors.get(j.min(errors.len() - 1)).copied()
    }
}

/// What one UAV copy did over the run.
#[derive(Debug, Clone, PartialEq)]
pub struct CopyRecord {
    /// The tracker it flew.
    pub tracker: TrackerId,
    /// Index of the UAV this is a copy of.
    pub uav: usize,
    /// Index of the target it tracks.
    pub target: usize,
    /// The measurement model of this copy (scenario runs; `None` in the analytic loop).
    pub gating: Option<MeasurementModel>,
    /// One record per step.
    pub steps: Vec<StepRecord>,
    /// Realised cost J = Σ eᵀQe + uᵀRu, e = x − [p_t; v_t] (truth), u applied.
    pub cost: f64,
    /// Data-guided diagnostics (for dg trackers).
    pub data_guided: Option<DataGuidedReport>,
    /// Q-learning diagnostics (the qlearning tracker).
    pub qlearning: Option<QLearningReport>,
}

/// A finished run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// True state of each target at each step.
    pub truth: Vec<Vec<TargetState>>,
    /// One entry per UAV copy, ordered by measurement model, then UAV, then tracker.
    pub copies: Vec<CopyRecord>,
    /// Building footprints' outer rings (scenario runs): the boxes' corners, then the prisms'
    /// rings, for the plot.
    pub buildings: Vec<Vec<Vector2<f64>>>,
    /// The prisms' courtyards (their footprints' holes), drawn over the buildings in the plot.
    pub courtyards: Vec<Vec<Vector2<f64>>>,
    /// The adapter that rendered, if anything was rendered.
    pub adapter: Option<AdapterReport>,
    /// Camera images rendered (measurements and saved frames).
    pub images_rendered: usize,
    /// Frame images handed to the frame sink (colour and id images count one each).
    pub frame_images: usize,
    /// A few frames of the first rendered copy with what the vision found (rendered runs).
    pub contact_sheet: Option<ContactSheet>,
    /// Steps of the transient: the m snapshots before the data-guided law may act. The error
    /// "after the transient" is taken over steps k ≥ m, i.e. t ≥ m·Ts, for every tracker alike.
    pub transient_steps: usize,
    /// What the `dg2-team` copies' exchanges did: one team per target (and measurement model).
    pub teams: Vec<TeamReport>,
    /// The external detector that replaced the scenario's on rendered copies, by name.
    pub external_detector: Option<String>,
    /// Each UAV's camera footprint radius c(h) (2.5) (m), by UAV index.
    pub footprints_m: Vec<f64>,
}

/// A team's graph and what its exchanges did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TeamReport {
    /// The target the team tracks.
    pub target: usize,
    /// The measurement model its copies fly under (scenario runs).
    pub measurement: Option<&'static str>,
    /// The UAVs (graph node i is UAV `uavs[i]`).
    pub uavs: Vec<usize>,
    /// Members.
    pub agents: usize,
    /// The graph's edges (UAV indices).
    pub edges: Vec<(usize, usize)>,
    /// Eigenvalues of the Laplacian, ascending.
    pub laplacian_eigenvalues: Vec<f64>,
    /// λ₂.
    pub lambda2: f64,
    /// λ_N.
    pub lambda_max: f64,
    /// The step ε or k_I in use.
    pub step: f64,
    /// ‖I − εL − 11ᵀ/N‖₂, the per-round contraction of the disagreement.
    pub rate: f64,
    /// Exchanges held.
    pub exchanges: usize,
    /// Exchanges skipped (fewer than two members with a model; with the dynamic and per-edge
    /// methods, any member without one).
    pub skipped: usize,
    /// Directed messages sent and dropped.
    pub messages_sent: usize,
    /// Of those, dropped.
    pub messages_dropped: usize,
    /// Adoptions refused by a member (it kept its own model).
    pub adoption_failures: usize,
}

impl TeamReport {
    /// The report of `team`, which tracks `target` with `uavs` under `measurement`.
    pub fn of(
        team: &skytrack_control::team::TeamConsensus,
        target: usize,
        uavs: Vec<usize>,
        measurement: Option<&'static str>,
    ) -> Self {
        let g = team.graph();
        let s = team.stats();
        Self {
            target,
            measurement,
            uavs,
            agents: g.agents(),
            edges: g.edges().to_vec(),
            laplacian_eigenvalues: g.spectrum().to_vec(),
            lambda2: g.lambda2(),
            lambda_max: g.lambda_max(),
            step: team.step(),
            rate: g.rate(team.step()),
            exchanges: s.exchanges,
            skipped: s.skipped,
            messages_sent: s.messages_sent,
            messages_dropped: s.messages_dropped,
            adoption_failures: s.adoption_failures,
        }
    }
}

impl RunRecord {
    /// Number of control steps.
    pub fn steps(&self) -> usize {
        self.truth.first().map_or(0, Vec::len)
    }
}
