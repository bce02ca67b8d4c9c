//! The id pass: the boxes' ids — and, when asked for, their linear depth along the optical axis
//! (the f32 bits in a u32 image; +∞ where nothing is hit) — single-sampled, with no shading.
//! It runs when the colour is multisampled (whose pass cannot write exact ids), when colour is
//! not asked for, or when depth is.

use super::super::Images;
use super::super::pipelines::Pipelines;
use super::super::scene::Instances;
use super::super::targets::CameraSlot;
use super::{TileDraw, attachment, begin_pass, draw_boxes, scratch_depth};

/// The depth clear value: the bits of +∞ (f32), exactly representable as the f64 a clear takes.
const FAR_BITS: f64 = 2_139_095_040.0;

/// Records the id pass of `slot` for `tiles`, when it runs: colour multisampled (the colour
/// pass wrote no ids), colour not asked for, or depth asked for.
pub(in crate::renderer) fn encode(
    encoder: &mut wgpu::CommandEncoder,
    p: &Pipelines,
    instances: &Instances,
    (slot, images): (&CameraSlot, Images),
    tiles: &[TileDraw<'_>],
) {
    let depth = slot.depth.as_ref().filter(|_| images.depth);
    let pipelines = match depth {
        Some(_) => (p.ids_depth.as_ref(), p.mesh.ids_depth.as_ref()),
        None if !images.colour || slot.msaa_view.is_some() => (p.ids.as_ref(), p.mesh.ids.as_ref()),
        None => (None, None),
    };
    let (Some(pipeline), mesh) = pipelines else {
        return;
    };
    let far = wgpu::Color {
        r: FAR_BITS,
        g: 0.0,
        b: 0.0,
        a: 0.0,
    };
    let mut colour = vec![attachment(
        &slot.scene_ids.view,
        None,
        wgpu::Color::TRANSPARENT,
    )];
    colour.extend(depth.map(|d| attachment(&d.scene.view, None, far)));
    let depth_buffer = slot.id_depth_view.as_ref().unwrap_or(&slot.depth_view);
    let mut pass = begin_pass(encoder, "ids", &colour, scratch_depth(depth_buffer));
    draw_boxes(&mut pass, instances, tiles, (pipeline, mesh), None);
}
