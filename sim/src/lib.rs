//! `skytrack-sim`: the simulated world the UAVs fly over.
//!
//! Today this crate holds the target motion classes ([`motion`]): the commanded planar velocity
//! of a ground vehicle (DESIGN.md §3), which the analytic closed loop integrates directly. The
//! Rapier world — city scenes, vehicle bodies driven by these commands, UAVs, gimbals and
//! line-of-sight visibility — arrives with the issue "Physics world". The crate knows nothing of
//! wgpu.

pub mod motion;
pub mod scene;
pub mod visibility;
pub mod world;
