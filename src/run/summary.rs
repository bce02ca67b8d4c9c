//! What a run's record says, computed (no I/O): tracking-error statistics, measurement gaps,
//! the realised-cost ratio η against the baseline copy, visibility shares and the agreement of
//! every pair of visibility models — per UAV copy.

use serde::Serialize;

use super::record::{Associated, ColourOutcome, CopyRecord, RunRecord, Visibility};
use crate::scenario::TrackerKind;

/// Mean, RMS, max and final of a tracking-error series d_k (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Mean of d_k.
    pub mean_m: f64,
    /// Root mean square of d_k.
    pub rms_m: f64,
    /// Largest d_k.
    pub max_m: f64,
    /// d_k at the last step.
    pub final_m: f64,
}

impl ErrorStats {
    /// Statistics of `errors`; all zero for an empty series.
    pub fn of(errors: &[f64]) -> Self {
        if errors.is_empty() {
            return Self {
                mean_m: 0.0,
                rms_m: 0.0,
                max_m: 0.0,
                final_m: 0.0,
            };
        }
        let n = errors.len() as f64;
        Self {
            mean_m: errors.iter().sum::<f64>() / n,
            rms_m: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            max_m: errors.iter().copied().fold(0.0, f64::max),
            final_m: errors[errors.len() - 1],
        }
    }
}

/// Runs of consecutive steps without a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GapStats {
    /// Steps with a measurement.
    pub measured_steps: usize,
    /// Share of steps with a measurement.
    pub measured_share: f64,
    /// Number of gaps (maximal runs of missing steps).
    pub count: usize,
    /// Mean gap length (steps); 0 without gaps.
    pub mean_length_steps: f64,
    /// Longest gap (steps).
    pub max_length_steps: usize,
}

impl GapStats {
    /// Gap statistics of a per-step "measured" mask.
    pub fn of(measured: &[bool]) -> Self {
        let mut lengths = Vec::new();
        let mut run = 0;
        for &m in measured {
            if m {
                if run > 0 {
                    lengths.push(run);
                }
                run = 0;
            } else {
                run += 1;
            }
        }
        if run > 0 {
            lengths.push(run);
        }
        let measured_steps = measured.iter().filter(|m| **m).count();
        Self {
            measured_steps,
            measured_share: if measured.is_empty() {
                0.0
            } else {
                measured_steps as f64 / measured.len() as f64
            },
            count: lengths.len(),
            mean_length_steps: if lengths.is_empty() {
                0.0
            } else {
                lengths.iter().sum::<usize>() as f64 / lengths.len() as f64
            },
            max_length_steps: lengths.iter().copied().max().unwrap_or(0),
        }
    }
}

/// Whether the target stayed in view: measured after it was first measured, and inside the
/// camera footprint c(h) (2.5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TargetLoss {
    /// The first step with a measurement (acquisition); `None`: never measured.
    pub acquired_step: Option<usize>,
    /// Share of the steps after acquisition without a measurement; `None` when there are none.
    pub unmeasured_after_acquisition_share: Option<f64>,
    /// The first step k with d_k > c(h); `None`: the target never left the footprint.
    pub first_outside_footprint_step: Option<usize>,
    /// The target left the footprint and d_k < c(h) never held again: lost for good.
    pub lost: bool,
}

impl TargetLoss {
    /// From each step's "measured" mask and d_k, with footprint radius `footprint_m`.
    pub fn of(measured: &[bool], errors_m: &[f64], footprint_m: f64) -> Self {
        let acquired_step = measured.iter().position(|&m| m);
        let after = acquired_step.map(|k| &measured[k + 1..]);
        let first_outside_footprint_step = errors_m.iter().position(|&d| d > footprint_m);
        Self {
            acquired_step,
            unmeasured_after_acquisition_share: after
                .filter(|a| !a.is_empty())
                .map(|a| a.iter().filter(|&&m| !m).count() as f64 / a.len() as f64),
            first_outside_footprint_step,
            lost: first_outside_footprint_step
                .is_some_and(|k| errors_m[k + 1..].iter().all(|&d| d >= footprint_m)),
        }
    }
}

/// Relative performance η (3.26) from realised closed-loop costs: (J_LQR − J) / J_LQR.
/// Positive: the tracker did better than the LQR baseline on the same run.
pub fn relative_performance(cost_lqr: f64, cost: f64) -> Option<f64> {
    (cost_lqr > 0.0).then(|| (cost_lqr - cost) / cost_lqr)
}

