//! Camera slots: the targets, uniforms and readback buffers of one camera image of one size and
//! lens, made on first use and reused by every later call with a camera of that key. A slot's
//! depth images are made the first time depth is asked of it.

use super::Images;
use super::bindings::{Shared, texture_desc, uniform_buffer};
use super::passes::post::PostUniform;
use super::pipelines::{COLOUR_FORMAT, DEPTH_FORMAT, FLOAT_BITS_FORMAT, ID_FORMAT, Layouts};

/// The sizes a camera slot is made for: the output image, and the pinhole image rendered for it
/// (larger than the output when a lens needs a margin).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct SlotKey {
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) scene_width: u32,
    pub(super) scene_height: u32,
    /// The lens traced back through: the bits of f, c_x, c_y, k1, k2, p1, p2.
    pub(super) lens: Option<[u64; 7]>,
    /// Drawn through the post pass (a lens or a sensor).
    pub(super) post: bool,
}

impl SlotKey {
    /// The lens margin on each side (px).
    pub(super) fn margin(&self) -> [f64; 2] {
        [
            f64::from(self.scene_width - self.width) / 2.0,
            f64::from(self.scene_height - self.height) / 2.0,
        ]
    }
}

/// A texture and its view.
pub(super) struct Target {
    pub(super) texture: wgpu::Texture,
    pub(super) view: wgpu::TextureView,
}

impl Target {
    fn new(device: &wgpu::Device, desc: &wgpu::TextureDescriptor) -> Self {
        let texture = device.create_texture(desc);
        Self {
            view: texture.create_view(&Default::default()),
            texture,
        }
    }
}

/// The post pass's resources of a slot.
pub(super) struct PostTargets {
    pub(super) uniform: wgpu::Buffer,
    pub(super) bind_group: wgpu::BindGroup,
    pub(super) colour: Target,
    pub(super) ids: Target,
}

/// A slot's linear depth: the pinhole image's, the output's behind a lens, and its readback.
pub(super) struct DepthTargets {
    pub(super) scene: Target,
    pub(super) out: Option<Target>,
    pub(super) readback: wgpu::Buffer,
}

/// The GPU resources of one camera image of one size.
pub(super) struct CameraSlot {
    pub(super) key: SlotKey,
    pub(super) padded_row_bytes: u32,
    pub(super) uniform: wgpu::Buffer,
    pub(super) bind_group: wgpu::BindGroup,
    pub(super) scene_colour: Target,
    pub(super) scene_ids: Target,
    /// The multisampled colour target, resolved into `scene_colour`.
    pub(super) msaa_view: Option<wgpu::TextureView>,
    pub(super) depth_view: wgpu::TextureView,
    /// The id pass's single-sample depth when colour is multisampled.
    pub(super) id_depth_view: Option<wgpu::TextureView>,
    pub(super) lens_map: Option<[wgpu::TextureView; 2]>,
    pub(super) post: Option<PostTargets>,
    pub(super) depth: Option<DepthTargets>,
    pub(super) colour_readback: wgpu::Buffer,
    pub(super) ids_readback: wgpu::Buffer,
}

/// What a slot is made with.
pub(super) struct SlotMaker<'a> {
    pub(super) device: &'a wgpu::Device,
    pub(super) layouts: &'a Layouts,
    pub(super) shared: &'a Shared,
    pub(super) samples: u32,
}

