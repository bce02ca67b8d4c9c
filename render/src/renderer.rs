//! The renderer: instanced unit cubes scaled, turned and placed per instance, drawn from each
//! camera into its slot's targets by a sequence of passes, and read back. This file is the
//! facade; the pieces live beside it:
//!
//! - `scene`: boxes, cameras, frames, the instance buffer and the camera uniform;
//! - `pipelines`: shaders, layouts and the pipelines a [`Look`] needs;
//! - `bindings`: what the bind groups share (noise, samplers, shadow map, placeholders);
//! - `targets`: camera slots keyed by image size and lens, made on first use and reused;
//! - `lens`: the lens model and the margin a distorted camera needs;
//! - `passes`: shadow, colour, ids (and depth), post, lens map;
//! - `readback`: the copies, the mapping of every buffer of a call, the unpadding;
//! - `tiles`: many small cameras in the tiles of one pass.
//!
//! Every camera of a call is encoded into one command buffer and submitted once; only the
//! images asked for ([`Images`]) are rendered and read back.

mod bindings;
mod lens;
mod passes;
mod pipelines;
mod readback;
mod scene;
mod targets;
#[cfg(test)]
mod tests;
mod tiles;

use std::sync::Arc;

use glam::Mat4;

pub use scene::{BoxInstance, CameraView, Frame, MeshInstance, Surface};

use crate::adapter::{AdapterChoice, AdapterReport};
use crate::error::RenderError;
use crate::gpu::Gpu;
use crate::look::Look;
use bindings::Shared;
use lens::{Margins, lens_bits, lens_margin};
use passes::TileDraw;
use passes::shadow::{ShadowMap, light};
use pipelines::{COLOUR_FORMAT, DEPTH_FORMAT, Pipelines};
use scene::{CameraUniform, Instances, Lighting, camera_uniform};
use targets::{CameraSlot, SlotKey, SlotMaker, Slots};

/// Which images a call renders and returns besides the ids, which it always returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Images {
    /// The shaded colour image, with every realism option of the look. Without it no shading,
    /// shadow, sky or sensor work is done: ids come from one single-sampled pass.
    pub colour: bool,
    /// The linear depth along the optical axis (m; `Frame::depth_m`).
    pub depth: bool,
}

impl Default for Images {
    /// Colour and ids, no depth.
    fn default() -> Self {
        Self {
            colour: true,
            depth: false,
        }
    }
}

impl Images {
    /// Ids only.
    pub const IDS: Self = Self {
        colour: false,
        depth: false,
    };
}

