//! The renderer: one device per run and one instanced pipeline drawing unit cubes scaled,
//! turned and placed per instance, into per-camera colour (RGBA8) and id (R32Uint) targets with a
//! depth buffer, plus the passes the realism options add ([`Look`]): a shadow map drawn once
//! per call from the sun, the sky behind everything, a separate single-sample id pass when the
//! colour is multisampled, and a post pass for lens distortion and the sensor model.
//!
//! Cameras may differ in image size and lens. Targets, uniform buffers and readback buffers
//! live in camera slots keyed by their sizes, made on first use and reused; every camera of a
//! call is encoded into one command buffer and submitted once, all readbacks are mapped together,
//! and every mapping's result is checked before its bytes are read.

use std::sync::{Arc, Mutex};

use glam::{DMat3, DVec3, Mat4, Vec3, Vec4};
use wgpu::util::DeviceExt;

use crate::adapter::{AdapterChoice, AdapterReport};
use crate::error::RenderError;
use crate::gpu::Gpu;
use crate::look::Look;
use crate::projection::{camera_from_world, clip_from_camera};

mod tiles;

/// How a box's surface is shaded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Surface {
    /// Flat colour with Lambert shading.
    #[default]
    Plain,
    /// The ground: a faint 10 m grid on top of the colour (asphalt with textures on).
    Grid,
    /// A building: plain, or a facade with windows and a roof with textures on.
    Facade,
}

/// One box to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxInstance {
    /// Centre in ENU (m).
    pub centre: Vec3,
    /// Half extents along the box's own x, y, z (m).
    pub half_extents: Vec3,
    /// Rotation about z, counter-clockwise from east (rad).
    pub yaw_ccw_from_east_rad: f32,
    /// Linear RGB colour in [0, 1].
    pub colour: [f32; 3],
    /// Object id written to the id image (0 is reserved for "nothing").
    pub id: u32,
    /// Surface shading.
    pub surface: Surface,
}

/// A camera to render from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraView {
    /// Image width (px).
    pub width_px: u32,
    /// Image height (px).
    pub height_px: u32,
    /// Optical centre in ENU (m).
    pub position: DVec3,
    /// Rotation from the optical frame (x right, y down, z forward) to ENU.
    pub world_from_camera: DMat3,
    /// Focal length (px).
    pub focal_px: f64,
    /// Principal point (px).
    pub centre_px: [f64; 2],
    /// Brown–Conrady lens distortion [k1, k2, p1, p2] (OpenCV's convention); zeros: a pinhole.
    pub distortion: [f64; 4],
}

/// One camera's images.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Frame {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// RGBA8, row-major from the top-left, no padding.
    pub colour: Vec<u8>,
    /// Object id per pixel (0: nothing), row-major from the top-left.
    pub ids: Vec<u32>,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct GpuInstance {
    centre: [f32; 3],
    half_extents: [f32; 3],
    yaw: f32,
    colour: [f32; 3],
    id: u32,
    surface: u32,
}

impl From<&BoxInstance> for GpuInstance {
    fn from(b: &BoxInstance) -> Self {
        Self {
            centre: b.centre.to_array(),
            half_extents: b.half_extents.to_array(),
            yaw: b.yaw_ccw_from_east_rad,
            colour: b.colour,
            id: b.id,
            surface: match b.surface {
                Surface::Plain => 0,
                Surface::Grid => 1,
                Surface::Facade => 2,
            },
        }
    }
}

/// `Camera` of shader.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct CameraUniform {
    clip_from_world: [f32; 16],
    world_from_camera: [f32; 16],
    light_from_world: [f32; 16],
    intrinsics: [f32; 4],
    to_sun: [f32; 4],
    flags: [u32; 4],
}

/// `Post` of post.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct PostUniform {
    intrinsics: [f32; 4],
    scene_centre: [f32; 4],
    distortion: [f32; 4],
    sensor: [f32; 4],
    counter: [u32; 4],
}

const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// A lens map holds f32 bits in two u32 images (GL cannot render to float formats).
const LENS_MAP_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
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
/// The fixed fill light when there is no sun.
const FILL_LIGHT: Vec3 = Vec3::new(0.35, -0.45, 0.82);
/// The uniform sky colour when the sky gradient is off.
const SKY: wgpu::Color = wgpu::Color {
    r: 0.62,
    g: 0.75,
    b: 0.9,
    a: 1.0,
};

/// What each readback's `map_async` callback reported (`None`: not called yet).
type MapResults = Arc<(
    Mutex<Vec<Option<Result<(), wgpu::BufferAsyncError>>>>,
    std::sync::Condvar,
)>;

/// How long a readback may take to be reported after the device went idle. Another thread
/// polling the same device may run this thread's callbacks, a moment after this thread's own
/// poll returned.
const MAP_REPORT_WAIT: std::time::Duration = std::time::Duration::from_secs(60);

/// The sizes a camera slot is made for: the output image, and the pinhole image rendered for it
/// (larger than the output when a lens needs a margin).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct SlotKey {
    width: u32,
    height: u32,
    scene_width: u32,
    scene_height: u32,
    /// The lens traced back through: the bits of f, c_x, c_y, k1, k2, p1, p2.
    lens: Option<[u64; 7]>,
    /// Drawn through the post pass (a lens or a sensor).
    post: bool,
}

/// The post pass's resources of a slot.
struct PostTargets {
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    colour: wgpu::Texture,
    ids: wgpu::Texture,
    colour_view: wgpu::TextureView,
    ids_view: wgpu::TextureView,
}

/// The GPU resources of one camera image of one size.
struct CameraSlot {
    key: SlotKey,
    padded_row_bytes: u32,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    scene_colour: wgpu::Texture,
    scene_ids: wgpu::Texture,
    scene_colour_view: wgpu::TextureView,
    scene_ids_view: wgpu::TextureView,
    /// The multisampled colour target, resolved into `scene_colour`.
    msaa_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
    /// The id pass's single-sample depth when colour is multisampled.
    id_depth_view: Option<wgpu::TextureView>,
    post: Option<PostTargets>,
    colour_readback: wgpu::Buffer,
    ids_readback: wgpu::Buffer,
}

impl CameraSlot {
    /// The textures read back: the post pass's output, or the scene's.
    fn outputs(&self) -> (&wgpu::Texture, &wgpu::Texture) {
        match &self.post {
            Some(p) => (&p.colour, &p.ids),
            None => (&self.scene_colour, &self.scene_ids),
        }
    }
}

/// The pipelines a [`Look`] needs.
struct Pipelines {
    /// Boxes: colour and id (one sample), or colour only (multisampled).
    boxes: wgpu::RenderPipeline,
    /// Boxes into the id image alone, when colour is multisampled.
    ids: Option<wgpu::RenderPipeline>,
    sky: Option<wgpu::RenderPipeline>,
    shadow: Option<wgpu::RenderPipeline>,
    /// The post pass through a pinhole and through a lens.
    post: [wgpu::RenderPipeline; 2],
    /// Draws a lens map.
    lens_map: wgpu::RenderPipeline,
}

/// The shadow map and what draws into it.
struct ShadowMap {
    side_px: u32,
    view: wgpu::TextureView,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

/// The headless renderer.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    look: Look,
    pipelines: Pipelines,
    camera_layout: wgpu::BindGroupLayout,
    post_layout: wgpu::BindGroupLayout,
    shadow: Option<ShadowMap>,
    /// Bound in place of the shadow map when there is no sun.
    no_shadow_view: wgpu::TextureView,
    /// Bound in place of a lens map for a pinhole.
    no_lens_view: wgpu::TextureView,
    noise_view: wgpu::TextureView,
    noise_sampler: wgpu::Sampler,
    lens_layout: wgpu::BindGroupLayout,
    comparison_sampler: wgpu::Sampler,
    linear_sampler: wgpu::Sampler,
    cube: wgpu::Buffer,
    instances: wgpu::Buffer,
    instance_capacity: usize,
    static_instances: Vec<GpuInstance>,
    /// Bounds (min, max) of the static boxes that cast shadows.
    static_bounds: Option<(Vec3, Vec3)>,
    /// Lens margins computed so far, by image size and lens.
    margins: Vec<(LensKey, [u32; 2])>,
    /// Camera slots by size; a call with n cameras of one key uses the first n.
    slots: Vec<(SlotKey, Vec<CameraSlot>)>,
    /// Calls so far: the sensor noise's frame counter.
    calls: u32,
    max_side: u32,
    report: AdapterReport,
    /// The uniforms and bind groups of tiled cameras (`render_tiled`), one per tile.
    tile_bindings: Vec<(wgpu::Buffer, wgpu::BindGroup)>,
    /// The tiled image as read back, before it is cut into frames.
    atlas: Frame,
}

