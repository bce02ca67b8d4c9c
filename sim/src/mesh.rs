//! Static triangle meshes — city models that come as meshes — read from Wavefront OBJ, placed in
//! the scene (scale, yaw, offset, which axis is up), and tested against segments for line of
//! sight: Möller and Trumbore's segment–triangle test behind a bounding-volume hierarchy over the
//! triangles. OBJ because it is plain text that every modelling tool exports and trimesh,
//! Blender and MeshLab read, with nothing to decode (glTF keeps its geometry in binary buffers).
//!
//! Read: `v x y z [w]` and `f` with any number of vertices (`i`, `i/t`, `i/t/n`, `i//n`;
//! negative indices count back from the last vertex), a polygon split into a fan from its first
//! vertex (so polygons must be convex, as OBJ exporters write them). Skipped: normals, texture
//! coordinates, groups, objects, smoothing, materials, lines, points. Every refusal names the
//! line.

use nalgebra::{Rotation3, Vector3};

/// Most triangles one mesh may have.
pub const MAX_MESH_TRIANGLES: usize = 2_000_000;
/// Triangles per leaf of the hierarchy.
const LEAF_SIZE: usize = 4;

/// How a mesh's coordinates become the scene's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Uniform scale applied first (file units to metres).
    pub scale: f64,
    /// Whether the file's y axis is up (as Blender's and glTF's exports are); else z is.
    pub y_up: bool,
    /// Rotation about the up axis, counter-clockwise from east (rad), after scaling.
    pub yaw_rad: f64,
    /// Offset [east, north, up] (m), last.
    pub offset_m: [f64; 3],
}

/// An OBJ file that cannot be read, with its line (1-based).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {reason}")]
pub struct ObjError {
    /// The line.
    pub line: usize,
    /// What was expected.
    pub reason: String,
}

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Leaf: the first triangle in `order`; inner node: the right child (the left one follows).
    first_or_right: u32,
    /// Triangles of a leaf; 0 for an inner node.
    count: u32,
}

/// A placed triangle mesh with its hierarchy.
#[derive(Debug, Clone, Default)]
pub struct TriMesh {
    triangles: Vec<[[f64; 3]; 3]>,
    nodes: Vec<Node>,
    order: Vec<u32>,
}

impl PartialEq for TriMesh {
    /// Meshes of the same triangles are equal (their hierarchies follow from them).
    fn eq(&self, other: &Self) -> bool {
        self.triangles == other.triangles
    }
}

fn refuse<T>(line: usize, reason: impl Into<String>) -> Result<T, ObjError> {
    Err(ObjError {
        line,
        reason: reason.into(),
    })
}

/// The vertex an OBJ face index names, 1-based or negative, of `n` so far.
fn vertex_index(token: &str, n: usize, line: usize) -> Result<usize, ObjError> {
    let first = token.split('/').next().unwrap_or("");
    let i: i64 = first
        .parse()
        .or_else(|_| refuse(line, format!("`{first}` is not a vertex index")))?;
    let index = if i > 0 { i - 1 } else { n as i64 + i };
    if i == 0 || index < 0 || index >= n as i64 {
        return refuse(
            line,
            format!("vertex {i} does not exist ({n} vertices so far)"),
        );
    }
    Ok(index as usize)
}

/// Reads OBJ `text` and places it.
pub fn read_obj(text: &str, placement: &Placement) -> Result<TriMesh, ObjError> {
    let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), placement.yaw_rad);
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut triangles: Vec<[[f64; 3]; 3]> = Vec::new();
    for (k, raw) in text.lines().enumerate() {
        let line = k + 1;
        let mut tokens = raw.split_whitespace();
        match tokens.next() {
            Some("v") => {
                let xyz: Vec<f64> = tokens
                    .take(3)
                    .map(str::parse)
                    .collect::<Result<_, _>>()
                    .or_else(|_| refuse(line, "expected `v x y z` with three numbers"))?;
                if xyz.len() != 3 || !xyz.iter().all(|x| x.is_finite() && x.abs() <= 1e7) {
                    return refuse(
                        line,
                        "expected `v x y z` with three finite numbers within ±10⁷",
                    );
                }
                let (x, y, z) = if placement.y_up {
                    (xyz[0], -xyz[2], xyz[1])
                } else {
                    (xyz[0], xyz[1], xyz[2])
                };
                let p = rotation * (Vector3::new(x, y, z) * placement.scale);
                vertices.push([0, 1, 2].map(|a| p[a] + placement.offset_m[a]));
            }
            Some("f") => {
                let ids = tokens
                    .map(|t| vertex_index(t, vertices.len(), line))
                    .collect::<Result<Vec<_>, _>>()?;
                if ids.len() < 3 {
                    return refuse(line, "a face needs at least 3 vertices");
                }
                for w in 1..ids.len() - 1 {
                    triangles.push([vertices[ids[0]], vertices[ids[w]], vertices[ids[w + 1]]]);
                }
                if triangles.len() > MAX_MESH_TRIANGLES {
                    return refuse(line, format!("more than {MAX_MESH_TRIANGLES} triangles"));
                }
            }
            _ => {}
        }
    }
    if triangles.is_empty() {
        return refuse(text.lines().count().max(1), "the file has no faces");
    }
    Ok(TriMesh::new(triangles))
}

