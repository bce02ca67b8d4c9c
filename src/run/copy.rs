//! One UAV flown by one tracker: the unit both closed loops are made of.
//!
//! [`UavCopy::advance`] is one control step: the tracker maps (x_k, measurement) to u_k, the
//! UAV model (2.1) saturates and integrates it, the realised stage cost is added and the step is
//! logged. The analytic loop and the scenario loop differ only in where the measurement comes
//! from.

use nalgebra::{Vector2, Vector4};
use skytrack_control::Measurement;
use skytrack_control::tracker::{DataGuidedTracker, LqrDesign};
use skytrack_sim::motion::TargetState;

use super::any_tracker::AnyTracker;
use super::error::{Diverged, RunError};
use super::external::{CopyInfo, ExternalCopy, TrackerChoice, TrackerId};
use super::record::{CopyRecord, GapReason, StepRecord};
use crate::scenario::{MeasurementModel, TrackerParams};
use crate::streams::Streams;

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

/// Which UAV a copy is of, what it tracks and under which measurement model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CopyOf {
    /// The UAV's index.
    pub uav: usize,
    /// The target it tracks.
    pub target: usize,
    /// The measurement model (scenario copies; `None` in the analytic loop).
    pub gating: Option<MeasurementModel>,
}

/// One UAV flown by one tracker, with its log.
#[derive(Debug)]
pub struct UavCopy {
    id: TrackerId,
    of: CopyOf,
    tracker: AnyTracker,
    design: LqrDesign,
    state: Vector4<f64>,
    steps: Vec<StepRecord>,
    cost: f64,
}

impl UavCopy {
    /// The data-guided tracker this copy flies, if it flies one (for a team's exchange).
    pub fn data_guided_mut(&mut self) -> Option<&mut DataGuidedTracker> {
        self.tracker.data_guided_mut()
    }

    /// The tracker it flies.
    pub fn tracker(&self) -> &TrackerId {
        &self.id
    }

    /// A copy of the UAV `of` names at `start`, flown by a new `choice` tracker, with room for
    /// `steps` records; a learner's exploration stream is the UAV's of the run's `streams`.
    pub fn new(
        choice: &TrackerChoice,
        of: CopyOf,
        design: &LqrDesign,
        params: &TrackerParams,
        start: Vector4<f64>,
        steps: usize,
        streams: Streams,
    ) -> Result<Self, RunError> {
        let tracker = match choice {
            TrackerChoice::Builtin(kind) => {
                let exploration_seed = streams.exploration_seed(of.uav);
                AnyTracker::new(*kind, design, params, exploration_seed)
                    .map_err(RunError::Tracker)?
            }
            TrackerChoice::External(factory) => {
                let info = CopyInfo {
                    uav: of.uav,
                    target: of.target,
                    measurement_model: of.gating,
                    ts_s: design.model.ts_s,
                    start,
                    max_accel_mps2: design.model.max_accel_mps2,
                    max_speed_mps: design.model.max_speed_mps,
                };
                let copy = ExternalCopy::new(factory.as_ref(), &info).map_err(|source| {
                    RunError::External {
                        tracker: factory.name().to_string(),
                        uav: of.uav,
                        step: None,
                        source,
                    }
                })?;
                AnyTracker::External(Box::new(copy))
            }
        };
        Ok(Self {
            id: choice.id(),
            of,
            tracker,
            design: design.clone(),
            state: start,
            steps: Vec::with_capacity(steps),
            cost: 0.0,
        })
    }

    /// The UAV's state x_k = [p, v] now.
    pub fn state(&self) -> Vector4<f64> {
        self.state
    }

    /// Its LQ design: the UAV model (2.1) with its limits, and the weights Q, R.
    pub fn design(&self) -> &LqrDesign {
        &self.design
    }

    /// Which UAV this is a copy of.
    pub fn of(&self) -> CopyOf {
        self.of
    }

    /// The tracker's current idea of where the target is.
    pub fn target_estimate(&self) -> Option<Vector2<f64>> {
        self.tracker.target_estimate()
    }

    /// The steps logged so far.
    pub fn steps(&self) -> &[StepRecord] {
        &self.steps
    }

    /// One control step against the target's true state `truth`: the tracker gets
    /// `measurement` (a gap when it is `Err`, with the reason logged), the model (2.1) applies the
    /// saturated command, the realised cost is added. Returns the step's record, for the caller
    /// to add what it observed (visibility, detection).
    pub fn advance(
        &mut self,
        measurement: Result<Measurement, GapReason>,
        truth: &TargetState,
    ) -> Result<&mut StepRecord, RunError> {
        let x = self.state;
        let m = measurement.ok();
        let commanded = self.tracker.step(&x, m);
        if let Some(source) = self.tracker.take_fault() {
            return Err(RunError::External {
                tracker: self.id.name().to_string(),
                uav: self.of.uav,
                step: Some(self.steps.len()),
                source,
            });
        }
        if !commanded.iter().all(|v| v.is_finite()) {
            return Err(Diverged {
                tracker: self.id.name().to_string(),
                uav: self.of.uav,
                step: self.steps.len(),
            }
            .into());
        }
        let st = self.design.model.step(&x, &commanded);
        self.tracker
            .applied(&st.applied_accel, st.accel_saturated || st.speed_saturated);
        self.cost += stage_cost(&self.design, &x, truth, &st.applied_accel);
        self.steps.push(StepRecord {
            uav: x,
            measurement: m.map(|m| m.position_m()),
            measurement_covariance: m.map(|m| m.covariance_m2()),
            gap: measurement.err(),
            visibility: None,
            detection: None,
            colour: None,
            commanded,
            applied: st.applied_accel,
            accel_saturated: st.accel_saturated,
            speed_saturated: st.speed_saturated,
            estimate: self.tracker.target_estimate(),
            error_m: (Vector2::new(x[0], x[1]) - truth.position).norm(),
        });
        self.state = st.state;
        let last = self.steps.len() - 1;
        Ok(&mut self.steps[last])
    }

