//! Buildings of any footprint: a simple polygon with holes (courtyards), extruded from the
//! ground to its height — a prism. The geometry every consumer shares lives here: validation,
//! area, the point and segment tests that line of sight and start checks use, and the
//! triangulation the physics mesh and the renderer draw.
//!
//! Rings are stored without the closing vertex; the outer ring counter-clockwise, the holes
//! clockwise, whatever the input's winding. Every test is exact in f64 and treats the region as
//! closed: touching a wall counts.

use nalgebra::Vector2;

/// Most vertices one footprint may have, all rings together.
pub const MAX_FOOTPRINT_VERTICES: usize = 4_096;
/// Smallest footprint area (m²): a smaller one is a modelling mistake that still blocks rays.
pub const MIN_FOOTPRINT_AREA_M2: f64 = 0.25;

/// A footprint that is not a simple polygon with holes inside it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FootprintError {
    /// A ring has fewer than 3 distinct vertices.
    #[error("ring {ring} has {vertices} distinct vertices; a ring needs at least 3")]
    TooFewVertices {
        /// 0 is the outer ring, 1… the holes.
        ring: usize,
        /// How many it has.
        vertices: usize,
    },
    /// Too many vertices in all.
    #[error("{0} vertices in all; a footprint may have at most {MAX_FOOTPRINT_VERTICES}")]
    TooManyVertices(usize),
    /// A coordinate is NaN or infinite.
    #[error("ring {ring}, vertex {vertex} is not a finite coordinate")]
    NotFinite {
        /// The ring.
        ring: usize,
        /// The vertex.
        vertex: usize,
    },
    /// The ring's area is (nearly) zero.
    #[error("ring {ring} encloses {area_m2:.3} m²; at least {MIN_FOOTPRINT_AREA_M2} m² expected")]
    TooSmall {
        /// The ring.
        ring: usize,
        /// Its area.
        area_m2: f64,
    },
    /// Two edges of one ring cross or touch away from their shared vertex.
    #[error("ring {ring} intersects itself (edges {edges:?})")]
    SelfIntersecting {
        /// The ring.
        ring: usize,
        /// The two edges, by their first vertex.
        edges: [usize; 2],
    },
    /// A hole is not strictly inside the outer ring, or it meets another hole.
    #[error("hole ring {ring} {reason}")]
    BadHole {
        /// The hole's ring.
        ring: usize,
        /// What is wrong.
        reason: &'static str,
    },
}

/// A simple polygon with holes, in the scene's east-north frame (m).
#[derive(Debug, Clone, PartialEq)]
pub struct Footprint {
    outer: Vec<Vector2<f64>>,
    holes: Vec<Vec<Vector2<f64>>>,
    bounds: [f64; 4],
}

/// A footprint extruded from the ground (z = 0) to `height_m`.
#[derive(Debug, Clone, PartialEq)]
pub struct Prism {
    /// Its footprint.
    pub footprint: Footprint,
    /// Its height (m).
    pub height_m: f64,
}