/// 36 vertices of the cube [−1, 1]³ with outward normals.
fn cube_vertices() -> Vec<Vertex> {
    let faces: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
        ([-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]),
        ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
        ([0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        ([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]),
    ];
    let mut out = Vec::with_capacity(36);
    for (n, u, v) in faces {
        let n = Vec3::from(n);
        let (u, v) = (Vec3::from(u), Vec3::from(v));
        let corner = |a: f32, b: f32| Vertex {
            position: (n + u * a + v * b).to_array(),
            normal: n.to_array(),
        };
        for (a, b) in [
            (-1.0, -1.0),
            (1.0, -1.0),
            (1.0, 1.0),
            (-1.0, -1.0),
            (1.0, 1.0),
            (-1.0, 1.0),
        ] {
            out.push(corner(a, b));
        }
    }
    out
}

/// An image size and the bits of a lens: f, c_x, c_y, k1, k2, p1, p2.
type LensKey = ((u32, u32), [u64; 7]);

/// The bits of `cam`'s f, c_x, c_y, k1, k2, p1, p2.
fn lens_bits(cam: &CameraView) -> [u64; 7] {
    let [cx, cy] = cam.centre_px;
    let [k1, k2, p1, p2] = cam.distortion;
    [cam.focal_px, cx, cy, k1, k2, p1, p2].map(f64::to_bits)
}

/// Brown–Conrady distortion of a normalised point (OpenCV's convention).
fn distort(k: &[f64; 4], x: [f64; 2]) -> [f64; 2] {
    let r2 = x[0] * x[0] + x[1] * x[1];
    let radial = 1.0 + k[0] * r2 + k[1] * r2 * r2;
    [
        x[0] * radial + 2.0 * k[2] * x[0] * x[1] + k[3] * (r2 + 2.0 * x[0] * x[0]),
        x[1] * radial + k[2] * (r2 + 2.0 * x[1] * x[1]) + 2.0 * k[3] * x[0] * x[1],
    ]
}

/// The pinhole point whose distortion is `xd`, by Newton's method from x = xd as the post
/// pass traces it (50 steps at most; the caller checks the residual).
fn undistort(k: &[f64; 4], xd: [f64; 2]) -> [f64; 2] {
    let mut x = xd;
    for _ in 0..50 {
        let r2 = x[0] * x[0] + x[1] * x[1];
        let radial = 1.0 + k[0] * r2 + k[1] * r2 * r2;
        let dr = 2.0 * k[0] + 4.0 * k[1] * r2;
        let j00 = radial + dr * x[0] * x[0] + 2.0 * k[2] * x[1] + 6.0 * k[3] * x[0];
        let j01 = dr * x[0] * x[1] + 2.0 * k[2] * x[0] + 2.0 * k[3] * x[1];
        let j11 = radial + dr * x[1] * x[1] + 6.0 * k[2] * x[1] + 2.0 * k[3] * x[0];
        let d = distort(k, x);
        let e = [d[0] - xd[0], d[1] - xd[1]];
        let det = j00 * j11 - j01 * j01;
        x = [
            x[0] - (j11 * e[0] - j01 * e[1]) / det,
            x[1] - (-j01 * e[0] + j00 * e[1]) / det,
        ];
    }
    x
}

/// How far the pinhole image must extend beyond the output on each side (px) for every output
/// pixel to trace back into it: the output's border pulled back through the lens
/// ([`undistort`]), plus 2 px. An error where the iteration does not
/// settle (the lens folds over inside the image) or the margin exceeds the image itself.
fn lens_margin(cam: &CameraView) -> Result<[u32; 2], RenderError> {
    let k = cam.distortion;
    if k == [0.0; 4] {
        return Ok([0, 0]);
    }
    let fail = |reason: String| RenderError::Distortion {
        coefficients: k,
        reason,
    };
    if k.iter().any(|c| !c.is_finite()) {
        return Err(fail("expected finite coefficients".into()));
    }
    let (w, h) = (cam.width_px as f64, cam.height_px as f64);
    let (f, [cx, cy]) = (cam.focal_px, cam.centre_px);
    let mut border = Vec::new();
    for i in 0..=64 {
        let t = i as f64 / 64.0;
        border.extend([[t * w, 0.0], [t * w, h], [0.0, t * h], [w, t * h]]);
    }
    let (mut mx, mut my) = (0.0f64, 0.0f64);
    for [u, v] in border {
        let xd = [(u - cx) / f, (v - cy) / f];
        let x = undistort(&k, xd);
        let d = distort(&k, x);
        let residual_px = (d[0] - xd[0]).hypot(d[1] - xd[1]) * f;
        if residual_px.is_nan() || residual_px >= 1e-3 {
            return Err(fail(format!(
                "the lens does not invert at output pixel ({u:.0}, {v:.0}) — it folds over \
                 inside the image; expected a distortion monotonic over the field of view"
            )));
        }
        let (su, sv) = (cx + f * x[0], cy + f * x[1]);
        mx = mx.max(-su).max(su - w);
        my = my.max(-sv).max(sv - h);
    }
    if mx > w || my > h {
        return Err(fail(format!(
            "the pinhole image behind the lens would need margins of {mx:.0} × {my:.0} px, more \
             than the {w} × {h} px image itself"
        )));
    }
    Ok([mx.ceil() as u32 + 2, my.ceil() as u32 + 2])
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

fn uniform_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn texture_entry(binding: u32, sample_type: wgpu::TextureSampleType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type,
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

fn sampler_entry(binding: u32, kind: wgpu::SamplerBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Sampler(kind),
        count: None,
    }
}

/// What a pipeline draws into.
struct Targets<'a> {
    colour: &'a [Option<wgpu::ColorTargetState>],
    depth: Option<wgpu::DepthStencilState>,
    samples: u32,
}

/// A pipeline of `module`'s `vs` and `fs` (`fs` `None`: depth only); `boxes` selects the
/// instanced cube vertex layout, otherwise a full-screen triangle with no vertex buffers.
fn pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    (vs, fs): (&str, Option<&str>),
    boxes: bool,
    targets: Targets,
    constants: &[(&str, f64)],
) -> wgpu::RenderPipeline {
    let options = wgpu::PipelineCompilationOptions {
        constants,
        ..Default::default()
    };
    let vertex_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
    let instance_attrs = wgpu::vertex_attr_array![
        2 => Float32x3, 3 => Float32x3, 4 => Float32, 5 => Float32x3, 6 => Uint32, 7 => Uint32
    ];
    let buffers = [
        Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &vertex_attrs,
        }),
        Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuInstance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &instance_attrs,
        }),
    ];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(vs),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vs),
            compilation_options: options.clone(),
            buffers: if boxes { &buffers } else { &[] },
        },
        primitive: wgpu::PrimitiveState {
            cull_mode: boxes.then_some(wgpu::Face::Back),
            front_face: wgpu::FrontFace::Ccw,
            ..Default::default()
        },
        depth_stencil: targets.depth,
        multisample: wgpu::MultisampleState {
            count: targets.samples,
            ..Default::default()
        },
        fragment: fs.map(|fs| wgpu::FragmentState {
            module,
            entry_point: Some(fs),
            compilation_options: options.clone(),
            targets: targets.colour,
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn depth_state(write: bool, compare: wgpu::CompareFunction) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(write),
        depth_compare: Some(compare),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

fn colour_target(format: wgpu::TextureFormat) -> Option<wgpu::ColorTargetState> {
    Some(wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })
}

impl Renderer {
    /// The pipelines on this thread's device for `choice`, every realism option off.
    pub fn new(choice: &AdapterChoice) -> Result<Self, RenderError> {
        Self::with_look(choice, Look::default())
    }

    /// The pipelines `look` needs on this thread's device for `choice` ([`Gpu::for_this_thread`]).
    pub fn with_look(choice: &AdapterChoice, look: Look) -> Result<Self, RenderError> {
        Self::on(Gpu::for_this_thread(choice)?, look)
    }

    /// Creates the pipelines `look` needs on `gpu` (shared with other renderers).
    // Exception to the 120-line rule: this file is split into passes by its own issue (the
    // renderer as passes); until then the device set-up, the slots and the frame are each one piece.
    #[allow(clippy::too_many_lines)]
    pub fn on(gpu: Arc<Gpu>, look: Look) -> Result<Self, RenderError> {
        look.validate()?;
        let (adapter, report) = (&gpu.adapter, gpu.adapter().clone());
        let samples = look.samples();
        if samples > 1 {
            for format in [COLOUR_FORMAT, DEPTH_FORMAT] {
                if !adapter
                    .get_texture_format_features(format)
                    .flags
                    .sample_count_supported(samples)
                {
                    return Err(RenderError::Unsupported {
                        what: format!("{samples}× multisampling of {format:?}"),
                        adapter: report.name.clone(),
                    });
                }
            }
        }
        let (device, queue) = (gpu.device.clone(), gpu.queue.clone());
        let max_side = gpu.max_texture_side();
        if let Some(sun) = &look.sun
            && sun.shadow_map_px > max_side
        {
            return Err(RenderError::Look {
                field: "sun.shadow_map_px".into(),
                reason: format!("at most {max_side} px on {}", report.name),
            });
        }
        let scene_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("boxes"),
            source: wgpu::ShaderSource::Wgsl(
                concat!(include_str!("screen.wgsl"), include_str!("shader.wgsl")).into(),
            ),
        });
        let post_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("post"),
            source: wgpu::ShaderSource::Wgsl(
                concat!(include_str!("screen.wgsl"), include_str!("post.wgsl")).into(),
            ),
        });
        let camera_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("camera"),
            entries: &[
                uniform_entry(0),
                texture_entry(1, wgpu::TextureSampleType::Depth),
                sampler_entry(2, wgpu::SamplerBindingType::Comparison),
                texture_entry(3, wgpu::TextureSampleType::Float { filterable: true }),
                sampler_entry(4, wgpu::SamplerBindingType::Filtering),
            ],
        });
        let shadow_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow"),
            entries: &[uniform_entry(0)],
        });
        let post_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("post"),
            entries: &[
                uniform_entry(0),
                texture_entry(1, wgpu::TextureSampleType::Float { filterable: true }),
                texture_entry(2, wgpu::TextureSampleType::Uint),
                sampler_entry(3, wgpu::SamplerBindingType::Filtering),
                texture_entry(4, wgpu::TextureSampleType::Uint),
                texture_entry(5, wgpu::TextureSampleType::Uint),
            ],
        });
        let lens_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lens map"),
            entries: &[uniform_entry(0)],
        });
        let layout_of = |layout: &wgpu::BindGroupLayout| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &[Some(layout)],
                immediate_size: 0,
            })
        };
        let (camera_pl, shadow_pl, post_pl, lens_pl) = (
            layout_of(&camera_layout),
            layout_of(&shadow_layout),
            layout_of(&post_layout),
            layout_of(&lens_layout),
        );
        let less = depth_state(true, wgpu::CompareFunction::Less);
        let behind = depth_state(false, wgpu::CompareFunction::LessEqual);
        let both = [colour_target(COLOUR_FORMAT), colour_target(ID_FORMAT)];
        let colour_only = [colour_target(COLOUR_FORMAT)];
        let id_only = [colour_target(ID_FORMAT)];
        let multisampled = samples > 1;
        let main_targets = |depth: &wgpu::DepthStencilState| Targets {
            colour: if multisampled { &colour_only } else { &both },
            depth: Some(depth.clone()),
            samples,
        };
        let on = |b: bool| if b { 1.0 } else { 0.0 };
        let scene_constants = [
            ("TEXTURES", on(look.textures)),
            ("SUN", on(look.sun.is_some())),
        ];
        let sensor = on(look.sensor.is_some());
        let post = |lens: bool| {
            pipeline(
                &device,
                &post_pl,
                &post_shader,
                ("vs_screen", Some("fs_post")),
                false,
                Targets {
                    colour: &both,
                    depth: None,
                    samples: 1,
                },
                &[("LENS", on(lens)), ("SENSOR", sensor)],
            )
        };
        let pipelines = Pipelines {
            boxes: pipeline(
                &device,
                &camera_pl,
                &scene_shader,
                (
                    "vs_main",
                    Some(if multisampled { "fs_colour" } else { "fs_main" }),
                ),
                true,
                main_targets(&less),
                &scene_constants,
            ),
            ids: multisampled.then(|| {
                pipeline(
                    &device,
                    &camera_pl,
                    &scene_shader,
                    ("vs_main", Some("fs_id")),
                    true,
                    Targets {
                        colour: &id_only,
                        depth: Some(less.clone()),
                        samples: 1,
                    },
                    &scene_constants,
                )
            }),
            sky: look.sky.then(|| {
                pipeline(
                    &device,
                    &camera_pl,
                    &scene_shader,
                    (
                        "vs_screen",
                        Some(if multisampled {
                            "fs_sky_colour"
                        } else {
                            "fs_sky"
                        }),
                    ),
                    false,
                    main_targets(&behind),
                    &scene_constants,
                )
            }),
            shadow: look.sun.map(|_| {
                pipeline(
                    &device,
                    &shadow_pl,
                    &scene_shader,
                    ("vs_shadow", None),
                    true,
                    Targets {
                        colour: &[],
                        depth: Some(wgpu::DepthStencilState {
                            bias: wgpu::DepthBiasState {
                                constant: 2,
                                slope_scale: 2.0,
                                clamp: 0.0,
                            },
                            ..less.clone()
                        }),
                        samples: 1,
                    },
                    &scene_constants,
                )
            }),
            post: [post(false), post(true)],
            lens_map: pipeline(
                &device,
                &lens_pl,
                &post_shader,
                ("vs_screen", Some("fs_lens_map")),
                false,
                Targets {
                    colour: &[
                        colour_target(LENS_MAP_FORMAT),
                        colour_target(LENS_MAP_FORMAT),
                    ],
                    depth: None,
                    samples: 1,
                },
                &[("LENS", 1.0), ("SENSOR", 0.0)],
            ),
        };
        let depth_texture = |side: u32| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some("shadow map"),
                size: wgpu::Extent3d {
                    width: side,
                    height: side,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: DEPTH_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            })
        };
        let shadow = look.sun.map(|sun| {
            let uniform = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("shadow camera"),
                size: std::mem::size_of::<CameraUniform>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("shadow camera"),
                layout: &shadow_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                }],
            });
            ShadowMap {
                side_px: sun.shadow_map_px,
                view: depth_texture(sun.shadow_map_px).create_view(&Default::default()),
                uniform,
                bind_group,
            }
        });
        let no_shadow_view = depth_texture(1).create_view(&Default::default());
        let no_lens_view = device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("no lens"),
                size: wgpu::Extent3d {
                    width: 1,
                    height: 1,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: LENS_MAP_FORMAT,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            })
            .create_view(&Default::default());
        let noise_view = device
            .create_texture_with_data(
                &queue,
                &wgpu::TextureDescriptor {
                    label: Some("noise"),
                    size: wgpu::Extent3d {
                        width: NOISE_SIDE,
                        height: NOISE_SIDE,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: wgpu::TextureFormat::R8Unorm,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                },
                wgpu::util::TextureDataOrder::LayerMajor,
                &noise_tile(),
            )
            .create_view(&Default::default());
        let noise_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("noise"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let comparison_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let linear_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("lens"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let cube = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cube"),
            contents: bytemuck::cast_slice(&cube_vertices()),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let instance_capacity = 256;
        let instances = Self::instance_buffer(&device, instance_capacity);
        Ok(Self {
            device,
            queue,
            look,
            pipelines,
            camera_layout,
            post_layout,
            shadow,
            no_shadow_view,
            no_lens_view,
            noise_view,
            noise_sampler,
            lens_layout,
            comparison_sampler,
            linear_sampler,
            cube,
            instances,
            instance_capacity,
            static_instances: Vec::new(),
            static_bounds: None,
            margins: Vec::new(),
            slots: Vec::new(),
            calls: 0,
            tile_bindings: Vec::new(),
            atlas: Frame::default(),
            max_side,
            report,
        })
    }

    /// Grows the instance buffer to hold `n` instances, re-uploading the static ones.
    fn reserve_instances(&mut self, n: usize) {
        if n > self.instance_capacity {
            self.instance_capacity = n.next_power_of_two();
            self.instances = Self::instance_buffer(&self.device, self.instance_capacity);
            self.queue.write_buffer(
                &self.instances,
                0,
                bytemuck::cast_slice(&self.static_instances),
            );
        }
    }

    fn instance_buffer(device: &wgpu::Device, n: usize) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("instances"),
            size: (n * std::mem::size_of::<GpuInstance>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// The adapter in use.
    pub fn adapter(&self) -> &AdapterReport {
        &self.report
    }

    /// The realism options in use.
    pub fn look(&self) -> &Look {
        &self.look
    }

    /// The largest image side this adapter renders (px).
    pub fn max_image_side(&self) -> u32 {
        self.max_side
    }

    /// Checks that a `width` × `height` image can be rendered on this adapter.
    pub fn check_size(&self, width: u32, height: u32) -> Result<(), RenderError> {
        if width == 0 || height == 0 || width > self.max_side || height > self.max_side {
            return Err(RenderError::Size {
                width,
                height,
                max_side: self.max_side,
            });
        }
        Ok(())
    }

    /// Checks that `camera` can be rendered: its size, and its lens over the whole image.
    pub fn check_camera(&self, camera: &CameraView) -> Result<(), RenderError> {
        self.check_size(camera.width_px, camera.height_px)?;
        self.key_of(camera, lens_margin(camera)?).map(|_| ())
    }

    /// The margin `camera`'s lens needs ([`lens_margin`]), computed once per size and lens.
    fn margin_of(&mut self, cam: &CameraView) -> Result<[u32; 2], RenderError> {
        if cam.distortion == [0.0; 4] {
            return Ok([0, 0]);
        }
        let lens = ((cam.width_px, cam.height_px), lens_bits(cam));
        if let Some((_, margin)) = self.margins.iter().find(|(l, _)| *l == lens) {
            return Ok(*margin);
        }
        let margin = lens_margin(cam)?;
        self.margins.push((lens, margin));
        Ok(margin)
    }

    /// The slot sizes of `camera` with its lens margin [m_x, m_y].
    fn key_of(&self, cam: &CameraView, [mx, my]: [u32; 2]) -> Result<SlotKey, RenderError> {
        let key = SlotKey {
            width: cam.width_px,
            height: cam.height_px,
            scene_width: cam.width_px + 2 * mx,
            scene_height: cam.height_px + 2 * my,
            lens: (mx > 0 || my > 0).then(|| lens_bits(cam)),
            post: mx > 0 || my > 0 || self.look.sensor.is_some(),
        };
        self.check_size(key.scene_width, key.scene_height)?;
        Ok(key)
    }

    /// Sets the boxes drawn in every frame (ground, buildings).
    pub fn set_static(&mut self, boxes: &[BoxInstance]) {
        self.static_instances = boxes.iter().map(GpuInstance::from).collect();
        self.static_bounds = bounds(boxes.iter().filter(|b| b.surface != Surface::Grid));
        self.reserve_instances(self.static_instances.len());
        self.queue.write_buffer(
            &self.instances,
            0,
            bytemuck::cast_slice(&self.static_instances),
        );
    }

    /// A camera's uniform buffer and the bind group that reads it (with the shadow map, the
    /// noise texture and their samplers).
    fn camera_binding(&self) -> (wgpu::Buffer, wgpu::BindGroup) {
        let d = &self.device;
        let uniform = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: std::mem::size_of::<CameraUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let shadow_view = self
            .shadow
            .as_ref()
            .map_or(&self.no_shadow_view, |s| &s.view);
        let bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("camera"),
            layout: &self.camera_layout,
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

    // Exception to the 120-line rule: this file is split into passes by its own issue (the
    // renderer as passes); until then the device set-up, the slots and the frame are each one piece.
    #[allow(clippy::too_many_lines)]
    fn slot(&self, key: SlotKey) -> CameraSlot {
        let d = &self.device;
        let padded_row_bytes = (key.width * 4).div_ceil(256) * 256;
        let (uniform, bind_group) = self.camera_binding();
        let texture = |(width, height): (u32, u32), format, usage, samples| {
            d.create_texture(&wgpu::TextureDescriptor {
                label: None,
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
            })
        };
        let scene = (key.scene_width, key.scene_height);
        let out = (key.width, key.height);
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let target = attach | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::TEXTURE_BINDING;
        let samples = self.look.samples();
        let scene_colour = texture(scene, COLOUR_FORMAT, target, 1);
        let scene_ids = texture(scene, ID_FORMAT, target, 1);
        let msaa_view = (samples > 1).then(|| {
            texture(scene, COLOUR_FORMAT, attach, samples).create_view(&Default::default())
        });
        let depth_view =
            texture(scene, DEPTH_FORMAT, attach, samples).create_view(&Default::default());
        let id_depth_view = (samples > 1)
            .then(|| texture(scene, DEPTH_FORMAT, attach, 1).create_view(&Default::default()));
        let scene_colour_view = scene_colour.create_view(&Default::default());
        let scene_ids_view = scene_ids.create_view(&Default::default());
        let lens_map = key.lens.map(|_| {
            [(); 2].map(|_| {
                texture(
                    out,
                    LENS_MAP_FORMAT,
                    attach | wgpu::TextureUsages::TEXTURE_BINDING,
                    1,
                )
                .create_view(&Default::default())
            })
        });
        let post = key.post.then(|| {
            let uniform = d.create_buffer(&wgpu::BufferDescriptor {
                label: Some("post"),
                size: std::mem::size_of::<PostUniform>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("post"),
                layout: &self.post_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: uniform.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&scene_colour_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::TextureView(&scene_ids_view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::Sampler(&self.linear_sampler),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: wgpu::BindingResource::TextureView(
                            lens_map.as_ref().map_or(&self.no_lens_view, |m| &m[0]),
                        ),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: wgpu::BindingResource::TextureView(
                            lens_map.as_ref().map_or(&self.no_lens_view, |m| &m[1]),
                        ),
                    },
                ],
            });
            let copied = attach | wgpu::TextureUsages::COPY_SRC;
            let colour = texture(out, COLOUR_FORMAT, copied, 1);
            let ids = texture(out, ID_FORMAT, copied, 1);
            PostTargets {
                uniform,
                bind_group,
                colour_view: colour.create_view(&Default::default()),
                ids_view: ids.create_view(&Default::default()),
                colour,
                ids,
            }
        });
        let readback = || {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: u64::from(padded_row_bytes) * u64::from(key.height),
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            })
        };
        if let (Some(map), Some(lens)) = (&lens_map, key.lens) {
            self.draw_lens_map(map, key, lens);
        }
        CameraSlot {
            key,
            padded_row_bytes,
            uniform,
            bind_group,
            scene_colour,
            scene_ids,
            scene_colour_view,
            scene_ids_view,
            msaa_view,
            depth_view,
            id_depth_view,
            post,
            colour_readback: readback(),
            ids_readback: readback(),
        }
    }

    /// Draws the lens map of a slot: per output pixel, where Newton's method on the lens model
    /// (post.wgsl) says its ray lands in the rendered pinhole image.
    fn draw_lens_map(&self, map: &[wgpu::TextureView; 2], key: SlotKey, lens: [u64; 7]) {
        let [f, cx, cy, k1, k2, p1, p2] = lens.map(f64::from_bits);
        let margin = [
            f64::from(key.scene_width - key.width) / 2.0,
            f64::from(key.scene_height - key.height) / 2.0,
        ];
        let uniform = PostUniform {
            intrinsics: [f as f32, cx as f32, cy as f32, 0.0],
            scene_centre: [(cx + margin[0]) as f32, (cy + margin[1]) as f32, 0.0, 0.0],
            distortion: [k1, k2, p1, p2].map(|k| k as f32),
            sensor: [0.0; 4],
            counter: [0; 4],
        };
        let buffer = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("lens"),
                contents: bytemuck::bytes_of(&uniform),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("lens"),
            layout: &self.lens_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: buffer.as_entire_binding(),
            }],
        });
        let mut encoder = self.device.create_command_encoder(&Default::default());
        {
            let colour = map.each_ref().map(|view| {
                Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })
            });
            let mut pass = begin_pass(&mut encoder, "lens map", &colour, None);
            pass.set_pipeline(&self.pipelines.lens_map);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        self.queue.submit([encoder.finish()]);
    }

    /// Makes sure there are `n` slots for `key`; returns that key's group.
    fn reserve_slots(&mut self, key: SlotKey, n: usize) -> usize {
        let g = match self.slots.iter().position(|(k, _)| *k == key) {
            Some(g) => g,
            None => {
                self.slots.push((key, Vec::new()));
                self.slots.len() - 1
            }
        };
        while self.slots[g].1.len() < n {
            let slot = self.slot(key);
            self.slots[g].1.push(slot);
        }
        g
    }

    /// Uploads each scene's moving boxes after the static ones (which `set_static` put on the
    /// GPU); returns each scene's instance ranges: the static boxes', then its own.
    fn upload_dynamic(&mut self, dynamic: &[&[BoxInstance]]) -> Vec<[std::ops::Range<u32>; 2]> {
        let n_static = self.static_instances.len();
        let mut ranges = Vec::with_capacity(dynamic.len());
        let mut end = n_static as u32;
        for d in dynamic {
            ranges.push([0..n_static as u32, end..end + d.len() as u32]);
            end += d.len() as u32;
        }
        let total = end as usize;
        self.reserve_instances(total);
        if total > n_static {
            let moving: Vec<GpuInstance> = dynamic
                .iter()
                .flat_map(|d| d.iter().map(GpuInstance::from))
                .collect();
            let offset = (n_static * std::mem::size_of::<GpuInstance>()) as u64;
            self.queue
                .write_buffer(&self.instances, offset, bytemuck::cast_slice(&moving));
        }
        ranges
    }

    /// Maps the readback buffers of `slots` (after their copies were submitted) and waits until
    /// every mapping is reported — by this thread's poll, or by another thread's on a shared
    /// device.
    fn map_readbacks(&self, slots: &[&CameraSlot]) -> Result<(), RenderError> {
        // Each callback reports its result into `mapped` and wakes the waiter.
        let mapped: MapResults = Arc::new((
            Mutex::new(vec![None; 2 * slots.len()]),
            std::sync::Condvar::new(),
        ));
        for (n, slot) in slots.iter().enumerate() {
            for (k, b) in [&slot.colour_readback, &slot.ids_readback]
                .into_iter()
                .enumerate()
            {
                let mapped = Arc::clone(&mapped);
                b.slice(..).map_async(wgpu::MapMode::Read, move |result| {
                    let (lock, reported) = &*mapped;
                    if let Ok(mut m) = lock.lock() {
                        m[2 * n + k] = Some(result);
                    }
                    reported.notify_all();
                });
            }
        }
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(RenderError::Poll)?;
        let (lock, reported) = &*mapped;
        let guard = lock.lock().map_err(|_| RenderError::MapIncomplete)?;
        let (results, _) = reported
            .wait_timeout_while(guard, MAP_REPORT_WAIT, |m| m.iter().any(Option::is_none))
            .map_err(|_| RenderError::MapIncomplete)?;
        for r in results.iter() {
            r.clone()
                .ok_or(RenderError::MapIncomplete)?
                .map_err(RenderError::Map)?;
        }
        Ok(())
    }

    /// The light: towards the sun (or the fixed fill light), and the shadow map's clip matrix
    /// and texel size (m) over everything that casts a shadow.
    fn light(&self, dynamic: &[BoxInstance]) -> (Vec3, Option<(Mat4, f32)>) {
        let Some(sun) = &self.look.sun else {
            return (FILL_LIGHT.normalize(), None);
        };
        let to_sun = sun.direction().as_vec3();
        let moving = bounds(dynamic.iter());
        let all = match (self.static_bounds, moving) {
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
            let side = self.shadow.as_ref().map_or(1, |s| s.side_px) as f32;
            (
                light_from_world(to_sun, (lo + hi) / 2.0, radius),
                2.0 * radius / side,
            )
        });
        (to_sun, shadow)
    }

    /// Renders the static boxes plus `dynamic` from every camera, in one submission, and reads
    /// the images back into `frames` (resized to one per camera, in the order of `cameras`;
    /// their buffers are reused). Cameras may have different image sizes and lenses.
    pub fn render(
        &mut self,
        cameras: &[CameraView],
        dynamic: &[BoxInstance],
        frames: &mut Vec<Frame>,
    ) -> Result<(), RenderError> {
        self.render_in(cameras, &vec![0; cameras.len()], &[dynamic], frames)
    }

    /// Renders several scenes over the same static boxes — `scenes[i]` is cameras and the
    /// moving boxes only they see (one simulation's vehicles, say) — into `frames`, one per
    /// camera in scene order. Without shadows this is one submission for all of them; with the
    /// sun on, the shadow map is fitted to each scene's moving boxes, so each scene is its own.
    pub fn render_scenes(
        &mut self,
        scenes: &[(&[CameraView], &[BoxInstance])],
        frames: &mut Vec<Frame>,
    ) -> Result<(), RenderError> {
        if self.look.sun.is_some() && scenes.len() > 1 {
            let mut all = Vec::new();
            let mut one = Vec::new();
            for (cameras, dynamic) in scenes {
                self.render(cameras, dynamic, &mut one)?;
                all.append(&mut one);
            }
            *frames = all;
            return Ok(());
        }
        let cameras: Vec<CameraView> = scenes.iter().flat_map(|(c, _)| c.iter().copied()).collect();
        let scene_of: Vec<usize> = scenes
            .iter()
            .enumerate()
            .flat_map(|(i, (c, _))| std::iter::repeat_n(i, c.len()))
            .collect();
        let sets: Vec<&[BoxInstance]> = scenes.iter().map(|(_, d)| *d).collect();
        self.render_in(&cameras, &scene_of, &sets, frames)
    }

    /// Renders camera i with the static boxes and `dynamic[scene_of[i]]`, in one submission.
    // Exception to the 120-line rule: this file is split into passes by its own issue (the
    // renderer as passes); until then the device set-up, the slots and the frame are each one piece.
    #[allow(clippy::too_many_lines)]
    fn render_in(
        &mut self,
        cameras: &[CameraView],
        scene_of: &[usize],
        dynamic: &[&[BoxInstance]],
        frames: &mut Vec<Frame>,
    ) -> Result<(), RenderError> {
        // Which slot each camera uses: (key group, index within the group).
        let mut used: Vec<(SlotKey, usize)> = Vec::new();
        let mut assigned = Vec::with_capacity(cameras.len());
        for cam in cameras {
            self.check_size(cam.width_px, cam.height_px)?;
            let margin = self.margin_of(cam)?;
            let key = self.key_of(cam, margin)?;
            let n = match used.iter_mut().find(|(k, _)| *k == key) {
                Some((_, n)) => {
                    *n += 1;
                    *n
                }
                None => {
                    used.push((key, 1));
                    1
                }
            };
            let g = self.reserve_slots(key, n);
            assigned.push((g, n - 1));
        }
        let ranges = self.upload_dynamic(dynamic);
        let total = ranges
            .last()
            .map_or(self.static_instances.len(), |r| r[1].end as usize);
        // With the sun on, `render_scenes` passes one scene at a time.
        let (to_sun, shadow) = self.light(dynamic.first().copied().unwrap_or_default());
        let (light, texel_m) = shadow.unwrap_or((Mat4::IDENTITY, 0.0));
        let flags = [u32::from(shadow.is_some()), 0, 0, 0];
        self.calls = self.calls.wrapping_add(1);
        let mut encoder = self.device.create_command_encoder(&Default::default());
        if let (Some(map), Some(pipeline), Some(_)) = (&self.shadow, &self.pipelines.shadow, shadow)
        {
            let uniform = CameraUniform {
                clip_from_world: light.to_cols_array(),
                world_from_camera: Mat4::IDENTITY.to_cols_array(),
                light_from_world: light.to_cols_array(),
                intrinsics: [0.0; 4],
                to_sun: to_sun.extend(0.0).to_array(),
                flags,
            };
            self.queue
                .write_buffer(&map.uniform, 0, bytemuck::bytes_of(&uniform));
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &map.view,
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
            pass.set_bind_group(0, &map.bind_group, &[]);
            pass.set_vertex_buffer(0, self.cube.slice(..));
            pass.set_vertex_buffer(1, self.instances.slice(..));
            pass.draw(0..36, 0..total as u32);
        }
        for (n, (cam, &(g, i))) in cameras.iter().zip(&assigned).enumerate() {
            let slot = &self.slots[g].1[i];
            let key = slot.key;
            let margin = [
                f64::from(key.scene_width - key.width) / 2.0,
                f64::from(key.scene_height - key.height) / 2.0,
            ];
            let scene_centre = [cam.centre_px[0] + margin[0], cam.centre_px[1] + margin[1]];
            let lighting = Lighting {
                light,
                texel_m,
                to_sun,
                flags,
            };
            let uniform = camera_uniform(cam, &key, scene_centre, &lighting, [0.0; 2]);
            self.queue
                .write_buffer(&slot.uniform, 0, bytemuck::bytes_of(&uniform));
            if let Some(post) = &slot.post {
                let sensor = self.look.sensor;
                let seed = sensor.map_or(0, |s| s.seed);
                let uniform = PostUniform {
                    intrinsics: [
                        cam.focal_px as f32,
                        cam.centre_px[0] as f32,
                        cam.centre_px[1] as f32,
                        0.0,
                    ],
                    scene_centre: [scene_centre[0] as f32, scene_centre[1] as f32, 0.0, 0.0],
                    distortion: cam.distortion.map(|k| k as f32),
                    sensor: sensor.map_or([1.0, 0.0, 0.0, 0.0], |s| {
                        [
                            s.exposure as f32,
                            (s.read_noise_dn / 255.0) as f32,
                            s.full_well_e as f32,
                            0.0,
                        ]
                    }),
                    counter: [seed as u32, (seed >> 32) as u32, self.calls, n as u32],
                };
                self.queue
                    .write_buffer(&post.uniform, 0, bytemuck::bytes_of(&uniform));
            }
            let tile = TileDraw {
                bind_group: &slot.bind_group,
                viewport: None,
                instances: &ranges[scene_of.get(n).copied().unwrap_or(0)],
            };
            self.encode_camera(&mut encoder, slot, &[tile]);
        }
        self.queue.submit([encoder.finish()]);
        let slots: Vec<&CameraSlot> = assigned.iter().map(|&(g, i)| &self.slots[g].1[i]).collect();
        self.map_readbacks(&slots)?;
        frames.resize_with(cameras.len(), Frame::default);
        for (&(g, i), frame) in assigned.iter().zip(frames.iter_mut()) {
            read_back(&self.slots[g].1[i], frame)?;
        }
        Ok(())
    }

    /// Records a slot's passes and the copies of its images into the readback buffers: one
    /// camera filling it, or several cameras each in its tile.
    fn encode_camera(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        slot: &CameraSlot,
        tiles: &[TileDraw<'_>],
    ) {
        let p = &self.pipelines;
        let clear = |c: wgpu::Color| wgpu::Operations {
            load: wgpu::LoadOp::Clear(c),
            store: wgpu::StoreOp::Store,
        };
        let depth = |view| {
            Some(wgpu::RenderPassDepthStencilAttachment {
                view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            })
        };
        let attachment = |view, resolve_target, c| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: clear(c),
            })
        };
        let draw_boxes =
            |pass: &mut wgpu::RenderPass, pipeline, sky: Option<&wgpu::RenderPipeline>| {
                pass.set_vertex_buffer(0, self.cube.slice(..));
                pass.set_vertex_buffer(1, self.instances.slice(..));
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
                    if let Some(sky) = sky {
                        pass.set_pipeline(sky);
                        pass.draw(0..3, 0..1);
                    }
                }
            };
        {
            let colour = match &slot.msaa_view {
                Some(msaa) => vec![attachment(msaa, Some(&slot.scene_colour_view), SKY)],
                None => vec![
                    attachment(&slot.scene_colour_view, None, SKY),
                    attachment(&slot.scene_ids_view, None, wgpu::Color::TRANSPARENT),
                ],
            };
            let mut pass = begin_pass(encoder, "frame", &colour, depth(&slot.depth_view));
            draw_boxes(&mut pass, &p.boxes, p.sky.as_ref());
        }
        if let (Some(ids), Some(id_depth)) = (&p.ids, &slot.id_depth_view) {
            let colour = [attachment(
                &slot.scene_ids_view,
                None,
                wgpu::Color::TRANSPARENT,
            )];
            let mut pass = begin_pass(encoder, "ids", &colour, depth(id_depth));
            draw_boxes(&mut pass, ids, None);
        }
        if let Some(post) = &slot.post {
            let colour = [
                attachment(&post.colour_view, None, wgpu::Color::BLACK),
                attachment(&post.ids_view, None, wgpu::Color::TRANSPARENT),
            ];
            let mut pass = begin_pass(encoder, "post", &colour, None);
            pass.set_pipeline(&p.post[usize::from(slot.key.lens.is_some())]);
            pass.set_bind_group(0, &post.bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        let size = wgpu::Extent3d {
            width: slot.key.width,
            height: slot.key.height,
            depth_or_array_layers: 1,
        };
        let (colour, ids) = slot.outputs();
        for (texture, buffer) in [(colour, &slot.colour_readback), (ids, &slot.ids_readback)] {
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(slot.padded_row_bytes),
                        rows_per_image: Some(slot.key.height),
                    },
                },
                size,
            );
        }
    }
}

