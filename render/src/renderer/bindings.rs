//! What the passes' bind groups share: the procedural textures' noise tile and samplers, the
//! shadow map (or a placeholder when there is no sun), a placeholder for a missing lens map or
//! depth image; and the bind groups of a camera and of a post pass made from them.

use wgpu::util::DeviceExt;

use super::passes::shadow::ShadowMap;
use super::pipelines::{DEPTH_FORMAT, FLOAT_BITS_FORMAT, Layouts};
use super::scene::CameraUniform;

/// Side of the tiled white-noise texture the procedural textures filter (texels).
const NOISE_SIDE: u32 = 256;

/// The noise tile: one byte per texel from a fixed 64-bit xorshift stream, so every run draws
/// the same city.
fn noise_tile() -> Vec<u8> {
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    (0..NOISE_SIDE * NOISE_SIDE)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 56) as u8
        })
        .collect()
}

/// A 2D texture descriptor of one mip level.
pub(super) fn texture_desc<'a>(
    label: Option<&'a str>,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
    samples: u32,
) -> wgpu::TextureDescriptor<'a> {
    wgpu::TextureDescriptor {
        label,
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: samples,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    }
}

/// A uniform buffer of `size` bytes that the queue writes.
pub(super) fn uniform_buffer(device: &wgpu::Device, label: &str, size: usize) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The resources every camera's and post pass's bind group shares.
pub(super) struct Shared {
    pub(super) shadow: Option<ShadowMap>,
    /// Bound in place of the shadow map when there is no sun.
    no_shadow_view: wgpu::TextureView,
    /// Bound in place of a lens map for a pinhole, or of a depth image not asked for.
    pub(super) no_float_view: wgpu::TextureView,
    noise_view: wgpu::TextureView,
    noise_sampler: wgpu::Sampler,
    comparison_sampler: wgpu::Sampler,
    linear_sampler: wgpu::Sampler,
}

impl Shared {
    pub(super) fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        shadow: Option<ShadowMap>,
    ) -> Self {
        let view = |t: wgpu::Texture| t.create_view(&Default::default());
        let binding = wgpu::TextureUsages::TEXTURE_BINDING;
        let no_shadow_view = view(device.create_texture(&texture_desc(
            Some("no shadow"),
            (1, 1),
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | binding,
            1,
        )));
        let no_float_view = view(device.create_texture(&texture_desc(
            Some("no lens"),
            (1, 1),
            FLOAT_BITS_FORMAT,
            binding,
            1,
        )));
        let noise_view = view(device.create_texture_with_data(
            queue,
            &texture_desc(
                Some("noise"),
                (NOISE_SIDE, NOISE_SIDE),
                wgpu::TextureFormat::R8Unorm,
                binding,
                1,
            ),
            wgpu::util::TextureDataOrder::LayerMajor,
            &noise_tile(),
        ));
        let linear = |label, address_mode, compare| {
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some(label),
                address_mode_u: address_mode,
                address_mode_v: address_mode,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                compare,
                ..Default::default()
            })
        };
        let clamp = wgpu::AddressMode::ClampToEdge;
        Self {
            shadow,
            no_shadow_view,
            no_float_view,
            noise_view,
            noise_sampler: linear("noise", wgpu::AddressMode::Repeat, None),
            comparison_sampler: linear("shadow", clamp, Some(wgpu::CompareFunction::LessEqual)),
            linear_sampler: linear("lens", clamp, None),
        }
    }

    /// A camera's uniform buffer and the bind group that reads it (with the shadow map, the
    /// noise texture and their samplers).
    pub(super) fn camera_binding(
        &self,
        device: &wgpu::Device,
        layouts: &Layouts,
    ) -> (wgpu::Buffer, wgpu::BindGroup) {
        let uniform = uniform_buffer(device, "camera", std::mem::size_of::<CameraUniform>());
        let shadow_view = self
            .shadow
            .as_ref()
            .map_or(&self.no_shadow_view, |s| &s.view);
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("camera"),
            layout: &layouts.camera,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(shadow_view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&self.comparison_sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::TextureView(&self.noise_view),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: wgpu::BindingResource::Sampler(&self.noise_sampler),
                },
            ],
        });
        (uniform, bind_group)
    }

    /// The post pass's bind group: its uniform, the scene's colour and ids, the lens map (or
    /// placeholders), the scene's linear depth (or a placeholder).
    pub(super) fn post_binding(
        &self,
        device: &wgpu::Device,
        layouts: &Layouts,
        uniform: &wgpu::Buffer,
        scene: [&wgpu::TextureView; 2],
        lens_map: Option<&[wgpu::TextureView; 2]>,
        depth: Option<&wgpu::TextureView>,
    ) -> wgpu::BindGroup {
        let view = |binding, v| wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::TextureView(v),
        };
        let none = &self.no_float_view;
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("post"),
            layout: &layouts.post,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                view(1, scene[0]),
                view(2, scene[1]),
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::Sampler(&self.linear_sampler),
                },
                view(4, lens_map.map_or(none, |m| &m[0])),
                view(5, lens_map.map_or(none, |m| &m[1])),
                view(6, depth.unwrap_or(none)),
            ],
        })
    }
}
