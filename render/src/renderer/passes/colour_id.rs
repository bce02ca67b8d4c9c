//! The colour pass: shaded boxes and the sky into the slot's colour target — multisampled and
//! resolved, or single-sampled with the ids written beside the colour in the same pass.

use super::super::pipelines::Pipelines;
use super::super::scene::Instances;
use super::super::targets::CameraSlot;
use super::{TileDraw, attachment, begin_pass, draw_boxes, scratch_depth};

/// The uniform sky colour when the sky gradient is off.
const SKY: wgpu::Color = wgpu::Color {
    r: 0.62,
    g: 0.75,
    b: 0.9,
    a: 1.0,
};

/// Records the colour pass of `slot` for `tiles`.
pub(in crate::renderer) fn encode(
    encoder: &mut wgpu::CommandEncoder,
    p: &Pipelines,
    instances: &Instances,
    slot: &CameraSlot,
    tiles: &[TileDraw<'_>],
) {
    let colour = match &slot.msaa_view {
        Some(msaa) => vec![attachment(msaa, Some(&slot.scene_colour.view), SKY)],
        None => vec![
            attachment(&slot.scene_colour.view, None, SKY),
            attachment(&slot.scene_ids.view, None, wgpu::Color::TRANSPARENT),
        ],
    };
    let mut pass = begin_pass(encoder, "frame", &colour, scratch_depth(&slot.depth_view));
    let pipelines = (&p.boxes, p.mesh.colour.as_ref());
    draw_boxes(&mut pass, instances, tiles, pipelines, p.sky.as_ref());
}
