//! The render passes a call records, in order: [`shadow`] (once per call, with a sun), then per
//! camera slot [`colour_id`] (the shaded colour, and the ids when single-sampled), [`id_only`]
//! (the ids — and linear depth — in a single-sampled pass, when colour is multisampled, not
//! asked for, or depth is), and [`post`] (lens and sensor). [`lens`] draws a slot's lens map
//! once, when the slot is made.

pub(super) mod colour_id;
pub(super) mod id_only;
pub(super) mod lens;
pub(super) mod post;
pub(super) mod shadow;

use super::scene::Instances;

/// Begins a render pass into `colour` (and a depth buffer).
pub(super) fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    colour: &[Option<wgpu::RenderPassColorAttachment>],
    depth_stencil_attachment: Option<wgpu::RenderPassDepthStencilAttachment>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: colour,
        depth_stencil_attachment,
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

/// A colour attachment cleared to `clear` (and resolved into `resolve_target`), stored.
pub(super) fn attachment<'a>(
    view: &'a wgpu::TextureView,
    resolve_target: Option<&'a wgpu::TextureView>,
    clear: wgpu::Color,
) -> Option<wgpu::RenderPassColorAttachment<'a>> {
    Some(wgpu::RenderPassColorAttachment {
        view,
        depth_slice: None,
        resolve_target,
        ops: wgpu::Operations {
            load: wgpu::LoadOp::Clear(clear),
            store: wgpu::StoreOp::Store,
        },
    })
}

/// A depth buffer cleared to the far plane and discarded after the pass.
pub(super) fn scratch_depth(
    view: &wgpu::TextureView,
) -> Option<wgpu::RenderPassDepthStencilAttachment<'_>> {
    Some(wgpu::RenderPassDepthStencilAttachment {
        view,
        depth_ops: Some(wgpu::Operations {
            load: wgpu::LoadOp::Clear(1.0),
            store: wgpu::StoreOp::Discard,
        }),
        stencil_ops: None,
    })
}

/// One camera's draws into a slot: its bind group, its part of the target (`None`: all of it)
/// as [x, y, width, height] px, its instance ranges, and its clip matrix, by which it draws only
/// the static mesh chunks in its view (`None`: all of them).
pub(super) struct TileDraw<'a> {
    pub(super) bind_group: &'a wgpu::BindGroup,
    pub(super) viewport: Option<[u32; 4]>,
    pub(super) instances: &'a [std::ops::Range<u32>; 2],
    pub(super) clip_from_world: Option<glam::Mat4>,
}

/// Draws every tile's boxes with `pipeline` and the static meshes with `mesh` (its mesh twin,
/// when the scene has meshes), then (if given) the sky behind them.
pub(super) fn draw_boxes(
    pass: &mut wgpu::RenderPass,
    instances: &Instances,
    tiles: &[TileDraw<'_>],
    (pipeline, mesh): (&wgpu::RenderPipeline, Option<&wgpu::RenderPipeline>),
    sky: Option<&wgpu::RenderPipeline>,
) {
    instances.bind(pass);
    for tile in tiles {
        if let Some([x, y, w, h]) = tile.viewport {
            pass.set_viewport(x as f32, y as f32, w as f32, h as f32, 0.0, 1.0);
            pass.set_scissor_rect(x, y, w, h);
        }
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, tile.bind_group, &[]);
        for range in tile.instances {
            pass.draw(0..36, range.clone());
        }
        if let Some(mesh) = mesh {
            instances.draw_mesh(pass, mesh, tile.clip_from_world.as_ref());
        }
        if let Some(sky) = sky {
            pass.set_pipeline(sky);
            pass.draw(0..3, 0..1);
        }
    }
}
