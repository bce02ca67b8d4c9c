//! The renderer: one device per run and one instanced pipeline drawing unit cubes scaled,
//! turned and placed per instance, into per-camera colour (RGBA8) and id (R32Uint) targets with a
//! depth buffer.
//!
//! Cameras may differ in image size. Targets, uniform buffers and readback buffers live in camera
//! slots keyed by size, made on first use and reused; every camera of a call is encoded into one
//! command buffer and submitted once, all readbacks are mapped together, and every mapping's
//! result is checked before its bytes are read.

use std::sync::{Arc, Mutex};

use glam::{DMat3, DVec3, Vec3};
use wgpu::util::DeviceExt;

use crate::adapter::{AdapterChoice, AdapterReport, select};
use crate::error::RenderError;
use crate::projection::{camera_from_world, clip_from_camera};

/// How a box's surface is shaded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Surface {
    /// Flat colour with Lambert shading.
    #[default]
    Plain,
    /// The ground: a faint 10 m grid on top of the colour.
    Grid,
}

/// One box to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxInstance {
    /// Centre in ENU (m).
    pub centre: Vec3,
    /// Half extents along the box's own x, y, z (m).
    pub half_extents: Vec3,
    /// Rotation about z, counter-clockwise from east (rad).
    pub yaw_rad: f32,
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
            yaw: b.yaw_rad,
            colour: b.colour,
            id: b.id,
            surface: match b.surface {
                Surface::Plain => 0,
                Surface::Grid => 1,
            },
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct CameraUniform {
    clip_from_world: [f32; 16],
    to_sun: [f32; 4],
}

const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// What each readback's `map_async` callback reported (`None`: not called yet).
type MapResults = Arc<Mutex<Vec<Option<Result<(), wgpu::BufferAsyncError>>>>>;

/// The GPU resources of one camera image of one size.
struct CameraSlot {
    width: u32,
    height: u32,
    padded_row_bytes: u32,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    colour: wgpu::Texture,
    ids: wgpu::Texture,
    colour_view: wgpu::TextureView,
    ids_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    colour_readback: wgpu::Buffer,
    ids_readback: wgpu::Buffer,
}

/// The headless renderer.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    cube: wgpu::Buffer,
    instances: wgpu::Buffer,
    instance_capacity: usize,
    static_instances: Vec<GpuInstance>,
    /// Camera slots by image size; a call with n cameras of one size uses the first n.
    slots: Vec<((u32, u32), Vec<CameraSlot>)>,
    max_side: u32,
    report: AdapterReport,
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