/// Twice the signed area of a ring (positive: counter-clockwise), the shoelace formula.
fn twice_signed_area(ring: &[Vector2<f64>]) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| {
            let (a, b) = (ring[i], ring[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum()
}

/// The orientation of c relative to the line a → b: the z of (b − a) × (c − a).
fn cross(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether c, known to be on the line through a and b, lies within their bounding box.
fn on_segment(a: Vector2<f64>, b: Vector2<f64>, c: Vector2<f64>) -> bool {
    c[0] >= a[0].min(b[0])
        && c[0] <= a[0].max(b[0])
        && c[1] >= a[1].min(b[1])
        && c[1] <= a[1].max(b[1])
}

/// Whether the closed segments p1–p2 and q1–q2 meet (touching counts).
pub fn segments_meet(
    p1: Vector2<f64>,
    p2: Vector2<f64>,
    q1: Vector2<f64>,
    q2: Vector2<f64>,
) -> bool {
    meets_given_sides(p1, p2, q1, q2, cross(p1, p2, q1), cross(p1, p2, q2))
}

/// [`segments_meet`] with the sides `d3`, `d4` of q1 and q2 of the line p1 p2 (the `cross`
/// values) already known.
fn meets_given_sides(
    p1: Vector2<f64>,
    p2: Vector2<f64>,
    q1: Vector2<f64>,
    q2: Vector2<f64>,
    d3: f64,
    d4: f64,
) -> bool {
    let (d1, d2) = (cross(q1, q2, p1), cross(q1, q2, p2));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(q1, q2, p1))
        || (d2 == 0.0 && on_segment(q1, q2, p2))
        || (d3 == 0.0 && on_segment(p1, p2, q1))
        || (d4 == 0.0 && on_segment(p1, p2, q2))
}

/// The ring's vertices without the closing repeat and without consecutive repeats.
fn clean_ring(ring: &[[f64; 2]], index: usize) -> Result<Vec<Vector2<f64>>, FootprintError> {
    let mut out: Vec<Vector2<f64>> = Vec::with_capacity(ring.len());
    for (vertex, p) in ring.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(FootprintError::NotFinite {
                ring: index,
                vertex,
            });
        }
        let p = Vector2::new(p[0], p[1]);
        if out.last() != Some(&p) {
            out.push(p);
        }
    }
    while out.len() > 1 && out.first() == out.last() {
        out.pop();
    }
    if out.len() < 3 {
        return Err(FootprintError::TooFewVertices {
            ring: index,
            vertices: out.len(),
        });
    }
    Ok(out)
}

/// The edges of `ring`, i from vertex i to the next.
fn edges(ring: &[Vector2<f64>]) -> impl Iterator<Item = (Vector2<f64>, Vector2<f64>)> + '_ {
    let n = ring.len();
    (0..n).map(move |i| (ring[i], ring[(i + 1) % n]))
}

/// Calls `visit(i, j)`, i < j, for the pairs of `edges` whose east extents overlap (closed
/// segments whose extents do not cannot meet), until it returns true; whether it did. A sort
/// and sweep along east: about n log n for rings of short edges, as footprints are, where
/// testing every pair is n².
fn x_overlapping_pairs(
    edges: &[(Vector2<f64>, Vector2<f64>)],
    mut visit: impl FnMut(usize, usize) -> bool,
) -> bool {
    // (min east, max east, index), by min east.
    let mut sweep: Vec<(f64, f64, usize)> = (edges.iter().enumerate())
        .map(|(i, (p, q))| (p[0].min(q[0]), p[0].max(q[0]), i))
        .collect();
    sweep.sort_by(|x, y| x.0.total_cmp(&y.0));
    for (k, &(_, hi, i)) in sweep.iter().enumerate() {
        for &(lo, _, j) in &sweep[k + 1..] {
            if lo > hi {
                break;
            }
            if visit(i.min(j), i.max(j)) {
                return true;
            }
        }
    }
    false
}

/// Refuses a ring whose non-adjacent edges meet, or whose adjacent edges fold back on each other:
/// of several such pairs it names the first in edge order (a fold-back before a crossing that
/// starts at the same edge).
fn check_simple(ring: &[Vector2<f64>], index: usize) -> Result<(), FootprintError> {
    let n = ring.len();
    // The next edge shares b: it may only meet this one there (no fold-back along it).
    let fold_back = edges(ring).enumerate().find_map(|(i, (a, b))| {
        let c = ring[(i + 2) % n];
        (cross(a, b, c) == 0.0 && (b - a).dot(&(c - b)) < 0.0).then_some([i, (i + 1) % n])
    });
    let all: Vec<_> = edges(ring).collect();
    let mut crossing: Option<[usize; 2]> = None;
    x_overlapping_pairs(&all, |i, j| {
        let adjacent = j <= i + 1 || (i == 0 && j == n - 1);
        if !adjacent && segments_meet(all[i].0, all[i].1, all[j].0, all[j].1) {
            crossing = Some(crossing.map_or([i, j], |c| c.min([i, j])));
        }
        false
    });
    let first = match (fold_back, crossing) {
        (Some(f), Some(c)) => Some(if f[0] <= c[0] { f } else { c }),
        (f, c) => f.or(c),
    };
    first.map_or(Ok(()), |edges| {
        Err(FootprintError::SelfIntersecting { ring: index, edges })
    })
}

