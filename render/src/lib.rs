//! `skytrack-render`: the headless wgpu renderer.
//!
//! Draws boxes — the ground slab, buildings, target vehicles — seen from pinhole cameras into
//! off-screen colour (RGBA8), per-object id (R32Uint) and, when asked, linear depth targets and
//! reads them back to the CPU.
//! No window, no surface, no display server: a real GPU when there is one, otherwise Mesa's CPU
//! drivers (Vulkan lavapipe or GL llvmpipe). The crate takes plain geometry (glam types) and
//! knows nothing of Rapier.
//!
//! - [`adapter`]: choosing and describing the adapter;
//! - [`error`]: what can fail;
//! - [`gpu`]: the adapter, device and queue, made once per thread and shared by its renderers;
//! - [`look`]: the realism options (MSAA, sun and shadows, sky, textures, sensor noise; lens
//!   distortion per camera), all off by default;
//! - [`projection`]: the clip matrix of a pinhole camera in the optical convention x right,
//!   y down, z forward (docs/design.md, "Frames and units"), so that pixel centres match the
//!   camera model's;
//! - [`renderer`]: the renderer as passes (shadow, colour, ids and depth, post, lens map) on a
//!   shared device, camera slots keyed by image size (targets and readback buffers reused), all
//!   cameras of a call in one submission, and only the images asked for ([`Images`]).

pub mod adapter;
pub mod error;
pub mod gpu;
pub mod look;
pub mod projection;
pub mod renderer;

pub use adapter::{AdapterChoice, AdapterReport};
pub use error::RenderError;
pub use gpu::Gpu;
pub use look::{Look, Sensor, Sun};
pub use renderer::{BoxInstance, CameraView, Frame, Images, MeshInstance, Renderer, Surface};
