//! The shader modules, bind-group layouts and render pipelines a [`Look`] needs. Pipelines are
//! specialised by override constants, so that an option that is off costs nothing; those only
//! some calls use (the depth pass, the id-only lens pass) are made on first use.

use super::scene::{GpuInstance, MeshVertex, Vertex};
use crate::look::Look;

pub(super) const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
pub(super) const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;
pub(super) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Float images (lens maps, linear depth) hold f32 bits in u32 images: GL cannot render to
/// float formats.
pub(super) const FLOAT_BITS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;

/// The bind-group layouts: a camera (uniform, shadow map, noise), the shadow pass, the shadow
/// map's restore from its static casters, the post pass, the lens map.
pub(super) struct Layouts {
    pub(super) camera: wgpu::BindGroupLayout,
    pub(super) shadow: wgpu::BindGroupLayout,
    pub(super) shadow_restore: wgpu::BindGroupLayout,
    pub(super) post: wgpu::BindGroupLayout,
    pub(super) lens: wgpu::BindGroupLayout,
}

impl Layouts {
    fn new(device: &wgpu::Device) -> Self {
        let layout = |label, entries: &[wgpu::BindGroupLayoutEntry]| {
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries,
            })
        };
        let float = wgpu::TextureSampleType::Float { filterable: true };
        let uint = wgpu::TextureSampleType::Uint;
        Self {
            camera: layout(
                "camera",
                &[
                    uniform_entry(0),
                    texture_entry(1, wgpu::TextureSampleType::Depth),
                    sampler_entry(2, wgpu::SamplerBindingType::Comparison),
                    texture_entry(3, float),
                    sampler_entry(4, wgpu::SamplerBindingType::Filtering),
                ],
            ),
            shadow: layout("shadow", &[uniform_entry(0)]),
            shadow_restore: layout(
                "shadow restore",
                &[texture_entry(
                    0,
                    wgpu::TextureSampleType::Float { filterable: false },
                )],
            ),
            post: layout(
                "post",
                &[
                    uniform_entry(0),
                    texture_entry(1, float),
                    texture_entry(2, uint),
                    sampler_entry(3, wgpu::SamplerBindingType::Filtering),
                    texture_entry(4, uint),
                    texture_entry(5, uint),
                    texture_entry(6, uint),
                ],
            ),
            lens: layout("lens map", &[uniform_entry(0)]),
        }
    }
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

/// A pipeline's shader: its module, vertex and fragment entry points (`fs` `None`: depth only),
/// and its override constants.
struct Stage<'a> {
    module: &'a wgpu::ShaderModule,
    vs: &'a str,
    fs: Option<&'a str>,
    constants: &'a [(&'a str, f64)],
}

/// What a pipeline's vertices are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Geometry {
    /// The instanced cube: vertex buffer 0 the cube, 1 the box instances.
    Boxes,
    /// Static triangle meshes: one vertex buffer carrying every attribute per vertex, with the
    /// box placement set to the identity (the same shader entry points).
    Mesh,
    /// A full-screen triangle, no vertex buffers.
    Screen,
}