    /// The copy's record at the end of the run.
    pub fn finish(self) -> CopyRecord {
        CopyRecord {
            tracker: self.id,
            uav: self.of.uav,
            target: self.of.target,
            gating: self.of.gating,
            data_guided: self.tracker.report(),
            qlearning: self.tracker.qlearning_report(),
            steps: self.steps,
            cost: self.cost,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skytrack_control::uav::UavModel;

    const OF: CopyOf = CopyOf {
        uav: 0,
        target: 0,
        gating: None,
    };

    fn params() -> TrackerParams {
        let t =
            crate::scenario::Tuning::try_from(&crate::scenario::TrackingSpec::default()).unwrap();
        t.for_uav(1.0, 28.0, 8.0)
    }

    fn design(max_accel: f64, max_speed: f64) -> LqrDesign {
        let model = UavModel::new(2.0, max_accel, max_speed).unwrap();
        crate::scenario::lqr_design(model, [1.0, 1.0, 0.1, 0.1], [0.5, 0.5]).unwrap()
    }

    /// An LQR copy of UAV 0 at `start` under design `d`.
    fn lqr_copy(d: &LqrDesign, start: Vector4<f64>) -> UavCopy {
        UavCopy::new(
            &TrackerChoice::Builtin(crate::scenario::TrackerKind::Lqr),
            OF,
            d,
            &params(),
            start,
            2,
            Streams::new(1),
        )
        .unwrap()
    }

    fn target(x: f64, y: f64, vx: f64) -> TargetState {
        TargetState {
            t_s: 0.0,
            position: Vector2::new(x, y),
            velocity: Vector2::new(vx, 0.0),
        }
    }

    #[test]
    fn advance_applies_the_lqr_law_the_model_and_the_cost_by_hand() {
        // scipy's gain for this design: K = [k_p I, k_v I] (see the control crate's tests).
        let (kp, kv) = (0.293_924_785_209_386_64, 0.772_326_840_369_290_7);
        let d = design(f64::INFINITY, f64::INFINITY);
        let start = Vector4::new(0.0, -30.0, 0.0, 0.0);
        let mut c = lqr_copy(&d, start);
        let truth = target(10.0, 0.0, 1.0);
        let y = Measurement::with_variance(Vector2::new(10.0, 0.0), 1.0).unwrap();
        let r = *c.advance(Ok(y), &truth).unwrap();
        // u = −K (x − [ȳ; 0]) = −k_p (p − ȳ) at rest.
        let u = Vector2::new(10.0 * kp, 30.0 * kp);
        assert!((r.commanded - u).norm() < 1e-9, "{}", r.commanded);
        assert_eq!(r.applied, r.commanded, "no limits");
        assert!((r.error_m - (100.0f64 + 900.0).sqrt()).abs() < 1e-12);
        assert_eq!(
            (r.measurement, r.gap),
            (Some(Vector2::new(10.0, 0.0)), None)
        );
        // x₁ = A x₀ + B u with Ts = 2: p += 2 u, v += 2 u.
        let x1 = c.state();
        assert!(
            (x1 - Vector4::new(2.0 * u[0], -30.0 + 2.0 * u[1], 2.0 * u[0], 2.0 * u[1])).norm()
                < 1e-9
        );
        // J₀ = eᵀQe + uᵀRu with e = x₀ − [p_t; v_t] = (−10, −30, −1, 0).
        let j0 = 100.0 + 900.0 + 0.1 * 1.0 + 0.5 * u.norm_squared();
        // A gap: the baseline holds ȳ, the reason is logged, the cost accumulates.
        let r = *c.advance(Err(GapReason::NotVisible), &truth).unwrap();
        assert_eq!((r.measurement, r.gap), (None, Some(GapReason::NotVisible)));
        let u1 = -(Vector2::new(x1[0] - 10.0, x1[1]) * kp + Vector2::new(x1[2], x1[3]) * kv);
        assert!((r.commanded - u1).norm() < 1e-9);
        let e1 = x1 - Vector4::new(10.0, 0.0, 1.0, 0.0);
        let j1 = e1[0].powi(2)
            + e1[1].powi(2)
            + 0.1 * (e1[2].powi(2) + e1[3].powi(2))
            + 0.5 * u1.norm_squared();
        let rec = c.finish();
        assert!(
            (rec.cost - (j0 + j1)).abs() < 1e-9,
            "{} vs {}",
            rec.cost,
            j0 + j1
        );
        assert_eq!(rec.steps.len(), 2);
        assert!(rec.tracker.is(crate::scenario::TrackerKind::Lqr));
    }

    #[test]
    fn advance_logs_saturation() {
        // ū = 0.5 m/s²: the first command (≈ 9.3 m/s² on y) is clipped per axis.
        let d = design(0.5, 10.0);
        let start = Vector4::new(0.0, -30.0, 0.0, 0.0);
        let mut c = lqr_copy(&d, start);
        let y = Measurement::with_variance(Vector2::new(10.0, 0.0), 1.0).unwrap();
        let r = *c.advance(Ok(y), &target(10.0, 0.0, 0.0)).unwrap();
        assert!(r.accel_saturated);
        assert_eq!(r.applied, Vector2::new(0.5, 0.5));
    }
}
