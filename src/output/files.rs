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

/// An uncompressed little-endian baseline TIFF of one 32-bit float channel (SampleFormat 3,
/// one strip): `width` × `height` samples, row-major from the top-left. OpenCV
/// (`IMREAD_UNCHANGED`), tifffile and Pillow read it as float32.
pub fn encode_float_tiff(width: u32, height: u32, samples: &[f32]) -> Vec<u8> {
    const SHORT: u16 = 3;
    const LONG: u16 = 4;
    // Header (8 bytes), the IFD (entry count, 10 entries, next-IFD offset), 2 bytes of padding
    // so that the samples start 4-byte aligned.
    const ENTRIES: u16 = 10;
    let data_offset = 8 + 2 + 12 * u32::from(ENTRIES) + 4 + 2;
    let bytes = 4 * width * height;
    let entries: [(u16, u16, u32); ENTRIES as usize] = [
        (256, LONG, width),       // ImageWidth
        (257, LONG, height),      // ImageLength
        (258, SHORT, 32),         // BitsPerSample
        (259, SHORT, 1),          // Compression: none
        (262, SHORT, 1),          // PhotometricInterpretation: BlackIsZero
        (273, LONG, data_offset), // StripOffsets
        (277, SHORT, 1),          // SamplesPerPixel
        (278, LONG, height),      // RowsPerStrip
        (279, LONG, bytes),       // StripByteCounts
        (339, SHORT, 3),          // SampleFormat: IEEE float
    ];
    let mut out = Vec::with_capacity(data_offset as usize + bytes as usize);
    out.extend_from_slice(b"II");
    out.extend_from_slice(&42u16.to_le_bytes());
    out.extend_from_slice(&8u32.to_le_bytes());
    out.extend_from_slice(&ENTRIES.to_le_bytes());
    for (tag, kind, value) in entries {
        out.extend_from_slice(&tag.to_le_bytes());
        out.extend_from_slice(&kind.to_le_bytes());
        out.extend_from_slice(&1u32.to_le_bytes());
        // A SHORT value sits in the first two bytes of the field.
        out.extend_from_slice(&value.to_le_bytes());
    }
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&[0, 0]);
    for v in samples {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_float_tiff_has_its_samples_where_its_strip_offset_says() {
        let samples = [0.5f32, 1.0, f32::INFINITY, -2.0, 3.25, 1e-3];
        let tiff = encode_float_tiff(3, 2, &samples);
        let u16_at = |i: usize| u16::from_le_bytes([tiff[i], tiff[i + 1]]);
        let u32_at =
            |i: usize| u32::from_le_bytes([tiff[i], tiff[i + 1], tiff[i + 2], tiff[i + 3]]);
        assert_eq!(&tiff[..4], b"II\x2a\x00");
        let ifd = u32_at(4) as usize;
        let n = usize::from(u16_at(ifd));
        let field = |tag: u16| {
            (0..n)
                .map(|k| ifd + 2 + 12 * k)
                .find(|&e| u16_at(e) == tag)
                .map(|e| {
                    if u16_at(e + 2) == 3 {
                        u32::from(u16_at(e + 8))
                    } else {
                        u32_at(e + 8)
                    }
                })
        };
        assert_eq!((field(256), field(257)), (Some(3), Some(2)));
        assert_eq!(
            (field(258), field(339), field(259)),
            (Some(32), Some(3), Some(1))
        );
        let start = field(273).unwrap() as usize;
        assert_eq!(start % 4, 0);
        assert_eq!(field(279), Some(24));
        assert_eq!(tiff.len(), start + 24);
        let back: Vec<f32> = tiff[start..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        assert_eq!(back, samples);
    }
}