/// A visibility model's verdict read off a step's [`Visibility`].
type VisibilityTest = fn(&Visibility) -> bool;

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

impl VisibilitySummary {
    /// The shares over `vis` (one entry per step); `None` without any step.
    pub fn of(vis: &[Visibility]) -> Option<Self> {
        if vis.is_empty() {
            return None;
        }
        let share = |f: &dyn Fn(&Visibility) -> bool| {
            vis.iter().filter(|v| f(v)).count() as f64 / vis.len() as f64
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
        Some(Self {
            ideal_fov_share: share(&|v| v.ideal_fov),
            line_of_sight_share: share(&|v| v.line_of_sight),
            fov_visible_los_blocked_share: share(&|v| v.ideal_fov && !v.line_of_sight),
            los_visible_fov_outside_share: share(&|v| v.line_of_sight && !v.ideal_fov),
            rendered_share: rendered.then(|| share(&|v| v.rendered == Some(true))),
            agreement,
        })
    }
}

/// Steps without a measurement, by reason.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GapReasonCount {
    /// The reason, as in `steps.csv`'s `gap_reason` column.
    pub reason: &'static str,
    /// Steps with it.
    pub steps: usize,
}

/// Per-copy metrics for the summary and the printed table.
#[derive(Debug, Clone, PartialEq, Serialize)]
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
    /// d_k statistics over the steps after the transient, k ≥ m (t ≥ m·Ts); `None` when the
    /// run is no longer than its transient.
    pub error_after_transient: Option<ErrorStats>,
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
    /// Whether the target stayed in view (the UAV's footprint c(h)).
    pub target_loss: TargetLoss,
    /// Average minimum error (Figs 5.5–5.6, 5.9): the mean over steps of the smallest d_k among
    /// the UAVs flying this tracker on this target under this measurement model — how close the
    /// closest of them is. Only where two or more such UAVs fly.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_error_among_uavs_m: Option<f64>,
    /// Time to converge (Fig 3.11): the t_k from which d_k < [`SETTLED_ERROR_M`] holds to the
    /// end of the run; `None` when the last step is not below it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settling_time_s: Option<f64>,
    /// ‖ȳ_k − p_t‖ over the steps with a measurement: the error of the measurements themselves.
    pub measurement_error: ErrorStats,
    /// Visibility by model (scenario runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub visibility: Option<VisibilitySummary>,
    /// Data-guided diagnostics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub data_guided: Option<super::record::DataGuidedReport>,
    /// Q-learning diagnostics.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub qlearning: Option<super::record::QLearningReport>,
    /// Steps without a measurement by reason, in order of first occurrence.
    pub gap_reasons: Vec<GapReasonCount>,
    /// The colour detector's associations scored against the id image (rendered copies with
    /// the colour detector).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub colour_detector: Option<ColourScore>,
    /// The external detector's choices, scored the same way (when one replaced the scenario's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub external_detector: Option<ExternalDetectorScore>,
}

/// An external detector's score over a run ([`ColourScore`]; its detection is what it returned).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExternalDetectorScore {
    /// The detector's name.
    pub name: String,
    /// Its choices against the id image.
    #[serde(flatten)]
    pub score: ColourScore,
}

/// The colour detector against the id image's truth over a run. A frame is a positive when the
/// target has at least `min_target_pixels` pixels in the id image; a detection is the blob the
/// association chose.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ColourScore {
    /// Rendered frames scored.
    pub frames: usize,
    /// Frames in which the target is visible in the id image.
    pub target_visible_frames: usize,
    /// Detections that are the target (true positives).
    pub correct: usize,
    /// Detections that are a distractor (wrong associations).
    pub wrong_distractor: usize,
    /// Detections that are neither (false detections on buildings, ground).
    pub wrong_clutter: usize,
    /// Frames with the target visible and not detected (false negatives).
    pub missed: usize,
    /// correct / detections.
    pub precision: Option<f64>,
    /// correct / frames with the target visible.
    pub recall: Option<f64>,
    /// ‖ȳ − p_t‖ of the correct detections (m).
    pub correct_geolocation_error: ErrorStats,
}

