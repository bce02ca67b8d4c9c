//! The shadow pass: the depth of every box but the ground seen from the sun, into a square map
//! fitted to everything that casts a shadow.
//!
//! Buildings and the sun do not move; only vehicles do. Once the light's matrix has come out the
//! same for two calls in a row, the static casters are drawn once into a map of their own, and
//! each later call with that matrix restores their depth only where the last call's moving boxes
//! were, then draws this call's: the same depth texel for texel as drawing everything (a depth
//! map is the nearest of what covers a texel, in any order), at the cost of the vehicles alone.
//! Any other call draws everything, as without the cache.

use glam::{Mat4, Vec3, Vec4};

use super::super::bindings::{texture_desc, uniform_buffer};
use super::super::pipelines::{DEPTH_FORMAT, Layouts};
use super::super::scene::{BoxInstance, CameraUniform, Instances, bounds};
use crate::look::Look;

/// The fixed fill light when there is no sun.
const FILL_LIGHT: Vec3 = Vec3::new(0.35, -0.45, 0.82);

/// Texels added around a moving box's projected bounds when restoring, against the rounding of
/// the projection.
const RESTORE_MARGIN_PX: f32 = 2.0;

/// What a cached static map was drawn with: the light's clip matrix (its bits) and the static
/// boxes' and meshes' generation.
type CacheKey = ([u32; 16], u64);

/// The pipelines of the shadow pass: boxes, the static meshes' twin, the restore.
pub(in crate::renderer) type ShadowPipelines<'a> = (
    &'a wgpu::RenderPipeline,
    Option<&'a wgpu::RenderPipeline>,
    &'a wgpu::RenderPipeline,
);

