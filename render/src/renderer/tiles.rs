//! Many small cameras of one size in one render pass: each draws into its own tile of one target
//! (its viewport and scissor), so a CPU rasteriser, which splits a pass into 64 × 64 px bins and
//! shares them among its threads, works on all of them at once — a 64 × 48 camera alone is one
//! bin, one thread. A tile's pixels are those of the camera rendered alone up to the rounding of
//! the viewport's offset (an edge may fall on the other side of a pixel centre).

use super::passes::TileDraw;
use super::scene::{BoxInstance, CameraView, Frame, camera_uniform};
use super::targets::{CameraSlot, SlotKey};
use super::{RenderError, Renderer, readback};

impl Renderer {
    /// Renders `scenes` as [`Renderer::render_scenes`] does, every camera in its tile of one
    /// target in one pass. Only cameras of one size without a lens, and a look without sun or
    /// sensor noise, are tiled; anything else (or a layout beyond the adapter's largest image)
    /// is rendered as `render_scenes` renders it.
    pub fn render_tiled(
        &mut self,
        scenes: &[(&[CameraView], &[BoxInstance])],
        frames: &mut Vec<Frame>,
    ) -> Result<(), RenderError> {
        let cameras: Vec<(usize, CameraView)> = scenes
            .iter()
            .enumerate()
            .flat_map(|(i, (c, _))| c.iter().map(move |c| (i, *c)))
            .collect();
        let Some(layout) = self.tile_layout(&cameras) else {
            return self.render_scenes(scenes, frames);
        };
        let mesh = self.instances.has_mesh();
        self.pipelines
            .prepare(&self.device, self.images, (false, mesh));
        let sets: Vec<&[BoxInstance]> = scenes.iter().map(|(_, d)| *d).collect();
        let ranges = self
            .instances
            .upload_dynamic(&self.device, &self.queue, &sets);
        let (lighting, _) = self.lighting(&[]);
        while self.tile_bindings.len() < cameras.len() {
            let binding = self.camera_binding();
            self.tile_bindings.push(binding);
        }
        let g = self.reserve_slots(layout.key, 1);
        let single = SlotKey {
            width: layout.tile[0],
            height: layout.tile[1],
            scene_width: layout.tile[0],
            scene_height: layout.tile[1],
            lens: None,
            post: false,
        };
        for (n, (_, cam)) in cameras.iter().enumerate() {
            let [x, y, _, _] = layout.viewport(n);
            let uniform = camera_uniform(
                cam,
                &single,
                cam.centre_px,
                &lighting,
                [f64::from(x), f64::from(y)],
            );
            self.queue
                .write_buffer(&self.tile_bindings[n].0, 0, bytemuck::bytes_of(&uniform));
        }
        self.calls = self.calls.wrapping_add(1);
        let tiles: Vec<TileDraw<'_>> = cameras
            .iter()
            .enumerate()
            .map(|(n, (scene, _))| TileDraw {
                bind_group: &self.tile_bindings[n].1,
                viewport: Some(layout.viewport(n)),
                instances: &ranges[*scene],
                clip_from_world: None,
            })
            .collect();
        let slot: &CameraSlot = self.slots.get((g, 0));
        let mut encoder = self.device.create_command_encoder(&Default::default());
        self.encode_camera(&mut encoder, slot, &tiles);
        self.queue.submit([encoder.finish()]);
        readback::map(&self.device, &[slot], self.images)?;
        readback::read(slot, self.images, &mut self.atlas)?;
        frames.resize_with(cameras.len(), Frame::default);
        for (n, frame) in frames.iter_mut().enumerate() {
            cut(&self.atlas, layout.viewport(n), frame);
        }
        Ok(())
    }

    /// The tiles' layout, when the cameras can be tiled.
    fn tile_layout(&self, cameras: &[(usize, CameraView)]) -> Option<TileLayout> {
        let (_, first) = cameras.first()?;
        let (w, h) = (first.width_px, first.height_px);
        let plain = self.look.sun.is_none()
            && self.look.sensor.is_none()
            && cameras
                .iter()
                .all(|(_, c)| c.width_px == w && c.height_px == h && c.distortion == [0.0; 4]);
        if !plain || cameras.len() < 2 || w == 0 || h == 0 {
            return None;
        }
        let n = u32::try_from(cameras.len()).ok()?;
        let columns = (self.max_side / w).clamp(1, n);
        let rows = n.div_ceil(columns);
        let key = SlotKey {
            width: columns * w,
            height: rows * h,
            scene_width: columns * w,
            scene_height: rows * h,
            lens: None,
            post: false,
        };
        self.check_size(key.width, key.height).ok()?;
        Some(TileLayout {
            key,
            tile: [w, h],
            columns,
        })
    }
}

/// Cameras of one size in a grid, row by row.
struct TileLayout {
    key: SlotKey,
    tile: [u32; 2],
    columns: u32,
}

impl TileLayout {
    /// Tile `n`'s [x, y, width, height] (px).
    fn viewport(&self, n: usize) -> [u32; 4] {
        let n = n as u32;
        let [w, h] = self.tile;
        [(n % self.columns) * w, (n / self.columns) * h, w, h]
    }
}

/// Copies the `[x, y, w, h]` part of `atlas` into `frame`.
fn cut(atlas: &Frame, [x, y, w, h]: [u32; 4], frame: &mut Frame) {
    let (x, y, w, h, stride) = (
        x as usize,
        y as usize,
        w as usize,
        h as usize,
        atlas.width as usize,
    );
    frame.width = w as u32;
    frame.height = h as u32;
    frame.colour.clear();
    frame.ids.clear();
    frame.depth_m.clear();
    for row in y..y + h {
        let start = row * stride + x;
        if !atlas.colour.is_empty() {
            frame
                .colour
                .extend_from_slice(&atlas.colour[4 * start..4 * (start + w)]);
        }
        frame.ids.extend_from_slice(&atlas.ids[start..start + w]);
        if !atlas.depth_m.is_empty() {
            frame
                .depth_m
                .extend_from_slice(&atlas.depth_m[start..start + w]);
        }
    }
}
