//! `skytrack-render`: the headless wgpu renderer.
//!
//! Draws boxes — the ground slab, buildings, target vehicles — seen from pinhole cameras into
//! off-screen colour (RGBA8) and per-object id (R32Uint) targets and reads both back to the CPU.
//! No window, no surface, no display server: a real GPU when there is one, otherwise Mesa's CPU
//! drivers (Vulkan lavapipe or GL llvmpipe). The crate takes plain geometry (glam types) and
//! knows nothing of Rapier.
//!
//! - [`adapter`]: choosing and describing the adapter;
//! - [`projection`]: the clip matrix of a pinhole camera in the optical convention x right,
//!   y down, z forward (DESIGN.md §2), so that pixel centres match the camera model's;
//! - [`renderer`]: pipelines, reused per-camera targets and readback buffers, multi-camera frames.

pub mod adapter;
pub mod projection;
pub mod renderer;

pub use adapter::{AdapterChoice, AdapterReport};
pub use renderer::{BoxInstance, CameraView, Frame, RenderError, Renderer, Surface};