fn begin_pass<'e>(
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

/// One camera's draws into a slot: its bind group, its part of the target (`None`: all of it)
/// as [x, y, width, height] px, and its instance ranges.
struct TileDraw<'a> {
    bind_group: &'a wgpu::BindGroup,
    viewport: Option<[u32; 4]>,
    instances: &'a [std::ops::Range<u32>; 2],
}

/// The light every camera of a submission shares: the shadow map's matrix and texel size, the
/// direction to the sun, the shader's flags.
struct Lighting {
    light: Mat4,
    texel_m: f32,
    to_sun: Vec3,
    flags: [u32; 4],
}

/// The uniform of camera `cam` drawn into a slot of `key`'s sizes with its principal point at
/// `scene_centre`; `offset` (px) is where its image starts in the target (a tile's corner), for
/// the shaders that read the fragment's position.
fn camera_uniform(
    cam: &CameraView,
    key: &SlotKey,
    scene_centre: [f64; 2],
    lighting: &Lighting,
    offset: [f64; 2],
) -> CameraUniform {
    let clip = clip_from_camera(
        key.scene_width,
        key.scene_height,
        cam.focal_px,
        scene_centre,
    ) * camera_from_world(cam.world_from_camera, cam.position);
    let r = cam.world_from_camera.as_mat3();
    CameraUniform {
        clip_from_world: clip.as_mat4().to_cols_array(),
        world_from_camera: Mat4::from_cols(
            r.x_axis.extend(0.0),
            r.y_axis.extend(0.0),
            r.z_axis.extend(0.0),
            cam.position.as_vec3().extend(1.0),
        )
        .to_cols_array(),
        light_from_world: lighting.light.to_cols_array(),
        intrinsics: [
            cam.focal_px as f32,
            (scene_centre[0] + offset[0]) as f32,
            (scene_centre[1] + offset[1]) as f32,
            lighting.texel_m,
        ],
        to_sun: lighting.to_sun.extend(0.0).to_array(),
        flags: lighting.flags,
    }
}

