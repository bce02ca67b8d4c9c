//! The copies of a scenario run and what each carries through a step: a `Fleet` holds one
//! `ModelCopies` per measurement model, each one `UavCopies` per UAV with that UAV's
//! `CameraCopy` for every tracker — its gimbal, its colour detector's gate and what it sensed.
//! A tracker's copies of all UAVs are its team.

use nalgebra::{Vector2, Vector3};
use skytrack_render::{Frame, Renderer};
use skytrack_sim::motion::TargetState;
use skytrack_sim::visibility::{Gimbal, LineOfSight};
use skytrack_vision::associate::{GATE_CHI2_99, TrackGate};

use super::copy::{CopyOf, UavCopy};
use super::error::RunError;
use super::external::TrackerChoice;
use crate::scenario::{MeasurementModel, Scenario, UavSetup};

/// One UAV copy with its gimbal and what it sensed this step.
pub(super) struct CameraCopy {
    pub(super) copy: UavCopy,
    pub(super) gimbal: Gimbal,
    pub(super) sensed: Option<Sensed>,
    /// The colour detector's association gate (rendered copies with the colour detector).
    pub(super) gate: TrackGate,
}

/// Process noise q of the association gate's constant-velocity model (m²/s³): enough for a
/// car turning a street corner at 8 m/s between two frames a second apart (a prediction up to
/// about 8 m off; q/3 = 13 m² of the one-step position variance admits it). Measured on the
/// default scenario: q = 10 rejected the car on 11 of 90 frames, every one at a corner; 40
/// rejects none.
pub(super) const GATE_PROCESS_NOISE: f64 = 40.0;
/// Control periods without an association after which the gate's track counts as lost and the
/// largest blob is taken again.
pub(super) const GATE_MAX_COAST_STEPS: usize = 5;

/// What a copy's camera saw at this step, before measuring.
pub(super) struct Sensed {
    /// Camera position a = [p, h] (m).
    pub(super) position: Vector3<f64>,
    pub(super) ideal_fov: bool,
    pub(super) los: LineOfSight,
    /// Index of its frame in this step's rendered frames (rendered copies).
    pub(super) frame: Option<usize>,
}

/// One UAV's copies under one measurement model: one per tracker, in the scenario's order.
/// The copies of all UAVs at one tracker index form that tracker's team (the group that would
/// exchange data in cooperative tracking).
pub(super) struct UavCopies {
    pub(super) by_tracker: Vec<CameraCopy>,
}

/// All copies flown under one measurement model, one [`UavCopies`] per UAV.
pub(super) struct ModelCopies {
    pub(super) model: MeasurementModel,
    pub(super) uavs: Vec<UavCopies>,
}

/// Every copy of the run, stored in record order: model, then UAV, then tracker.
pub(super) struct Fleet {
    pub(super) models: Vec<ModelCopies>,
}

impl Fleet {
    /// Every copy of `s` for the `trackers` it flies.
    pub(super) fn new(s: &Scenario, trackers: &[TrackerChoice]) -> Result<Self, RunError> {
        let steps = s.steps();
        let copy = |model, j: usize, u: &UavSetup, tracker| -> Result<CameraCopy, RunError> {
            let of = CopyOf {
                uav: j,
                target: u.target,
                gating: Some(model),
            };
            Ok(CameraCopy {
                copy: UavCopy::new(
                    tracker,
                    of,
                    &u.design,
                    &u.trackers,
                    u.start,
                    steps,
                    s.streams(),
                )?,
                gimbal: Gimbal::nadir(u.gimbal_max_rate_rad_s),
                sensed: None,
                gate: TrackGate::new(
                    GATE_PROCESS_NOISE,
                    GATE_CHI2_99,
                    s.targets[u.target].max_speed_mps,
                    GATE_MAX_COAST_STEPS,
                ),
            })
        };
        let mut models = Vec::with_capacity(s.models().len());
        for &model in s.models() {
            let mut uavs = Vec::with_capacity(s.uavs.len());
            for (j, u) in s.uavs.iter().enumerate() {
                let by_tracker = trackers
                    .iter()
                    .map(|tracker| copy(model, j, u, tracker))
                    .collect::<Result<_, _>>()?;
                uavs.push(UavCopies { by_tracker });
            }
            models.push(ModelCopies { model, uavs });
        }
        Ok(Self { models })
    }

    /// Every copy with its measurement model, in record order.
    pub(super) fn copies_mut(
        &mut self,
    ) -> impl Iterator<Item = (MeasurementModel, &mut CameraCopy)> {
        self.models.iter_mut().flat_map(|m| {
            let model = m.model;
            m.uavs
                .iter_mut()
                .flat_map(|u| u.by_tracker.iter_mut())
                .map(move |c| (model, c))
        })
    }

    /// The copy whose camera is filmed for UAV `uav`: the first model's first tracker's.
    pub(super) fn filmed(&self, uav: usize) -> Option<&CameraCopy> {
        self.models.first()?.uavs.get(uav)?.by_tracker.first()
    }

    /// Every copy with its measurement model, in record order.
    pub(super) fn copies(&self) -> impl Iterator<Item = (MeasurementModel, &CameraCopy)> {
        self.models.iter().flat_map(|m| {
            let model = m.model;
            m.uavs
                .iter()
                .flat_map(|u| u.by_tracker.iter())
                .map(move |c| (model, c))
        })
    }

    pub(super) fn finish(self) -> Vec<super::record::CopyRecord> {
        self.models
            .into_iter()
            .flat_map(|m| m.uavs)
            .flat_map(|u| u.by_tracker)
            .map(|c| c.copy.finish())
            .collect()
    }
}

/// The renderer of a run and this step's frames of the rendered copies.
pub(super) struct Rendering {
    pub(super) renderer: Renderer,
    pub(super) frames: Vec<Frame>,
    pub(super) images: usize,
}

/// The noise of one UAV at one step, shared by all its copies.
pub(super) struct NoiseDraw {
    pub(super) geolocation: Vector2<f64>,
    pub(super) pixel: Vector2<f64>,
    pub(super) attitude: Vector3<f64>,
}

/// A target at t_k: its true planar state and the centre of its box.
pub(super) struct TargetNow {
    pub(super) state: TargetState,
    pub(super) centre: Vector3<f64>,
}

/// The camera position a = [p, h] of a copy.
pub(super) fn camera_position(c: &CameraCopy, u: &UavSetup) -> Vector3<f64> {
    let x = c.copy.state();
    Vector3::new(x[0], x[1], u.altitude_m)
}
