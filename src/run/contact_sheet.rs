//! The contact sheet: a grid of a few rendered frames with what the vision found drawn on them —
//! a green box and cross on the detected target, a red frame where nothing was detected — so a
//! person sees at a glance that detection works. Collected while the run renders; the output
//! module encodes it.

use skytrack_render::Frame;
use skytrack_vision::detect::Detection;

const COLUMNS: usize = 4;
const ROWS: usize = 2;
const TILE_W: usize = 320;
const BORDER: usize = 4;

/// Collects the tiles while a run renders.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSheet {
    wanted: Vec<usize>,
    tiles: Vec<(usize, Vec<u8>, usize)>,
}

impl ContactSheet {
    /// A sheet of frames at up to eight evenly spaced steps of a run of `steps` steps.
    pub fn new(steps: usize) -> Self {
        let n = COLUMNS * ROWS;
        let mut wanted: Vec<usize> = (0..n)
            .map(|i| {
                if n > 1 {
                    i * steps.saturating_sub(1) / (n - 1)
                } else {
                    0
                }
            })
            .collect();
        wanted.dedup();
        Self {
            wanted,
            tiles: Vec::new(),
        }
    }

    /// Whether step `k` is one of the chosen steps (its frame needs colour).
    pub fn wants(&self, k: usize) -> bool {
        self.wanted.contains(&k)
    }

    /// Keeps step `k`'s frame (scaled to a tile, marked) if it is one of the chosen steps.
    pub fn offer(&mut self, k: usize, frame: &Frame, detection: Option<&Detection>) {
        if !self.wants(k) || frame.colour.is_empty() {
            return;
        }
        let (w, h) = (frame.width as usize, frame.height as usize);
        let scale = w as f64 / TILE_W as f64;
        let tile_h = ((h as f64 / scale).round() as usize).max(1);
        let mut tile = vec![0u8; TILE_W * tile_h * 3];
        for y in 0..tile_h {
            for x in 0..TILE_W {
                let (sx, sy) = (
                    ((x as f64 + 0.5) * scale) as usize,
                    ((y as f64 + 0.5) * scale) as usize,
                );
                let i = (sy.min(h - 1) * w + sx.min(w - 1)) * 4;
                tile[(y * TILE_W + x) * 3..(y * TILE_W + x) * 3 + 3]
                    .copy_from_slice(&frame.colour[i..i + 3]);
            }
        }
        let mut put = |x: i64, y: i64, c: [u8; 3]| {
            if (0..TILE_W as i64).contains(&x) && (0..tile_h as i64).contains(&y) {
                let i = (y as usize * TILE_W + x as usize) * 3;
                tile[i..i + 3].copy_from_slice(&c);
            }
        };
        match detection {
            Some(d) => {
                let green = [40, 255, 60];
                let s = |v: f64| (v / scale).round() as i64;
                let [u0, v0, u1, v1] = d.bbox.map(|b| b as f64);
                let (x0, y0, x1, y1) = (s(u0) - 2, s(v0) - 2, s(u1 + 1.0) + 2, s(v1 + 1.0) + 2);
                for x in x0..=x1 {
                    put(x, y0, green);
                    put(x, y1, green);
                }
                for y in y0..=y1 {
                    put(x0, y, green);
                    put(x1, y, green);
                }
                let (cx, cy) = (s(d.centroid[0]), s(d.centroid[1]));
                for o in -6..=6 {
                    put(cx + o, cy, green);
                    put(cx, cy + o, green);
                }
            }
            None => {
                let red = [230, 30, 30];
                for b in 0..3 {
                    for x in 0..TILE_W as i64 {
                        put(x, b, red);
                        put(x, tile_h as i64 - 1 - b, red);
                    }
                    for y in 0..tile_h as i64 {
                        put(b, y, red);
                        put(TILE_W as i64 - 1 - b, y, red);
                    }
                }
            }
        }
        self.tiles.push((k, tile, tile_h));
    }

    /// The sheet as an RGB8 image (width, height, pixels): tiles left to right, top to bottom,
    /// in step order, on white.
    pub fn image(&self) -> (u32, u32, Vec<u8>) {
        let tile_h = self.tiles.iter().map(|t| t.2).max().unwrap_or(1);
        let (sheet_w, sheet_h) = (
            COLUMNS * TILE_W + (COLUMNS + 1) * BORDER,
            ROWS * tile_h + (ROWS + 1) * BORDER,
        );
        let mut img = vec![255u8; sheet_w * sheet_h * 3];
        for (n, (_, tile, th)) in self.tiles.iter().enumerate().take(COLUMNS * ROWS) {
            let (ox, oy) = (
                BORDER + (n % COLUMNS) * (TILE_W + BORDER),
                BORDER + (n / COLUMNS) * (tile_h + BORDER),
            );
            for y in 0..*th {
                let src = &tile[y * TILE_W * 3..(y + 1) * TILE_W * 3];
                let dst = ((oy + y) * sheet_w + ox) * 3;
                img[dst..dst + TILE_W * 3].copy_from_slice(src);
            }
        }
        (sheet_w as u32, sheet_h as u32, img)
    }
}