/// A pipeline of `stage` drawing `geometry`.
fn pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    stage: &Stage,
    geometry: Geometry,
    targets: Targets,
) -> wgpu::RenderPipeline {
    let options = wgpu::PipelineCompilationOptions {
        constants: stage.constants,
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
    let mesh_attrs = wgpu::vertex_attr_array![
        0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Float32x3, 4 => Float32,
        5 => Float32x3, 6 => Uint32, 7 => Uint32
    ];
    let mesh = [Some(wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<MeshVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &mesh_attrs,
    })];
    let solid = geometry != Geometry::Screen;
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(stage.fs.unwrap_or(stage.vs)),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: stage.module,
            entry_point: Some(stage.vs),
            compilation_options: options.clone(),
            buffers: match geometry {
                Geometry::Boxes => &buffers,
                Geometry::Mesh => &mesh,
                Geometry::Screen => &[],
            },
        },
        primitive: wgpu::PrimitiveState {
            cull_mode: solid.then_some(wgpu::Face::Back),
            front_face: wgpu::FrontFace::Ccw,
            ..Default::default()
        },
        depth_stencil: targets.depth,
        multisample: wgpu::MultisampleState {
            count: targets.samples,
            ..Default::default()
        },
        fragment: stage.fs.map(|fs| wgpu::FragmentState {
            module: stage.module,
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

fn on(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

/// The shader modules and pipeline layouts, with the look's constants, that every pipeline is
/// made of.
struct Shaders {
    scene: wgpu::ShaderModule,
    post: wgpu::ShaderModule,
    shadow_restore: wgpu::ShaderModule,
    camera_layout: wgpu::PipelineLayout,
    post_layout: wgpu::PipelineLayout,
    shadow_layout: wgpu::PipelineLayout,
    shadow_restore_layout: wgpu::PipelineLayout,
    lens_layout: wgpu::PipelineLayout,
    /// TEXTURES and SUN of shader.wgsl.
    scene_constants: [(&'static str, f64); 2],
    /// SENSOR of post.wgsl.
    sensor: f64,
    samples: u32,
}

impl Shaders {
    fn new(device: &wgpu::Device, layouts: &Layouts, look: &Look) -> Self {
        let module = |label, source: &'static str| {
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            })
        };
        let layout_of = |layout: &wgpu::BindGroupLayout| {
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &[Some(layout)],
                immediate_size: 0,
            })
        };
        Self {
            scene: module(
                "boxes",
                concat!(
                    include_str!("../screen.wgsl"),
                    include_str!("../shader.wgsl")
                ),
            ),
            post: module(
                "post",
                concat!(include_str!("../screen.wgsl"), include_str!("../post.wgsl")),
            ),
            shadow_restore: module(
                "shadow restore",
                concat!(
                    include_str!("../screen.wgsl"),
                    include_str!("../shadow_restore.wgsl")
                ),
            ),
            camera_layout: layout_of(&layouts.camera),
            post_layout: layout_of(&layouts.post),
            shadow_layout: layout_of(&layouts.shadow),
            shadow_restore_layout: layout_of(&layouts.shadow_restore),
            lens_layout: layout_of(&layouts.lens),
            scene_constants: [
                ("TEXTURES", on(look.textures)),
                ("SUN", on(look.sun.is_some())),
            ],
            sensor: on(look.sensor.is_some()),
            samples: look.samples(),
        }
    }

    fn scene_stage<'a>(&'a self, vs: &'a str, fs: Option<&'a str>) -> Stage<'a> {
        Stage {
            module: &self.scene,
            vs,
            fs,
            constants: &self.scene_constants,
        }
    }

    /// The colour pass's targets: colour and ids single-sampled, colour alone multisampled.
    fn main_targets(
        &self,
        depth: wgpu::DepthStencilState,
        f: impl FnOnce(Targets) -> wgpu::RenderPipeline,
    ) -> wgpu::RenderPipeline {
        let both = [colour_target(COLOUR_FORMAT), colour_target(ID_FORMAT)];
        let colour_only = [colour_target(COLOUR_FORMAT)];
        f(Targets {
            colour: if self.samples > 1 {
                &colour_only
            } else {
                &both
            },
            depth: Some(depth),
            samples: self.samples,
        })
    }

    /// The colour pass of `geometry` (with the ids when single-sampled).
    fn boxes(&self, device: &wgpu::Device, geometry: Geometry) -> wgpu::RenderPipeline {
        let depth = depth_state(true, wgpu::CompareFunction::Less);
        self.colour_pass(
            device,
            ("vs_main", ["fs_main", "fs_colour"]),
            depth,
            geometry,
        )
    }

    /// The sky, behind every box.
    fn sky(&self, device: &wgpu::Device) -> wgpu::RenderPipeline {
        let depth = depth_state(false, wgpu::CompareFunction::LessEqual);
        self.colour_pass(
            device,
            ("vs_screen", ["fs_sky", "fs_sky_colour"]),
            depth,
            Geometry::Screen,
        )
    }

    /// A pipeline of the colour pass: `vs` with the single-sampled or the multisampled fragment
    /// entry point of `fs`, drawing `geometry`.
    fn colour_pass(
        &self,
        device: &wgpu::Device,
        (vs, fs): (&str, [&str; 2]),
        depth: wgpu::DepthStencilState,
        geometry: Geometry,
    ) -> wgpu::RenderPipeline {
        let stage = self.scene_stage(vs, Some(fs[usize::from(self.samples > 1)]));
        self.main_targets(depth, |t| {
            pipeline(device, &self.camera_layout, &stage, geometry, t)
        })
    }

    /// The shadow map's depth of `geometry`, biased against acne.
    fn shadow(&self, device: &wgpu::Device, geometry: Geometry) -> wgpu::RenderPipeline {
        let depth = wgpu::DepthStencilState {
            bias: wgpu::DepthBiasState {
                constant: 2,
                slope_scale: 2.0,
                clamp: 0.0,
            },
            ..depth_state(true, wgpu::CompareFunction::Less)
        };
        let targets = Targets {
            colour: &[],
            depth: Some(depth),
            samples: 1,
        };
        let stage = self.scene_stage("vs_shadow", None);
        pipeline(device, &self.shadow_layout, &stage, geometry, targets)
    }

    /// The copy of the static casters' shadow depth into the working map: every texel the
    /// scissor lets through, whatever is there.
    fn shadow_restore(&self, device: &wgpu::Device) -> wgpu::RenderPipeline {
        let stage = Stage {
            module: &self.shadow_restore,
            vs: "vs_screen",
            fs: Some("fs_restore"),
            constants: &[],
        };
        let targets = Targets {
            colour: &[],
            depth: Some(depth_state(true, wgpu::CompareFunction::Always)),
            samples: 1,
        };
        pipeline(
            device,
            &self.shadow_restore_layout,
            &stage,
            Geometry::Screen,
            targets,
        )
    }

    /// The single-sampled id pass of `geometry`: ids alone, or ids and linear depth (`depth`).
    fn ids(&self, device: &wgpu::Device, depth: bool, geometry: Geometry) -> wgpu::RenderPipeline {
        let ids_only = [colour_target(ID_FORMAT)];
        let with_depth = [colour_target(ID_FORMAT), colour_target(FLOAT_BITS_FORMAT)];
        let targets = Targets {
            colour: if depth { &with_depth } else { &ids_only },
            depth: Some(depth_state(true, wgpu::CompareFunction::Less)),
            samples: 1,
        };
        let stage = self.scene_stage("vs_main", Some(if depth { "fs_id_depth" } else { "fs_id" }));
        pipeline(device, &self.camera_layout, &stage, geometry, targets)
    }

    /// A full-screen pass of post.wgsl's `fs` into `formats`, through a lens or not, with the
    /// sensor (`sensor`) or not, on the post pass's bind group.
    fn post(
        &self,
        device: &wgpu::Device,
        fs: &str,
        formats: &[wgpu::TextureFormat],
        lens_sensor: (bool, bool),
    ) -> wgpu::RenderPipeline {
        self.screen(device, (&self.post_layout, fs), formats, lens_sensor)
    }

    /// The pass that draws a lens map (its own bind group: the lens uniform alone).
    fn lens_map(&self, device: &wgpu::Device) -> wgpu::RenderPipeline {
        let formats = [FLOAT_BITS_FORMAT, FLOAT_BITS_FORMAT];
        let layout = (&self.lens_layout, "fs_lens_map");
        self.screen(device, layout, &formats, (true, false))
    }

    /// A full-screen pass of post.wgsl's `fs` on `layout`.
    fn screen(
        &self,
        device: &wgpu::Device,
        (layout, fs): (&wgpu::PipelineLayout, &str),
        formats: &[wgpu::TextureFormat],
        (lens, sensor): (bool, bool),
    ) -> wgpu::RenderPipeline {
        let constants = [
            ("LENS", on(lens)),
            ("SENSOR", if sensor { self.sensor } else { 0.0 }),
        ];
        let stage = Stage {
            module: &self.post,
            vs: "vs_screen",
            fs: Some(fs),
            constants: &constants,
        };
        let colour: Vec<_> = formats.iter().map(|&f| colour_target(f)).collect();
        let targets = Targets {
            colour: &colour,
            depth: None,
            samples: 1,
        };
        pipeline(device, layout, &stage, Geometry::Screen, targets)
    }
}

