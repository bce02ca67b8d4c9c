//! Line of sight through prism buildings at city scale: a uniform grid over the prisms' ground
//! boxes, walked cell by cell along a segment's ground track (Amanatides and Woo's traversal)
//! from its lower end up. A cell is skipped when the segment is already above its tallest prism
//! there, and the walk stops once the segment rises above the tallest prism of the city — so a
//! ray from a camera down to a car tests the few buildings around the car, nearest first, and
//! stops at the first that blocks it.
//!
//! Each cell keeps its prisms' boxes inline (in f32, rounded outwards past a margin), so a walk
//! reads one run of memory per cell and rejects most prisms by a slab test on their box. Only a
//! prism whose box the segment meets gets the exact f64 test of [`Prism::meets_segment`]; the box
//! test is conservative, so the answer is that exact test's. The grid tests its own flat copy
//! of the prisms — their heights and bounds in one list, every vertex in another — ordered by
//! cell, so that neighbouring buildings are near each other in memory and a prism's vertices
//! are one read away from its box: a random ray over a large city otherwise waits on the cache
//! more than it computes.

use nalgebra::Vector2;

use crate::footprint::{Prism, Region};

/// Most cells the grid may have.
const MAX_CELLS: usize = 1 << 22;
/// How far past its bounds a prism is entered into cells and widened in its box (m): far more
/// than the rounding of the walk and of the box test.
const BOX_MARGIN_M: f64 = 1e-6;

/// A prism's bounding box as a cell keeps it: [min east, min north, max east, max north, top]
/// (m; the bottom is the ground, less the margin), rounded outwards, and the prism's index.
#[derive(Debug, Clone, Copy)]
struct PrismBox {
    bounds_m: [f32; 5],
    prism: u32,
}

impl PrismBox {
    fn new(prism: &Prism, index: usize) -> Self {
        let b = prism.footprint.bounds();
        let below = |v: f64| {
            let f = (v - BOX_MARGIN_M) as f32;
            if f64::from(f) > v - BOX_MARGIN_M {
                f.next_down()
            } else {
                f
            }
        };
        let above = |v: f64| {
            let f = (v + BOX_MARGIN_M) as f32;
            if f64::from(f) < v + BOX_MARGIN_M {
                f.next_up()
            } else {
                f
            }
        };
        Self {
            bounds_m: [
                below(b[0]),
                below(b[1]),
                above(b[2]),
                above(b[3]),
                above(prism.height_m),
            ],
            prism: index as u32,
        }
    }
}

/// A prism as the walk keeps it: its exact height and bounds, and where its rings lie.
#[derive(Debug, Clone, Copy)]
struct Shape {
    /// [min east, min north, max east, max north] (m).
    bounds_m: [f64; 4],
    height_m: f64,
    /// The outer ring's vertices in the grid's `vertices`: [start, end).
    outer: [u32; 2],
    /// Its holes' spans in the grid's `holes`: [start, end).
    holes: [u32; 2],
}

/// A cell: where its boxes start in the grid's list, and the top of the tallest (m).
#[derive(Debug, Clone, Copy)]
struct Cell {
    start: u32,
    tallest_m: f32,
}

/// The grid over a city's prisms.
#[derive(Debug, Clone, Default)]
pub struct PrismGrid {
    /// The prisms in the order given.
    prisms: Vec<Prism>,
    /// The same, flat, row by row of the cells their centres are in; boxes point into this.
    shapes: Vec<Shape>,
    /// Every ring's vertices, prism after prism in the order of `shapes`.
    vertices: Vec<Vector2<f64>>,
    /// Each hole's vertices in `vertices`: [start, end).
    holes: Vec<[u32; 2]>,
    /// [min east, min north] of the grid (m).
    origin: [f64; 2],
    cell_m: f64,
    /// 1 / `cell_m` (1/m).
    per_cell_m: f64,
    cells: [usize; 2],
    /// Row by row, one more than there are cells (the last marks the end of `boxes`).
    cell_list: Vec<Cell>,
    boxes: Vec<PrismBox>,
    /// The tallest prism of all (m).
    ceiling_m: f64,
}

/// The segment `low` + s `d`, 0 ≤ s ≤ 1, with 1 / `d` per axis (finite where `d` is 0).
struct Walk {
    low: [f64; 3],
    d: [f64; 3],
    per_d: [f64; 3],
}

impl Walk {
    fn new(low: [f64; 3], high: [f64; 3]) -> Self {
        let d = [0, 1, 2].map(|k| high[k] - low[k]);
        // A tiny stand-in for 0 keeps 0 × 1/d finite (a segment in a box's face touches it).
        let per_d = d.map(|v| 1.0 / if v.abs() < 1e-300 { 1e-300 } else { v });
        Self { low, d, per_d }
    }