impl SlotMaker<'_> {
    fn target(
        &self,
        size: (u32, u32),
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> Target {
        Target::new(self.device, &texture_desc(None, size, format, usage, 1))
    }

    fn readback(&self, key: SlotKey, padded_row_bytes: u32) -> wgpu::Buffer {
        self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(padded_row_bytes) * u64::from(key.height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        })
    }

    /// A new slot for `key` (its lens map not yet drawn: see `passes::lens`).
    pub(super) fn slot(&self, key: SlotKey) -> CameraSlot {
        let padded_row_bytes = (key.width * 4).div_ceil(256) * 256;
        let (uniform, bind_group) = self.shared.camera_binding(self.device, self.layouts);
        let scene = (key.scene_width, key.scene_height);
        let out = (key.width, key.height);
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let target = attach | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::TEXTURE_BINDING;
        let samples = self.samples;
        let view = |size, format, samples| {
            self.device
                .create_texture(&texture_desc(None, size, format, attach, samples))
                .create_view(&Default::default())
        };
        let scene_colour = self.target(scene, COLOUR_FORMAT, target);
        let scene_ids = self.target(scene, ID_FORMAT, target);
        let lens_map = key.lens.map(|_| {
            [(); 2].map(|_| {
                self.target(
                    out,
                    FLOAT_BITS_FORMAT,
                    attach | wgpu::TextureUsages::TEXTURE_BINDING,
                )
                .view
            })
        });
        let post = key.post.then(|| {
            let uniform = uniform_buffer(self.device, "post", std::mem::size_of::<PostUniform>());
            let bind_group = self.shared.post_binding(
                self.device,
                self.layouts,
                &uniform,
                [&scene_colour.view, &scene_ids.view],
                lens_map.as_ref(),
                None,
            );
            let copied = attach | wgpu::TextureUsages::COPY_SRC;
            PostTargets {
                uniform,
                bind_group,
                colour: self.target(out, COLOUR_FORMAT, copied),
                ids: self.target(out, ID_FORMAT, copied),
            }
        });
        CameraSlot {
            key,
            padded_row_bytes,
            uniform,
            bind_group,
            msaa_view: (samples > 1).then(|| view(scene, COLOUR_FORMAT, samples)),
            depth_view: view(scene, DEPTH_FORMAT, samples),
            id_depth_view: (samples > 1).then(|| view(scene, DEPTH_FORMAT, 1)),
            scene_colour,
            scene_ids,
            lens_map,
            post,
            depth: None,
            colour_readback: self.readback(key, padded_row_bytes),
            ids_readback: self.readback(key, padded_row_bytes),
        }
    }

    /// Gives `slot` its depth images, once; behind a lens the post pass reads the scene's.
    pub(super) fn add_depth(&self, slot: &mut CameraSlot) {
        if slot.depth.is_some() {
            return;
        }
        let key = slot.key;
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::TEXTURE_BINDING;
        let scene = self.target(
            (key.scene_width, key.scene_height),
            FLOAT_BITS_FORMAT,
            usage,
        );
        if let Some(post) = &mut slot.post {
            post.bind_group = self.shared.post_binding(
                self.device,
                self.layouts,
                &post.uniform,
                [&slot.scene_colour.view, &slot.scene_ids.view],
                slot.lens_map.as_ref(),
                Some(&scene.view),
            );
        }
        slot.depth = Some(DepthTargets {
            out: key
                .lens
                .map(|_| self.target((key.width, key.height), FLOAT_BITS_FORMAT, usage)),
            scene,
            readback: self.readback(key, slot.padded_row_bytes),
        });
    }
}

impl CameraSlot {
    /// The textures read back for `images`: colour (when asked for), ids, depth (when asked
    /// for) — each the post pass's output where it ran, or the scene's.
    pub(super) fn outputs(&self, images: Images) -> [Option<(&wgpu::Texture, &wgpu::Buffer)>; 3] {
        let post_ids = self.key.lens.is_some() || images.colour;
        let colour = match &self.post {
            Some(p) => &p.colour.texture,
            None => &self.scene_colour.texture,
        };
        let ids = match &self.post {
            Some(p) if post_ids => &p.ids.texture,
            _ => &self.scene_ids.texture,
        };
        let depth = self.depth.as_ref().filter(|_| images.depth).map(|d| {
            (
                d.out.as_ref().map_or(&d.scene.texture, |t| &t.texture),
                &d.readback,
            )
        });
        [
            images.colour.then_some((colour, &self.colour_readback)),
            Some((ids, &self.ids_readback)),
            depth,
        ]
    }
}

/// The slots made so far, grouped by key; a call with n cameras of one key uses the group's
/// first n.
#[derive(Default)]
pub(super) struct Slots(pub(super) Vec<(SlotKey, Vec<CameraSlot>)>);

impl Slots {
    /// Makes sure there are `n` slots for `key` (`new` makes one); returns that key's group.
    pub(super) fn reserve(
        &mut self,
        key: SlotKey,
        n: usize,
        mut new: impl FnMut() -> CameraSlot,
    ) -> usize {
        let g = match self.0.iter().position(|(k, _)| *k == key) {
            Some(g) => g,
            None => {
                self.0.push((key, Vec::new()));
                self.0.len() - 1
            }
        };
        while self.0[g].1.len() < n {
            self.0[g].1.push(new());
        }
        g
    }

    /// Slot `i` of group `g`.
    pub(super) fn get(&self, (g, i): (usize, usize)) -> &CameraSlot {
        &self.0[g].1[i]
    }

    /// Slot `i` of group `g`, to add to.
    pub(super) fn get_mut(&mut self, (g, i): (usize, usize)) -> &mut CameraSlot {
        &mut self.0[g].1[i]
    }
}
