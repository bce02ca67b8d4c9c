//! The position-feedback LQR baseline (the dissertation's "standard LQR"): u = −K (x − [ȳ; 0])
//! on the latest measurement ȳ, held through gaps.

use nalgebra::{Vector2, Vector4};

use super::{LqrDesign, Tracker};
use crate::measurement::Measurement;

/// The position-feedback LQR baseline (the dissertation's "standard LQR").
#[derive(Debug, Clone)]
pub struct LqrTracker {
    design: LqrDesign,
    held: Option<Vector2<f64>>,
}

impl LqrTracker {
    /// A baseline with the shared design.
    pub fn new(design: LqrDesign) -> Self {
        Self { design, held: None }
    }
}

impl Tracker for LqrTracker {
    fn name(&self) -> &str {
        "lqr"
    }

    fn step(&mut self, uav: &Vector4<f64>, measurement: Option<Measurement>) -> Vector2<f64> {
        if let Some(m) = measurement {
            self.held = Some(m.position_m());
        }
        match self.held {
            // u = −K (x − [ȳ; 0]); with nothing seen yet, no command.
            Some(y) => self
                .design
                .feedback(&(uav - Vector4::new(y[0], y[1], 0.0, 0.0))),
            None => Vector2::zeros(),
        }
    }

    fn target_estimate(&self) -> Option<Vector2<f64>> {
        self.held
    }
}
