//! What is drawn and from where: boxes (their GPU form and the instance buffer that holds the
//! static ones first, then each call's moving ones), static triangle meshes (buildings of any
//! shape, every attribute per vertex), cameras, the images a camera returns, and the per-camera
//! uniform the scene shader reads.

use glam::{DMat3, DVec3, Mat4, Vec3};
use wgpu::util::DeviceExt;

use super::targets::SlotKey;
use crate::projection::{camera_from_world, clip_from_camera};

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

/// A static triangle mesh to draw: a building of any shape.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshInstance {
    /// Its triangles in ENU (m), each counter-clockwise seen from outside.
    pub triangles: Vec<[Vec3; 3]>,
    /// Linear RGB colour in [0, 1].
    pub colour: [f32; 3],
    /// Object id written to the id image.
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
    /// RGBA8, row-major from the top-left, no padding; empty when colour was not asked for
    /// ([`super::Images`]).
    pub colour: Vec<u8>,
    /// Object id per pixel (0: nothing), row-major from the top-left.
    pub ids: Vec<u32>,
    /// Depth per pixel along the optical axis (m; +∞ where nothing was hit), row-major from
    /// the top-left; empty unless depth was asked for ([`super::Images`]).
    pub depth_m: Vec<f32>,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct GpuInstance {
    centre: [f32; 3],
    half_extents: [f32; 3],
    yaw: f32,
    colour: [f32; 3],
    id: u32,
    surface: u32,
}

fn surface_code(surface: Surface) -> u32 {
    match surface {
        Surface::Plain => 0,
        Surface::Grid => 1,
        Surface::Facade => 2,
    }
}

impl From<&BoxInstance> for GpuInstance {
    fn from(b: &BoxInstance) -> Self {
        Self {
            centre: b.centre.to_array(),
            half_extents: b.half_extents.to_array(),
            yaw: b.yaw_ccw_from_east_rad,
            colour: b.colour,
            id: b.id,
            surface: surface_code(b.surface),
        }
    }
}

/// A mesh vertex: a cube vertex and a box instance in one, the placement the identity (centre
/// 0, half extents 1, yaw 0), so that the box shaders draw it unchanged.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct MeshVertex {
    vertex: Vertex,
    instance: GpuInstance,
}