/// Whether p is inside the ring or on its boundary (crossing number, boundary checked first).
fn ring_contains(ring: &[Vector2<f64>], p: Vector2<f64>) -> bool {
    let n = ring.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        if cross(a, b, p) == 0.0 && on_segment(a, b, p) {
            return true;
        }
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Whether p is strictly inside the ring (inside and not on its boundary).
fn ring_strictly_contains(ring: &[Vector2<f64>], p: Vector2<f64>) -> bool {
    let n = ring.len();
    let on_boundary = (0..n).any(|i| {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        cross(a, b, p) == 0.0 && on_segment(a, b, p)
    });
    !on_boundary && ring_contains(ring, p)
}

/// Whether the closed segment a–b meets an edge of `ring`. Each vertex's side of the line ab
/// is found once, and only an edge whose ends are not strictly on one side of it gets the rest
/// of [`segments_meet`] — the same predicate, with half the orientation tests.
fn ring_meets_segment(ring: &[Vector2<f64>], a: Vector2<f64>, b: Vector2<f64>) -> bool {
    let mut q1 = ring[ring.len() - 1];
    let mut side1 = cross(a, b, q1);
    for &q2 in ring {
        let side2 = cross(a, b, q2);
        let apart = (side1 > 0.0 && side2 > 0.0) || (side1 < 0.0 && side2 < 0.0);
        if !apart && meets_given_sides(a, b, q1, q2, side1, side2) {
            return true;
        }
        (q1, side1) = (q2, side2);
    }
    false
}

/// Whether an edge of ring `a` meets one of ring `b`.
fn rings_meet(a: &[Vector2<f64>], b: &[Vector2<f64>]) -> bool {
    let both: Vec<_> = edges(a).chain(edges(b)).collect();
    let n = a.len();
    // Pairs i < j with i in a and j in b.
    x_overlapping_pairs(&both, |i, j| {
        i < n && j >= n && segments_meet(both[i].0, both[i].1, both[j].0, both[j].1)
    })
}

impl Footprint {
    /// The footprint with outer ring `outer` and holes `holes` (each a list of [east, north]
    /// metres, closed or not, either winding), or why it is not a simple polygon with holes
    /// strictly inside it and apart from each other.
    pub fn new(outer: &[[f64; 2]], holes: &[Vec<[f64; 2]>]) -> Result<Self, FootprintError> {
        let total = outer.len() + holes.iter().map(Vec::len).sum::<usize>();
        if total > MAX_FOOTPRINT_VERTICES {
            return Err(FootprintError::TooManyVertices(total));
        }
        let mut outer = clean_ring(outer, 0)?;
        check_simple(&outer, 0)?;
        let area = twice_signed_area(&outer) / 2.0;
        if area.abs() < MIN_FOOTPRINT_AREA_M2 {
            return Err(FootprintError::TooSmall {
                ring: 0,
                area_m2: area.abs(),
            });
        }
        if area < 0.0 {
            outer.reverse();
        }
        let mut cleaned: Vec<Vec<Vector2<f64>>> = Vec::with_capacity(holes.len());
        for (k, hole) in holes.iter().enumerate() {
            let ring = k + 1;
            let mut h = clean_ring(hole, ring)?;
            check_simple(&h, ring)?;
            let area = twice_signed_area(&h) / 2.0;
            if area.abs() < MIN_FOOTPRINT_AREA_M2 {
                return Err(FootprintError::TooSmall {
                    ring,
                    area_m2: area.abs(),
                });
            }
            if !h.iter().all(|p| ring_strictly_contains(&outer, *p)) || rings_meet(&outer, &h) {
                return Err(FootprintError::BadHole {
                    ring,
                    reason: "is not strictly inside the outer ring",
                });
            }
            let overlapping = cleaned
                .iter()
                .any(|o| rings_meet(o, &h) || ring_contains(o, h[0]) || ring_contains(&h, o[0]));
            if overlapping {
                return Err(FootprintError::BadHole {
                    ring,
                    reason: "meets or contains another hole",
                });
            }
            if area > 0.0 {
                h.reverse();
            }
            cleaned.push(h);
        }
        let bounds = outer.iter().fold(
            [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ],
            |b, p| {
                [
                    b[0].min(p[0]),
                    b[1].min(p[1]),
                    b[2].max(p[0]),
                    b[3].max(p[1]),
                ]
            },
        );
        Ok(Self {
            outer,
            holes: cleaned,
            bounds,
        })
    }

    /// The axis-aligned rectangle of a box building's corners, as a footprint.
    pub fn from_corners(corners: &[Vector2<f64>; 4]) -> Result<Self, FootprintError> {
        Self::new(&corners.map(|c| [c[0], c[1]]), &[])
    }

    /// The outer ring, counter-clockwise, without the closing vertex.
    pub fn outer(&self) -> &[Vector2<f64>] {
        &self.outer
    }

    /// The holes, each clockwise, without the closing vertex.
    pub fn holes(&self) -> &[Vec<Vector2<f64>>] {
        &self.holes
    }

    /// Every ring: the outer one, then the holes.
    pub fn rings(&self) -> impl Iterator<Item = &[Vector2<f64>]> {
        std::iter::once(self.outer.as_slice()).chain(self.holes.iter().map(Vec::as_slice))
    }

    /// [min east, min north, max east, max north] (m).
    pub fn bounds(&self) -> [f64; 4] {
        self.bounds
    }

    /// The area (m²): the outer ring's less the holes'.
    pub fn area_m2(&self) -> f64 {
        self.rings().map(twice_signed_area).sum::<f64>() / 2.0
    }

    /// The footprint as the exact tests read it.
    fn region(&self) -> Region<'_, impl Iterator<Item = &[Vector2<f64>]> + Clone> {
        Region {
            outer: &self.outer,
            holes: self.holes.iter().map(Vec::as_slice),
            bounds: self.bounds,
        }
    }

    /// Whether p is in the closed region (inside the outer ring, not strictly inside a hole).
    pub fn contains(&self, p: Vector2<f64>) -> bool {
        self.region().contains(p)
    }

    /// Whether the closed segment a–b meets the closed region: an end inside, or an edge
    /// crossed.
    pub fn meets_segment(&self, a: Vector2<f64>, b: Vector2<f64>) -> bool {
        self.region().meets_segment(a, b)
    }

    /// Whether the region overlaps the convex polygon `corners` (counter-clockwise or not):
    /// an edge of one crosses the other's, or one holds a vertex of the other.
    pub fn overlaps_convex(&self, corners: &[Vector2<f64>]) -> bool {
        let n = corners.len();
        let edges_cross = (0..n).any(|i| self.meets_segment(corners[i], corners[(i + 1) % n]));
        edges_cross || ring_contains(corners, self.outer[0])
    }

    /// Triangles covering the region exactly, each counter-clockwise: a constrained Delaunay
    /// triangulation of the rings, keeping the triangles whose centroid lies in the region.
    pub fn triangulate(&self) -> Vec<[Vector2<f64>; 3]> {
        use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
        let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
        for ring in self.rings() {
            let handles: Vec<_> = ring
                .iter()
                .filter_map(|p| cdt.insert(Point2::new(p[0], p[1])).ok())
                .collect();
            for (i, &h) in handles.iter().enumerate() {
                let next = handles[(i + 1) % handles.len()];
                if h != next {
                    cdt.try_add_constraint(h, next);
                }
            }
        }
        cdt.inner_faces()
            .filter_map(|f| {
                let [a, b, c] = f.positions().map(|p| Vector2::new(p.x, p.y));
                let centroid = (a + b + c) / 3.0;
                let inside = ring_strictly_contains(&self.outer, centroid)
                    && !self.holes.iter().any(|h| ring_contains(h, centroid));
                inside.then(|| {
                    if cross(a, b, c) >= 0.0 {
                        [a, b, c]
                    } else {
                        [a, c, b]
                    }
                })
            })
            .collect()
    }
}

