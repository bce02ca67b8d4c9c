//! [`AnyTracker`]: a tracker of any kind behind the common [`Tracker`] trait, built from its
//! [`TrackerKind`] and the UAV's parameters (or by an external factory), with access to each
//! kind's diagnostics.

use nalgebra::{Vector2, Vector4};
use skytrack_control::qlearning::{
    LearnerState, QEstimator, QLearningStatus, QLearningTracker, QLearningTrackerConfig,
};
use skytrack_control::tracker::{
    DataGuidedConfig, DataGuidedStats, DataGuidedTracker, FeedforwardLaw, FeedforwardUpdate,
    ImmTracker, KalmanTracker, LqrDesign, LqrTracker, Tracker,
};
use skytrack_control::{ControlError, Measurement};

use super::external::ExternalCopy;
use super::record::{DataGuidedReport, LearnerOutcome, QLearningReport};
use crate::scenario::{QEstimatorSpec, TrackerKind, TrackerParams};

/// A tracker of any kind, with access to its diagnostics.
#[derive(Debug)]
pub enum AnyTracker {
    /// LQR baseline.
    Lqr(Box<LqrTracker>),
    /// Kalman filter baseline.
    Kf(Box<KalmanTracker>),
    /// IMM filter baseline.
    Imm(Box<ImmTracker>),
    /// Model-free Q-learning.
    Qlearning(Box<QLearningTracker>),
    /// Data-guided tracker.
    Dg(Box<DataGuidedTracker>),
    /// A tracker written outside skytrack.
    External(Box<ExternalCopy>),
}

impl AnyTracker {
    /// Builds a tracker of `kind`; `exploration_seed` seeds a learner's exploration stream.
    pub fn new(
        kind: TrackerKind,
        design: &LqrDesign,
        p: &TrackerParams,
        exploration_seed: u64,
    ) -> Result<Self, ControlError> {
        let data_guided = |kind| DataGuidedConfig {
            snapshots: p.snapshots,
            dmd: p.dmd,
            update: if kind == TrackerKind::Dg1 {
                FeedforwardUpdate::OnResidual {
                    threshold_m: p.residual_threshold_m,
                }
            } else {
                FeedforwardUpdate::EveryStep
            },
            law: if kind == TrackerKind::Dg2Line8 {
                FeedforwardLaw::OneStepServo
            } else {
                FeedforwardLaw::Stein
            },
        };
        Ok(match kind {
            TrackerKind::Qlearning | TrackerKind::QlearningEz => {
                let state = if kind == TrackerKind::Qlearning {
                    LearnerState::Relative
                } else {
                    LearnerState::ErrorAndTarget {
                        model: data_guided(TrackerKind::Dg2),
                    }
                };
                AnyTracker::Qlearning(Box::new(QLearningTracker::new(
                    design.clone(),
                    QLearningTrackerConfig {
                        exploration_seed,
                        state,
                        ..p.qlearning
                    },
                )?))
            }
            TrackerKind::Lqr => AnyTracker::Lqr(Box::new(LqrTracker::new(design.clone()))),
            TrackerKind::Kf => AnyTracker::Kf(Box::new(KalmanTracker::new(design.clone(), p.kf)?)),
            TrackerKind::Imm => AnyTracker::Imm(Box::new(ImmTracker::new(design.clone(), p.imm)?)),
            TrackerKind::Dg1 | TrackerKind::Dg2 | TrackerKind::Dg2Line8 | TrackerKind::Dg2Team => {
                AnyTracker::Dg(Box::new(DataGuidedTracker::new(
                    kind.name(),
                    design.clone(),
                    data_guided(kind),
                )?))
            }
        })
    }

    /// The built-in tracker behind the common trait (the one place that dispatches on the
    /// kind); `None` for an external one.
    fn inner(&self) -> Option<&dyn Tracker> {
        Some(match self {
            AnyTracker::Lqr(t) => t.as_ref(),
            AnyTracker::Kf(t) => t.as_ref(),
            AnyTracker::Imm(t) => t.as_ref(),
            AnyTracker::Qlearning(t) => t.as_ref(),
            AnyTracker::Dg(t) => t.as_ref(),
            AnyTracker::External(_) => return None,
        })
    }