fn bounds_of(t: &[[f64; 3]; 3]) -> ([f64; 3], [f64; 3]) {
    let lo = [0, 1, 2].map(|a| t[0][a].min(t[1][a]).min(t[2][a]));
    let hi = [0, 1, 2].map(|a| t[0][a].max(t[1][a]).max(t[2][a]));
    (lo, hi)
}

impl TriMesh {
    /// The mesh of `triangles` (scene coordinates, m).
    pub fn new(triangles: Vec<[[f64; 3]; 3]>) -> Self {
        let boxes: Vec<_> = triangles.iter().map(bounds_of).collect();
        let mut order: Vec<u32> = (0..triangles.len() as u32).collect();
        let mut nodes = Vec::new();
        if !triangles.is_empty() {
            build(&boxes, &mut order, 0, &mut nodes);
        }
        Self {
            triangles,
            nodes,
            order,
        }
    }

    /// The triangles, in file order.
    pub fn triangles(&self) -> &[[[f64; 3]; 3]] {
        &self.triangles
    }

    /// [min, max] corners of the mesh's box (m); `None` for an empty mesh.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        self.nodes.first().map(|n| (n.lo, n.hi))
    }

    /// Whether the closed box of half extents `half` about `centre` (m), turned `yaw` (rad,
    /// counter-clockwise from east) about the vertical, meets a triangle: an edge of the
    /// triangle enters the box, or an edge of the box crosses the triangle (a triangle and a
    /// convex solid that meet always meet so).
    pub fn meets_box(&self, centre: [f64; 3], half: [f64; 3], yaw: f64) -> bool {
        let (s, c) = yaw.sin_cos();
        let local = |p: [f64; 3]| {
            let (x, y) = (p[0] - centre[0], p[1] - centre[1]);
            [c * x + s * y, -s * x + c * y, p[2] - centre[2]]
        };
        let corner = |k: usize| [0, 1, 2].map(|a| if k >> a & 1 == 0 { -half[a] } else { half[a] });
        // The 12 edges: corner pairs that differ in one axis.
        let edges: Vec<(usize, usize)> = (0..8)
            .flat_map(|k| {
                (0..3)
                    .filter(move |a| k >> a & 1 == 0)
                    .map(move |a| (k, k | 1 << a))
            })
            .collect();
        self.triangles.iter().any(|t| {
            let t = t.map(local);
            let (lo, hi) = bounds_of(&t);
            if (0..3).any(|a| lo[a] > half[a] || hi[a] < -half[a]) {
                return false;
            }
            let edge_in = (0..3).any(|i| segment_hits_box(t[i], t[(i + 1) % 3], half, 1.0));
            edge_in
                || edges.iter().any(|&(k, j)| {
                    let (a, b) = (corner(k), corner(j));
                    segment_meets_triangle(a, [0, 1, 2].map(|i| b[i] - a[i]), 1.0, &t)
                })
        })
    }

    /// Whether the segment `from` + t (`to` − `from`), 0 ≤ t ≤ `t_max`, meets a triangle.
    pub fn blocks(&self, from: [f64; 3], to: [f64; 3], t_max: f64) -> bool {
        let d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
        let inv = d.map(|x| 1.0 / x);
        let mut stack = vec![0u32];
        while let Some(index) = stack.pop() {
            let Some(node) = self.nodes.get(index as usize) else {
                continue;
            };
            if !slab(node, from, inv, t_max) {
                continue;
            }
            if node.count > 0 {
                let first = node.first_or_right as usize;
                let leaf = &self.order[first..first + node.count as usize];
                if leaf
                    .iter()
                    .any(|&i| segment_meets_triangle(from, d, t_max, &self.triangles[i as usize]))
                {
                    return true;
                }
            } else {
                stack.push(node.first_or_right);
                stack.push(index + 1);
            }
        }
        false
    }
}

