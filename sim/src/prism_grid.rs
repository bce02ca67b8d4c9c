//! Line of sight through prism buildings at city scale: a uniform grid over the prisms' ground
//! boxes, walked cell by cell along a segment's ground track (Amanatides and Woo's traversal)
//! from its lower end up, with the exact segment test of [`Prism::meets_segment`] for the
//! prisms of each cell. A cell is skipped when the segment is already above its tallest prism
//! there, and the walk stops once the segment rises above the tallest prism of the city — so a
//! ray from a camera down to a car tests the few buildings around the car, nearest first, and
//! stops at the first that blocks it. Exact in f64.

use crate::footprint::Prism;

/// Most cells the grid may have.
const MAX_CELLS: usize = 1 << 22;

/// The grid over a city's prisms.
#[derive(Debug, Clone, Default)]
pub struct PrismGrid {
    prisms: Vec<Prism>,
    /// [min east, min north] of the grid (m).
    origin: [f64; 2],
    cell_m: f64,
    cells: [usize; 2],
    /// Per cell: where its prisms start in `items` (one more entry than cells).
    starts: Vec<u32>,
    items: Vec<u32>,
    /// Per cell: the tallest of its prisms (m).
    tallest: Vec<f64>,
    /// The tallest prism of all (m).
    ceiling_m: f64,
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
            cells,
            ceiling_m: prisms.iter().map(|p| p.height_m).fold(0.0, f64::max),
            ..Self::default()
        };
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); cells[0] * cells[1]];
        for (i, b) in bounds.iter().enumerate() {
            let (x0, y0) = grid.cell_of(b[0], b[1]);
            let (x1, y1) = grid.cell_of(b[2], b[3]);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    lists[y * cells[0] + x].push(i as u32);
                }
            }
        }
        grid.starts.push(0);
        for list in &lists {
            grid.items.extend(list);
            grid.starts.push(grid.items.len() as u32);
            let tallest = list.iter().map(|&i| prisms[i as usize].height_m);
            grid.tallest.push(tallest.fold(f64::NEG_INFINITY, f64::max));
        }
        grid.prisms = prisms;
        grid
    }

    /// The prisms, in the order given.
    pub fn prisms(&self) -> &[Prism] {
        &self.prisms
    }

    /// The cell holding (x, y), clamped to the grid.
    fn cell_of(&self, x: f64, y: f64) -> (usize, usize) {
        let c = |v: f64, o: f64, n: usize| {
            (((v - o) / self.cell_m).floor().max(0.0) as usize).min(n - 1)
        };
        (
            c(x, self.origin[0], self.cells[0]),
            c(y, self.origin[1], self.cells[1]),
        )
    }

    /// Whether the segment `from` + t (`to` − `from`), 0 ≤ t ≤ `t_max`, meets a prism.
    pub fn blocks(&self, from: [f64; 3], to: [f64; 3], t_max: f64) -> bool {
        if self.prisms.is_empty() {
            return false;
        }
        let end = [0, 1, 2].map(|k| from[k] + t_max * (to[k] - from[k]));
        // Walk from the lower end up: the height only grows along the walk.
        let (low, high) = if end[2] <= from[2] {
            (end, from)
        } else {
            (from, end)
        };
        let d = [high[0] - low[0], high[1] - low[1], high[2] - low[2]];
        // The part of the ground track over the grid: s in [s0, s1].
        let (mut s0, mut s1) = (0.0_f64, 1.0_f64);
        let hi = [
            self.origin[0] + self.cells[0] as f64 * self.cell_m,
            self.origin[1] + self.cells[1] as f64 * self.cell_m,
        ];
        for k in 0..2 {
            if d[k].abs() < 1e-12 {
                if low[k] < self.origin[k] || low[k] > hi[k] {
                    return false;
                }
                continue;
            }
            let (a, b) = ((self.origin[k] - low[k]) / d[k], (hi[k] - low[k]) / d[k]);
            s0 = s0.max(a.min(b));
            s1 = s1.min(a.max(b));
        }
        if s0 > s1 {
            return false;
        }
        let at = |s: f64, k: usize| low[k] + s * d[k];
        let (mut x, mut y) = self.cell_of(at(s0, 0), at(s0, 1));
        // Per axis: the step, the s of the next cell boundary, and the s one cell takes.
        let axis = |k: usize, cell: usize| -> (isize, f64, f64) {
            if d[k].abs() < 1e-12 {
                return (0, f64::INFINITY, f64::INFINITY);
            }
            let step = if d[k] > 0.0 { 1 } else { -1 };
            let boundary =
                self.origin[k] + (cell as f64 + f64::from(u8::from(d[k] > 0.0))) * self.cell_m;
            ((step), (boundary - low[k]) / d[k], self.cell_m / d[k].abs())
        };
        let (step_x, mut next_x, delta_x) = axis(0, x);
        let (step_y, mut next_y, delta_y) = axis(1, y);
        let mut s = s0;
        // The last prisms tested (a prism spans a few cells): each is tested once per walk.
        let mut tested = [u32::MAX; 8];
        let mut slot = 0;
        loop {
            let z = low[2] + s * d[2];
            if z > self.ceiling_m {
                return false;
            }
            let cell = y * self.cells[0] + x;
            if z <= self.tallest[cell] {
                let items = &self.items[self.starts[cell] as usize..self.starts[cell + 1] as usize];
                for &i in items {
                    if tested.contains(&i) {
                        continue;
                    }
                    if self.prisms[i as usize].meets_segment(from, to, t_max) {
                        return true;
                    }
                    tested[slot] = i;
                    slot = (slot + 1) % tested.len();
                }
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
}
