//! `skytrack-render`: the headless wgpu renderer.
//!
//! This crate will draw the ground, the buildings and the target vehicles seen from each UAV's
//! camera into off-screen colour and per-object id targets and read them back to the CPU. It takes
//! plain geometry (glam types) and knows nothing of Rapier. The renderer itself arrives with the
//! issue "Headless wgpu renderer and image sequences"; until then the crate only pins its
//! dependencies (wgpu 30, glam 0.33) so the workspace resolves one copy of each.
