//! The shadow pass: the depth of every box but the ground seen from the sun, drawn once per call
//! into a square map fitted to everything that casts a shadow.

use glam::{Mat4, Vec3, Vec4};

use super::super::bindings::{texture_desc, uniform_buffer};
use super::super::pipelines::{DEPTH_FORMAT, Layouts};
use super::super::scene::{BoxInstance, CameraUniform, Instances, bounds};
use crate::look::Look;

/// The fixed fill light when there is no sun.
const FILL_LIGHT: Vec3 = Vec3::new(0.35, -0.45, 0.82);

/// The shadow map and what draws into it.
pub(in crate::renderer) struct ShadowMap {
    side_px: u32,
    pub(in crate::renderer) view: wgpu::TextureView,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl ShadowMap {
    /// The map of `look`'s sun (`None` without one).
    pub(in crate::renderer) fn of(
        device: &wgpu::Device,
        layouts: &Layouts,
        look: &Look,
    ) -> Option<Self> {
        let sun = look.sun.as_ref()?;
        let uniform = uniform_buffer(
            device,
            "shadow camera",
            std::mem::size_of::<CameraUniform>(),
        );
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow camera"),
            layout: &layouts.shadow,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let side = sun.shadow_map_px;
        let texture = device.create_texture(&texture_desc(
            Some("shadow map"),
            (side, side),
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            1,
        ));
        Some(Self {
            side_px: side,
            view: texture.create_view(&Default::default()),
            uniform,
            bind_group,
        })
    }

    /// Records the shadow pass with the light's clip matrix `light`, drawing the first
    /// `total` instances (and the static meshes with `mesh`).
    pub(in crate::renderer) fn encode(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        (pipeline, mesh): (&wgpu::RenderPipeline, Option<&wgpu::RenderPipeline>),
        (instances, total): (&Instances, u32),
        uniform: &CameraUniform,
    ) {
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(uniform));
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("shadow"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        instances.bind(&mut pass);
        pass.draw(0..36, 0..total);
        if let Some(mesh) = mesh {
            instances.draw_mesh(&mut pass, mesh, None);
        }
    }
}

/// The light: towards the sun (or the fixed fill light), and the shadow map's clip matrix
/// and texel size (m) over everything that casts a shadow — the static boxes within
/// `static_bounds` and `dynamic`.
pub(in crate::renderer) fn light(
    look: &Look,
    map: Option<&ShadowMap>,
    static_bounds: Option<(Vec3, Vec3)>,
    dynamic: &[BoxInstance],
) -> (Vec3, Option<(Mat4, f32)>) {
    let Some(sun) = &look.sun else {
        return (FILL_LIGHT.normalize(), None);
    };
    let to_sun = sun.direction().as_vec3();
    let moving = bounds(dynamic.iter());
    let all = match (static_bounds, moving) {
        (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
        (a, b) => a.or(b),
    };
    let shadow = all.map(|(lo, hi)| {
        // Reach the ground where the tallest box's shadow falls: h / tan(elevation) away.
        let el = sun.elevation_deg.to_radians();
        let reach = (hi.z.max(0.0) as f64 / el.tan()).min(2000.0) as f32;
        let lo = Vec3::new(lo.x - reach, lo.y - reach, lo.z.min(0.0));
        let hi = Vec3::new(hi.x + reach, hi.y + reach, hi.z);
        let radius = ((hi - lo).length() / 2.0).max(1.0);
        let side = map.map_or(1, |s| s.side_px) as f32;
        (
            light_from_world(to_sun, (lo + hi) / 2.0, radius),
            2.0 * radius / side,
        )
    });
    (to_sun, shadow)
}

/// An orthographic clip matrix looking along −`to_sun` at a sphere (`centre`, `radius`), depth 0
/// at the near side and 1 at the far side (wgpu's convention).
fn light_from_world(to_sun: Vec3, centre: Vec3, radius: f32) -> Mat4 {
    let forward = -to_sun;
    let up_hint = if forward.z.abs() > 0.99 {
        Vec3::Y
    } else {
        Vec3::Z
    };
    let right = forward.cross(up_hint).normalize();
    let up = right.cross(forward);
    let eye = centre - forward * (radius + 1.0);
    // Rows: right, up, forward; clip x = right·(p − eye)/r, y = up·(p − eye)/r,
    // z = (forward·(p − eye) − 1)/(2r).
    let depth = 2.0 * radius;
    Mat4::from_cols(
        Vec4::new(right.x / radius, up.x / radius, forward.x / depth, 0.0),
        Vec4::new(right.y / radius, up.y / radius, forward.y / depth, 0.0),
        Vec4::new(right.z / radius, up.z / radius, forward.z / depth, 0.0),
        Vec4::new(
            -right.dot(eye) / radius,
            -up.dot(eye) / radius,
            (-forward.dot(eye) - 1.0) / depth,
            1.0,
        ),
    )
}