/// The headless renderer.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    look: Look,
    pipelines: Pipelines,
    shared: Shared,
    instances: Instances,
    margins: Margins,
    slots: Slots,
    /// What the next calls render.
    images: Images,
    /// Calls so far: the sensor noise's frame counter.
    calls: u32,
    max_side: u32,
    report: AdapterReport,
    /// The uniforms and bind groups of tiled cameras (`render_tiled`), one per tile.
    tile_bindings: Vec<(wgpu::Buffer, wgpu::BindGroup)>,
    /// The tiled image as read back, before it is cut into frames.
    atlas: Frame,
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
    pub fn on(gpu: Arc<Gpu>, look: Look) -> Result<Self, RenderError> {
        look.validate()?;
        let report = gpu.adapter().clone();
        check_look(&gpu, &look, &report)?;
        let (device, queue) = (gpu.device.clone(), gpu.queue.clone());
        let pipelines = Pipelines::new(&device, &look);
        let shadow = ShadowMap::of(&device, &pipelines.layouts, &look);
        Ok(Self {
            shared: Shared::new(&device, &queue, shadow),
            instances: Instances::new(&device),
            pipelines,
            device,
            queue,
            look,
            margins: Margins::default(),
            slots: Slots::default(),
            images: Images::default(),
            calls: 0,
            tile_bindings: Vec::new(),
            atlas: Frame::default(),
            max_side: gpu.max_texture_side(),
            report,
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

    /// The images the next calls render ([`Images::default`]: colour and ids).
    pub fn images(&self) -> Images {
        self.images
    }

    /// Sets the images the next calls render; the pipelines and targets a new choice needs are
    /// made on first use.
    pub fn set_images(&mut self, images: Images) {
        self.images = images;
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
        self.instances.set_static(&self.device, &self.queue, boxes);
    }

    /// Sets the triangle meshes drawn in every frame (buildings of any shape), beside the
    /// static boxes.
    pub fn set_static_meshes(&mut self, meshes: &[MeshInstance]) {
        self.instances.set_static_meshes(&self.device, meshes);
    }

    /// A camera's uniform buffer and bind group.
    fn camera_binding(&self) -> (wgpu::Buffer, wgpu::BindGroup) {
        self.shared
            .camera_binding(&self.device, &self.pipelines.layouts)
    }

    /// Makes sure there are `n` slots for `key` (drawing a new slot's lens map), with depth
    /// images when they are asked for; returns that key's group.
    fn reserve_slots(&mut self, key: SlotKey, n: usize) -> usize {
        let maker = SlotMaker {
            device: &self.device,
            layouts: &self.pipelines.layouts,
            shared: &self.shared,
            samples: self.look.samples(),
        };
        let (device, queue, pipelines) = (&self.device, &self.queue, &self.pipelines);
        let g = self.slots.reserve(key, n, || {
            let slot = maker.slot(key);
            if let (Some(map), Some(lens)) = (&slot.lens_map, key.lens) {
                passes::lens::draw_map((device, queue), pipelines, map, key, lens);
            }
            slot
        });
        if self.images.depth {
            for i in 0..n {
                maker.add_depth(self.slots.get_mut((g, i)));
            }
        }
        g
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
    /// sun on (and colour asked for), the shadow map is fitted to each scene's moving boxes, so
    /// each scene is its own.
    pub fn render_scenes(
        &mut self,
        scenes: &[(&[CameraView], &[BoxInstance])],
        frames: &mut Vec<Frame>,
    ) -> Result<(), RenderError> {
        if self.look.sun.is_some() && self.images.colour && scenes.len() > 1 {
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

    /// The slot of each camera, (key group, index within the group), made where missing.
    fn assign_slots(&mut self, cameras: &[CameraView]) -> Result<Vec<(usize, usize)>, RenderError> {
        let mut used: Vec<(SlotKey, usize)> = Vec::new();
        let mut assigned = Vec::with_capacity(cameras.len());
        for cam in cameras {
            self.check_size(cam.width_px, cam.height_px)?;
            let margin = self.margins.of(cam)?;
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
        Ok(assigned)
    }

    /// The light of a call whose moving boxes are `dynamic`: the shared lighting, and the shadow
    /// pass's uniform when the sun casts shadows (and colour is asked for).
    fn lighting(&self, dynamic: &[BoxInstance]) -> (Lighting, Option<CameraUniform>) {
        let (to_sun, shadow) = light(
            &self.look,
            self.shared.shadow.as_ref(),
            self.instances.static_bounds,
            dynamic,
        );
        let shadow = shadow.filter(|_| self.images.colour);
        let (light, texel_m) = shadow.unwrap_or((Mat4::IDENTITY, 0.0));
        let flags = [u32::from(shadow.is_some()), 0, 0, 0];
        let shadow_uniform = shadow.map(|_| CameraUniform {
            clip_from_world: light.to_cols_array(),
            world_from_camera: Mat4::IDENTITY.to_cols_array(),
            light_from_world: light.to_cols_array(),
            intrinsics: [0.0; 4],
            to_sun: to_sun.extend(0.0).to_array(),
            flags,
        });
        let lighting = Lighting {
            light,
            texel_m,
            to_sun,
            flags,
        };
        (lighting, shadow_uniform)
    }

    /// Writes camera `n`'s uniforms into its slot; returns its clip matrix.
    fn write_uniforms(
        &self,
        (n, cam): (usize, &CameraView),
        slot: &CameraSlot,
        lighting: &Lighting,
    ) -> Mat4 {
        let key = slot.key;
        let margin = key.margin();
        let scene_centre = [cam.centre_px[0] + margin[0], cam.centre_px[1] + margin[1]];
        let uniform = camera_uniform(cam, &key, scene_centre, lighting, [0.0; 2]);
        self.queue
            .write_buffer(&slot.uniform, 0, bytemuck::bytes_of(&uniform));
        if let Some(post) = &slot.post {
            let call = (self.calls, n);
            let uniform = passes::post::uniform(cam, scene_centre, self.look.sensor.as_ref(), call);
            self.queue
                .write_buffer(&post.uniform, 0, bytemuck::bytes_of(&uniform));
        }
        Mat4::from_cols_array(&uniform.clip_from_world)
    }

    /// Renders camera i with the static boxes and `dynamic[scene_of[i]]`, in one submission.
    fn render_in(
        &mut self,
        cameras: &[CameraView],
        scene_of: &[usize],
        dynamic: &[&[BoxInstance]],
        frames: &mut Vec<Frame>,
    ) -> Result<(), RenderError> {
        let lens = cameras.iter().any(|c| c.distortion != [0.0; 4]);
        let mesh = self.instances.has_mesh();
        self.pipelines
            .prepare(&self.device, self.images, (lens, mesh));
        let assigned = self.assign_slots(cameras)?;
        let ranges = self
            .instances
            .upload_dynamic(&self.device, &self.queue, dynamic);
        let total = ranges
            .last()
            .map_or(self.instances.n_static(), |r| r[1].end as usize);
        // With the sun on, `render_scenes` passes one scene at a time.
        let (lighting, shadow) = self.lighting(dynamic.first().copied().unwrap_or_default());
        self.calls = self.calls.wrapping_add(1);
        let mut encoder = self.device.create_command_encoder(&Default::default());
        if let (Some(map), Some(pipeline), Some(restore), Some(uniform)) = (
            &mut self.shared.shadow,
            &self.pipelines.shadow,
            &self.pipelines.shadow_restore,
            shadow,
        ) {
            let n_static = self.instances.n_static() as u32;
            let instances = (&self.instances, n_static, total as u32);
            let pipelines = (pipeline, self.pipelines.mesh.shadow.as_ref(), restore);
            let queue = (&self.queue, &mut encoder);
            map.encode(queue, pipelines, instances, &uniform, dynamic);
        }
        for (n, (cam, &at)) in cameras.iter().zip(&assigned).enumerate() {
            let slot = self.slots.get(at);
            let clip = self.write_uniforms((n, cam), slot, &lighting);
            let tile = TileDraw {
                bind_group: &slot.bind_group,
                viewport: None,
                instances: &ranges[scene_of.get(n).copied().unwrap_or(0)],
                clip_from_world: Some(clip),
            };
            self.encode_camera(&mut encoder, slot, &[tile]);
        }
        self.queue.submit([encoder.finish()]);
        let slots: Vec<&CameraSlot> = assigned.iter().map(|&at| self.slots.get(at)).collect();
        readback::map(&self.device, &slots, self.images)?;
        frames.resize_with(cameras.len(), Frame::default);
        for (slot, frame) in slots.iter().zip(frames.iter_mut()) {
            readback::read(slot, self.images, frame)?;
        }
        Ok(())
    }

    /// Records a slot's passes for the images asked for, and the copies of its images into the
    /// readback buffers: one camera filling it, or several cameras each in its tile.
    fn encode_camera(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        slot: &CameraSlot,
        tiles: &[TileDraw<'_>],
    ) {
        let (p, images) = (&self.pipelines, self.images);
        if images.colour {
            passes::colour_id::encode(encoder, p, &self.instances, slot, tiles);
        }
        passes::id_only::encode(encoder, p, &self.instances, (slot, images), tiles);
        passes::post::encode(encoder, p, slot, images);
        readback::encode_copies(encoder, slot, images);
    }
}

/// Checks that the adapter supports what `look` needs: its multisampling, its shadow map's size.
fn check_look(gpu: &Gpu, look: &Look, report: &AdapterReport) -> Result<(), RenderError> {
    let samples = look.samples();
    if samples > 1 {
        for format in [COLOUR_FORMAT, DEPTH_FORMAT] {
            if !gpu
                .adapter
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
    let max_side = gpu.max_texture_side();
    if let Some(sun) = &look.sun
        && sun.shadow_map_px > max_side
    {
        return Err(RenderError::Look {
            field: "sun.shadow_map_px".into(),
            reason: format!("at most {max_side} px on {}", report.name),
        });
    }
    Ok(())
}
