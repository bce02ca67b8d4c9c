//! Finding the target in a frame.
//!
//! [`detect_id`] reads the renderer's exact per-object id image: every pixel carrying the target's
//! id counts. [`detect_colour`] works from the colour image alone, the way a real camera would:
//! pixels whose colour passes the target's colour test are grouped into 4-connected components
//! ([`colour_blobs`]); on its own, the largest one is the detection, and with other vehicles of
//! the target's colour about, `associate` picks among them. Either way a partly hidden target yields the centroid of
//! what is visible, shifted from the car's centre — a real effect that shows up downstream.

use nalgebra::Point2;

/// The target as seen in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Pixels belonging to the target.
    pub pixel_count: usize,
    /// Centroid (px), pixel centres at +0.5.
    pub centroid: Point2<f64>,
    /// Bounding box [u_min, v_min, u_max, v_max] in pixel indices (inclusive).
    pub bbox: [u32; 4],
}

struct Accumulator {
    n: usize,
    su: f64,
    sv: f64,
    bbox: [u32; 4],
}

impl Accumulator {
    fn new() -> Self {
        Self {
            n: 0,
            su: 0.0,
            sv: 0.0,
            bbox: [u32::MAX, u32::MAX, 0, 0],
        }
    }

    fn add(&mut self, u: u32, v: u32) {
        self.n += 1;
        self.su += u as f64 + 0.5;
        self.sv += v as f64 + 0.5;
        self.bbox = [
            self.bbox[0].min(u),
            self.bbox[1].min(v),
            self.bbox[2].max(u),
            self.bbox[3].max(v),
        ];
    }

    fn finish(self, min_pixels: usize) -> Option<Detection> {
        (self.n >= min_pixels.max(1)).then(|| Detection {
            pixel_count: self.n,
            centroid: Point2::new(self.su / self.n as f64, self.sv / self.n as f64),
            bbox: self.bbox,
        })
    }
}

/// The target's pixels in an id image (row-major, `width` per row); `None` below `min_pixels`.
/// A branch-free pass over each row (which the compiler vectorises) finds the rows the target is
/// in; only those are walked pixel by pixel, in row-major order, so the sums are the same.
pub fn detect_id(ids: &[u32], width: u32, target_id: u32, min_pixels: usize) -> Option<Detection> {
    let mut acc = Accumulator::new();
    for (v, row) in ids.chunks(width.max(1) as usize).enumerate() {
        if !row.iter().fold(false, |seen, &id| seen | (id == target_id)) {
            continue;
        }
        for (u, &id) in row.iter().enumerate() {
            if id == target_id {
                acc.add(u as u32, v as u32);
            }
        }
    }
    acc.finish(min_pixels)
}

/// A colour test for the target: red clearly above green and blue, and bright enough.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColourTest {
    /// Smallest red value (0–255).
    pub min_red: u8,
    /// Red must exceed `ratio` × green and `ratio` × blue.
    pub ratio: f32,
}

impl Default for ColourTest {
    /// Matches the simulator's red vehicles under its lighting, and not the grey ground, the beige
    /// buildings or the blue sky.
    fn default() -> Self {
        Self {
            min_red: 80,
            ratio: 2.5,
        }
    }
}

impl ColourTest {
    fn matches(&self, px: &[u8]) -> bool {
        let (r, g, b) = (px[0] as f32, px[1] as f32, px[2] as f32);
        px[0] >= self.min_red && r > self.ratio * g && r > self.ratio * b
    }
}

/// One 4-connected region of target-coloured pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct ColourBlob {
    /// Its size, centroid and bounds.
    pub detection: Detection,
    /// Its pixels (row-major indices).
    pub pixels: Vec<usize>,
}

/// Every 4-connected region of target-coloured pixels in an RGBA8 image with at least
/// `min_pixels` pixels, largest first (ties: first found in row-major order first).
pub fn colour_blobs(
    rgba: &[u8],
    width: u32,
    height: u32,
    test: &ColourTest,
    min_pixels: usize,
) -> Vec<ColourBlob> {
    let (w, h) = (width as usize, height as usize);
    let n = w * h;
    if rgba.len() < n * 4 {
        return Vec::new();
    }
    let mut mask: Vec<bool> = (0..n)
        .map(|i| test.matches(&rgba[i * 4..i * 4 + 4]))
        .collect();
    let mut blobs = Vec::new();
    let mut stack = Vec::new();
    for start in 0..n {
        if !mask[start] {
            continue;
        }
        mask[start] = false;
        stack.push(start);
        let mut acc = Accumulator::new();
        let mut pixels = Vec::new();
        while let Some(i) = stack.pop() {
            let (u, v) = (i % w, i / w);
            acc.add(u as u32, v as u32);
            pixels.push(i);
            let mut visit = |j: usize| {
                if mask[j] {
                    mask[j] = false;
                    stack.push(j);
                }
            };
            if u > 0 {
                visit(i - 1);
            }
            if u + 1 < w {
                visit(i + 1);
            }
            if v > 0 {
                visit(i - w);
            }
            if v + 1 < h {
                visit(i + w);
            }
        }
        if let Some(detection) = acc.finish(min_pixels) {
            pixels.sort_unstable();
            blobs.push(ColourBlob { detection, pixels });
        }
    }
    // Stable: equal sizes keep their row-major order.
    blobs.sort_by_key(|b| std::cmp::Reverse(b.detection.pixel_count));
    blobs
}