impl Renderer {
    /// Chooses an adapter and creates the device and the pipeline.
    pub fn new(choice: &AdapterChoice) -> Result<Self, RenderError> {
        let (_instance, adapter) = select(choice)?;
        let report = AdapterReport::of(&adapter.get_info());
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("skytrack"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(limits.clone()),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|source| RenderError::Device {
            adapter: report.name.clone(),
            source,
        })?;
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("boxes"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("camera"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("boxes"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let vertex_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let instance_attrs = wgpu::vertex_attr_array![
            2 => Float32x3, 3 => Float32x3, 4 => Float32, 5 => Float32x3, 6 => Uint32, 7 => Uint32
        ];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("boxes"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[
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
                ],
            },
            primitive: wgpu::PrimitiveState {
                cull_mode: Some(wgpu::Face::Back),
                front_face: wgpu::FrontFace::Ccw,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[
                    Some(wgpu::ColorTargetState {
                        format: COLOUR_FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                    Some(wgpu::ColorTargetState {
                        format: ID_FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                ],
            }),
            multiview_mask: None,
            cache: None,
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
            pipeline,
            layout,
            cube,
            instances,
            instance_capacity,
            static_instances: Vec::new(),
            slots: Vec::new(),
            max_side: limits.max_texture_dimension_2d,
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

    /// Sets the boxes drawn in every frame (ground, buildings).
    pub fn set_static(&mut self, boxes: &[BoxInstance]) {
        self.static_instances = boxes.iter().map(GpuInstance::from).collect();
        self.reserve_instances(self.static_instances.len());
        self.queue.write_buffer(
            &self.instances,
            0,
            bytemuck::cast_slice(&self.static_instances),
        );
    }

    fn slot(&self, width: u32, height: u32) -> CameraSlot {
        let d = &self.device;
        let padded_row_bytes = (width * 4).div_ceil(256) * 256;
        let uniform = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: std::mem::size_of::<CameraUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("camera"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |format, usage| {
            d.create_texture(&wgpu::TextureDescriptor {
                label: None,
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let target = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
        let colour = texture(COLOUR_FORMAT, target);
        let ids = texture(ID_FORMAT, target);
        let depth = texture(DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        let readback = || {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: u64::from(padded_row_bytes) * u64::from(height),
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            })
        };
        CameraSlot {
            width,
            height,
            padded_row_bytes,
            uniform,
            bind_group,
            colour_view: colour.create_view(&Default::default()),
            ids_view: ids.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            colour,
            ids,
            colour_readback: readback(),
            ids_readback: readback(),
        }
    }

    /// Makes sure there are `n` slots of images `width` × `height`; returns that size's group.
    fn reserve_slots(&mut self, width: u32, height: u32, n: usize) -> usize {
        let g = match self.slots.iter().position(|(s, _)| *s == (width, height)) {
            Some(g) => g,
            None => {
                self.slots.push(((width, height), Vec::new()));
                self.slots.len() - 1
            }
        };
        while self.slots[g].1.len() < n {
            let slot = self.slot(width, height);
            self.slots[g].1.push(slot);
        }
        g
    }

    /// Renders the static boxes plus `dynamic` from every camera, in one submission, and reads
    /// the images back into `frames` (resized to one per camera, in the order of `cameras`;
    /// their buffers are reused). Cameras may have different image sizes.
    pub fn render(
        &mut self,
        cameras: &[CameraView],
        dynamic: &[BoxInstance],
        frames: &mut Vec<Frame>,
    ) -> Result<(), RenderError> {
        // Which slot each camera uses: (size group, index within the group).
        let mut used: Vec<((u32, u32), usize)> = Vec::new();
        let mut assigned = Vec::with_capacity(cameras.len());
        for cam in cameras {
            self.check_size(cam.width_px, cam.height_px)?;
            let size = (cam.width_px, cam.height_px);
            let n = match used.iter_mut().find(|(s, _)| *s == size) {
                Some((_, n)) => {
                    *n += 1;
                    *n
                }
                None => {
                    used.push((size, 1));
                    1
                }
            };
            let g = self.reserve_slots(size.0, size.1, n);
            assigned.push((g, n - 1));
        }
        // The static boxes are already on the GPU (set_static); only the dynamic ones go up.
        let n_static = self.static_instances.len();
        let total = n_static + dynamic.len();
        self.reserve_instances(total);
        if !dynamic.is_empty() {
            let moving: Vec<GpuInstance> = dynamic.iter().map(GpuInstance::from).collect();
            let offset = (n_static * std::mem::size_of::<GpuInstance>()) as u64;
            self.queue
                .write_buffer(&self.instances, offset, bytemuck::cast_slice(&moving));
        }
        let to_sun = Vec3::new(0.35, -0.45, 0.82).normalize();
        let mut encoder = self.device.create_command_encoder(&Default::default());
        for (cam, &(g, i)) in cameras.iter().zip(&assigned) {
            let slot = &self.slots[g].1[i];
            let clip = clip_from_camera(slot.width, slot.height, cam.focal_px, cam.centre_px)
                * camera_from_world(cam.world_from_camera, cam.position);
            let uniform = CameraUniform {
                clip_from_world: clip.as_mat4().to_cols_array(),
                to_sun: to_sun.extend(0.0).to_array(),
            };
            self.queue
                .write_buffer(&slot.uniform, 0, bytemuck::bytes_of(&uniform));
            encode_camera(
                &mut encoder,
                &self.pipeline,
                &self.cube,
                &self.instances,
                slot,
                total,
            );
        }
        self.queue.submit([encoder.finish()]);
        // Map every readback; each callback reports its result into `mapped`.
        let mapped: MapResults = Arc::new(Mutex::new(vec![None; 2 * cameras.len()]));
        for (n, &(g, i)) in assigned.iter().enumerate() {
            let slot = &self.slots[g].1[i];
            for (k, b) in [&slot.colour_readback, &slot.ids_readback]
                .into_iter()
                .enumerate()
            {
                let mapped = Arc::clone(&mapped);
                b.slice(..).map_async(wgpu::MapMode::Read, move |result| {
                    if let Ok(mut m) = mapped.lock() {
                        m[2 * n + k] = Some(result);
                    }
                });
            }
        }
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(RenderError::Poll)?;
        let results = mapped
            .lock()
            .map_err(|_| RenderError::MapIncomplete)?
            .clone();
        for r in results {
            r.ok_or(RenderError::MapIncomplete)?
                .map_err(RenderError::Map)?;
        }
        frames.resize_with(cameras.len(), Frame::default);
        for (&(g, i), frame) in assigned.iter().zip(frames.iter_mut()) {
            read_back(&self.slots[g].1[i], frame)?;
        }
        Ok(())
    }
}

/// Records one camera's render pass and the copies of its images into the readback buffers.
fn encode_camera(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::RenderPipeline,
    cube: &wgpu::Buffer,
    instances: &wgpu::Buffer,
    slot: &CameraSlot,
    total_instances: usize,
) {
    {
        let clear = |c: wgpu::Color| wgpu::Operations {
            load: wgpu::LoadOp::Clear(c),
            store: wgpu::StoreOp::Store,
        };
        let sky = wgpu::Color {
            r: 0.62,
            g: 0.75,
            b: 0.9,
            a: 1.0,
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("frame"),
            color_attachments: &[
                Some(wgpu::RenderPassColorAttachment {
                    view: &slot.colour_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: clear(sky),
                }),
                Some(wgpu::RenderPassColorAttachment {
                    view: &slot.ids_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: clear(wgpu::Color::TRANSPARENT),
                }),
            ],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &slot.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &slot.bind_group, &[]);
        pass.set_vertex_buffer(0, cube.slice(..));
        pass.set_vertex_buffer(1, instances.slice(..));
        pass.draw(0..36, 0..total_instances as u32);
    }
    let size = wgpu::Extent3d {
        width: slot.width,
        height: slot.height,
        depth_or_array_layers: 1,
    };
    for (texture, buffer) in [
        (&slot.colour, &slot.colour_readback),
        (&slot.ids, &slot.ids_readback),
    ] {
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
                    rows_per_image: Some(slot.height),
                },
            },
            size,
        );
    }
}

/// Copies a slot's mapped readback buffers into `frame` (dropping the row padding) and unmaps
/// them.
fn read_back(slot: &CameraSlot, frame: &mut Frame) -> Result<(), RenderError> {
    let (w, h, row) = (
        slot.width as usize,
        slot.height as usize,
        slot.padded_row_bytes as usize,
    );
    frame.width = slot.width;
    frame.height = slot.height;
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
        }
    }

    fn ground() -> BoxInstance {
        BoxInstance {
            centre: Vec3::new(0.0, 0.0, -0.5),
            half_extents: Vec3::new(500.0, 500.0, 0.5),
            yaw_rad: 0.0,
            colour: [0.5, 0.55, 0.5],
            id: 1,
            surface: Surface::Grid,
        }
    }

    fn car(centre: Vec3, yaw: f32) -> BoxInstance {
        BoxInstance {
            centre,
            half_extents: Vec3::new(2.25, 0.9, 0.75),
            yaw_rad: yaw,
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
            yaw_rad: 0.0,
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
    }
}
