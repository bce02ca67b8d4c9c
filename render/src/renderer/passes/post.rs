//! The post pass: each output pixel traced back through the lens into the pinhole image —
//! colour bilinearly, ids and depth at the nearest pixel — and the sensor's exposure and noise
//! applied to the colour. Without colour only the lens's ids (and depth) are traced; a sensor
//! alone then needs no pass.

use super::super::Images;
use super::super::pipelines::Pipelines;
use super::super::targets::CameraSlot;
use super::{attachment, begin_pass};
use crate::look::Sensor;
use crate::renderer::CameraView;

/// `Post` of post.wgsl.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(in crate::renderer) struct PostUniform {
    pub(in crate::renderer) intrinsics: [f32; 4],
    pub(in crate::renderer) scene_centre: [f32; 4],
    pub(in crate::renderer) distortion: [f32; 4],
    pub(in crate::renderer) sensor: [f32; 4],
    pub(in crate::renderer) counter: [u32; 4],
}

/// The post uniform of camera `cam` (number `n` of call `call`) whose principal point sits at
/// `scene_centre` in the rendered image.
pub(in crate::renderer) fn uniform(
    cam: &CameraView,
    scene_centre: [f64; 2],
    sensor: Option<&Sensor>,
    (call, n): (u32, usize),
) -> PostUniform {
    let seed = sensor.map_or(0, |s| s.seed);
    PostUniform {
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
        counter: [seed as u32, (seed >> 32) as u32, call, n as u32],
    }
}

/// Records `slot`'s post passes for `images`, where it has any.
pub(in crate::renderer) fn encode(
    encoder: &mut wgpu::CommandEncoder,
    p: &Pipelines,
    slot: &CameraSlot,
    images: Images,
) {
    let Some(post) = &slot.post else { return };
    let lens = slot.key.lens.is_some();
    let mut draw = |label, pipeline: Option<&wgpu::RenderPipeline>, colour: &[_]| {
        let Some(pipeline) = pipeline else { return };
        let mut pass = begin_pass(encoder, label, colour, None);
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &post.bind_group, &[]);
        pass.draw(0..3, 0..1);
    };
    let ids = attachment(&post.ids.view, None, wgpu::Color::TRANSPARENT);
    if images.colour {
        let colour = attachment(&post.colour.view, None, wgpu::Color::BLACK);
        draw("post", Some(&p.post[usize::from(lens)]), &[colour, ids]);
    } else if lens {
        draw("post ids", p.post_ids.as_ref(), &[ids]);
    }
    if let (true, Some(out)) = (
        images.depth,
        slot.depth.as_ref().and_then(|d| d.out.as_ref()),
    ) {
        let far = attachment(&out.view, None, wgpu::Color::TRANSPARENT);
        draw("post depth", p.post_depth.as_ref(), &[far]);
    }
}
