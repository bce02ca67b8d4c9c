//! The data-guided tracker: an operator learned online from the measurements (DMD with
//! forgetting) drives the augmented LQR; Algorithm 1 re-solves the feed-forward when the
//! prediction residual exceeds β c(h), Algorithm 2 every step. Teams (chapter 5) adopt what
//! they agreed on through [`DataGuidedTracker::adopt`].

use nalgebra::{DMatrix, DVector, Vector2, Vector4};

use super::{AugmentedDesign, FeedforwardLaw, LqrDesign, LqrTracker, Tracker};
use crate::ControlError;
use crate::dmd::{DmdOptions, Observable, OnlineDmd, SharedModel, SnapshotPair};
use crate::measurement::Measurement;

/// When the data-guided tracker re-solves its feed-forward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FeedforwardUpdate {
    /// Algorithm 2: with every new snapshot pair.
    EveryStep,
    /// Algorithm 1: only when the residual ℰ = ‖ȳ_k − C 𝒜 z(ȳ_{k−1})‖ of the latest fit on the
    /// latest snapshot pair, before the pair is folded in (lines 7–9), exceeds the threshold
    /// ε = β c(h) (metres). Before the fit exists, the first fit is always used.
    OnResidual {
        /// ε in metres.
        threshold_m: f64,
    },
}

/// Configuration of the data-guided tracker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DataGuidedConfig {
    /// m: the number of snapshots before the learned model is used (m − 1 pairs, as X and Y
    /// of (3.1)–(3.2) hold m − 1 columns).
    pub snapshots: usize,
    /// How the operator is learned.
    pub dmd: DmdOptions,
    /// Algorithm 1 or 2.
    pub update: FeedforwardUpdate,
    /// The Stein feed-forward or Algorithm 2's line 8.
    pub law: FeedforwardLaw,
}

/// Counters describing what the data-guided tracker did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DataGuidedStats {
    /// Times the feed-forward was (re)computed with a new operator.
    pub feedforward_updates: usize,
    /// Times a fit or a design failed (degenerate data, unsolvable Stein equation); the tracker
    /// then kept its previous law (the LQR baseline before the first success).
    pub failures: usize,
    /// Steps on which the augmented law (not the warm-up LQR) gave the command.
    pub augmented_steps: usize,
    /// Of the feed-forward updates, those whose operator carried the noise-bias correction
    /// (3.8) — it is skipped where the first-order correction is not small (see `dmd`).
    pub noise_corrected_updates: usize,
}

/// The data-guided augmented LQR.
#[derive(Debug, Clone)]
pub struct DataGuidedTracker {
    name: String,
    design: LqrDesign,
    config: DataGuidedConfig,
    learner: OnlineDmd,
    warm_up: LqrTracker,
    /// Measurements are learned from as y − c: c is the first measurement for the affine
    /// observable (so the fit's numbers do not grow with the distance to the origin and the
    /// tracker is origin-free in floating point too), the origin for the position observable
    /// (whose 2×2 operator is defined about the world origin).
    centre: Option<Vector2<f64>>,
    previous_measurement: Option<Vector2<f64>>,
    control: Option<AugmentedDesign>,
    z: Option<DVector<f64>>,
    last_residual_m: Option<f64>,
    stats: DataGuidedStats,
    /// Keeping a team's agreed law until the next agreement (no re-solves in between).
    holding: bool,
}

/// How a team member takes on an agreement ([`DataGuidedTracker::adopt`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Adoption {
    /// The learner restarts from the agreement; `hold` keeps the agreed law until the next.
    Restart {
        /// Keep the agreed law between agreements.
        hold: bool,
    },
    /// Only the law flies the agreement (until the next); the learner keeps its own.
    LawOnly,
}

/// What a team agreed on ([`DataGuidedTracker::adopt`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Agreed {
    /// A regression 𝒜 (2×d): consensus on operators.
    Regression(DMatrix<f64>),
    /// The data sums: consensus on the data, 𝒜 = G C⁻¹.
    Sums {
        /// C (d×d).
        gram: DMatrix<f64>,
        /// G (2×d).
        cross: DMatrix<f64>,
    },
}

impl DataGuidedTracker {
    /// A tracker named `name` (e.g. "dg-alg2").
    pub fn new(
        name: impl Into<String>,
        design: LqrDesign,
        config: DataGuidedConfig,
    ) -> Result<Self, ControlError> {
        let min = config.dmd.observable.dim() + 1;
        if config.snapshots < min {
            return Err(ControlError::InvalidParameter {
                name: "snapshots",
                reason: format!(
                    "m must be at least {min} for a {}-dimensional observable, got {}",
                    config.dmd.observable.dim(),
                    config.snapshots
                ),
            });
        }
        if let FeedforwardUpdate::OnResidual { threshold_m } = config.update
            && !(threshold_m.is_finite() && threshold_m >= 0.0)
        {
            return Err(ControlError::InvalidParameter {
                name: "residual threshold",
                reason: format!("must be a finite distance ≥ 0 m, got {threshold_m}"),
            });
        }
        Ok(Self {
            name: name.into(),
            learner: OnlineDmd::new(config.dmd)?,
            warm_up: LqrTracker::new(design.clone()),
            design,
            config,
            centre: None,
            previous_measurement: None,
            control: None,
            z: None,
            last_residual_m: None,
            stats: DataGuidedStats::default(),
            holding: false,
        })
    }

    /// The design currently in the loop, if past the warm-up.
    pub fn augmented(&self) -> Option<&AugmentedDesign> {
        self.control.as_ref()
    }