impl Prism {
    /// Whether the segment `from` → `to` (ENU, m), for the parameter in [0, `t_max`], meets the
    /// closed prism: clipped to the slab 0 ≤ z ≤ height, its ground track meets the footprint.
    pub fn meets_segment(&self, from: [f64; 3], to: [f64; 3], t_max: f64) -> bool {
        self.footprint
            .region()
            .prism_meets_segment(self.height_m, from, to, t_max)
    }
}

/// A footprint's rings and bounds, borrowed: from a [`Footprint`], or from a store that keeps
/// many footprints' vertices in one run of memory. The exact tests are written once, here.
#[derive(Debug, Clone)]
pub(crate) struct Region<'a, H> {
    /// The outer ring, counter-clockwise, without the closing vertex.
    pub outer: &'a [Vector2<f64>],
    /// The holes, each clockwise, without the closing vertex.
    pub holes: H,
    /// [min east, min north, max east, max north] of the outer ring (m).
    pub bounds: [f64; 4],
}

impl<'a, H: Iterator<Item = &'a [Vector2<f64>]> + Clone> Region<'a, H> {
    /// Whether p is in the closed region (inside the outer ring, not strictly inside a hole).
    pub fn contains(&self, p: Vector2<f64>) -> bool {
        let b = self.bounds;
        if p[0] < b[0] || p[0] > b[2] || p[1] < b[1] || p[1] > b[3] {
            return false;
        }
        ring_contains(self.outer, p) && !self.holes.clone().any(|h| ring_strictly_contains(h, p))
    }

    /// Whether the closed segment a–b meets the closed region: an end inside, or an edge
    /// crossed.
    pub fn meets_segment(&self, a: Vector2<f64>, b: Vector2<f64>) -> bool {
        // A segment that crosses no ring lies in one face of the plane: a's.
        let mut rings = std::iter::once(self.outer).chain(self.holes.clone());
        rings.any(|ring| ring_meets_segment(ring, a, b)) || self.contains(a)
    }

    /// Whether the segment `from` → `to` (ENU, m), for the parameter in [0, `t_max`], meets the
    /// region extruded from the ground to `height_m`: clipped to the slab 0 ≤ z ≤ height, its
    /// ground track meets the region.
    pub fn prism_meets_segment(
        &self,
        height_m: f64,
        from: [f64; 3],
        to: [f64; 3],
        t_max: f64,
    ) -> bool {
        let dz = to[2] - from[2];
        let (mut t0, mut t1) = (0.0_f64, t_max);
        if dz.abs() < 1e-12 {
            if from[2] < 0.0 || from[2] > height_m {
                return false;
            }
        } else {
            let (a, b) = (-from[2] / dz, (height_m - from[2]) / dz);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
            if t0 > t1 {
                return false;
            }
        }
        let at = |t: f64| {
            Vector2::new(
                from[0] + t * (to[0] - from[0]),
                from[1] + t * (to[1] - from[1]),
            )
        };
        let (a, b) = (at(t0), at(t1));
        // The part below the roof is often short: reject it by the footprint's bounds first.
        let f = self.bounds;
        let outside = a[0].max(b[0]) < f[0]
            || a[0].min(b[0]) > f[2]
            || a[1].max(b[1]) < f[1]
            || a[1].min(b[1]) > f[3];
        !outside && self.meets_segment(a, b)
    }
}

