//! The street network of a GeoJSON city: its streets' vertices as nodes (vertices within 1 mm
//! are one node, so streets that share an end meet there), their segments as edges weighted by
//! length, and shortest paths along it (Dijkstra) — how a route "from A to B along the streets"
//! becomes waypoints.

use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};

use nalgebra::Vector2;

use crate::geojson::Street;

/// The graph of a city's streets.
#[derive(Debug, Clone, Default)]
pub struct StreetNetwork {
    nodes: Vec<Vector2<f64>>,
    /// Per node: (neighbour, length m).
    edges: Vec<Vec<(usize, f64)>>,
}

/// The node key of a point: its coordinates in whole millimetres.
fn key(p: Vector2<f64>) -> (i64, i64) {
    (
        (p[0] * 1000.0).round() as i64,
        (p[1] * 1000.0).round() as i64,
    )
}

impl StreetNetwork {
    /// The network of `streets`.
    pub fn new(streets: &[Street]) -> Self {
        let mut index: HashMap<(i64, i64), usize> = HashMap::new();
        let mut net = Self::default();
        for s in streets {
            let ids: Vec<usize> = s
                .points_m
                .iter()
                .map(|&p| {
                    *index.entry(key(p)).or_insert_with(|| {
                        net.nodes.push(p);
                        net.edges.push(Vec::new());
                        net.nodes.len() - 1
                    })
                })
                .collect();
            for w in ids.windows(2) {
                let (a, b) = (w[0], w[1]);
                if a != b {
                    let len = (net.nodes[a] - net.nodes[b]).norm();
                    net.edges[a].push((b, len));
                    net.edges[b].push((a, len));
                }
            }
        }
        net
    }

    /// The nodes, in the order first met.
    pub fn nodes(&self) -> &[Vector2<f64>] {
        &self.nodes
    }

    /// Whether there are no streets.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node nearest `p`.
    fn nearest(&self, p: Vector2<f64>) -> Option<usize> {
        (0..self.nodes.len()).min_by(|&a, &b| {
            (self.nodes[a] - p)
                .norm_squared()
                .total_cmp(&(self.nodes[b] - p).norm_squared())
        })
    }

    /// The shortest path from node `from` to node `to`, as node indices, or `None` when they
    /// are not connected.
    fn path(&self, from: usize, to: usize) -> Option<Vec<usize>> {
        let mut dist = vec![f64::INFINITY; self.nodes.len()];
        let mut previous = vec![usize::MAX; self.nodes.len()];
        let mut heap = BinaryHeap::new();
        dist[from] = 0.0;
        // Distances as ordered bits: non-negative f64s order as their bit patterns.
        heap.push(Reverse((0u64, from)));
        while let Some(Reverse((d, n))) = heap.pop() {
            let d = f64::from_bits(d);
            if n == to {
                break;
            }
            if d > dist[n] {
                continue;
            }
            for &(m, len) in &self.edges[n] {
                let nd = d + len;
                if nd < dist[m] {
                    dist[m] = nd;
                    previous[m] = n;
                    heap.push(Reverse((nd.to_bits(), m)));
                }
            }
        }
        if !dist[to].is_finite() {
            return None;
        }
        let mut out = vec![to];
        while let Some(&last) = out.last() {
            if last == from {
                break;
            }
            out.push(previous[last]);
        }
        out.reverse();
        Some(out)
    }

    /// Waypoints along the streets through `via` in order (each snapped to its nearest street
    /// node), by the shortest path between consecutive ones — and, when `closed`, back from the
    /// last to the first, without repeating the first at the end. `Err` names the leg (its first
    /// via point's index) that the network does not connect.
    pub fn route(&self, via: &[Vector2<f64>], closed: bool) -> Result<Vec<Vector2<f64>>, usize> {
        let snapped: Vec<usize> = via.iter().filter_map(|&p| self.nearest(p)).collect();
        if snapped.len() != via.len() {
            return Err(0);
        }
        let mut legs: Vec<(usize, usize)> = snapped.windows(2).map(|w| (w[0], w[1])).collect();
        if closed {
            legs.push((snapped[snapped.len() - 1], snapped[0]));
        }
        let mut nodes: Vec<usize> = vec![snapped[0]];
        for (leg, &(a, b)) in legs.iter().enumerate() {
            let path = self.path(a, b).ok_or(leg)?;
            nodes.extend(path.into_iter().skip(1));
        }
        if closed && nodes.len() > 1 && nodes.last() == nodes.first() {
            nodes.pop();
        }
        nodes.dedup();
        Ok(nodes.into_iter().map(|n| self.nodes[n]).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn street(points: &[[f64; 2]]) -> Street {
        Street {
            name: None,
            points_m: points.iter().map(|p| Vector2::new(p[0], p[1])).collect(),
        }
    }

    /// A 2 × 2 grid of 100 m squares, without the middle street's western half, and a detour.
    fn grid() -> StreetNetwork {
        StreetNetwork::new(&[
            street(&[[0.0, 0.0], [100.0, 0.0], [200.0, 0.0]]),
            street(&[[100.0, 100.0], [200.0, 100.0]]),
            street(&[[0.0, 200.0], [100.0, 200.0], [200.0, 200.0]]),
            street(&[[0.0, 0.0], [0.0, 100.0], [0.0, 200.0]]),
            street(&[[100.0, 0.0], [100.0, 100.0], [100.0, 200.0]]),
            street(&[[200.0, 0.0], [200.0, 100.0], [200.0, 200.0]]),
            street(&[[500.0, 500.0], [600.0, 500.0]]),
        ])
    }

    #[test]
    fn shortest_paths_follow_the_streets() {
        let g = grid();
        // From (0, 100) east: the middle street's western half is missing, so the car goes
        // round by (0, 0) or (0, 200) and the middle avenue — 400 m either way.
        let r = g
            .route(
                &[Vector2::new(3.0, 98.0), Vector2::new(199.0, 101.0)],
                false,
            )
            .unwrap();
        let length: f64 = r.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        assert!((length - 400.0).abs() < 1e-9, "{r:?}");
        assert_eq!(
            r[0],
            Vector2::new(0.0, 100.0),
            "snapped to the nearest node"
        );
        assert_eq!(*r.last().unwrap(), Vector2::new(200.0, 100.0));
        // Every leg is a street segment: 100 m long, axis-parallel.
        assert!(
            r.windows(2)
                .all(|w| ((w[1] - w[0]).norm() - 100.0).abs() < 1e-9)
        );
    }

    #[test]
    fn a_closed_route_comes_back_along_the_streets() {
        let g = grid();
        let via = [Vector2::new(0.0, 0.0), Vector2::new(200.0, 200.0)];
        let r = g.route(&via, true).unwrap();
        // There and back: 400 m each way, 8 segments, the first node not repeated.
        assert_eq!(r.len(), 8, "{r:?}");
        assert_ne!(r.first(), r.last());
    }

    #[test]
    fn disconnected_legs_are_named() {
        let g = grid();
        let via = [
            Vector2::new(0.0, 0.0),
            Vector2::new(100.0, 0.0),
            Vector2::new(550.0, 500.0),
        ];
        assert_eq!(g.route(&via, false), Err(1));
    }
}
