//! Algorithm 3 in the loop: the learner state (relative to a Kalman reference, or [e; z] with a
//! learned target model), the seeded exploration and what the UAV actually flew.

use nalgebra::{DMatrix, DVector, Vector2, Vector4};

use super::{
    Exploration, PolicyIteration, QLearningConfig, discounted_augmented_gain, discounted_lqr,
};
use crate::ControlError;
use crate::measurement::Measurement;
use crate::tracker::{
    DataGuidedConfig, DataGuidedTracker, KalmanConfig, KalmanTracker, LqrDesign, Tracker,
};

/// What the Q-learner sees as its state (docs/design.md, "Q-learning").
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LearnerState {
    /// The 4-D relative state x̂ = x − [p̂; v̂] to a constant-velocity Kalman filter's estimate
    /// of the target: the model-free variant (p = 21).
    Relative,
    /// s = [e; z] with e = x − L z, L = [I; (𝒜 − I)/Ts]: the target's observable z and the
    /// operator 𝒜 come from an online DMD as in the data-guided tracker (p = 36 for the position
    /// observable), fed with the reference filter's position estimates rather than the raw
    /// measurements (with noise-free measurements the two are the same). Raw noisy z in the
    /// learner state is an errors-in-variables regression that neither RLS nor LSTD-Q can
    /// undo. Here the optimal gain is unique and equals the discounted augmented LQR's.
    ErrorAndTarget {
        /// How 𝒜 is learned (the data-guided tracker's settings; its command is not used, and
        /// its noise correction is off: the filtered positions carry no white noise to undo).
        model: DataGuidedConfig,
    },
}

/// The Q-learning tracker's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QLearningTrackerConfig {
    /// The policy iteration.
    pub learning: QLearningConfig,
    /// K₁ = −[k_p I, k_v I] on the UAV's part of the state (zero on z): the stabilising gain it
    /// starts from and falls back to.
    pub initial_gain: [f64; 2],
    /// The learner's state.
    pub state: LearnerState,
    /// The reference filter: the relative state's reference, or the filter whose position
    /// estimates the target model of [`LearnerState::ErrorAndTarget`] learns from.
    pub reference: KalmanConfig,
    /// Seed of the exploration stream.
    pub exploration_seed: u64,
    /// Steps with a reference before the learner takes samples, while the filter (or the
    /// target model) settles: its transient is not the UAV's dynamics.
    pub settle_steps: usize,
}

/// Where the learner's reference comes from.
#[derive(Debug, Clone)]
enum Reference {
    Kalman(Box<KalmanTracker>),
    /// The target model learned from the filter's position estimates.
    Model {
        filter: Box<KalmanTracker>,
        model: Box<DataGuidedTracker>,
    },
}

/// The UAV state and the target's observable at one step, in the model's coordinates (the
/// learner state is formed from them with the newest L, so that both ends of a transition use
/// the same coordinates).
#[derive(Debug, Clone)]
struct Snapshot {
    uav: DVector<f64>,
    z: Option<DVector<f64>>,
}

/// Algorithm 3 in the loop: on the relative state to a Kalman-filtered reference, or on
/// [e; z] with a learned target operator.
#[derive(Debug, Clone)]
pub struct QLearningTracker {
    name: &'static str,
    design: LqrDesign,
    reference: Reference,
    learner: PolicyIteration,
    exploration: Exploration,
    /// The step's snapshot, waiting for the input the UAV flew.
    pending: Option<Snapshot>,
    /// Steps flown with a reference so far.
    referenced_steps: usize,
    settle_steps: usize,
    /// (snapshot k, u_k applied, saturated) of the last step, waiting for step k + 1.
    previous: Option<(Snapshot, DVector<f64>, bool)>,
    /// The last measured position, for the warm-up before a target model exists.
    last_measurement: Option<Vector2<f64>>,
}

impl QLearningTracker {
    /// A tracker with the shared design (its weights make the cost; its model is used only
    /// for the reference gain K* that the report compares with, never by the learner).
    pub fn new(design: LqrDesign, config: QLearningTrackerConfig) -> Result<Self, ControlError> {
        let [kp, kv] = config.initial_gain;
        let (name, reference, z_dim) = match config.state {
            LearnerState::Relative => (
                "qlearning",
                Reference::Kalman(Box::new(KalmanTracker::new(
                    design.clone(),
                    config.reference,
                )?)),
                0,
            ),
            LearnerState::ErrorAndTarget { model } => {
                let mut model = model;
                model.dmd.noise_var = None;
                (
                    "qlearning-ez",
                    Reference::Model {
                        filter: Box::new(KalmanTracker::new(design.clone(), config.reference)?),
                        model: Box::new(DataGuidedTracker::new(
                            "qlearning-ez model",
                            design.clone(),
                            model,
                        )?),
                    },
                    model.dmd.observable.dim(),
                )
            }
        };
        let mut initial = DMatrix::zeros(2, 4 + z_dim);
        initial
            .view_mut((0, 0), (2, 4))
            .copy_from_slice(&[-kp, 0.0, 0.0, -kp, -kv, 0.0, 0.0, -kv]);
        Ok(Self {
            name,
            learner: PolicyIteration::new(config.learning, initial)?.monitoring_leading(4),
            reference,
            design,
            exploration: Exploration::new(config.exploration_seed),
            pending: None,
            referenced_steps: 0,
            settle_steps: config.settle_steps,
            previous: None,
            last_measurement: None,
        })
    }