/// The vertices of `meshes`, three per triangle, each with its triangle's normal.
fn mesh_vertices(meshes: &[MeshInstance]) -> Vec<MeshVertex> {
    let mut out = Vec::new();
    for m in meshes {
        let instance = GpuInstance {
            centre: [0.0; 3],
            half_extents: [1.0; 3],
            yaw: 0.0,
            colour: m.colour,
            id: m.id,
            surface: surface_code(m.surface),
        };
        for [a, b, c] in &m.triangles {
            let normal = (*b - *a).cross(*c - *a).normalize_or_zero().to_array();
            out.extend([a, b, c].map(|p| MeshVertex {
                vertex: Vertex {
                    position: p.to_array(),
                    normal,
                },
                instance,
            }));
        }
    }
    out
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

/// The cube's vertices and the instance buffer: the static boxes first (uploaded once by
/// `set_static`), then each call's moving boxes.
pub(super) struct Instances {
    pub(super) cube: wgpu::Buffer,
    pub(super) buffer: wgpu::Buffer,
    capacity: usize,
    statics: Vec<GpuInstance>,
    /// Counts the changes of the static boxes and meshes (what a cached shadow map depends on).
    pub(super) static_generation: u64,
    /// Bounds (min, max) of the static boxes and meshes that cast shadows.
    pub(super) static_bounds: Option<(Vec3, Vec3)>,
    /// Bounds of the static boxes alone.
    box_bounds: Option<(Vec3, Vec3)>,
    /// The static meshes' vertices and their count.
    mesh: Option<(wgpu::Buffer, u32)>,
    /// The meshes' vertices in chunks of nearby meshes: each chunk's vertex range and bounds,
    /// so that a camera draws only the chunks in its view.
    mesh_chunks: Vec<MeshChunk>,
    /// Bounds of the static meshes.
    mesh_bounds: Option<(Vec3, Vec3)>,
}

impl Instances {
    pub(super) fn new(device: &wgpu::Device) -> Self {
        let capacity = 256;
        Self {
            cube: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("cube"),
                contents: bytemuck::cast_slice(&cube_vertices()),
                usage: wgpu::BufferUsages::VERTEX,
            }),
            buffer: instance_buffer(device, capacity),
            capacity,
            statics: Vec::new(),
            static_generation: 0,
            static_bounds: None,
            box_bounds: None,
            mesh: None,
            mesh_chunks: Vec::new(),
            mesh_bounds: None,
        }
    }

    /// Replaces the static meshes.
    pub(super) fn set_static_meshes(&mut self, device: &wgpu::Device, meshes: &[MeshInstance]) {
        let (ordered, chunks) = chunked(meshes);
        let vertices = mesh_vertices(&ordered);
        self.mesh_chunks = chunks;
        self.mesh = (!vertices.is_empty()).then(|| {
            let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("static meshes"),
                contents: bytemuck::cast_slice(&vertices),
                usage: wgpu::BufferUsages::VERTEX,
            });
            (buffer, vertices.len() as u32)
        });
        self.mesh_bounds = meshes
            .iter()
            .filter(|m| m.surface != Surface::Grid)
            .flat_map(|m| m.triangles.iter().flatten())
            .fold(None, |acc, &p| {
                Some(acc.map_or((p, p), |(lo, hi): (Vec3, Vec3)| (lo.min(p), hi.max(p))))
            });
        self.static_bounds = union(self.box_bounds, self.mesh_bounds);
        self.static_generation += 1;
    }

    /// Whether there are static meshes.
    pub(super) fn has_mesh(&self) -> bool {
        self.mesh.is_some()
    }

    /// Draws the static meshes with `pipeline` (which must be a mesh pipeline) — only the
    /// chunks that meet the view of `clip_from_world`, when given — then binds the boxes'
    /// buffers again.
    pub(super) fn draw_mesh(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        pipeline: &wgpu::RenderPipeline,
        clip_from_world: Option<&Mat4>,
    ) {
        let Some((buffer, n)) = &self.mesh else {
            return;
        };
        pass.set_pipeline(pipeline);
        pass.set_vertex_buffer(0, buffer.slice(..));
        match clip_from_world {
            None => pass.draw(0..*n, 0..1),
            Some(clip) => {
                for chunk in &self.mesh_chunks {
                    if in_view(clip, chunk.lo, chunk.hi) {
                        pass.draw(chunk.vertices.clone(), 0..1);
                    }
                }
            }
        }
        self.bind(pass);
    }

    /// How many static boxes there are.
    pub(super) fn n_static(&self) -> usize {
        self.statics.len()
    }

    /// Replaces the static boxes.
    pub(super) fn set_static(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        boxes: &[BoxInstance],
    ) {
        self.statics = boxes.iter().map(GpuInstance::from).collect();
        self.box_bounds = bounds(boxes.iter().filter(|b| b.surface != Surface::Grid));
        self.static_bounds = union(self.box_bounds, self.mesh_bounds);
        self.static_generation += 1;
        self.reserve(device, queue, self.statics.len());
        queue.write_buffer(&self.buffer, 0, bytemuck::cast_slice(&self.statics));
    }

    /// Grows the buffer to hold `n` instances, re-uploading the static ones.
    fn reserve(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, n: usize) {
        if n > self.capacity {
            self.capacity = n.next_power_of_two();
            self.buffer = instance_buffer(device, self.capacity);
            queue.write_buffer(&self.buffer, 0, bytemuck::cast_slice(&self.statics));
        }
    }

    /// Uploads each scene's moving boxes after the static ones; returns each scene's instance
    /// ranges: the static boxes', then its own.
    pub(super) fn upload_dynamic(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        dynamic: &[&[BoxInstance]],
    ) -> Vec<[std::ops::Range<u32>; 2]> {
        let n_static = self.statics.len();
        let mut ranges = Vec::with_capacity(dynamic.len());
        let mut end = n_static as u32;
        for d in dynamic {
            ranges.push([0..n_static as u32, end..end + d.len() as u32]);
            end += d.len() as u32;
        }
        let total = end as usize;
        self.reserve(device, queue, total);
        if total > n_static {
            let moving: Vec<GpuInstance> = dynamic
                .iter()
                .flat_map(|d| d.iter().map(GpuInstance::from))
                .collect();
            let offset = (n_static * std::mem::size_of::<GpuInstance>()) as u64;
            queue.write_buffer(&self.buffer, offset, bytemuck::cast_slice(&moving));
        }
        ranges
    }

    /// Binds the cube and the instances as vertex buffers 0 and 1.
    pub(super) fn bind<'p>(&self, pass: &mut wgpu::RenderPass<'p>) {
        pass.set_vertex_buffer(0, self.cube.slice(..));
        pass.set_vertex_buffer(1, self.buffer.slice(..));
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

/// The axis-aligned bounds of boxes (their bounding spheres' boxes, so turned boxes fit).
pub(super) fn bounds<'a>(boxes: impl Iterator<Item = &'a BoxInstance>) -> Option<(Vec3, Vec3)> {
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

/// Side of a mesh chunk (m): meshes whose first vertex falls in the same square go together.
const CHUNK_M: f32 = 60.0;

/// Nearby meshes' vertices: their range in the mesh buffer and their bounds.
pub(super) struct MeshChunk {
    vertices: std::ops::Range<u32>,
    lo: Vec3,
    hi: Vec3,
}

/// The meshes ordered chunk by chunk, and the chunks.
fn chunked(meshes: &[MeshInstance]) -> (Vec<MeshInstance>, Vec<MeshChunk>) {
    let key = |m: &MeshInstance| {
        let p = m.triangles.first().map_or(Vec3::ZERO, |t| t[0]);
        (
            (p.x / CHUNK_M).floor() as i64,
            (p.y / CHUNK_M).floor() as i64,
        )
    };
    let mut ordered = meshes.to_vec();
    ordered.sort_by_key(key);
    let mut chunks: Vec<MeshChunk> = Vec::new();
    let mut start = 0u32;
    let mut last = None;
    for m in &ordered {
        let n = 3 * m.triangles.len() as u32;
        let k = key(m);
        let (lo, hi) = m.triangles.iter().flatten().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        match chunks.last_mut() {
            Some(c) if last == Some(k) => {
                c.vertices.end += n;
                c.lo = c.lo.min(lo);
                c.hi = c.hi.max(hi);
            }
            _ => chunks.push(MeshChunk {
                vertices: start..start + n,
                lo,
                hi,
            }),
        }
        start += n;
        last = Some(k);
    }
    (ordered, chunks)
}

/// Whether the box [lo, hi] may meet the view volume of `clip`: false only when all its corners
/// lie beyond one of the clip planes (−w ≤ x, y ≤ w, 0 ≤ z ≤ w).
fn in_view(clip: &Mat4, lo: Vec3, hi: Vec3) -> bool {
    let corners = [0usize, 1, 2, 3, 4, 5, 6, 7].map(|i| {
        let pick = |bit: usize, a: f32, b: f32| if i & bit == 0 { a } else { b };
        *clip
            * glam::Vec4::new(
                pick(1, lo.x, hi.x),
                pick(2, lo.y, hi.y),
                pick(4, lo.z, hi.z),
                1.0,
            )
    });
    let beyond = |f: fn(&glam::Vec4) -> bool| corners.iter().all(f);
    !(beyond(|c| c.x < -c.w)
        || beyond(|c| c.x > c.w)
        || beyond(|c| c.y < -c.w)
        || beyond(|c| c.y > c.w)
        || beyond(|c| c.z < 0.0)
        || beyond(|c| c.z > c.w))
}

/// The box holding both (either may be absent).
fn union(a: Option<(Vec3, Vec3)>, b: Option<(Vec3, Vec3)>) -> Option<(Vec3, Vec3)> {
    match (a, b) {
        (Some((l, h)), Some((m, k))) => Some((l.min(m), h.max(k))),
        (a, b) => a.or(b),
    }
}

/// `Camera` of shader.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct CameraUniform {
    pub(super) clip_from_world: [f32; 16],
    pub(super) world_from_camera: [f32; 16],
    pub(super) light_from_world: [f32; 16],
    pub(super) intrinsics: [f32; 4],
    pub(super) to_sun: [f32; 4],
    pub(super) flags: [u32; 4],
}

/// The light every camera of a submission shares: the shadow map's matrix and texel size, the
/// direction to the sun, the shader's flags.
pub(super) struct Lighting {
    pub(super) light: Mat4,
    pub(super) texel_m: f32,
    pub(super) to_sun: Vec3,
    pub(super) flags: [u32; 4],
}

/// The uniform of camera `cam` drawn into a slot of `key`'s sizes with its principal point at
/// `scene_centre`; `offset` (px) is where its image starts in the target (a tile's corner), for
/// the shaders that read the fragment's position.
pub(super) fn camera_uniform(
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
