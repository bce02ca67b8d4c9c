//! `skytrack-sim`: the simulated world the UAVs fly over. It knows nothing of wgpu.
//!
//! - [`motion`]: the target motion classes — the commanded planar velocity of a ground vehicle
//!   (docs/design.md, "Motion classes"), which the analytic closed loop integrates directly;
//! - [`footprint`]: buildings of any footprint — polygons with holes extruded to prisms;
//! - [`prism_grid`]: line of sight through thousands of prisms, exact, behind a uniform grid;
//! - [`mesh`]: static triangle meshes from OBJ files, with their segment test;
//! - [`geojson`]: footprints and streets read from GeoJSON, lon/lat projected to metres;
//! - [`streets`]: the GeoJSON streets as a graph, shortest routes along it;
//! - [`synthetic`]: a lattice city of thousands of footprints, for benchmarks and tests;
//! - [`scene`]: city scenes (ground, buildings, routes) and their validation;
//! - [`world`]: the Rapier world — buildings as static colliders, vehicles servoed to their
//!   motion class;
//! - [`visibility`]: the ideal-FOV disc, ray-traced line of sight, the gimbal;
//! - [`fixed_array`]: strict reading of fixed-length arrays in scene and scenario files.

pub mod fixed_array;
pub mod footprint;
pub mod geojson;
pub mod mesh;
pub mod motion;
pub mod prism_grid;
pub mod scene;
pub mod streets;
pub mod synthetic;
pub mod visibility;
pub mod world;
