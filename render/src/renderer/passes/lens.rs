//! The lens map of a slot, drawn once when the slot is made: per output pixel, where Newton's
//! method on the lens model (post.wgsl) says its ray lands in the rendered pinhole image.

use wgpu::util::DeviceExt;

use super::super::pipelines::Pipelines;
use super::super::targets::SlotKey;
use super::post::PostUniform;
use super::{attachment, begin_pass};

/// Draws `map` for `key` and its lens bits `lens`, in its own submission.
pub(in crate::renderer) fn draw_map(
    (device, queue): (&wgpu::Device, &wgpu::Queue),
    p: &Pipelines,
    map: &[wgpu::TextureView; 2],
    key: SlotKey,
    lens: [u64; 7],
) {
    let [f, cx, cy, k1, k2, p1, p2] = lens.map(f64::from_bits);
    let margin = key.margin();
    let uniform = PostUniform {
        intrinsics: [f as f32, cx as f32, cy as f32, 0.0],
        scene_centre: [(cx + margin[0]) as f32, (cy + margin[1]) as f32, 0.0, 0.0],
        distortion: [k1, k2, p1, p2].map(|k| k as f32),
        sensor: [0.0; 4],
        counter: [0; 4],
    };
    let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("lens"),
        contents: bytemuck::bytes_of(&uniform),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("lens"),
        layout: &p.layouts.lens,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: buffer.as_entire_binding(),
        }],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let colour = map
            .each_ref()
            .map(|view| attachment(view, None, wgpu::Color::TRANSPARENT));
        let mut pass = begin_pass(&mut encoder, "lens map", &colour, None);
        pass.set_pipeline(&p.lens_map);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
    queue.submit([encoder.finish()]);
}