/// The twins of the box pipelines that draw static meshes, made once a scene has meshes (and
/// each, like its box twin, only when a call needs it).
#[derive(Default)]
pub(super) struct MeshPipelines {
    pub(super) colour: Option<wgpu::RenderPipeline>,
    pub(super) ids: Option<wgpu::RenderPipeline>,
    pub(super) ids_depth: Option<wgpu::RenderPipeline>,
    pub(super) shadow: Option<wgpu::RenderPipeline>,
}

/// The pipelines of one look.
pub(super) struct Pipelines {
    pub(super) layouts: Layouts,
    shaders: Shaders,
    /// Boxes: colour and id (one sample), or colour only (multisampled).
    pub(super) boxes: wgpu::RenderPipeline,
    /// Boxes into the id image alone, single-sampled: the id pass when colour is multisampled
    /// (made with the look) or not asked for (made on first use).
    pub(super) ids: Option<wgpu::RenderPipeline>,
    /// Boxes into the id and the linear depth images (made on first use).
    pub(super) ids_depth: Option<wgpu::RenderPipeline>,
    pub(super) sky: Option<wgpu::RenderPipeline>,
    pub(super) shadow: Option<wgpu::RenderPipeline>,
    /// Restores the shadow map's static casters where moving boxes were.
    pub(super) shadow_restore: Option<wgpu::RenderPipeline>,
    /// The post pass through a pinhole and through a lens.
    pub(super) post: [wgpu::RenderPipeline; 2],
    /// The post pass of the ids alone through a lens, and of the depth through a lens (made on
    /// first use).
    pub(super) post_ids: Option<wgpu::RenderPipeline>,
    pub(super) post_depth: Option<wgpu::RenderPipeline>,
    /// Draws a lens map.
    pub(super) lens_map: wgpu::RenderPipeline,
    /// The mesh twins of `boxes`, `ids`, `ids_depth` and `shadow`.
    pub(super) mesh: MeshPipelines,
}

