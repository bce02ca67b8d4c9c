//! `skytrack-control`: the tracking controllers, as pure math.
//!
//! Everything here works on plain matrices (nalgebra) and knows nothing of physics, rendering or
//! files. The pieces, bottom up:
//!
//! - [`uav`]: the UAV's planar double integrator (2.1) with acceleration and speed saturation;
//! - [`riccati`]: the discrete algebraic Riccati equation and the LQR gain;
//! - [`stein`]: the Stein (discrete Sylvester) equation that gives the feed-forward block P12;
//! - [`dmd`]: learning the target's linear operator from snapshot pairs — weighted batch fit,
//!   online rank-1 updates (3.18)–(3.19), noise-bias correction (3.8), the stability-constrained
//!   fit by constraint generation (3.9)–(3.13), and the affine lifting;
//! - [`measurement`]: the checked measurement (position and covariance) trackers consume;
//! - [`tracker`]: the trackers behind one trait, one file each — the LQR baseline, the
//!   constant-velocity Kalman filter, the interacting-multiple-model filter and the data-guided
//!   augmented LQR (Algorithms 1 and 2);
//! - [`qlearning`]: model-free policy iteration on Q-functions (Algorithm 3);
//! - [`consensus`]: a team's agreement on what it learned — graphs, (5.4), static and dynamic
//!   average consensus (5.5)–(5.9), and the per-edge variant that survives drops and departures;
//! - [`team`]: data-guided trackers that agree on the target model every N_h steps (Algorithm 5).

pub mod consensus;
pub mod dmd;
mod error;
pub mod linalg;
pub mod measurement;
pub mod qlearning;
pub mod riccati;
pub mod stein;
pub mod team;
pub mod tracker;
pub mod uav;

pub use error::ControlError;
pub use measurement::{InvalidMeasurement, Measurement};