    /// The design in the loop, the target's observable z (predicted through gaps) and the
    /// centre the learner's coordinates are taken about (the UAV's position is `x − [c; 0]` in
    /// them), once past the warm-up.
    pub fn model_state(&self) -> Option<(&AugmentedDesign, &DVector<f64>, Vector2<f64>)> {
        match (&self.control, &self.z) {
            (Some(c), Some(z)) => Some((c, z, self.centre.unwrap_or_default())),
            _ => None,
        }
    }

    /// What this tracker shares with its team: its learner's regression and data sums (in its
    /// learning coordinates; the position observable's are the world's). `None` before the
    /// learner is initialised.
    pub fn shared(&self) -> Option<SharedModel> {
        self.learner.shared()
    }

    /// Takes on what the team agreed. `Restart`: the learner continues from the agreement
    /// (later pairs refine it) and, with `hold`, the law stays the agreed one until the next
    /// agreement. `LawOnly`: the law flies the agreement until the next one while the learner
    /// keeps its own estimate — what dynamic consensus needs, whose signals must be the
    /// members' own estimates, not its own output fed back.
    pub fn adopt(&mut self, agreed: &Agreed, adoption: Adoption) -> Result<(), ControlError> {
        let mut learner = self.learner.clone();
        match agreed {
            Agreed::Regression(r) => learner.adopt_regression(r)?,
            Agreed::Sums { gram, cross } => learner.adopt_sums(gram, cross)?,
        }
        let law = AugmentedDesign::new(&self.design, learner.operator()?)?;
        self.count_update(&law);
        self.control = Some(law);
        self.holding = match adoption {
            Adoption::Restart { hold } => {
                self.learner = learner;
                hold
            }
            Adoption::LawOnly => true,
        };
        Ok(())
    }

    /// Leaves the team: the law follows this tracker's own learner again from the next fit.
    pub fn release(&mut self) {
        self.holding = false;
    }

    /// Counters.
    pub fn stats(&self) -> DataGuidedStats {
        self.stats
    }

    /// ℰ of the latest fit on the latest snapshot pair (before the pair updated it), at the last
    /// step that made a pair after the initialisation (metres).
    pub fn last_residual_m(&self) -> Option<f64> {
        self.last_residual_m
    }

    fn refresh(&mut self) {
        match self
            .learner
            .operator()
            .and_then(|op| AugmentedDesign::new(&self.design, op))
        {
            Ok(d) => {
                self.count_update(&d);
                self.control = Some(d);
            }
            Err(_) => self.stats.failures += 1,
        }
    }

    /// Counts a feed-forward update with `law`'s operator.
    fn count_update(&mut self, law: &AugmentedDesign) {
        self.stats.feedforward_updates += 1;
        self.stats.noise_corrected_updates += usize::from(law.operator.noise_corrected);
    }
}

impl Tracker for DataGuidedTracker {
    fn name(&self) -> &str {
        &self.name
    }

    fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64> {
        let obs = self.config.dmd.observable;
        let mut new_pair = false;
        self.last_residual_m = None;
        let centre = match (self.centre, measurement) {
            (Some(c), _) => c,
            (None, Some(m)) => *self.centre.insert(match obs {
                Observable::Affine => m.position_m(),
                Observable::Position => Vector2::zeros(),
            }),
            (None, None) => Vector2::zeros(),
        };
        match measurement.map(|m| m.position_m() - centre) {
            Some(y) => {
                if let Some(x) = self.previous_measurement {
                    let pair = SnapshotPair { x, y };
                    // Line 8 of Algorithm 1: the residual of the latest fit on the latest pair,
                    // taken before the rank-1 update of line 7 folds the pair in. (After the
                    // update it is the same residual times γ = 1/(1 + zᵀP̂z) < 1 of (3.19b),
                    // which forgetting drives toward 0: Algorithm 1 would then never re-solve.)
                    self.last_residual_m = self.learner.residual_m(&pair);
                    new_pair = self.learner.push(&pair).is_ok();
                }
                self.z = Some(obs.lift(&y));
                self.previous_measurement = Some(y);
            }
            None => {
                // Through a gap the learned model carries the target on.
                if let (Some(c), Some(z)) = (&self.control, &self.z) {
                    self.z = Some(c.operator.predict(z));
                }
                self.previous_measurement = None;
            }
        }
        if !self.learner.is_initialized()
            && new_pair
            && self.learner.pairs() + 1 >= self.config.snapshots
            && self.learner.initialize().is_err()
        {
            self.stats.failures += 1;
        }
        if new_pair && self.learner.is_initialized() {
            let due = match self.config.update {
                FeedforwardUpdate::EveryStep => true,
                FeedforwardUpdate::OnResidual { threshold_m } => {
                    self.control.is_none() || self.last_residual_m.is_some_and(|e| e > threshold_m)
                }
            };
            if due && !self.holding {
                self.refresh();
            }
        }
        let u_warm_up = self.warm_up.step(uav, measurement);
        match (&self.control, &self.z) {
            (Some(c), Some(z)) => {
                self.stats.augmented_steps += 1;
                // The UAV in the same centred coordinates (A [c; 0] = [c; 0]).
                let uav = uav - Vector4::new(centre[0], centre[1], 0.0, 0.0);
                match self.config.law {
                    FeedforwardLaw::Stein => c.control(&self.design, &uav, z),
                    FeedforwardLaw::OneStepServo => c.servo_control(&self.design, &uav, z),
                }
            }
            _ => u_warm_up,
        }
    }

    fn target_estimate(&self) -> Option<Vector2<f64>> {
        match &self.z {
            Some(z) if self.control.is_some() => {
                Some(self.config.dmd.observable.position(z) + self.centre.unwrap_or_default())
            }
            _ => self.warm_up.target_estimate(),
        }
    }
}