impl ColourScore {
    /// The score of `copy`'s steps; `None` when it has no colour outcomes.
    pub fn of(copy: &CopyRecord, truth: &[skytrack_sim::motion::TargetState]) -> Option<Self> {
        let scored: Vec<_> = copy
            .steps
            .iter()
            .zip(truth)
            .filter_map(|(s, tr)| s.colour.map(|c| (s, c, tr)))
            .collect();
        if scored.is_empty() {
            return None;
        }
        let count =
            |f: &dyn Fn(&ColourOutcome) -> bool| scored.iter().filter(|(_, c, _)| f(c)).count();
        let correct = count(&|c| c.associated == Some(Associated::Target));
        let wrong_distractor = count(&|c| matches!(c.associated, Some(Associated::Distractor(_))));
        let wrong_clutter = count(&|c| c.associated == Some(Associated::Clutter));
        let visible = count(&|c| c.truth_visible);
        let missed = count(&|c| c.truth_visible && c.associated != Some(Associated::Target));
        let detections = correct + wrong_distractor + wrong_clutter;
        let errors: Vec<f64> = scored
            .iter()
            .filter(|(_, c, _)| c.associated == Some(Associated::Target))
            .filter_map(|(s, _, tr)| s.measurement.map(|m| (m - tr.position).norm()))
            .collect();
        Some(Self {
            frames: scored.len(),
            target_visible_frames: visible,
            correct,
            wrong_distractor,
            wrong_clutter,
            missed,
            precision: (detections > 0).then(|| correct as f64 / detections as f64),
            recall: (visible > 0).then(|| correct as f64 / visible as f64),
            correct_geolocation_error: ErrorStats::of(&errors),
        })
    }
}

impl TrackerSummary {
    /// The metrics of `copy`; `baseline` is the baseline tracker's copy of the same UAV under the
    /// same measurement model, when one ran (η is measured against it).
    pub fn of(copy: &CopyRecord, record: &RunRecord, baseline: Option<&CopyRecord>) -> Self {
        let t = copy;
        let mask: Vec<bool> = t.steps.iter().map(|s| s.measurement.is_some()).collect();
        let truth = &record.truth[t.target];
        let measurement_errors: Vec<f64> = t
            .steps
            .iter()
            .zip(truth)
            .filter_map(|(s, tr)| s.measurement.map(|m| (m - tr.position).norm()))
            .collect();
        let vis: Vec<Visibility> = t.steps.iter().filter_map(|s| s.visibility).collect();
        let errors: Vec<f64> = t.steps.iter().map(|s| s.error_m).collect();
        let mut gap_reasons: Vec<GapReasonCount> = Vec::new();
        for reason in t.steps.iter().filter_map(|s| s.gap) {
            match gap_reasons.iter_mut().find(|g| g.reason == reason.name()) {
                Some(g) => g.steps += 1,
                None => gap_reasons.push(GapReasonCount {
                    reason: reason.name(),
                    steps: 1,
                }),
            }
        }
        TrackerSummary {
            name: t.tracker.name().to_string(),
            uav: t.uav,
            target: t.target,
            gating: t.gating.map(|g| g.name()),
            error: ErrorStats::of(&errors),
            error_after_transient: (t.steps.len() > record.transient_steps).then(|| {
                let late: Vec<f64> = t.steps[record.transient_steps..]
                    .iter()
                    .map(|s| s.error_m)
                    .collect();
                ErrorStats::of(&late)
            }),
            cost: t.cost,
            eta_vs_lqr: baseline.and_then(|b| relative_performance(b.cost, t.cost)),
            accel_saturated_steps: t.steps.iter().filter(|s| s.accel_saturated).count(),
            speed_saturated_steps: t.steps.iter().filter(|s| s.speed_saturated).count(),
            measurements: GapStats::of(&mask),
            target_loss: TargetLoss::of(
                &mask,
                &errors,
                record
                    .footprints_m
                    .get(t.uav)
                    .copied()
                    .unwrap_or(f64::INFINITY),
            ),
            min_error_among_uavs_m: min_error_among_uavs(copy, record),
            settling_time_s: settling_step(&errors).and_then(|k| truth.get(k).map(|s| s.t_s)),
            measurement_error: ErrorStats::of(&measurement_errors),
            visibility: VisibilitySummary::of(&vis),
            data_guided: t.data_guided.clone(),
            qlearning: t.qlearning.clone(),
            gap_reasons,
            colour_detector: None,
            external_detector: None,
        }
        .with_detector_score(
            ColourScore::of(t, truth),
            record.external_detector.as_deref(),
        )
    }