/// The shadow map and what draws into it.
pub(in crate::renderer) struct ShadowMap {
    side_px: u32,
    /// The map the colour pass samples.
    pub(in crate::renderer) view: wgpu::TextureView,
    /// The static casters alone, bound for the restore.
    statics_view: wgpu::TextureView,
    statics_bind_group: wgpu::BindGroup,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    /// The key of the last call.
    last_key: Option<CacheKey>,
    /// The key `statics_view` was drawn with while `view` holds it plus the last call's moving
    /// boxes, and those boxes' texel rectangles [x, y, width, height].
    cached: Option<(CacheKey, Vec<[u32; 4]>)>,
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
        let map = |label| {
            device
                .create_texture(&texture_desc(
                    Some(label),
                    (side, side),
                    DEPTH_FORMAT,
                    wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                    1,
                ))
                .create_view(&Default::default())
        };
        let statics_view = map("static shadow casters");
        let statics_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow restore"),
            layout: &layouts.shadow_restore,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&statics_view),
            }],
        });
        Some(Self {
            side_px: side,
            view: map("shadow map"),
            statics_view,
            statics_bind_group,
            uniform,
            bind_group,
            last_key: None,
            cached: None,
        })
    }

    /// Records the shadow pass with the light's clip matrix in `uniform`: the static instances
    /// (the first `n_static`, and the static meshes) and the moving ones up to `total`, whose
    /// boxes are `moving` (scene by scene).
    pub(in crate::renderer) fn encode(
        &mut self,
        (queue, encoder): (&wgpu::Queue, &mut wgpu::CommandEncoder),
        pipelines: ShadowPipelines<'_>,
        (instances, n_static, total): (&Instances, u32, u32),
        uniform: &CameraUniform,
        moving: &[&[BoxInstance]],
    ) {
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(uniform));
        let key = (
            uniform.light_from_world.map(f32::to_bits),
            instances.static_generation,
        );
        let (boxes, mesh, restore) = pipelines;
        let hit = self.cached.as_ref().is_some_and(|(k, _)| *k == key);
        if !hit && self.last_key != Some(key) {
            // The light moved: draw everything, as without the cache.
            let mut pass = depth_pass(encoder, &self.view, wgpu::LoadOp::Clear(1.0));
            self.draw_casters(&mut pass, (boxes, mesh), instances, 0..total, true);
            self.last_key = Some(key);
            self.cached = None;
            return;
        }
        if !hit {
            let mut pass = depth_pass(encoder, &self.statics_view, wgpu::LoadOp::Clear(1.0));
            self.draw_casters(&mut pass, (boxes, mesh), instances, 0..n_static, true);
        }
        let mut pass = depth_pass(encoder, &self.view, wgpu::LoadOp::Load);
        pass.set_pipeline(restore);
        pass.set_bind_group(0, &self.statics_bind_group, &[]);
        match &self.cached {
            Some((_, dirty)) if hit => {
                for r in dirty {
                    pass.set_scissor_rect(r[0], r[1], r[2], r[3]);
                    pass.draw(0..3, 0..1);
                }
                pass.set_scissor_rect(0, 0, self.side_px, self.side_px);
            }
            _ => pass.draw(0..3, 0..1),
        }
        self.draw_casters(&mut pass, (boxes, mesh), instances, n_static..total, false);
        let light = Mat4::from_cols_array(&uniform.light_from_world);
        let rects = (moving.iter().flat_map(|d| d.iter()))
            .filter_map(|b| self.texels_of(b, &light))
            .collect();
        self.last_key = Some(key);
        self.cached = Some((key, rects));
    }

    /// Draws the box instances `range` (and the static meshes with `meshes`) into `pass`.
    fn draw_casters(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        (boxes, mesh): (&wgpu::RenderPipeline, Option<&wgpu::RenderPipeline>),
        instances: &Instances,
        range: std::ops::Range<u32>,
        meshes: bool,
    ) {
        pass.set_pipeline(boxes);
        pass.set_bind_group(0, &self.bind_group, &[]);
        instances.bind(pass);
        if !range.is_empty() {
            pass.draw(0..36, range);
        }
        if let (Some(mesh), true) = (mesh, meshes) {
            instances.draw_mesh(pass, mesh, None);
        }
    }

    /// The texels [x, y, width, height] of the map a box may cover under the clip matrix
    /// `light`, widened by [`RESTORE_MARGIN_PX`]; `None` when it falls off the map.
    fn texels_of(&self, b: &BoxInstance, light: &Mat4) -> Option<[u32; 4]> {
        let (lo, hi) = bounds(std::iter::once(b))?;
        let side = self.side_px as f32;
        let (mut min, mut max) = (
            glam::Vec2::splat(f32::INFINITY),
            glam::Vec2::splat(f32::NEG_INFINITY),
        );
        for k in 0..8 {
            let pick = |bit: usize, a: f32, b: f32| if k & bit == 0 { a } else { b };
            let corner = Vec3::new(
                pick(1, lo.x, hi.x),
                pick(2, lo.y, hi.y),
                pick(4, lo.z, hi.z),
            );
            let clip = light.project_point3(corner);
            // Framebuffer texels: x right from the left edge, y down from the top.
            let texel = glam::Vec2::new((clip.x + 1.0) / 2.0 * side, (1.0 - clip.y) / 2.0 * side);
            (min, max) = (min.min(texel), max.max(texel));
        }
        let lo = (min - RESTORE_MARGIN_PX).floor().max(glam::Vec2::ZERO);
        let hi = (max + RESTORE_MARGIN_PX)
            .ceil()
            .min(glam::Vec2::splat(side));
        (hi.x > lo.x && hi.y > lo.y).then(|| {
            let (x, y) = (lo.x as u32, lo.y as u32);
            [x, y, hi.x as u32 - x, hi.y as u32 - y]
        })
    }
}

/// A depth-only pass into `view`, starting from `load`.
fn depth_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    view: &'e wgpu::TextureView,
    load: wgpu::LoadOp<f32>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("shadow"),
        color_attachments: &[],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view,
            depth_ops: Some(wgpu::Operations {
                load,
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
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