/// Whether the segment a + t (b − a), 0 ≤ t ≤ `t_max`, meets the box of half extents `half`
/// centred at the origin and aligned with the axes (the slab test).
pub fn segment_hits_box(a: [f64; 3], b: [f64; 3], half: [f64; 3], t_max: f64) -> bool {
    let (mut enter, mut exit) = (0.0_f64, t_max);
    for k in 0..3 {
        let d = b[k] - a[k];
        if d.abs() < 1e-12 {
            if a[k].abs() > half[k] {
                return false;
            }
            continue;
        }
        let (t0, t1) = ((-half[k] - a[k]) / d, (half[k] - a[k]) / d);
        enter = enter.max(t0.min(t1));
        exit = exit.min(t0.max(t1));
        if enter > exit {
            return false;
        }
    }
    true
}

/// Möller–Trumbore: whether from + t d, 0 ≤ t ≤ t_max, meets the closed triangle.
fn segment_meets_triangle(from: [f64; 3], d: [f64; 3], t_max: f64, tri: &[[f64; 3]; 3]) -> bool {
    let v = |p: [f64; 3]| Vector3::new(p[0], p[1], p[2]);
    let (o, d) = (v(from), v(d));
    let (a, b, c) = (v(tri[0]), v(tri[1]), v(tri[2]));
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-14 * e1.norm() * e2.norm() * d.norm() {
        return false;
    }
    let s = (o - a) / det;
    let u = s.dot(&p);
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = s.cross(&e1);
    let w = d.dot(&q);
    if w < 0.0 || u + w > 1.0 {
        return false;
    }
    let t = e2.dot(&q);
    (0.0..=t_max).contains(&t)
}