/// The largest 4-connected region of target-coloured pixels in an RGBA8 image; `None` below
/// `min_pixels`.
pub fn detect_colour(
    rgba: &[u8],
    width: u32,
    height: u32,
    test: &ColourTest,
    min_pixels: usize,
) -> Option<Detection> {
    colour_blobs(rgba, width, height, test, min_pixels)
        .into_iter()
        .next()
        .map(|b| b.detection)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn id_detection_by_hand() {
        // A 4 × 3 image with the target (7) on pixels (1,0), (2,0), (2,1).
        let ids = [0, 7, 7, 0, 1, 1, 7, 1, 1, 1, 1, 1];
        let d = detect_id(&ids, 4, 7, 1).unwrap();
        assert_eq!(d.pixel_count, 3);
        assert!(
            (d.centroid - Point2::new((1.5 + 2.5 + 2.5) / 3.0, (0.5 + 0.5 + 1.5) / 3.0)).norm()
                < 1e-12
        );
        assert_eq!(d.bbox, [1, 0, 2, 1]);
        assert!(detect_id(&ids, 4, 7, 4).is_none(), "below the threshold");
        assert!(detect_id(&ids, 4, 9, 1).is_none());
    }

    #[test]
    fn skipping_rows_without_the_target_gives_the_pixel_by_pixel_detection() {
        // Every pixel tested in row-major order, as the definition reads.
        let by_pixel = |ids: &[u32], width: u32, target: u32| {
            let mut acc = Accumulator::new();
            for (i, &id) in ids.iter().enumerate() {
                if id == target {
                    acc.add(i as u32 % width, i as u32 / width);
                }
            }
            acc.finish(1)
        };
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut detected = 0;
        for _ in 0..200 {
            let (w, h) = (1 + next() % 70, 1 + next() % 50);
            // Sparse targets (2) in a few rows among ground (1) and other ids (3).
            let rows_with_target = next();
            let ids: Vec<u32> = (0..w * h)
                .map(|i| match next() % 8 {
                    0 if rows_with_target >> ((i / w) % 64) & 1 == 1 => 2,
                    1 => 3,
                    _ => 1,
                })
                .collect();
            let (w, found) = (w as u32, detect_id(&ids, w as u32, 2, 1));
            // Bit for bit: the same additions in the same order.
            assert_eq!(found, by_pixel(&ids, w, 2), "{w} px wide");
            detected += usize::from(found.is_some());
        }
        assert!(
            detected > 150,
            "only {detected} of 200 images hold the target"
        );
    }

    #[test]
    fn colour_detection_keeps_the_largest_red_component() {
        let (w, h) = (10u32, 6u32);
        let mut img = vec![0u8; (w * h * 4) as usize];
        for px in img.chunks_exact_mut(4) {
            px.copy_from_slice(&[128, 140, 128, 255]); // ground grey
        }
        let mut paint = |u: u32, v: u32, c: [u8; 4]| {
            let i = ((v * w + u) * 4) as usize;
            img[i..i + 4].copy_from_slice(&c);
        };
        // A 3 × 2 car and a lone red pixel elsewhere.
        for (u, v) in [(2, 2), (3, 2), (4, 2), (2, 3), (3, 3), (4, 3)] {
            paint(u, v, [200, 25, 20, 255]);
        }
        paint(8, 5, [210, 30, 20, 255]);
        // Beige building and sky pixels are not the target.
        paint(0, 0, [204, 194, 178, 255]);
        paint(1, 0, [158, 191, 230, 255]);
        let d = detect_colour(&img, w, h, &ColourTest::default(), 2).unwrap();
        assert_eq!(d.pixel_count, 6);
        assert!((d.centroid - Point2::new(3.5, 3.0)).norm() < 1e-12);
        assert_eq!(d.bbox, [2, 2, 4, 3]);
        // Every blob, largest first, with its pixels; the lone pixel falls below 2.
        let blobs = colour_blobs(&img, w, h, &ColourTest::default(), 1);
        assert_eq!(blobs.len(), 2);
        assert_eq!(blobs[0].detection, d);
        assert_eq!(blobs[0].pixels, [22, 23, 24, 32, 33, 34]);
        assert_eq!(blobs[1].pixels, [58]);
        assert_eq!(colour_blobs(&img, w, h, &ColourTest::default(), 2).len(), 1);
    }
}
