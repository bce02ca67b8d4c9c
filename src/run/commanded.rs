//! Copies flown from outside step by step: a `commanded` copy's acceleration and gimbal aim are
//! whatever was last written into its UAV's slot of a shared [`Actions`] (by a Python `Sim`, a
//! learning environment's agent, …) before the step that acts.

use std::sync::{Arc, Mutex};

use nalgebra::{Vector2, Vector4};
use skytrack_control::Measurement;

use super::external::{CopyInfo, ExternalFault, ExternalTracker, TrackerFactory};

/// The name commanded copies go by.
pub const COMMANDED: &str = "commanded";

/// One UAV's action for a step: its commanded acceleration and where its gimbal aims.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Action {
    /// Commanded acceleration (m/s², east and north), before the UAV model's saturation.
    pub accel_mps2: Vector2<f64>,
    /// Ground point the gimbal aims at (m); `None`: at the last measurement.
    pub aim_m: Option<Vector2<f64>>,
}

/// This step's action of every UAV (indexed by UAV), shared by whoever writes them and the
/// commanded copies that read them.
pub type Actions = Arc<Mutex<Vec<Option<Action>>>>;

/// No action was written for a UAV that a commanded copy flies.
#[derive(Debug, thiserror::Error)]
#[error("no action was given for UAV {uav}, which a commanded copy flies")]
pub struct NoAction {
    /// The UAV.
    pub uav: usize,
}

/// Builds the commanded copies that read `actions`.
pub struct CommandedFactory {
    /// The actions the copies read.
    pub actions: Actions,
}

impl TrackerFactory for CommandedFactory {
    fn name(&self) -> &str {
        COMMANDED
    }

    fn build(&self, info: &CopyInfo) -> Result<Box<dyn ExternalTracker>, ExternalFault> {
        Ok(Box::new(Commanded {
            uav: info.uav,
            actions: Arc::clone(&self.actions),
        }))
    }
}

struct Commanded {
    uav: usize,
    actions: Actions,
}

impl Commanded {
    fn action(&self) -> Option<Action> {
        let actions = self.actions.lock().ok()?;
        actions.get(self.uav).copied().flatten()
    }
}

impl ExternalTracker for Commanded {
    fn step(
        &mut self,
        _t_s: f64,
        _uav: &Vector4<f64>,
        _measurement: Option<&Measurement>,
    ) -> Result<Vector2<f64>, ExternalFault> {
        match self.action() {
            Some(a) => Ok(a.accel_mps2),
            None => Err(Box::new(NoAction { uav: self.uav })),
        }
    }

    fn target_estimate(&self) -> Option<Vector2<f64>> {
        self.action().and_then(|a| a.aim_m)
    }
}