fn slab(node: &Node, from: [f64; 3], inv: [f64; 3], t_max: f64) -> bool {
    let (mut t0, mut t1) = (0.0_f64, t_max);
    for k in 0..3 {
        if inv[k].is_infinite() {
            if from[k] < node.lo[k] || from[k] > node.hi[k] {
                return false;
            }
            continue;
        }
        let (a, b) = (
            (node.lo[k] - from[k]) * inv[k],
            (node.hi[k] - from[k]) * inv[k],
        );
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Builds the subtree over `order` (at `first` in the full order); returns its index.
fn build(
    boxes: &[([f64; 3], [f64; 3])],
    order: &mut [u32],
    first: usize,
    nodes: &mut Vec<Node>,
) -> u32 {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for &i in order.iter() {
        let (l, h) = boxes[i as usize];
        for k in 0..3 {
            lo[k] = lo[k].min(l[k]);
            hi[k] = hi[k].max(h[k]);
        }
    }
    let index = nodes.len() as u32;
    nodes.push(Node {
        lo,
        hi,
        first_or_right: first as u32,
        count: order.len() as u32,
    });
    if order.len() <= LEAF_SIZE {
        return index;
    }
    let centre = |i: u32, k: usize| boxes[i as usize].0[k] + boxes[i as usize].1[k];
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0);
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| centre(a, axis).total_cmp(&centre(b, axis)));
    let (left, right) = order.split_at_mut(mid);
    build(boxes, left, first, nodes);
    let right_index = build(boxes, right, first + mid, nodes);
    nodes[index as usize].first_or_right = right_index;
    nodes[index as usize].count = 0;
    index
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT_CUBE: &str = "# a 2 m cube on the ground, quads\n\
        v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nv -1 -1 2\nv 1 -1 2\nv 1 1 2\nv -1 1 2\n\
        vn 0 0 1\nf 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2/1 3/1 7/1 6/1\nf 3//1 4//1 8//1 7//1\nf -8 -4 -1 -5\n";

    fn identity() -> Placement {
        Placement {
            scale: 1.0,
            y_up: false,
            yaw_rad: 0.0,
            offset_m: [0.0; 3],
        }
    }

    #[test]
    fn a_cube_reads_as_twelve_triangles_and_blocks_exactly() {
        let m = read_obj(UNIT_CUBE, &identity()).unwrap();
        assert_eq!(m.triangles().len(), 12);
        assert_eq!(m.bounds(), Some(([-1.0, -1.0, 0.0], [1.0, 1.0, 2.0])));
        assert!(m.blocks([-5.0, 0.0, 1.0], [5.0, 0.0, 1.0], 1.0));
        assert!(!m.blocks([-5.0, 0.0, 2.5], [5.0, 0.0, 2.5], 1.0));
        // Stopped 0.1 short of the face at x = −1: t_max = 0.39 of the way from −5 to 5.
        assert!(!m.blocks([-5.0, 0.0, 1.0], [5.0, 0.0, 1.0], 0.39));
        assert!(m.blocks([-5.0, 0.0, 1.0], [5.0, 0.0, 1.0], 0.41));
    }

    #[test]
    fn a_box_meets_a_mesh_where_their_solids_touch_its_surface() {
        // The cube spans [-1, 1]² × [0, 2]; a 4 × 1 × 1 box, its centre at height 1.
        let m = read_obj(UNIT_CUBE, &identity()).unwrap();
        let half = [2.0, 0.5, 0.5];
        let meets =
            |x: f64, y: f64, yaw_deg: f64| m.meets_box([x, y, 1.0], half, yaw_deg.to_radians());
        // Overlapping a wall, just clear of it, and clear of it until turned onto it.
        assert!(meets(2.9, 0.0, 0.0));
        assert!(!meets(3.1, 0.0, 0.0));
        assert!(!meets(0.0, 1.6, 0.0));
        assert!(meets(0.0, 1.6, 90.0));
        // A box through the cube, crossing walls but with no corner inside: its edges cross
        // the faces.
        assert!(m.meets_box([0.0, 0.0, 1.0], [3.0, 0.2, 0.2], 0.0));
        // A thin pillar through the middle of a box: the pillar's edges enter the box.
        let pillar = read_obj(
            "v -0.1 -0.1 0\nv 0.1 -0.1 0\nv 0.1 0.1 0\nv -0.1 0.1 0\nv -0.1 -0.1 5\nv 0.1 -0.1 5\n\
             v 0.1 0.1 5\nv -0.1 0.1 5\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n",
            &identity(),
        )
        .unwrap();
        assert!(pillar.meets_box([0.0, 0.0, 0.75], [2.25, 0.9, 0.7], 0.3));
        assert!(!pillar.meets_box([3.0, 0.0, 0.75], [2.25, 0.9, 0.7], 0.0));
    }

    #[test]
    fn placement_scales_turns_and_moves_y_up_files() {
        // y up, in centimetres: the cube's top at y = 200.
        let y_up = "v -100 0 100\nv 100 0 100\nv 100 200 100\nv -100 200 100\nf 1 2 3 4\n";
        let p = Placement {
            scale: 0.01,
            y_up: true,
            yaw_rad: std::f64::consts::FRAC_PI_2,
            offset_m: [10.0, 0.0, 0.0],
        };
        let m = read_obj(y_up, &p).unwrap();
        // (x, y, z) = (−1, 0, 1) cm-scaled → z-up (−1, −1, 0) → turned 90° → (1, −1, 0) → +10 east.
        let t = m.triangles()[0][0];
        assert!(
            (t[0] - 11.0).abs() < 1e-12 && (t[1] + 1.0).abs() < 1e-12 && t[2].abs() < 1e-12,
            "{t:?}"
        );
    }

    #[test]
    fn bad_files_are_refused_at_their_line() {
        for (text, line, want) in [
            ("v 0 0 0\nv 1 0 0\nf 1 2 3\n", 3, "vertex 3 does not exist"),
            ("v 0 0\n", 1, "three"),
            ("v 0 0 nan\n", 1, "finite"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, "at least 3"),
            (
                "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 x 3\n",
                4,
                "not a vertex index",
            ),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 4, "vertex 0"),
            ("# nothing\nv 0 0 0\n", 2, "no faces"),
        ] {
            let e = read_obj(text, &identity()).unwrap_err();
            assert_eq!(e.line, line, "{text:?}: {e}");
            assert!(e.reason.contains(want), "{text:?}: {e}");
        }
    }
}