    fn inner_mut(&mut self) -> Option<&mut dyn Tracker> {
        Some(match self {
            AnyTracker::Lqr(t) => t.as_mut(),
            AnyTracker::Kf(t) => t.as_mut(),
            AnyTracker::Imm(t) => t.as_mut(),
            AnyTracker::Qlearning(t) => t.as_mut(),
            AnyTracker::Dg(t) => t.as_mut(),
            AnyTracker::External(_) => return None,
        })
    }

    /// One control step: u_k from x_k and the measurement (see [`Tracker::step`]).
    pub fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64> {
        match self {
            AnyTracker::External(t) => t.step(uav, measurement),
            _ => self
                .inner_mut()
                .map_or(Vector2::zeros(), |t| t.step(uav, measurement)),
        }
    }

    /// Where it believes the target is.
    pub fn target_estimate(&self) -> Option<Vector2<f64>> {
        match self {
            AnyTracker::External(t) => t.target_estimate(),
            _ => self.inner().and_then(|t| t.target_estimate()),
        }
    }

    /// The input flown after the last step and whether a limit cut it.
    pub fn applied(&mut self, input: &Vector2<f64>, saturated: bool) {
        if let Some(t) = self.inner_mut() {
            t.applied(input, saturated);
        }
    }

    /// The failure of an external tracker's last step.
    pub fn take_fault(&mut self) -> Option<super::external::ExternalFault> {
        match self {
            AnyTracker::External(t) => t.take_fault(),
            _ => None,
        }
    }

    /// The data-guided tracker it is, if it is one (for a team's exchange).
    pub fn data_guided_mut(&mut self) -> Option<&mut DataGuidedTracker> {
        match self {
            AnyTracker::Dg(t) => Some(t.as_mut()),
            _ => None,
        }
    }

    /// Diagnostics of the Q-learning tracker; `None` for the others.
    pub fn qlearning_report(&self) -> Option<QLearningReport> {
        let AnyTracker::Qlearning(t) = self else {
            return None;
        };
        let l = t.learner();
        // K* where the model gives one (always for the relative state; on [e; z] once a
        // target operator is in the loop and its Stein equation is solvable).
        let k_star = t.optimal_gain().ok().flatten();
        let (status, iteration, reason) = match l.status() {
            QLearningStatus::Learning { iteration } => (LearnerOutcome::Learning, iteration, None),
            QLearningStatus::Converged { iteration } => {
                (LearnerOutcome::Converged, iteration, None)
            }
            QLearningStatus::IterationLimit { iteration } => {
                (LearnerOutcome::IterationLimit, iteration, None)
            }
            QLearningStatus::Diverged { iteration, reason } => {
                (LearnerOutcome::Diverged, iteration, Some(reason.into()))
            }
        };
        Some(QLearningReport {
            parameters: l.parameters(),
            samples_per_interval: l.samples_per_interval(),
            few_samples: l.few_samples(),
            underdetermined: l.underdetermined(),
            unknowns: l.unknowns(),
            estimator: match l.config().estimator {
                QEstimator::RecursiveLeastSquares => QEstimatorSpec::Rls,
                QEstimator::Lstd => QEstimatorSpec::Lstd,
            },
            status,
            iteration,
            divergence: reason,
            gain_errors: k_star
                .map(|k_star| {
                    l.gains()
                        .iter()
                        .map(|k| (k - &k_star).norm() / k_star.norm())
                        .collect()
                })
                .unwrap_or_default(),
            samples_used: l.samples_used(),
            dropped_saturated: l.dropped_saturated(),
            improvements: l.gains().len() - 1,
        })
    }

    /// Diagnostics of a data-guided tracker; `None` for the baselines.
    pub fn report(&self) -> Option<DataGuidedReport> {
        let AnyTracker::Dg(t) = self else { return None };
        let DataGuidedStats {
            feedforward_updates,
            failures,
            augmented_steps,
            noise_corrected_updates,
        } = t.stats();
        let op = t.augmented().map(|a| &a.operator);
        Some(DataGuidedReport {
            feedforward_updates,
            failures,
            augmented_steps,
            noise_corrected_updates,
            operator: op.map(|o| {
                o.matrix
                    .row_iter()
                    .map(|r| r.iter().copied().collect())
                    .collect()
            }),
            eigenvalues: op.map(|o| o.eigenvalues.iter().map(|l| [l.re, l.im]).collect()),
            spectral_radius: op.map(|o| o.spectral_radius),
            operator_error: None,
        })
    }
}