impl Prism {
    /// The prism's surface as triangles [east, north, up] (m), each counter-clockwise seen from
    /// outside: two per wall edge (outer walls and courtyard walls), the roof's triangulation,
    /// and — with `floor` — the same turned over at z = 0.
    pub fn triangles(&self, floor: bool) -> Vec<[[f64; 3]; 3]> {
        let h = self.height_m;
        let mut out = Vec::new();
        for ring in self.footprint.rings() {
            let n = ring.len();
            for i in 0..n {
                let (a, b) = (ring[i], ring[(i + 1) % n]);
                let (a0, b0) = ([a[0], a[1], 0.0], [b[0], b[1], 0.0]);
                let (a1, b1) = ([a[0], a[1], h], [b[0], b[1], h]);
                out.push([a0, b0, b1]);
                out.push([a0, b1, a1]);
            }
        }
        for [a, b, c] in self.footprint.triangulate() {
            out.push([[a[0], a[1], h], [b[0], b[1], h], [c[0], c[1], h]]);
            if floor {
                out.push([[a[0], a[1], 0.0], [c[0], c[1], 0.0], [b[0], b[1], 0.0]]);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// check_simple as it was, testing every pair of edges in order.
    fn check_simple_every_pair(ring: &[Vector2<f64>]) -> Option<[usize; 2]> {
        let n = ring.len();
        let edge = |i: usize| (ring[i], ring[(i + 1) % n]);
        for i in 0..n {
            let (a, b) = edge(i);
            let c = ring[(i + 2) % n];
            if cross(a, b, c) == 0.0 && (b - a).dot(&(c - b)) < 0.0 {
                return Some([i, (i + 1) % n]);
            }
            for j in i + 2..n {
                let (p, q) = edge(j);
                if !(i == 0 && j == n - 1) && segments_meet(a, b, p, q) {
                    return Some([i, j]);
                }
            }
        }
        None
    }

    #[test]
    fn the_sweep_names_the_pair_that_testing_every_pair_names() {
        let mut next = crate::synthetic::lcg(17);
        let (mut simple, mut not) = (0, 0);
        for trial in 0..3_000 {
            // Stars of 5–40 vertices at jittered radii; the more jitter, the more cross. Some
            // vertices snap to a 1 m grid, so collinear and touching edges occur too.
            let n = 5 + trial % 36;
            let jitter = (trial % 7) as f64 * 0.15;
            let ring: Vec<Vector2<f64>> = (0..n)
                .map(|k| {
                    let angle = k as f64 / n as f64 * std::f64::consts::TAU + jitter * next();
                    let r = 10.0 * (1.0 + jitter * (next() - 0.5));
                    let p = Vector2::new(r * angle.cos(), r * angle.sin());
                    if next() < 0.3 { p.map(f64::round) } else { p }
                })
                .collect();
            let expected = check_simple_every_pair(&ring);
            let got = match check_simple(&ring, 0) {
                Ok(()) => None,
                Err(FootprintError::SelfIntersecting { edges, .. }) => Some(edges),
                Err(e) => panic!("{e}"),
            };
            assert_eq!(got, expected, "trial {trial}: {ring:?}");
            if expected.is_none() {
                simple += 1
            } else {
                not += 1
            }
            // Two rings: every pair against the sweep.
            let shifted: Vec<_> = ring
                .iter()
                .map(|p| p + Vector2::new(15.0 * next(), 0.0))
                .collect();
            let every =
                edges(&ring).any(|(a, b)| edges(&shifted).any(|(p, q)| segments_meet(a, b, p, q)));
            assert_eq!(rings_meet(&ring, &shifted), every, "trial {trial}");
        }
        assert!(simple > 300 && not > 300, "{simple} simple, {not} not");
    }

    fn square(c: [f64; 2], half: f64) -> Vec<[f64; 2]> {
        vec![
            [c[0] - half, c[1] - half],
            [c[0] + half, c[1] - half],
            [c[0] + half, c[1] + half],
            [c[0] - half, c[1] + half],
        ]
    }

    /// A 20 m square with a 10 m square courtyard, closed rings as GeoJSON writes them.
    fn courtyard() -> Footprint {
        let mut outer = square([0.0, 0.0], 10.0);
        outer.push(outer[0]);
        let mut hole = square([0.0, 0.0], 5.0);
        hole.reverse();
        Footprint::new(&outer, &[hole]).unwrap()
    }

    #[test]
    fn area_and_winding_by_hand() {
        let f = courtyard();
        assert!((f.area_m2() - 300.0).abs() < 1e-12);
        assert!(twice_signed_area(f.outer()) > 0.0);
        assert!(twice_signed_area(&f.holes()[0]) < 0.0);
        // A clockwise L: 3 × 3 less a 2 × 2 corner = 5 m².
        let l = [
            [0.0, 0.0],
            [0.0, 3.0],
            [1.0, 3.0],
            [1.0, 1.0],
            [3.0, 1.0],
            [3.0, 0.0],
        ];
        assert!((Footprint::new(&l, &[]).unwrap().area_m2() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn triangles_cover_the_region_exactly() {
        for f in [
            courtyard(),
            Footprint::new(
                &[
                    [0.0, 0.0],
                    [3.0, 0.0],
                    [3.0, 1.0],
                    [1.0, 1.0],
                    [1.0, 3.0],
                    [0.0, 3.0],
                ],
                &[],
            )
            .unwrap(),
        ] {
            let tris = f.triangulate();
            let sum: f64 = tris.iter().map(|[a, b, c]| cross(*a, *b, *c) / 2.0).sum();
            assert!((sum - f.area_m2()).abs() < 1e-9, "{sum} vs {}", f.area_m2());
            assert!(tris.iter().all(|[a, b, c]| cross(*a, *b, *c) > 0.0));
            assert!(tris.iter().all(|[a, b, c]| f.contains((a + b + c) / 3.0)));
        }
    }

    #[test]
    fn containment_counts_the_boundary_and_not_the_courtyard() {
        let f = courtyard();
        assert!(f.contains(Vector2::new(7.0, 0.0)));
        assert!(f.contains(Vector2::new(10.0, 3.0)), "outer wall");
        assert!(f.contains(Vector2::new(5.0, 0.0)), "courtyard wall");
        assert!(!f.contains(Vector2::new(0.0, 0.0)), "courtyard");
        assert!(!f.contains(Vector2::new(11.0, 0.0)));
        // A segment across the courtyard, end to end inside it, meets nothing; one that
        // leaves it meets the wall.
        assert!(!f.meets_segment(Vector2::new(-4.0, 0.0), Vector2::new(4.0, 1.0)));
        assert!(f.meets_segment(Vector2::new(-4.0, 0.0), Vector2::new(6.0, 0.0)));
        assert!(f.meets_segment(Vector2::new(-20.0, 7.0), Vector2::new(20.0, 7.0)));
        assert!(!f.meets_segment(Vector2::new(-20.0, 11.0), Vector2::new(20.0, 12.0)));
    }

    #[test]
    fn a_prism_blocks_only_within_its_height() {
        let p = Prism {
            footprint: courtyard(),
            height_m: 20.0,
        };
        // Over the roof, then down into the courtyard: the ray passes the east wall at x = 10
        // and x = 5 on the way. From (30, 0, 60) to (0, 0, 0): z = 2x, so at x = 10 it is at
        // 20 m, the roof's edge (touching counts) and at x = 5 at 10 m, inside the wall.
        assert!(p.meets_segment([30.0, 0.0, 60.0], [0.0, 0.0, 0.0], 1.0));
        // Steeper: z = 10x passes x = 10 at 100 m and x = 5 at 50 m, above the roof.
        assert!(!p.meets_segment([6.0, 0.0, 60.0], [0.0, 0.0, 0.0], 1.0));
        // Horizontal at 25 m: above it.
        assert!(!p.meets_segment([-30.0, 0.0, 25.0], [30.0, 0.0, 25.0], 1.0));
        // The same ray stopped short of the wall.
        assert!(!p.meets_segment([-30.0, 7.0, 5.0], [30.0, 7.0, 5.0], 0.3));
        assert!(p.meets_segment([-30.0, 7.0, 5.0], [30.0, 7.0, 5.0], 0.4));
    }

    #[test]
    fn the_surface_is_closed_and_faces_out() {
        let p = Prism {
            footprint: courtyard(),
            height_m: 20.0,
        };
        let tris = p.triangles(true);
        // Divergence theorem: Σ (centroid · n) A / 3 over a closed outward surface is the
        // volume, 300 m² × 20 m.
        let volume: f64 = tris
            .iter()
            .map(|[a, b, c]| {
                let (a, b, c) = (
                    nalgebra::Vector3::from(*a),
                    nalgebra::Vector3::from(*b),
                    nalgebra::Vector3::from(*c),
                );
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum();
        assert!((volume - 6000.0).abs() < 1e-6, "{volume}");
    }

    #[test]
    fn invalid_rings_are_refused_with_their_ring() {
        let bow = [[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]];
        assert!(matches!(
            Footprint::new(&bow, &[]),
            Err(FootprintError::SelfIntersecting { ring: 0, .. })
        ));
        assert!(matches!(
            Footprint::new(&[[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]], &[]),
            Err(FootprintError::TooFewVertices {
                ring: 0,
                vertices: 2
            })
        ));
        assert!(matches!(
            Footprint::new(&[[0.0, 0.0], [1.0, 0.0], [0.0, 0.1]], &[]),
            Err(FootprintError::TooSmall { ring: 0, .. })
        ));
        assert!(matches!(
            Footprint::new(&[[0.0, 0.0], [f64::NAN, 0.0], [0.0, 1.0]], &[]),
            Err(FootprintError::NotFinite { ring: 0, vertex: 1 })
        ));
        let outer = square([0.0, 0.0], 10.0);
        assert!(matches!(
            Footprint::new(&outer, &[square([9.0, 0.0], 2.0)]),
            Err(FootprintError::BadHole { ring: 1, .. })
        ));
        assert!(matches!(
            Footprint::new(&outer, &[square([0.0, 0.0], 3.0), square([1.0, 0.0], 3.0)]),
            Err(FootprintError::BadHole { ring: 2, .. })
        ));
        // A spike that doubles back along itself.
        let spike = [
            [0.0, 0.0],
            [4.0, 0.0],
            [4.0, 4.0],
            [4.0, 6.0],
            [4.0, 5.0],
            [0.0, 4.0],
        ];
        assert!(Footprint::new(&spike, &[]).is_err());
    }

    #[test]
    fn convex_overlap_matches_the_box_test() {
        let f = Footprint::new(&square([0.0, 0.0], 5.0), &[]).unwrap();
        let car = |x: f64| {
            [[-2.25, -0.9], [2.25, -0.9], [2.25, 0.9], [-2.25, 0.9]]
                .map(|[a, b]| Vector2::new(a + x, b))
        };
        assert!(f.overlaps_convex(&car(0.0)));
        assert!(f.overlaps_convex(&car(7.2)));
        assert!(!f.overlaps_convex(&car(7.3)));
        // The car entirely inside and the footprint entirely inside the car.
        assert!(f.overlaps_convex(&car(1.0)));
        let big: Vec<_> = square([0.0, 0.0], 50.0)
            .into_iter()
            .map(|[a, b]| Vector2::new(a, b))
            .collect();
        assert!(f.overlaps_convex(&big));
    }
}