/// The axis-aligned bounds of boxes (their bounding spheres' boxes, so turned boxes fit).
fn bounds<'a>(boxes: impl Iterator<Item = &'a BoxInstance>) -> Option<(Vec3, Vec3)> {
    boxes.fold(None, |acc, b| {
        let r = b.half_extents.truncate().length();
        let e = Vec3::new(r, r, b.half_extents.z);
        let (lo, hi) = (b.centre - e, b.centre + e);
        Some(match acc {
            Some((a, c)) => (lo.min(a), hi.max(c)),
            None => (lo, hi),
        })
    })
}

/// Copies a slot's mapped readback buffers into `frame` (dropping the row padding) and unmaps
/// them.
fn read_back(slot: &CameraSlot, frame: &mut Frame) -> Result<(), RenderError> {
    let (w, h, row) = (
        slot.key.width as usize,
        slot.key.height as usize,
        slot.padded_row_bytes as usize,
    );
    frame.width = slot.key.width;
    frame.height = slot.key.height;
    frame.colour.clear();
    frame.ids.clear();
    {
        let data = slot
            .colour_readback
            .slice(..)
            .get_mapped_range()
            .map_err(RenderError::MappedRange)?;
        for r in 0..h {
            frame
                .colour
                .extend_from_slice(&data[r * row..r * row + w * 4]);
        }
    }
    {
        let data = slot
            .ids_readback
            .slice(..)
            .get_mapped_range()
            .map_err(RenderError::MappedRange)?;
        for r in 0..h {
            let bytes = &data[r * row..r * row + w * 4];
            frame.ids.extend(
                bytes
                    .chunks_exact(4)
                    .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]])),
            );
        }
    }
    slot.colour_readback.unmap();
    slot.ids_readback.unmap();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::look::Look;

    const W: u32 = 640;
    const H: u32 = 480;

    fn renderer(choice: &AdapterChoice) -> Renderer {
        Renderer::new(choice).unwrap_or_else(|e| panic!("{e}"))
    }

    fn focal() -> f64 {
        H as f64 / 2.0 / (30f64.to_radians()).tan()
    }

    /// Looking straight down from `position`, image right = east, image down = south.
    fn nadir(position: DVec3) -> CameraView {
        CameraView {
            width_px: W,
            height_px: H,
            position,
            world_from_camera: DMat3::from_cols(DVec3::X, DVec3::NEG_Y, DVec3::NEG_Z),
            focal_px: focal(),
            centre_px: [W as f64 / 2.0, H as f64 / 2.0],
            distortion: [0.0; 4],
        }
    }

    fn ground() -> BoxInstance {
        BoxInstance {
            centre: Vec3::new(0.0, 0.0, -0.5),
            half_extents: Vec3::new(500.0, 500.0, 0.5),
            yaw_ccw_from_east_rad: 0.0,
            colour: [0.5, 0.55, 0.5],
            id: 1,
            surface: Surface::Grid,
        }
    }

    fn car(centre: Vec3, yaw: f32) -> BoxInstance {
        BoxInstance {
            centre,
            half_extents: Vec3::new(2.25, 0.9, 0.75),
            yaw_ccw_from_east_rad: yaw,
            colour: [0.9, 0.1, 0.1],
            id: 7,
            surface: Surface::Plain,
        }
    }

    /// Area and centroid of the convex hull of points (shoelace over the hull).
    fn hull(points: &[[f64; 2]]) -> (f64, [f64; 2]) {
        let mut pts = points.to_vec();
        pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
            (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
        };
        let mut h: Vec<[f64; 2]> = Vec::new();
        for pass in 0..2 {
            let start = h.len();
            let iter: Vec<[f64; 2]> = if pass == 0 {
                pts.clone()
            } else {
                pts.iter().rev().copied().collect()
            };
            for p in iter {
                while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                    h.pop();
                }
                h.push(p);
            }
            h.pop();
        }
        let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
        for i in 0..h.len() {
            let (p, q) = (h[i], h[(i + 1) % h.len()]);
            let c = p[0] * q[1] - q[0] * p[1];
            a += c;
            cx += (p[0] + q[0]) * c;
            cy += (p[1] + q[1]) * c;
        }
        (a.abs() / 2.0, [cx / (3.0 * a), cy / (3.0 * a)])
    }

    fn id_stats(frame: &Frame, id: u32) -> (usize, [f64; 2]) {
        let (mut n, mut sx, mut sy) = (0usize, 0.0, 0.0);
        for (i, v) in frame.ids.iter().enumerate() {
            if *v == id {
                n += 1;
                sx += (i % frame.width as usize) as f64 + 0.5;
                sy += (i / frame.width as usize) as f64 + 0.5;
            }
        }
        (n, [sx / n.max(1) as f64, sy / n.max(1) as f64])
    }

    #[test]
    fn box_lands_on_its_projected_pixels() {
        let mut r = renderer(&AdapterChoice::Auto);
        r.set_static(&[ground()]);
        let cam = nadir(DVec3::new(0.0, 0.0, 50.0));
        let b = car(Vec3::new(6.0, -4.0, 0.75), 0.4);
        let mut frames = Vec::new();
        r.render(&[cam], &[b], &mut frames).unwrap();
        let f = &frames[0];
        assert_eq!(
            (f.width, f.height, f.ids.len(), f.colour.len()),
            (W, H, (W * H) as usize, (W * H * 4) as usize)
        );
        // Analytic silhouette: the convex hull of the 8 corners through the pinhole written out
        // for this nadir camera (x_cam = east, y_cam = south, z_cam = down from 50 m).
        let pinhole = |p: DVec3| {
            [
                320.0 + focal() * p.x / (50.0 - p.z),
                240.0 + focal() * (-p.y) / (50.0 - p.z),
            ]
        };
        let (c, s) = (0.4f64.cos(), 0.4f64.sin());
        let mut corners = Vec::new();
        for (dx, dy, dz) in [
            (1.0, 1.0, 1.0),
            (1.0, -1.0, 1.0),
            (-1.0, 1.0, 1.0),
            (-1.0, -1.0, 1.0),
            (1.0, 1.0, -1.0),
            (1.0, -1.0, -1.0),
            (-1.0, 1.0, -1.0),
            (-1.0, -1.0, -1.0),
        ] {
            let (lx, ly, lz) = (2.25 * dx, 0.9 * dy, 0.75 * dz);
            let p = DVec3::new(6.0 + c * lx - s * ly, -4.0 + s * lx + c * ly, 0.75 + lz);
            corners.push(pinhole(p));
        }
        let (area, centroid) = hull(&corners);
        let (n, got) = id_stats(f, 7);
        assert!(
            (n as f64 - area).abs() <= 0.1 * area,
            "area {n} px vs {area:.1} px"
        );
        let off = ((got[0] - centroid[0]).powi(2) + (got[1] - centroid[1]).powi(2)).sqrt();
        assert!(off <= 1.0, "centroid {got:?} vs {centroid:?}");
        // East of the nadir point is right of the centre, south is below it.
        assert!(got[0] > 320.0 && got[1] > 240.0);
        // The rest of the view is ground; the box's pixels are red.
        assert_eq!(
            f.ids.iter().filter(|v| **v == 1).count() + n,
            (W * H) as usize
        );
        let i = (got[1] as usize) * W as usize + got[0] as usize;
        let px = &f.colour[i * 4..i * 4 + 4];
        assert!(px[0] > 100 && px[1] < 60 && px[2] < 60, "{px:?}");
        let distinct: std::collections::HashSet<&[u8]> = f.colour.chunks_exact(4).collect();
        assert!(distinct.len() > 3, "the colour frame is not blank");
    }

    #[test]
    fn a_building_between_camera_and_car_hides_the_car() {
        let mut r = renderer(&AdapterChoice::Auto);
        let building = BoxInstance {
            centre: Vec3::new(20.0, 0.0, 20.0),
            half_extents: Vec3::new(10.0, 20.0, 20.0),
            yaw_ccw_from_east_rad: 0.0,
            colour: [0.8, 0.75, 0.7],
            id: 1000,
            surface: Surface::Plain,
        };
        r.set_static(&[ground(), building]);
        // UAV west of the building at 50 m, looking at a car hidden east of it.
        let position = DVec3::new(0.0, 0.0, 50.0);
        let target = DVec3::new(35.0, 0.0, 0.75);
        let fwd = (target - position).normalize();
        let right = fwd.cross(DVec3::Z).normalize();
        let down = fwd.cross(right);
        let cam = CameraView {
            width_px: W,
            height_px: H,
            position,
            world_from_camera: DMat3::from_cols(right, down, fwd),
            focal_px: focal(),
            centre_px: [320.0, 240.0],
            distortion: [0.0; 4],
        };
        let mut frames = Vec::new();
        r.render(&[cam], &[car(target.as_vec3(), 0.0)], &mut frames)
            .unwrap();
        assert_eq!(
            id_stats(&frames[0], 7).0,
            0,
            "car pixels behind the building"
        );
        assert!(
            id_stats(&frames[0], 1000).0 > 1000,
            "the building fills the view"
        );
        // Without the building the same view sees the car.
        r.set_static(&[ground()]);
        r.render(&[cam], &[car(target.as_vec3(), 0.0)], &mut frames)
            .unwrap();
        assert!(id_stats(&frames[0], 7).0 > 50);
    }

    #[test]
    fn several_cameras_in_one_submission() {
        let mut r = renderer(&AdapterChoice::Auto);
        r.set_static(&[ground()]);
        let b = car(Vec3::new(0.0, 0.0, 0.75), 0.0);
        let cams = [
            nadir(DVec3::new(0.0, 0.0, 50.0)),
            nadir(DVec3::new(0.0, 0.0, 100.0)),
            nadir(DVec3::new(10.0, 0.0, 50.0)),
        ];
        let mut frames = Vec::new();
        r.render(&cams, &[b], &mut frames).unwrap();
        assert_eq!(frames.len(), 3);
        let (n50, c50) = id_stats(&frames[0], 7);
        let (n100, _) = id_stats(&frames[1], 7);
        let (_, c_off) = id_stats(&frames[2], 7);
        // Twice the altitude, about a quarter of the pixels (perspective of a 1.5 m tall box).
        let ratio = n50 as f64 / n100 as f64;
        assert!((3.5..4.6).contains(&ratio), "{ratio}");
        // A camera 10 m east sees the car 10 m west of its nadir: f·10/48.5 px left of the centre.
        let shift = focal() * 10.0 / (50.0 - 1.5);
        assert!(
            (c50[0] - c_off[0] - shift).abs() < 3.0,
            "{c50:?} {c_off:?} {shift}"
        );
    }

    #[test]
    fn cameras_of_different_sizes_share_one_call() {
        let mut r = renderer(&AdapterChoice::Auto);
        r.set_static(&[ground()]);
        let b = car(Vec3::new(0.0, 0.0, 0.75), 0.0);
        let big = nadir(DVec3::new(0.0, 0.0, 50.0));
        // Half the image size and half the focal length: the same view at half resolution.
        let small = CameraView {
            width_px: W / 2,
            height_px: H / 2,
            focal_px: focal() / 2.0,
            centre_px: [W as f64 / 4.0, H as f64 / 4.0],
            ..big
        };
        let mut frames = Vec::new();
        r.render(&[small, big, small], &[b], &mut frames).unwrap();
        assert_eq!(
            frames
                .iter()
                .map(|f| (f.width, f.height))
                .collect::<Vec<_>>(),
            [(W / 2, H / 2), (W, H), (W / 2, H / 2)]
        );
        assert_eq!(frames[0].ids, frames[2].ids, "same camera, same image");
        let (n_big, c_big) = id_stats(&frames[1], 7);
        let (n_small, c_small) = id_stats(&frames[0], 7);
        // A quarter of the pixels (to edge effects), the centroid at half the coordinates.
        let ratio = n_big as f64 / n_small as f64;
        assert!((3.5..4.6).contains(&ratio), "{ratio}");
        assert!(
            (c_big[0] / 2.0 - c_small[0]).abs() < 0.5 && (c_big[1] / 2.0 - c_small[1]).abs() < 0.5
        );
        // An impossible size is refused with the adapter's limit, before anything is drawn.
        let huge = CameraView {
            width_px: r.max_image_side() + 1,
            ..big
        };
        let e = r.render(&[huge], &[b], &mut frames).unwrap_err();
        assert!(matches!(e, RenderError::Size { .. }), "{e}");
    }

    /// A block of four buildings round a crossing, a car in the street, seen obliquely.
    fn street_scene() -> (Vec<BoxInstance>, BoxInstance, CameraView) {
        let mut boxes = vec![ground()];
        for (k, (x, y, h)) in [
            (-25.0, -25.0, 30.0),
            (25.0, -25.0, 18.0),
            (-25.0, 25.0, 45.0),
            (25.0, 25.0, 24.0),
        ]
        .into_iter()
        .enumerate()
        {
            boxes.push(BoxInstance {
                centre: Vec3::new(x, y, h / 2.0),
                half_extents: Vec3::new(18.0, 18.0, h / 2.0),
                yaw_ccw_from_east_rad: 0.0,
                colour: [0.8, 0.76, 0.7],
                id: 1000 + k as u32,
                surface: Surface::Facade,
            });
        }
        let position = DVec3::new(-10.0, -60.0, 60.0);
        let target = DVec3::new(0.0, 0.0, 0.0);
        let fwd = (target - position).normalize();
        let right = fwd.cross(DVec3::Z).normalize();
        let cam = CameraView {
            width_px: W,
            height_px: H,
            position,
            world_from_camera: DMat3::from_cols(right, fwd.cross(right), fwd),
            focal_px: focal(),
            centre_px: [W as f64 / 2.0, H as f64 / 2.0],
            distortion: [0.0; 4],
        };
        (boxes, car(Vec3::new(2.0, -3.0, 0.75), 0.3), cam)
    }

    fn render_one(
        look: Look,
        boxes: &[BoxInstance],
        cam: CameraView,
        moving: &[BoxInstance],
    ) -> Frame {
        let mut r =
            Renderer::with_look(&AdapterChoice::Auto, look).unwrap_or_else(|e| panic!("{e}"));
        r.set_static(boxes);
        let mut frames = Vec::new();
        r.render(&[cam], moving, &mut frames)
            .unwrap_or_else(|e| panic!("{e}"));
        frames.swap_remove(0)
    }

    #[test]
    fn realism_leaves_the_id_image_exact() {
        let (boxes, car, cam) = street_scene();
        let plain = render_one(Look::default(), &boxes, cam, &[car]);
        let real = render_one(Look::all_on(), &boxes, cam, &[car]);
        assert_eq!(
            plain.ids, real.ids,
            "MSAA, sun, sky, textures and noise change no id"
        );
        let differ = plain
            .colour
            .chunks_exact(4)
            .zip(real.colour.chunks_exact(4))
            .filter(|(a, b)| a != b)
            .count();
        assert!(
            differ > (W * H) as usize * 9 / 10,
            "only {differ} colour pixels changed"
        );
    }

    /// The mean of channel `c` over pixels with `id` whose ground point (nadir camera at
    /// `altitude`, pinhole written out) satisfies `keep`.
    fn ground_mean(f: &Frame, id: u32, altitude: f64, keep: impl Fn(f64, f64) -> bool) -> f64 {
        let (mut sum, mut n) = (0.0, 0usize);
        for (i, px) in f.colour.chunks_exact(4).enumerate() {
            let (u, v) = ((i % W as usize) as f64 + 0.5, (i / W as usize) as f64 + 0.5);
            let (x, y) = (
                (u - 320.0) * altitude / focal(),
                -(v - 240.0) * altitude / focal(),
            );
            if f.ids[i] == id && keep(x, y) {
                sum += px[0] as f64;
                n += 1;
            }
        }
        assert!(n > 100, "only {n} pixels");
        sum / n as f64
    }

    #[test]
    fn the_sun_casts_a_building_s_shadow_away_from_it() {
        // A 20 m tower, the sun due east 45° up: its shadow covers the ground 5…25 m west.
        let tower = BoxInstance {
            centre: Vec3::new(0.0, 0.0, 10.0),
            half_extents: Vec3::new(5.0, 5.0, 10.0),
            yaw_ccw_from_east_rad: 0.0,
            colour: [0.8, 0.76, 0.7],
            id: 1000,
            surface: Surface::Facade,
        };
        let look = Look {
            sun: Some(crate::look::Sun {
                azimuth_cw_from_north_deg: 90.0,
                elevation_deg: 45.0,
                shadow_map_px: 1024,
            }),
            ..Look::default()
        };
        let f = render_one(
            look,
            &[ground(), tower],
            nadir(DVec3::new(0.0, 0.0, 100.0)),
            &[],
        );
        let strip = |x0: f64, x1: f64| move |x: f64, y: f64| (x0..x1).contains(&x) && y.abs() < 3.0;
        let west = ground_mean(&f, 1, 100.0, strip(-22.0, -8.0));
        let east = ground_mean(&f, 1, 100.0, strip(8.0, 22.0));
        let beyond = ground_mean(&f, 1, 100.0, strip(-45.0, -30.0));
        // Shadowed ground gets the ambient 0.38 only, lit ground 0.38 + 0.72·sin 45° = 0.89.
        let ratio = west / east;
        assert!(
            (ratio - 0.38 / 0.89).abs() < 0.06,
            "shadow/lit {west:.1}/{east:.1} = {ratio:.3}"
        );
        assert!(
            (beyond / east - 1.0).abs() < 0.05,
            "past the shadow {beyond:.1} vs {east:.1}"
        );
    }

    #[test]
    fn msaa_blends_the_edges_of_a_box() {
        let plain_ground = BoxInstance {
            surface: Surface::Plain,
            ..ground()
        };
        let cam = nadir(DVec3::new(0.0, 0.0, 30.0));
        let b = [car(Vec3::new(1.0, 2.0, 0.75), 0.5)];
        let distinct = |f: &Frame| {
            f.colour
                .chunks_exact(4)
                .collect::<std::collections::HashSet<_>>()
                .len()
        };
        let one = render_one(Look::default(), &[plain_ground], cam, &b);
        let four = render_one(
            Look {
                msaa_samples: 4,
                ..Look::default()
            },
            &[plain_ground],
            cam,
            &b,
        );
        // Without MSAA: ground, car top and at most two sides. With it: blends along every edge.
        assert!(
            distinct(&one) <= 4,
            "{} colours without MSAA",
            distinct(&one)
        );
        assert!(distinct(&four) > 8, "{} colours with MSAA", distinct(&four));
        assert_eq!(one.ids, four.ids);
    }

    #[test]
    fn sensor_noise_has_the_modelled_mean_and_variance() {
        let plain_ground = BoxInstance {
            surface: Surface::Plain,
            ..ground()
        };
        let cam = nadir(DVec3::new(0.0, 0.0, 30.0));
        let clean = render_one(Look::default(), &[plain_ground], cam, &[]);
        let sensor = crate::look::Sensor {
            exposure: 1.0,
            read_noise_dn: 4.0,
            full_well_e: 2000.0,
            seed: 42,
        };
        let look = Look {
            sensor: Some(sensor),
            ..Look::default()
        };
        let mut r =
            Renderer::with_look(&AdapterChoice::Auto, look).unwrap_or_else(|e| panic!("{e}"));
        r.set_static(&[plain_ground]);
        let (mut first, mut second) = (Vec::new(), Vec::new());
        r.render(&[cam], &[], &mut first).unwrap();
        r.render(&[cam], &[], &mut second).unwrap();
        for c in 0..3 {
            let s = clean.colour[c] as f64;
            let values: Vec<f64> = first[0]
                .colour
                .chunks_exact(4)
                .map(|p| p[c] as f64)
                .collect();
            let n = values.len() as f64;
            let mean = values.iter().sum::<f64>() / n;
            let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
            // σ² = read² + shot² (s/255 of full scale times 2000 e⁻, in DN) + 1/12 for rounding.
            let want = 4.0f64.powi(2) + s / 255.0 / 2000.0 * 255.0f64.powi(2) + 1.0 / 12.0;
            assert!((mean - s).abs() < 0.3, "channel {c}: mean {mean:.2} vs {s}");
            assert!(
                (var / want - 1.0).abs() < 0.05,
                "channel {c}: variance {var:.2} vs {want:.2}"
            );
        }
        assert_ne!(
            first[0].colour, second[0].colour,
            "each frame draws new noise"
        );
        // The same seed and the same sequence of calls give the same images.
        let mut again = Renderer::with_look(&AdapterChoice::Auto, look).unwrap();
        again.set_static(&[plain_ground]);
        let mut repeat = Vec::new();
        again.render(&[cam], &[], &mut repeat).unwrap();
        assert_eq!(first[0].colour, repeat[0].colour);
        // Exposure 2 doubles the signal.
        let bright = render_one(
            Look {
                sensor: Some(crate::look::Sensor {
                    exposure: 2.0,
                    read_noise_dn: 0.0,
                    full_well_e: 0.0,
                    seed: 0,
                }),
                ..Look::default()
            },
            &[plain_ground],
            cam,
            &[],
        );
        let s = clean.colour[1] as f64;
        assert!(((bright.colour[1] as f64) - (2.0 * s).min(255.0)).abs() <= 1.0);
    }

    /// OpenCV's Brown–Conrady model, written out: the distorted normalised point of x.
    fn brown_conrady(k: [f64; 4], x: [f64; 2]) -> [f64; 2] {
        let r2 = x[0] * x[0] + x[1] * x[1];
        let radial = 1.0 + k[0] * r2 + k[1] * r2 * r2;
        [
            x[0] * radial + 2.0 * k[2] * x[0] * x[1] + k[3] * (r2 + 2.0 * x[0] * x[0]),
            x[1] * radial + k[2] * (r2 + 2.0 * x[1] * x[1]) + 2.0 * k[3] * x[0] * x[1],
        ]
    }

    const LENS: [f64; 4] = [-0.28, 0.09, 0.0012, -0.0008];

    /// Renderers on two threads sharing one device (one queue, each thread's poll able to run
    /// the other's readback callbacks) each get exactly the frames a renderer alone gets.
    #[test]
    fn renderers_sharing_a_device_across_threads_get_their_own_frames() {
        let cam = nadir(DVec3::new(0.0, 0.0, 50.0));
        let cars = [
            car(Vec3::new(-10.0, 5.0, 0.75), 0.2),
            car(Vec3::new(12.0, -4.0, 0.75), 1.1),
        ];
        let alone: Vec<Frame> = cars
            .iter()
            .map(|c| render_one(Look::default(), &[ground()], cam, std::slice::from_ref(c)))
            .collect();
        let gpu = Arc::new(Gpu::new(&AdapterChoice::Auto).unwrap_or_else(|e| panic!("{e}")));
        std::thread::scope(|scope| {
            for (c, want) in cars.iter().zip(&alone) {
                let gpu = Arc::clone(&gpu);
                scope.spawn(move || {
                    let mut r = Renderer::on(gpu, Look::default()).unwrap();
                    r.set_static(&[ground()]);
                    let mut frames = Vec::new();
                    for _ in 0..12 {
                        r.render(&[cam], std::slice::from_ref(c), &mut frames)
                            .unwrap();
                        assert!(frames[0].ids == want.ids && frames[0].colour == want.colour);
                    }
                });
            }
        });
    }

    #[test]
    fn a_strong_pincushion_lens_has_a_margin_where_newton_inverts_it() {
        // k1 = 1 is monotonic everywhere, but x ← x + (x_d − distort(x)) diverges at the
        // corners (the Jacobian exceeds 2 there); the post pass's Newton inverts it.
        let lens = CameraView {
            distortion: [1.0, 0.0, 0.0, 0.0],
            ..nadir(DVec3::new(0.0, 0.0, 50.0))
        };
        assert_eq!(lens_margin(&lens).unwrap(), [2, 2]);
        let corner = undistort(&lens.distortion, [0.5, 0.4]);
        let back = distort(&lens.distortion, corner);
        assert!((back[0] - 0.5).hypot(back[1] - 0.4) < 1e-12, "{back:?}");
    }

    #[test]
    fn lens_distortion_moves_pixels_where_the_model_says_and_keeps_ids_exact() {
        let cam = nadir(DVec3::new(0.0, 0.0, 50.0));
        let lens = CameraView {
            distortion: LENS,
            ..cam
        };
        // A car near the top-left corner, where barrel distortion pulls it tens of px inwards.
        let b = [car(Vec3::new(-30.0, 20.0, 0.75), 0.2)];
        let pinhole = render_one(Look::default(), &[ground()], cam, &b);
        let distorted = render_one(Look::default(), &[ground()], lens, &b);
        let (n0, c0) = id_stats(&pinhole, 7);
        let (n1, c1) = id_stats(&distorted, 7);
        let f = focal();
        let want = brown_conrady(LENS, [(c0[0] - 320.0) / f, (c0[1] - 240.0) / f]);
        let want = [320.0 + f * want[0], 240.0 + f * want[1]];
        let moved = (c0[0] - want[0]).hypot(c0[1] - want[1]);
        let off = (c1[0] - want[0]).hypot(c1[1] - want[1]);
        assert!(moved > 15.0, "the lens moved the car only {moved:.1} px");
        assert!(
            off < 0.5,
            "centroid {c1:?} vs the model's {want:?}: {off:.2} px"
        );
        assert!(
            n1 < n0,
            "barrel distortion shrinks the car off-centre ({n1} vs {n0} px)"
        );
        // Every distorted pixel's id is the pinhole image's id where the model says its ray
        // went (fixed-point inversion written out here), barring rays within 0.02 px of a
        // pixel edge.
        let (mut checked, mut wrong) = (0usize, 0usize);
        for v in (0..H).step_by(3) {
            for u in (0..W).step_by(3) {
                let xd = [(u as f64 + 0.5 - 320.0) / f, (v as f64 + 0.5 - 240.0) / f];
                let mut x = xd;
                for _ in 0..200 {
                    let d = brown_conrady(LENS, x);
                    x = [x[0] + xd[0] - d[0], x[1] + xd[1] - d[1]];
                }
                let (pu, pv) = (320.0 + f * x[0], 240.0 + f * x[1]);
                let near_edge = |p: f64| (p - p.round()).abs() < 0.02;
                if !(0.0..W as f64).contains(&pu)
                    || !(0.0..H as f64).contains(&pv)
                    || near_edge(pu)
                    || near_edge(pv)
                {
                    continue;
                }
                checked += 1;
                let want = pinhole.ids[pv as usize * W as usize + pu as usize];
                if distorted.ids[(v * W + u) as usize] != want {
                    wrong += 1;
                }
            }
        }
        assert!(checked > 20_000, "{checked}");
        assert!(wrong * 1000 <= checked, "{wrong} of {checked} ids differ");
    }

    #[test]
    fn impossible_options_are_refused_by_name() {
        let r = renderer(&AdapterChoice::Auto);
        let folding = CameraView {
            distortion: [-1.5, 0.0, 0.0, 0.0],
            ..nadir(DVec3::new(0.0, 0.0, 50.0))
        };
        let e = r.check_camera(&folding).unwrap_err();
        assert!(matches!(e, RenderError::Distortion { .. }), "{e}");
        assert!(e.to_string().contains("folds over"), "{e}");
        let e = Look {
            msaa_samples: 3,
            ..Look::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("msaa_samples"), "{e}");
    }

    /// Whether Mesa's CPU driver for `backend` is installed (Debian's file layout): the lavapipe
    /// ICD of `mesa-vulkan-drivers`, the Mesa EGL vendor of `libegl-mesa0`.
    fn mesa_driver_installed(backend: wgpu::Backend) -> bool {
        let (dir, prefix) = match backend {
            wgpu::Backend::Vulkan => ("/usr/share/vulkan/icd.d", "lvp_icd"),
            _ => ("/usr/share/glvnd/egl_vendor.d", "50_mesa"),
        };
        std::fs::read_dir(dir).is_ok_and(|entries| {
            entries
                .flatten()
                .any(|e| e.file_name().to_string_lossy().starts_with(prefix))
        })
    }

    #[test]
    fn gl_and_vulkan_agree_where_both_exist() {
        let installed = [wgpu::Backend::Gl, wgpu::Backend::Vulkan].map(mesa_driver_installed);
        if installed != [true, true] {
            eprintln!("skipped: Mesa drivers installed (gl, vulkan) = {installed:?}");
            return;
        }
        // Both drivers are installed: each backend must be found, or this machine is broken.
        let mut gl = renderer(&AdapterChoice::Backend(wgpu::Backend::Gl));
        let mut vk = renderer(&AdapterChoice::Backend(wgpu::Backend::Vulkan));
        let cam = nadir(DVec3::new(3.0, 1.0, 40.0));
        let b = [
            car(Vec3::new(6.0, -4.0, 0.75), 0.7),
            car(Vec3::new(-8.0, 5.0, 0.75), -0.2),
        ];
        let (mut fg, mut fv) = (Vec::new(), Vec::new());
        for r in [&mut gl, &mut vk] {
            r.set_static(&[ground()]);
        }
        gl.render(&[cam], &b, &mut fg).unwrap();
        vk.render(&[cam], &b, &mut fv).unwrap();
        let differ = fg[0]
            .ids
            .iter()
            .zip(&fv[0].ids)
            .filter(|(a, b)| a != b)
            .count();
        let edge = id_stats(&fg[0], 7).0 / 10;
        assert!(
            differ <= edge.max(10),
            "{differ} id pixels differ between GL and Vulkan"
        );
        // Every realism option and a lens: both backends build the pipelines and agree on the
        // id image (the lens maps are computed in f32 on each, so edge pixels may differ).
        let (boxes, car, street) = street_scene();
        let lens = CameraView {
            distortion: LENS,
            ..street
        };
        let mut ids = Vec::new();
        for backend in [wgpu::Backend::Gl, wgpu::Backend::Vulkan] {
            let mut r = Renderer::with_look(&AdapterChoice::Backend(backend), Look::all_on())
                .unwrap_or_else(|e| panic!("{e}"));
            r.set_static(&boxes);
            let mut f = Vec::new();
            r.render(&[lens], &[car], &mut f).unwrap();
            ids.push(f.swap_remove(0).ids);
        }
        let differ = ids[0].iter().zip(&ids[1]).filter(|(a, b)| a != b).count();
        assert!(
            differ <= ids[0].len() / 200,
            "{differ} id pixels differ between GL and Vulkan with realism on"
        );
    }

    /// Tiled cameras see what they see alone: each tile's id image matches the camera rendered
    /// by itself but for edge pixels, each camera sees only its own scene's car, and a look the
    /// tiles cannot take (the sun) is rendered camera by camera, exactly.
    #[test]
    fn tiled_cameras_see_what_they_see_alone() {
        let (boxes, car_box, cam) = street_scene();
        let mut r = renderer(&AdapterChoice::Auto);
        r.set_static(&boxes);
        let cams: Vec<CameraView> = (0..5)
            .map(|i| CameraView {
                position: cam.position + DVec3::new(3.0 * i as f64, 0.0, 0.0),
                ..cam
            })
            .collect();
        let cars: Vec<[BoxInstance; 1]> = (0..5)
            .map(|i| {
                let mut c = car_box;
                c.centre.x += 2.0 * i as f32;
                [c]
            })
            .collect();
        let scenes: Vec<(&[CameraView], &[BoxInstance])> = (0..5)
            .map(|i| (std::slice::from_ref(&cams[i]), cars[i].as_slice()))
            .collect();
        let (mut tiled, mut alone) = (Vec::new(), Vec::new());
        r.render_tiled(&scenes, &mut tiled).unwrap();
        r.render_scenes(&scenes, &mut alone).unwrap();
        assert_eq!(tiled.len(), 5);
        for (t, a) in tiled.iter().zip(&alone) {
            assert_eq!((t.width, t.height), (a.width, a.height));
            let differ = t.ids.iter().zip(&a.ids).filter(|(x, y)| x != y).count();
            assert!(differ <= t.ids.len() / 100, "{differ} id pixels differ");
            let car = |f: &Frame| f.ids.iter().filter(|&&i| i == car_box.id).count();
            assert!(
                car(t).abs_diff(car(a)) <= car(a) / 10 + 2,
                "{} vs {}",
                car(t),
                car(a)
            );
        }
        let sunny = Look {
            sun: Some(crate::look::Sun::default()),
            ..Look::default()
        };
        let mut r =
            Renderer::with_look(&AdapterChoice::Auto, sunny).unwrap_or_else(|e| panic!("{e}"));
        r.set_static(&boxes);
        r.render_tiled(&scenes, &mut tiled).unwrap();
        r.render_scenes(&scenes, &mut alone).unwrap();
        assert_eq!(tiled, alone);
    }
}