impl Pipelines {
    /// The pipelines `look` needs on `device`.
    pub(super) fn new(device: &wgpu::Device, look: &Look) -> Self {
        let layouts = Layouts::new(device);
        let shaders = Shaders::new(device, &layouts, look);
        let both = [COLOUR_FORMAT, ID_FORMAT];
        Self {
            boxes: shaders.boxes(device, Geometry::Boxes),
            ids: (look.samples() > 1).then(|| shaders.ids(device, false, Geometry::Boxes)),
            ids_depth: None,
            sky: look.sky.then(|| shaders.sky(device)),
            shadow: look.sun.map(|_| shaders.shadow(device, Geometry::Boxes)),
            shadow_restore: look.sun.map(|_| shaders.shadow_restore(device)),
            post: [false, true].map(|lens| shaders.post(device, "fs_post", &both, (lens, true))),
            post_ids: None,
            post_depth: None,
            lens_map: shaders.lens_map(device),
            mesh: MeshPipelines::default(),
            layouts,
            shaders,
        }
    }

    /// Makes the pipelines `images` needs (`lens`: through a lens; `mesh`: the scene has static
    /// meshes) that are made on first use.
    pub(super) fn prepare(
        &mut self,
        device: &wgpu::Device,
        images: super::Images,
        (lens, mesh): (bool, bool),
    ) {
        let shaders = &self.shaders;
        if !images.colour && self.ids.is_none() {
            self.ids = Some(shaders.ids(device, false, Geometry::Boxes));
        }
        if images.depth && self.ids_depth.is_none() {
            self.ids_depth = Some(shaders.ids(device, true, Geometry::Boxes));
        }
        let through_lens = |fs, format| shaders.post(device, fs, &[format], (true, false));
        if lens && !images.colour && self.post_ids.is_none() {
            self.post_ids = Some(through_lens("fs_post_ids", ID_FORMAT));
        }
        if lens && images.depth && self.post_depth.is_none() {
            self.post_depth = Some(through_lens("fs_post_depth", FLOAT_BITS_FORMAT));
        }
        if mesh {
            self.prepare_mesh(device);
        }
    }

    /// Makes the mesh twin of every box pipeline there is.
    fn prepare_mesh(&mut self, device: &wgpu::Device) {
        let (s, m) = (&self.shaders, &mut self.mesh);
        let g = Geometry::Mesh;
        m.colour.get_or_insert_with(|| s.boxes(device, g));
        if self.ids.is_some() && m.ids.is_none() {
            m.ids = Some(s.ids(device, false, g));
        }
        if self.ids_depth.is_some() && m.ids_depth.is_none() {
            m.ids_depth = Some(s.ids(device, true, g));
        }
        if self.shadow.is_some() && m.shadow.is_none() {
            m.shadow = Some(s.shadow(device, g));
        }
    }
}
