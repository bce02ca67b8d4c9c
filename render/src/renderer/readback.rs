//! Readback: the copies of a slot's output images into its mappable buffers, the mapping of
//! every buffer of a call together (each result checked before its bytes are read), and the
//! unpadding of the rows into a [`Frame`].

use std::sync::{Arc, Condvar, Mutex};

use super::Images;
use super::scene::Frame;
use super::targets::CameraSlot;
use crate::error::RenderError;

/// What each readback's `map_async` callback reported (`None`: not called yet).
type MapResults = Arc<(
    Mutex<Vec<Option<Result<(), wgpu::BufferAsyncError>>>>,
    Condvar,
)>;

/// How long a readback may take to be reported after the device went idle. Another thread
/// polling the same device may run this thread's callbacks, a moment after this thread's own
/// poll returned.
const MAP_REPORT_WAIT: std::time::Duration = std::time::Duration::from_secs(60);

/// Records the copies of `slot`'s outputs for `images` into its readback buffers.
pub(super) fn encode_copies(encoder: &mut wgpu::CommandEncoder, slot: &CameraSlot, images: Images) {
    let size = wgpu::Extent3d {
        width: slot.key.width,
        height: slot.key.height,
        depth_or_array_layers: 1,
    };
    for (texture, buffer) in slot.outputs(images).into_iter().flatten() {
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

/// Maps the readback buffers of `slots` for `images` (after their copies were submitted) and
/// waits until every mapping is reported — by this thread's poll, or by another thread's on a
/// shared device.
pub(super) fn map(
    device: &wgpu::Device,
    slots: &[&CameraSlot],
    images: Images,
) -> Result<(), RenderError> {
    let buffers: Vec<&wgpu::Buffer> = slots
        .iter()
        .flat_map(|s| s.outputs(images).into_iter().flatten().map(|(_, b)| b))
        .collect();
    // Each callback reports its result into `mapped` and wakes the waiter.
    let mapped: MapResults = Arc::new((Mutex::new(vec![None; buffers.len()]), Condvar::new()));
    for (n, b) in buffers.iter().enumerate() {
        let mapped = Arc::clone(&mapped);
        b.slice(..).map_async(wgpu::MapMode::Read, move |result| {
            let (lock, reported) = &*mapped;
            if let Ok(mut m) = lock.lock() {
                m[n] = Some(result);
            }
            reported.notify_all();
        });
    }
    device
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

/// `bytes` as the words they hold, in place, where the host is little-endian and they are
/// aligned.
fn as_words(bytes: &[u8]) -> Option<&[u32]> {
    bytemuck::try_cast_slice(bytes)
        .ok()
        .filter(|_| cfg!(target_endian = "little"))
}

/// Copies a slot's mapped readback buffers for `images` into `frame` (dropping the row
/// padding; the images not asked for left empty) and unmaps them.
pub(super) fn read(
    slot: &CameraSlot,
    images: Images,
    frame: &mut Frame,
) -> Result<(), RenderError> {
    let (w, h, row) = (
        slot.key.width as usize,
        slot.key.height as usize,
        slot.padded_row_bytes as usize,
    );
    frame.width = slot.key.width;
    frame.height = slot.key.height;
    frame.colour.clear();
    frame.ids.clear();
    frame.depth_m.clear();
    let word = |c: &[u8]| [c[0], c[1], c[2], c[3]];
    // Rows start 256-byte aligned in a mapping aligned to at least 8 bytes: on a little-endian
    // host the words are cast in place, otherwise decoded one by one.
    let [colour, ids, depth] = slot.outputs(images);
    for (k, output) in [colour, ids, depth].into_iter().enumerate() {
        let Some((_, buffer)) = output else { continue };
        {
            let data = buffer
                .slice(..)
                .get_mapped_range()
                .map_err(RenderError::MappedRange)?;
            for r in 0..h {
                let bytes = &data[r * row..r * row + w * 4];
                match k {
                    0 => frame.colour.extend_from_slice(bytes),
                    1 => match as_words(bytes) {
                        Some(words) => frame.ids.extend_from_slice(words),
                        None => frame
                            .ids
                            .extend(bytes.chunks_exact(4).map(|c| u32::from_le_bytes(word(c)))),
                    },
                    _ => match as_words(bytes) {
                        Some(words) => frame
                            .depth_m
                            .extend(words.iter().map(|&w| f32::from_bits(w))),
                        None => frame
                            .depth_m
                            .extend(bytes.chunks_exact(4).map(|c| f32::from_le_bytes(word(c)))),
                    },
                }
            }
        }
        buffer.unmap();
    }
    Ok(())
}
