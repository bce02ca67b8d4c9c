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

/// The little-endian words of `bytes`.
fn words(bytes: &[u8]) -> impl Iterator<Item = u32> + '_ {
    bytes
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
}

/// Calls `each` on the first `h` rows of the mapped `buffer` — `row_bytes` of each `padded`-byte
/// row — then unmaps it.
fn rows(
    buffer: &wgpu::Buffer,
    (row_bytes, h, padded): (usize, usize, usize),
    mut each: impl FnMut(&[u8]),
) -> Result<(), RenderError> {
    {
        let data = buffer
            .slice(..)
            .get_mapped_range()
            .map_err(RenderError::MappedRange)?;
        for r in 0..h {
            each(&data[r * padded..r * padded + row_bytes]);
        }
    }
    buffer.unmap();
    Ok(())
}

/// Copies a slot's mapped readback buffers for `images` into `frame` (dropping the row
/// padding; the images not asked for left empty) and unmaps them.
pub(super) fn read(
    slot: &CameraSlot,
    images: Images,
    frame: &mut Frame,
) -> Result<(), RenderError> {
    let shape = (
        slot.key.width as usize * 4,
        slot.key.height as usize,
        slot.padded_row_bytes as usize,
    );
    frame.width = slot.key.width;
    frame.height = slot.key.height;
    frame.colour.clear();
    frame.ids.clear();
    frame.depth_m.clear();
    let [colour, ids, depth] = slot.outputs(images);
    if let Some((_, buffer)) = colour {
        rows(buffer, shape, |r| frame.colour.extend_from_slice(r))?;
    }
    if let Some((_, buffer)) = ids {
        rows(buffer, shape, |r| frame.ids.extend(words(r)))?;
    }
    if let Some((_, buffer)) = depth {
        rows(buffer, shape, |r| {
            frame.depth_m.extend(words(r).map(f32::from_bits))
        })?;
    }
    Ok(())
}
