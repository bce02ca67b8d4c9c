//! Writing a file so that only complete files ever exist ([`write_atomic`]), and PNG encoding.

use std::fs;
use std::io::Write;
use std::path::Path;

use super::error::OutputError;

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename; on any
/// failure the temporary file is removed, so only complete files ever exist.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(path.file_name().unwrap_or_default());
    tmp_name.push(".tmp");
    let tmp = path.with_file_name(tmp_name);
    let written = fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(bytes).and_then(|()| f.flush()))
        .and_then(|()| fs::rename(&tmp, path));
    written.map_err(|source| {
        let _ = fs::remove_file(&tmp);
        OutputError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Encodes an 8-bit RGB image as PNG (fast compression).
pub fn encode_rgb_png(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[u8],
) -> Result<Vec<u8>, OutputError> {
    encode_png(path, width, height, rgb, image::ExtendedColorType::Rgb8)
}

/// Encodes an image as PNG with the fast setting (~0.8 ms at 640×480; docs/design.md, "Rendering
/// on a CPU").
pub fn encode_png(
    path: &Path,
    width: u32,
    height: u32,
    bytes: &[u8],
    colour: image::ExtendedColorType,
) -> Result<Vec<u8>, OutputError> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut png = Vec::new();
    PngEncoder::new_with_quality(&mut png, CompressionType::Fast, FilterType::Adaptive)
        .write_image(bytes, width, height, colour)
        .map_err(|source| OutputError::Encode {
            path: path.to_path_buf(),
            source,
        })?;
    Ok(png)
}
