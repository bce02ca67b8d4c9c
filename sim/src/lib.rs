//! `skytrack-sim`: the simulated world the UAVs fly over. It knows nothing of wgpu.
//!
//! - [`motion`]: the target motion classes — the commanded planar velocity of a ground vehicle
//!   (docs/design.md, "Motion classes"), which the analytic closed loop integrates directly;
//! - [`scene`]: city scenes (ground, buildings, routes) and their validation;
//! - [`world`]: the Rapier world — buildings as static colliders, vehicles servoed to their
//!   motion class;
//! - [`visibility`]: the ideal-FOV disc, ray-traced line of sight, the gimbal;
//! - [`fixed_array`]: strict reading of fixed-length arrays in scene and scenario files.

pub mod fixed_array;
pub mod motion;
pub mod scene;
pub mod visibility;
pub mod world;