    /// The detector's score, under the name of the detector that chose.
    fn with_detector_score(mut self, score: Option<ColourScore>, external: Option<&str>) -> Self {
        match external {
            Some(name) => {
                self.external_detector = score.map(|score| ExternalDetectorScore {
                    name: name.to_string(),
                    score,
                });
            }
            None => self.colour_detector = score,
        }
        self
    }
}

/// The error below which a run counts as converged for its settling time (m).
pub const SETTLED_ERROR_M: f64 = 0.1;

/// The first step from which every d_k is below [`SETTLED_ERROR_M`]; `None` when the last is not.
fn settling_step(errors_m: &[f64]) -> Option<usize> {
    // A NaN error counts as not settled.
    let below = |d: f64| d.partial_cmp(&SETTLED_ERROR_M) == Some(std::cmp::Ordering::Less);
    let settled = match errors_m.iter().rposition(|&d| !below(d)) {
        Some(last_above) => last_above + 1,
        None => 0,
    };
    (settled < errors_m.len()).then_some(settled)
}

/// The mean over steps of min_j d_k^j over the copies of `copy`'s tracker, target and
/// measurement model (one per UAV); `None` when `copy` is the only one.
fn min_error_among_uavs(copy: &CopyRecord, record: &RunRecord) -> Option<f64> {
    let peers: Vec<&CopyRecord> = record
        .copies
        .iter()
        .filter(|o| o.tracker == copy.tracker && o.target == copy.target && o.gating == copy.gating)
        .collect();
    if peers.len() < 2 {
        return None;
    }
    let steps = peers.iter().map(|p| p.steps.len()).min().unwrap_or(0);
    let minima: Vec<f64> = (0..steps)
        .map(|k| {
            peers
                .iter()
                .map(|p| p.steps[k].error_m)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    (!minima.is_empty()).then(|| minima.iter().sum::<f64>() / minima.len() as f64)
}

/// Per-copy metrics of a whole run, in the record's order; η pairs every copy with the
/// [`TrackerKind::BASELINE`] copy of the same UAV under the same measurement model.
pub fn summaries(record: &RunRecord) -> Vec<TrackerSummary> {
    record
        .copies
        .iter()
        .map(|c| {
            let baseline = record.copies.iter().find(|o| {
                o.tracker.is(TrackerKind::BASELINE) && o.uav == c.uav && o.gating == c.gating
            });
            TrackerSummary::of(c, record, baseline)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_stats_by_hand() {
        let s = ErrorStats::of(&[3.0, 4.0, 0.0, 5.0]);
        assert_eq!(s.mean_m, 3.0);
        assert!((s.rms_m - (50.0f64 / 4.0).sqrt()).abs() < 1e-15);
        assert_eq!(s.max_m, 5.0);
        assert_eq!(s.final_m, 5.0);
    }

    #[test]
    fn gaps_are_maximal_runs() {
        let m = [
            true, false, false, true, true, false, true, false, false, false,
        ];
        let g = GapStats::of(&m);
        assert_eq!(g.count, 3);
        assert_eq!(g.max_length_steps, 3);
        assert!((g.mean_length_steps - 2.0).abs() < 1e-15);
        assert_eq!(g.measured_steps, 4);
        assert!((g.measured_share - 0.4).abs() < 1e-15);
        assert_eq!(GapStats::of(&[true; 5]).count, 0);
    }

    #[test]
    fn target_loss_by_hand() {
        // Measured from step 2; of the 5 steps after it, 2 unmeasured. d leaves c = 10 m at
        // step 3 and comes back at step 5: not lost. Then it leaves for good at step 6.
        let measured = [false, false, true, true, false, true, false, true];
        let d = [5.0, 8.0, 9.0, 11.0, 12.0, 4.0, 10.5, 20.0];
        let loss = TargetLoss::of(&measured, &d, 10.0);
        assert_eq!(loss.acquired_step, Some(2));
        assert_eq!(loss.unmeasured_after_acquisition_share, Some(2.0 / 5.0));
        assert_eq!(loss.first_outside_footprint_step, Some(3));
        assert!(!loss.lost);
        let gone = TargetLoss::of(
            &measured,
            &[5.0, 11.0, 12.0, 10.0, 30.0, 12.0, 11.0, 20.0],
            10.0,
        );
        // Back to exactly c(h) is not back inside (d_k < c(h) is inside).
        assert!(gone.lost);
        let never = TargetLoss::of(&[false; 3], &[1.0; 3], 10.0);
        assert_eq!(
            (never.acquired_step, never.first_outside_footprint_step),
            (None, None)
        );
        assert_eq!(never.unmeasured_after_acquisition_share, None);
        assert!(!never.lost);
    }

    #[test]
    fn the_settling_step_is_where_the_error_stays_below_10_cm() {
        assert_eq!(settling_step(&[5.0, 0.05, 0.2, 0.09, 0.0]), Some(3));
        assert_eq!(settling_step(&[0.01, 0.02]), Some(0));
        // Not settled at the end, or NaN: no settling time.
        assert_eq!(settling_step(&[0.01, 0.5]), None);
        assert_eq!(settling_step(&[0.01, f64::NAN, 0.01]), Some(2));
        assert_eq!(settling_step(&[]), None);
    }

    #[test]
    fn eta_is_relative_saving() {
        assert_eq!(relative_performance(200.0, 50.0), Some(0.75));
        assert_eq!(relative_performance(0.0, 1.0), None);
    }

    fn vis(ideal_fov: bool, line_of_sight: bool, rendered: Option<bool>) -> Visibility {
        Visibility {
            ideal_fov,
            line_of_sight,
            los_fraction: 0.0,
            rendered,
        }
    }

    #[test]
    fn agreement_shares_by_hand() {
        // Four steps: (fov, los, rendered) = (1,1,1), (1,0,0), (0,1,1), (0,0,1).
        let steps = [
            vis(true, true, Some(true)),
            vis(true, false, Some(false)),
            vis(false, true, Some(true)),
            vis(false, false, Some(true)),
        ];
        let s = VisibilitySummary::of(&steps).unwrap();
        assert_eq!((s.ideal_fov_share, s.line_of_sight_share), (0.5, 0.5));
        assert_eq!(s.fov_visible_los_blocked_share, 0.25);
        assert_eq!(s.los_visible_fov_outside_share, 0.25);
        assert_eq!(s.rendered_share, Some(0.75));
        let pair = |a: &str, b: &str| {
            let g = s.agreement.iter().find(|g| g.a == a && g.b == b).unwrap();
            [g.both, g.only_a, g.only_b, g.neither]
        };
        assert_eq!(pair("ideal_fov", "line_of_sight"), [0.25, 0.25, 0.25, 0.25]);
        assert_eq!(pair("ideal_fov", "rendered"), [0.25, 0.25, 0.5, 0.0]);
        assert_eq!(pair("line_of_sight", "rendered"), [0.5, 0.0, 0.25, 0.25]);
        assert_eq!(s.agreement.len(), 3);
        // Without rendered copies there is one pair and no rendered share.
        let s = VisibilitySummary::of(&[vis(true, false, None)]).unwrap();
        assert_eq!((s.agreement.len(), s.rendered_share), (1, None));
        assert!(VisibilitySummary::of(&[]).is_none());
    }

    fn copy(
        tracker: TrackerKind,
        uav: usize,
        gating: Option<crate::scenario::MeasurementModel>,
        cost: f64,
    ) -> CopyRecord {
        CopyRecord {
            tracker: crate::run::external::TrackerId::Builtin(tracker),
            uav,
            target: 0,
            gating,
            steps: Vec::new(),
            cost,
            data_guided: None,
            qlearning: None,
        }
    }

    #[test]
    fn colour_scores_by_hand() {
        use super::super::record::{Associated, ColourOutcome, StepRecord};
        use nalgebra::Vector2;
        // Truth at the origin throughout; per step (visible in the id image, what was chosen,
        // the measurement): 1. target at (3, 4); 2. distractor 2 at (10, 0); 3. hidden, clutter
        // chosen at (0, 7); 4. visible, nothing chosen; 5. target at (0, 1); 6. not scored.
        let outcomes = [
            (Some(true), Some(Associated::Target), Some([3.0, 4.0])),
            (
                Some(true),
                Some(Associated::Distractor(2)),
                Some([10.0, 0.0]),
            ),
            (Some(false), Some(Associated::Clutter), Some([0.0, 7.0])),
            (Some(true), None, None),
            (Some(true), Some(Associated::Target), Some([0.0, 1.0])),
            (None, None, None),
        ];
        let mut c = copy(TrackerKind::Kf, 0, None, 0.0);
        for (visible, associated, m) in outcomes {
            c.steps.push(StepRecord {
                measurement: m.map(nalgebra::Vector2::from),
                colour: visible.map(|v| ColourOutcome {
                    truth_pixels: if v { 50 } else { 0 },
                    truth_visible: v,
                    candidates: 1,
                    associated,
                    distance2: None,
                }),
                ..bare_step(0.0)
            });
        }
        let truth = vec![
            skytrack_sim::motion::TargetState {
                t_s: 0.0,
                position: Vector2::zeros(),
                velocity: Vector2::zeros(),
            };
            6
        ];
        let s = ColourScore::of(&c, &truth).unwrap();
        assert_eq!((s.frames, s.target_visible_frames, s.correct), (5, 4, 2));
        assert_eq!((s.wrong_distractor, s.wrong_clutter, s.missed), (1, 1, 2));
        // 2 correct of 4 detections, 2 correct of 4 visible frames; errors 5 m and 1 m.
        assert_eq!((s.precision, s.recall), (Some(0.5), Some(0.5)));
        assert_eq!(s.correct_geolocation_error.mean_m, 3.0);
        assert!(ColourScore::of(&copy(TrackerKind::Kf, 0, None, 0.0), &truth).is_none());
    }

    #[test]
    fn eta_pairs_each_copy_with_its_own_baseline() {
        use crate::scenario::MeasurementModel::{IdealFov, Rendered};
        let record = analytic_record(
            vec![
                copy(TrackerKind::Lqr, 0, Some(IdealFov), 100.0),
                copy(TrackerKind::Dg2, 0, Some(IdealFov), 40.0),
                copy(TrackerKind::Lqr, 1, Some(IdealFov), 10.0),
                copy(TrackerKind::Dg2, 1, Some(IdealFov), 20.0),
                copy(TrackerKind::Dg2, 0, Some(Rendered), 50.0),
            ],
            2,
        );
        let eta: Vec<Option<f64>> = summaries(&record).iter().map(|s| s.eta_vs_lqr).collect();
        // (100 − 40)/100, (10 − 20)/10 for UAV 1, none where no baseline flew that model.
        assert_eq!(eta, [Some(0.0), Some(0.6), Some(0.0), Some(-1.0), None]);
    }

    /// A step with this d_k and nothing else recorded.
    fn bare_step(error_m: f64) -> super::super::record::StepRecord {
        use nalgebra::{Vector2, Vector4};
        super::super::record::StepRecord {
            uav: Vector4::zeros(),
            measurement: None,
            measurement_covariance: None,
            gap: None,
            visibility: None,
            detection: None,
            colour: None,
            commanded: Vector2::zeros(),
            applied: Vector2::zeros(),
            accel_saturated: false,
            speed_saturated: false,
            estimate: None,
            error_m,
        }
    }

    /// `c` with one step per error, nothing else recorded.
    fn with_errors(mut c: CopyRecord, errors_m: &[f64]) -> CopyRecord {
        c.steps = errors_m.iter().map(|&e| bare_step(e)).collect();
        c
    }

    /// A record of these copies of `uavs` UAVs and nothing else (no truth, no scene).
    fn analytic_record(copies: Vec<CopyRecord>, uavs: usize) -> RunRecord {
        RunRecord {
            truth: vec![Vec::new()],
            copies,
            buildings: Vec::new(),
            courtyards: Vec::new(),
            adapter: None,
            images_rendered: 0,
            frame_images: 0,
            contact_sheet: None,
            external_detector: None,
            transient_steps: 0,
            teams: Vec::new(),
            footprints_m: vec![30.0; uavs],
        }
    }

    #[test]
    fn the_average_minimum_error_takes_the_closest_uav_of_each_tracker_per_step() {
        use crate::scenario::MeasurementModel::IdealFov;
        let lqr = |uav, e: &[f64]| with_errors(copy(TrackerKind::Lqr, uav, Some(IdealFov), 1.0), e);
        let dg = |uav, e: &[f64]| with_errors(copy(TrackerKind::Dg2, uav, Some(IdealFov), 1.0), e);
        let record = analytic_record(
            vec![
                lqr(0, &[3.0, 1.0, 4.0]),
                lqr(1, &[2.0, 5.0, 0.0]),
                lqr(2, &[9.0, 9.0, 9.0]),
                dg(0, &[1.0, 1.0, 1.0]),
            ],
            3,
        );
        let m: Vec<Option<f64>> = summaries(&record)
            .iter()
            .map(|s| s.min_error_among_uavs_m)
            .collect();
        // The LQR's minima per step are 2, 1, 0 (mean 1) on every LQR copy; the one dg copy
        // flies alone.
        assert_eq!(m, [Some(1.0), Some(1.0), Some(1.0), None]);
    }
}