    fn at(&self, s: f64, k: usize) -> f64 {
        self.low[k] + s * self.d[k]
    }

    /// Whether the segment meets the box (the slab test): conservative, as the box is widened.
    fn meets_box(&self, b: &[f32; 5]) -> bool {
        let lo = [f64::from(b[0]), f64::from(b[1]), -BOX_MARGIN_M];
        let hi = [f64::from(b[2]), f64::from(b[3]), f64::from(b[4])];
        let (mut s0, mut s1) = (0.0_f64, 1.0_f64);
        for k in 0..3 {
            let (a, b) = (
                (lo[k] - self.low[k]) * self.per_d[k],
                (hi[k] - self.low[k]) * self.per_d[k],
            );
            s0 = s0.max(a.min(b));
            s1 = s1.min(a.max(b));
        }
        s0 <= s1
    }
}

impl PrismGrid {
    /// The grid over `prisms`, its cells about the mean footprint's side.
    pub fn new(prisms: Vec<Prism>) -> Self {
        if prisms.is_empty() {
            return Self::default();
        }
        let bounds: Vec<[f64; 4]> = prisms.iter().map(|p| p.footprint.bounds()).collect();
        let all = bounds.iter().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |a, b| {
                [
                    a[0].min(b[0]),
                    a[1].min(b[1]),
                    a[2].max(b[2]),
                    a[3].max(b[3]),
                ]
            },
        );
        let (width, height) = ((all[2] - all[0]).max(1e-3), (all[3] - all[1]).max(1e-3));
        let mean_side = bounds
            .iter()
            .map(|b| (b[2] - b[0]).max(b[3] - b[1]))
            .sum::<f64>()
            / bounds.len() as f64;
        let fewest = (width * height / MAX_CELLS as f64).sqrt();
        let cell_m = mean_side.max(fewest).max(0.5);
        let cells = [
            ((width / cell_m).floor() as usize + 1).max(1),
            ((height / cell_m).floor() as usize + 1).max(1),
        ];
        let mut grid = Self {
            origin: [all[0], all[1]],
            cell_m,
            per_cell_m: 1.0 / cell_m,
            cells,
            ceiling_m: prisms.iter().map(|p| p.height_m).fold(0.0, f64::max),
            ..Self::default()
        };
        // The walk's copy of the prisms in row-major order of their cells, so that neighbours
        // are near each other in memory too.
        let mut order: Vec<usize> = (0..prisms.len()).collect();
        order.sort_by_key(|&i| {
            let b = bounds[i];
            let (x, y) = grid.cell_of((b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0);
            (y, x)
        });
        let mut lists: Vec<Vec<PrismBox>> = vec![Vec::new(); cells[0] * cells[1]];
        // Each prism goes into every cell its widened bounds meet, so that a segment passing
        // within rounding of a cell corner still finds it.
        for (i, prism) in order.iter().map(|&i| &prisms[i]).enumerate() {
            grid.keep_shape(prism);
            let b = prism.footprint.bounds();
            let (x0, y0) = grid.cell_of(b[0] - BOX_MARGIN_M, b[1] - BOX_MARGIN_M);
            let (x1, y1) = grid.cell_of(b[2] + BOX_MARGIN_M, b[3] + BOX_MARGIN_M);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    lists[y * cells[0] + x].push(PrismBox::new(prism, i));
                }
            }
        }
        for list in &lists {
            let tallest = list.iter().map(|b| b.bounds_m[4]);
            grid.cell_list.push(Cell {
                start: grid.boxes.len() as u32,
                tallest_m: tallest.fold(f32::NEG_INFINITY, f32::max),
            });
            grid.boxes.extend(list);
        }
        grid.cell_list.push(Cell {
            start: grid.boxes.len() as u32,
            tallest_m: f32::NEG_INFINITY,
        });
        grid.prisms = prisms;
        grid
    }

    /// Appends `prism` to the walk's flat copy.
    fn keep_shape(&mut self, prism: &Prism) {
        let mut span = |ring: &[Vector2<f64>]| {
            let start = self.vertices.len() as u32;
            self.vertices.extend_from_slice(ring);
            [start, self.vertices.len() as u32]
        };
        let outer = span(prism.footprint.outer());
        let holes: Vec<[u32; 2]> = prism.footprint.holes().iter().map(|h| span(h)).collect();
        let start = self.holes.len() as u32;
        self.holes.extend(holes);
        self.shapes.push(Shape {
            bounds_m: prism.footprint.bounds(),
            height_m: prism.height_m,
            outer,
            holes: [start, self.holes.len() as u32],
        });
    }

    /// Whether the walk's prism `i` meets the segment, by the exact test of
    /// [`Prism::meets_segment`].
    fn shape_meets_segment(&self, i: usize, (from, to, t_max): ([f64; 3], [f64; 3], f64)) -> bool {
        let shape = &self.shapes[i];
        let ring = |[start, end]: [u32; 2]| &self.vertices[start as usize..end as usize];
        let holes = &self.holes[shape.holes[0] as usize..shape.holes[1] as usize];
        Region {
            outer: ring(shape.outer),
            holes: holes.iter().map(|&h| ring(h)),
            bounds: shape.bounds_m,
        }
        .prism_meets_segment(shape.height_m, from, to, t_max)
    }

    /// The prisms, in the order given.
    pub fn prisms(&self) -> &[Prism] {
        &self.prisms
    }

    /// The cell holding (x, y), clamped to the grid. Truncating a non-negative value is its
    /// floor, without a call to `floor` on targets lacking SSE4.1.
    fn cell_of(&self, x: f64, y: f64) -> (usize, usize) {
        let c =
            |v: f64, o: f64, n: usize| (((v - o) * self.per_cell_m).max(0.0) as usize).min(n - 1);
        (
            c(x, self.origin[0], self.cells[0]),
            c(y, self.origin[1], self.cells[1]),
        )
    }

    /// The part s in [s0, s1] of the walk, within 0 ≤ s ≤ 1, whose ground track is over the
    /// grid, or `None` where it misses it.
    fn over_grid(&self, walk: &Walk) -> Option<(f64, f64)> {
        let (mut s0, mut s1) = (0.0_f64, 1.0_f64);
        for k in 0..2 {
            let hi = self.origin[k] + self.cells[k] as f64 * self.cell_m;
            let (low, high) = (walk.low[k], walk.at(1.0, k));
            if low.min(high) >= self.origin[k] && low.max(high) <= hi {
                continue;
            }
            if walk.d[k].abs() < 1e-12 {
                if low < self.origin[k] || low > hi {
                    return None;
                }
                continue;
            }
            let (a, b) = ((self.origin[k] - low) / walk.d[k], (hi - low) / walk.d[k]);
            s0 = s0.max(a.min(b));
            s1 = s1.min(a.max(b));
        }
        (s0 <= s1).then_some((s0, s1))
    }

    /// Whether a prism of `cell` not among the `tested` ones blocks the segment `from` +
    /// t (`to` − `from`), 0 ≤ t ≤ `t_max`; those tested join `tested` (a ring of the last few).
    fn cell_blocks(
        &self,
        cell: usize,
        walk: &Walk,
        segment: ([f64; 3], [f64; 3], f64),
        tested: &mut ([u32; 8], usize),
    ) -> bool {
        let boxes = &self.boxes
            [self.cell_list[cell].start as usize..self.cell_list[cell + 1].start as usize];
        for b in boxes {
            if tested.0.contains(&b.prism) || !walk.meets_box(&b.bounds_m) {
                continue;
            }
            if self.shape_meets_segment(b.prism as usize, segment) {
                return true;
            }
            tested.0[tested.1] = b.prism;
            tested.1 = (tested.1 + 1) % tested.0.len();
        }
        false
    }

    /// Whether the segment `from` + t (`to` − `from`), 0 ≤ t ≤ `t_max`, meets a prism.
    pub fn blocks(&self, from: [f64; 3], to: [f64; 3], t_max: f64) -> bool {
        if self.prisms.is_empty() {
            return false;
        }
        let end = [0, 1, 2].map(|k| from[k] + t_max * (to[k] - from[k]));
        // Walk from the lower end up: the height only grows along the walk.
        let walk = if end[2] <= from[2] {
            Walk::new(end, from)
        } else {
            Walk::new(from, end)
        };
        if walk.low[2] > self.ceiling_m {
            return false;
        }
        let Some((s0, s1)) = self.over_grid(&walk) else {
            return false;
        };
        let (mut x, mut y) = self.cell_of(walk.at(s0, 0), walk.at(s0, 1));
        // Per axis: the step, the s of the next cell boundary, and the s one cell takes.
        let axis = |k: usize, cell: usize| -> (isize, f64, f64) {
            if walk.d[k].abs() < 1e-12 {
                return (0, f64::INFINITY, f64::INFINITY);
            }
            let step = if walk.d[k] > 0.0 { 1 } else { -1 };
            let boundary =
                self.origin[k] + (cell as f64 + f64::from(u8::from(walk.d[k] > 0.0))) * self.cell_m;
            (
                step,
                (boundary - walk.low[k]) * walk.per_d[k],
                self.cell_m * walk.per_d[k].abs(),
            )
        };
        let (step_x, mut next_x, delta_x) = axis(0, x);
        let (step_y, mut next_y, delta_y) = axis(1, y);
        let mut s = s0;
        // The last prisms tested (a prism spans a few cells): each is tested once per walk.
        let mut tested = ([u32::MAX; 8], 0);
        loop {
            let z = walk.at(s, 2);
            if z > self.ceiling_m {
                return false;
            }
            let cell = y * self.cells[0] + x;
            if z <= f64::from(self.cell_list[cell].tallest_m)
                && self.cell_blocks(cell, &walk, (from, to, t_max), &mut tested)
            {
                return true;
            }
            s = next_x.min(next_y);
            if s > s1 {
                return false;
            }
            if next_x <= next_y {
                next_x += delta_x;
                match x.checked_add_signed(step_x) {
                    Some(n) if n < self.cells[0] => x = n,
                    _ => return false,
                }
            } else {
                next_y += delta_y;
                match y.checked_add_signed(step_y) {
                    Some(n) if n < self.cells[1] => y = n,
                    _ => return false,
                }
            }
        }
    }
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::footprint::Footprint;
    use rand::{RngExt, SeedableRng, rngs::StdRng};

    /// A 40 × 40 grid of random quadrilaterals (convex and not) of random heights.
    fn city(rng: &mut StdRng) -> Vec<Prism> {
        let mut out = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let (x, y) = (i as f64 * 25.0, j as f64 * 25.0);
                let r = |rng: &mut StdRng| rng.random_range(2.0..10.0);
                let ring = [
                    [x - r(rng), y - r(rng)],
                    [x + r(rng), y - r(rng)],
                    [x + r(rng) * 0.3, y],
                    [x + r(rng), y + r(rng)],
                    [x - r(rng), y + r(rng)],
                ];
                out.push(Prism {
                    footprint: Footprint::new(&ring, &[]).unwrap(),
                    height_m: rng.random_range(3.0..60.0),
                });
            }
        }
        out
    }

    #[test]
    fn the_grid_answers_as_testing_every_prism() {
        let mut rng = StdRng::seed_from_u64(5);
        let prisms = city(&mut rng);
        let grid = PrismGrid::new(prisms.clone());
        let mut blocked = 0;
        for _ in 0..20_000 {
            let a = [
                rng.random_range(-50.0..1050.0),
                rng.random_range(-50.0..1050.0),
                rng.random_range(0.0..120.0),
            ];
            let b = [
                a[0] + rng.random_range(-200.0..200.0),
                a[1] + rng.random_range(-200.0..200.0),
                rng.random_range(0.0..5.0),
            ];
            let brute = prisms.iter().any(|p| p.meets_segment(a, b, 1.0));
            assert_eq!(grid.blocks(a, b, 1.0), brute, "{a:?} → {b:?}");
            blocked += usize::from(brute);
        }
        // Both outcomes are exercised.
        assert!((2_000..18_000).contains(&blocked), "{blocked}");
        // Axis-parallel segments (infinite inverse directions).
        for p in &prisms[..50] {
            let b = p.footprint.bounds();
            let c = [(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0];
            assert!(
                grid.blocks([c[0], c[1], 200.0], [c[0], c[1], 0.0], 1.0)
                    == prisms.iter().any(|q| q.meets_segment(
                        [c[0], c[1], 200.0],
                        [c[0], c[1], 0.0],
                        1.0
                    ))
            );
        }
    }

    /// Segments that only touch a prism — along the line of its bounds, or level with its roof
    /// — where the boxes' margin must keep the exact test's answer (touching counts).
    #[test]
    fn touching_segments_are_found_as_by_the_exact_test() {
        let mut rng = StdRng::seed_from_u64(9);
        let prisms = city(&mut rng);
        let grid = PrismGrid::new(prisms.clone());
        let brute = |a: [f64; 3], b: [f64; 3]| prisms.iter().any(|p| p.meets_segment(a, b, 1.0));
        let mut touching = 0;
        for p in prisms.iter().step_by(7) {
            let b = p.footprint.bounds();
            let (h, mid) = (p.height_m, (b[1] + b[3]) / 2.0);
            let segments = [
                // Along the southern line of its bounds, low: it meets the southernmost vertex.
                ([b[0] - 3.0, b[1], 1.0], [b[2] + 3.0, b[1], 1.0]),
                // Along its western line, sloping.
                ([b[0], b[1] - 3.0, 0.5], [b[0], b[3] + 3.0, 2.0]),
                // Level with its roof, across it.
                ([b[0] - 3.0, mid, h], [b[2] + 3.0, mid, h]),
                // Down onto its roof's level from above, ending there.
                (
                    [(b[0] + b[2]) / 2.0, mid, h + 30.0],
                    [(b[0] + b[2]) / 2.0, mid, h],
                ),
            ];
            for (a, e) in segments {
                let expected = brute(a, e);
                assert_eq!(grid.blocks(a, e, 1.0), expected, "{a:?} → {e:?}");
                touching += usize::from(expected);
            }
        }
        assert!(touching > 100, "{touching}");
    }
}
