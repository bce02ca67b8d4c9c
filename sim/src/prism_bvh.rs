//! Line of sight through prism buildings at city scale: a bounding-volume hierarchy over the
//! prisms' boxes (median splits along the longest axis, four prisms a leaf), traversed
//! any-hit, with the exact segment test of [`Prism::meets_segment`] at the leaves. Exact in f64,
//! so that it agrees with an independent polygon library to the last ulp of its inputs.

use crate::footprint::Prism;

/// Prisms per leaf.
const LEAF_SIZE: usize = 4;

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Leaf: the first prism's index in `order`; inner node: the right child's index (the
    /// left child follows the node).
    first_or_right: u32,
    /// Prisms in the leaf; 0 for an inner node.
    count: u32,
}

/// The hierarchy over a city's prisms.
#[derive(Debug, Clone, Default)]
pub struct PrismBvh {
    prisms: Vec<Prism>,
    nodes: Vec<Node>,
    /// Prism indices in leaf order.
    order: Vec<u32>,
}

fn box_of(p: &Prism) -> ([f64; 3], [f64; 3]) {
    let b = p.footprint.bounds();
    ([b[0], b[1], 0.0], [b[2], b[3], p.height_m])
}

impl PrismBvh {
    /// The hierarchy over `prisms`.
    pub fn new(prisms: Vec<Prism>) -> Self {
        let boxes: Vec<_> = prisms.iter().map(box_of).collect();
        let mut order: Vec<u32> = (0..prisms.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * prisms.len() / LEAF_SIZE + 1);
        if !prisms.is_empty() {
            build(&boxes, &mut order, 0, &mut nodes);
        }
        Self {
            prisms,
            nodes,
            order,
        }
    }

    /// The prisms, in the order given.
    pub fn prisms(&self) -> &[Prism] {
        &self.prisms
    }

    /// Whether the segment `from` + t (`to` − `from`), 0 ≤ t ≤ `t_max`, meets a prism.
    pub fn blocks(&self, from: [f64; 3], to: [f64; 3], t_max: f64) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
        let inv = d.map(|x| 1.0 / x);
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let index = stack[top];
            let node = &self.nodes[index as usize];
            if !slab(node, from, inv, t_max) {
                continue;
            }
            if node.count > 0 {
                let first = node.first_or_right as usize;
                let leaf = &self.order[first..first + node.count as usize];
                if leaf
                    .iter()
                    .any(|&i| self.prisms[i as usize].meets_segment(from, to, t_max))
                {
                    return true;
                }
            } else if top + 2 <= stack.len() {
                stack[top] = node.first_or_right;
                // The left child follows its parent.
                stack[top + 1] = index + 1;
                top += 2;
            }
        }
        false
    }
}

/// Whether the segment meets the node's box, by the slab test (touching counts).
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

/// Builds the subtree over `order[..]` (offset `first` in the full order) and returns its index.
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
    let axis = (0..2)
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
    fn the_hierarchy_answers_as_testing_every_prism() {
        let mut rng = StdRng::seed_from_u64(5);
        let prisms = city(&mut rng);
        let bvh = PrismBvh::new(prisms.clone());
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
            assert_eq!(bvh.blocks(a, b, 1.0), brute, "{a:?} → {b:?}");
            blocked += usize::from(brute);
        }
        // Both outcomes are exercised.
        assert!((2_000..18_000).contains(&blocked), "{blocked}");
        // Axis-parallel segments (infinite inverse directions).
        for p in &prisms[..50] {
            let b = p.footprint.bounds();
            let c = [(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0];
            assert!(
                bvh.blocks([c[0], c[1], 200.0], [c[0], c[1], 0.0], 1.0)
                    == prisms.iter().any(|q| q.meets_segment(
                        [c[0], c[1], 200.0],
                        [c[0], c[1], 0.0],
                        1.0
                    ))
            );
        }
    }
}