    /// The learner.
    pub fn learner(&self) -> &PolicyIteration {
        &self.learner
    }

    /// K* in the learner's coordinates, from the UAV model (for reports; never used by the
    /// learner): the discounted DARE gain on the relative state, or on [e; z] the discounted
    /// augmented-LQR gain −[K, K_ff] of the target operator in the loop now (`None` before
    /// there is one).
    pub fn optimal_gain(&self) -> Result<Option<DMatrix<f64>>, ControlError> {
        let (a, b) = (self.design.model.a(), self.design.model.b());
        let gamma = self.learner.config().discount;
        match &self.reference {
            Reference::Kalman(_) => Ok(Some(
                -discounted_lqr(&a, &b, &self.design.q, &self.design.r, gamma)?.k,
            )),
            Reference::Model { model: m, .. } => match m.model_state() {
                Some((aug, _, _)) => discounted_augmented_gain(
                    &a,
                    &b,
                    &self.design.q,
                    &self.design.r,
                    gamma,
                    &aug.f,
                    &aug.operator.matrix,
                )
                .map(Some),
                None => Ok(None),
            },
        }
    }

    /// The learner state for `snap` with the current model: x̂ = x − [p̂; v̂] (already formed),
    /// or [x − L z; z]; and the error part that the cost weighs.
    fn learner_state(&self, snap: &Snapshot) -> Option<(DVector<f64>, DVector<f64>)> {
        match (&self.reference, &snap.z) {
            (Reference::Kalman(_), _) => Some((snap.uav.clone(), snap.uav.clone())),
            (Reference::Model { model: m, .. }, Some(z)) => {
                let (aug, _, _) = m.model_state()?;
                let e = &snap.uav - &aug.l * z;
                let s =
                    DVector::from_iterator(e.len() + z.len(), e.iter().chain(z.iter()).copied());
                Some((s, e))
            }
            (Reference::Model { .. }, None) => None,
        }
    }

    /// This step's snapshot, once the reference exists.
    fn snapshot(
        &mut self,
        uav: &Vector4<f64>,
        measurement: Option<Measurement>,
    ) -> Option<Snapshot> {
        match &mut self.reference {
            Reference::Kalman(kf) => {
                // The filter's own command is not used: only its estimate [p̂; v̂].
                kf.step(uav, measurement);
                let reference = kf.state_estimate()?;
                Some(Snapshot {
                    uav: DVector::from_column_slice((uav - reference).as_slice()),
                    z: None,
                })
            }
            Reference::Model { filter, model: m } => {
                filter.step(uav, measurement);
                // The model learns from the filtered position on measured steps and predicts
                // through gaps, as it would on raw measurements.
                let filtered = measurement
                    .and(filter.state_estimate())
                    .and_then(|r| Measurement::with_variance(Vector2::new(r[0], r[1]), 0.0).ok());
                m.step(uav, filtered);
                let (_, z, centre) = m.model_state()?;
                let x = uav - Vector4::new(centre[0], centre[1], 0.0, 0.0);
                Some(Snapshot {
                    uav: DVector::from_column_slice(x.as_slice()),
                    z: Some(z.clone()),
                })
            }
        }
    }
}

impl Tracker for QLearningTracker {
    fn name(&self) -> &str {
        self.name
    }

    fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64> {
        if let Some(m) = measurement {
            self.last_measurement = Some(m.position_m());
        }
        let Some(snap) = self.snapshot(uav, measurement) else {
            // Before a reference exists: K₁ on the position error to the last measurement.
            self.previous = None;
            let Some(y) = self.last_measurement else {
                return Vector2::zeros();
            };
            let e = uav - Vector4::new(y[0], y[1], 0.0, 0.0);
            let u = self.learner.initial_gain.view((0, 0), (2, 4)) * e;
            return Vector2::new(u[0], u[1]);
        };
        self.referenced_steps += 1;
        if let Some((snap_prev, u_prev, saturated)) = self.previous.take()
            && self.referenced_steps > self.settle_steps
            && let (Some((s_prev, e_prev)), Some((s, _))) =
                (self.learner_state(&snap_prev), self.learner_state(&snap))
        {
            let cost = (e_prev.transpose() * &self.design.q * &e_prev)[0]
                + (u_prev.transpose() * &self.design.r * &u_prev)[0];
            self.learner.observe(&s_prev, &u_prev, cost, &s, saturated);
        }
        let Some((s, _)) = self.learner_state(&snap) else {
            return Vector2::zeros();
        };
        let xi = DVector::from_fn(2, |_, _| self.exploration.standard_normal());
        let u = self.learner.action(&s, &xi);
        self.pending = Some(snap);
        Vector2::new(u[0], u[1])
    }

    fn target_estimate(&self) -> Option<Vector2<f64>> {
        match &self.reference {
            Reference::Kalman(kf) => kf.target_estimate(),
            Reference::Model { model: m, .. } => m.target_estimate(),
        }
    }

    fn applied(&mut self, input: &Vector2<f64>, saturated: bool) {
        if let Some(snap) = self.pending.take() {
            let u = DVector::from_column_slice(input.as_slice());
            self.previous = Some((snap, u, saturated));
        }
    }
}
