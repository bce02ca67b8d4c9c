//! `[distractors]`: other traffic on the scene's routes, some perhaps in the target's colour —
//! the spec ([`DistractorSpec`]), its ranges, checked as it converts into [`Traffic`], and the
//! vehicles placed along the routes from the traffic's seeded stream ([`Traffic::place`]).

use nalgebra::Vector2;
use rand::RngExt;
use serde::{Deserialize, Serialize};
use skytrack_sim::fixed_array::{exact, exact_each};
use skytrack_sim::motion::{MotionClass, TargetMotion};
use skytrack_sim::scene::{Route, Scene};
use skytrack_sim::streets::StreetNetwork;

use super::uav::MAX_SPEED_MPS;
use crate::config::check::{each, need, within};
use crate::config::{Invalid, clip};
use crate::streams::Streams;

/// Most distractor vehicles in one scenario.
pub const MAX_DISTRACTORS: usize = 500;

/// `[distractors]`: other vehicles driving the scene's routes, some perhaps in the target's
/// colour, for the colour detector to tell apart. Distractor i drives `routes[i mod n]` in
/// `colours[i mod m]`, starting at a seeded random point along it, at a seeded random speed in
/// `speed_mps`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DistractorSpec {
    /// How many.
    pub count: usize,
    /// Routes of the scene they drive (empty: every route of the scene).
    pub routes: Vec<String>,
    /// Linear RGB colours in [0, 1], cycled (three components each, no more, no fewer).
    #[serde(deserialize_with = "exact_each")]
    pub colours: Vec<[f64; 3]>,
    /// Range of their cruise speeds [min, max] (m/s).
    #[serde(deserialize_with = "exact")]
    pub speed_mps: [f64; 2],
    /// Seed of their starts and speeds (default: the scenario's seed).
    pub seed: Option<u64>,
    /// Drive the scene's street network instead of its routes: each distractor goes from a
    /// street node to another, both drawn, along the shortest path and back, round and round.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub streets: bool,
}

/// The colour of the target vehicles (linear RGB).
pub const TARGET_COLOUR: [f64; 3] = [0.92, 0.12, 0.10];

impl Default for DistractorSpec {
    fn default() -> Self {
        Self {
            count: 0,
            routes: Vec::new(),
            colours: vec![
                TARGET_COLOUR,
                [0.15, 0.35, 0.75],
                [0.90, 0.90, 0.88],
                [0.20, 0.20, 0.22],
            ],
            speed_mps: [4.0, 9.0],
            seed: None,
            streets: false,
        }
    }
}

impl DistractorSpec {
    /// No distractors, and nothing else set.
    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }
}

/// A distractor vehicle: how it drives and its colour (linear RGB).
#[derive(Debug, Clone, PartialEq)]
pub struct Distractor {
    /// Its motion (a route).
    pub motion: TargetMotion,
    /// Its colour.
    pub colour: [f64; 3],
}

/// The traffic settings, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Traffic {
    spec: DistractorSpec,
}

impl TryFrom<&DistractorSpec> for Traffic {
    type Error = Invalid;

    /// The count, colours and speeds against their ranges (routes are resolved in the scene by
    /// [`Traffic::place`]).
    fn try_from(d: &DistractorSpec) -> Result<Self, Invalid> {
        need(
            d.count <= MAX_DISTRACTORS,
            "count",
            format!(
                "expected at most {MAX_DISTRACTORS} distractors, got {}",
                d.count
            ),
        )?;
        need(
            !d.colours.is_empty() || d.count == 0,
            "colours",
            "expected at least one colour",
        )?;
        for (i, c) in d.colours.iter().enumerate() {
            each(
                &format!("colours[{i}]"),
                c,
                [0.0, 1.0],
                "a linear RGB value",
            )?;
        }
        let [lo, hi] = d.speed_mps;
        need(
            within(lo, [0.1, MAX_SPEED_MPS]) && within(hi, [0.1, MAX_SPEED_MPS]) && lo <= hi,
            "speed_mps",
            format!(
                "expected [min, max] with 0.1 ≤ min ≤ max ≤ {MAX_SPEED_MPS} m/s, got [{lo}, {hi}]"
            ),
        )?;
        Ok(Self { spec: d.clone() })
    }
}

impl Traffic {
    /// The distractors in `scene`: distractor i drives `routes[i mod n]` from a point drawn
    /// along it at a speed drawn in `speed_mps`, in `colours[i mod m]`; a start within 8 m of a
    /// target's is drawn again (up to 20 times). The draws come from the traffic stream of the
    /// `[distractors]` seed, else `scenario_seed` (the scenario file's).
    pub fn place(
        &self,
        scene: &Scene,
        targets: &[TargetMotion],
        scenario_seed: u64,
    ) -> Result<Vec<Distractor>, Invalid> {
        let d = &self.spec;
        if d.count == 0 {
            return Ok(Vec::new());
        }
        let routes = if d.streets {
            Vec::new()
        } else {
            self.routes(scene)?
        };
        // The street network, built only for street traffic.
        let network = if d.streets {
            StreetNetwork::new(&scene.streets)
        } else {
            StreetNetwork::default()
        };
        need(
            !d.streets || !network.is_empty(),
            "streets",
            "the scene has no streets (LineStrings tagged `highway` in its GeoJSON file)",
        )?;
        let mut rng = Streams::traffic(d.seed.unwrap_or(scenario_seed));
        let mut out = Vec::with_capacity(d.count);
        for i in 0..d.count {
            let (waypoints, closed) = if d.streets {
                (street_loop(&network, &mut rng)?, true)
            } else {
                let r = routes[i % routes.len()];
                let w = r
                    .waypoints_m
                    .iter()
                    .map(|w| Vector2::new(w[0], w[1]))
                    .collect();
                (w, r.closed)
            };
            let mut start = waypoints[0];
            for _ in 0..20 {
                start = point_along(&waypoints, closed, rng.random_range(0.0..1.0));
                if targets.iter().all(|t| (t.start - start).norm() > 8.0) {
                    break;
                }
            }
            let [lo, hi] = d.speed_mps;
            let speed = if hi > lo {
                rng.random_range(lo..hi)
            } else {
                lo
            };
            out.push(Distractor {
                motion: TargetMotion {
                    class: MotionClass::Route {
                        waypoints,
                        speed_mps: speed,
                        closed,
                    },
                    start,
                    max_speed_mps: speed,
                },
                colour: d.colours[i % d.colours.len()],
            });
        }
        Ok(out)
    }

    /// The routes the traffic drives: those named, or every route of the scene.
    ///
    /// (With `streets`, [`street_loop`] draws each distractor's own instead.)
    fn routes<'s>(&self, scene: &'s Scene) -> Result<Vec<&'s Route>, Invalid> {
        let routes: Vec<&Route> = if self.spec.routes.is_empty() {
            scene.routes.iter().collect()
        } else {
            self.spec
                .routes
                .iter()
                .enumerate()
                .map(|(i, name)| {
                    scene.route(name).ok_or_else(|| {
                        Invalid::at(
                            &format!("routes[{i}]"),
                            format!(
                                "expected a route of scene `{}`, got `{}`",
                                clip(&scene.name),
                                clip(name)
                            ),
                        )
                    })
                })
                .collect::<Result<_, _>>()?
        };
        need(
            !routes.is_empty(),
            "routes",
            format!(
                "scene `{}` has no routes for traffic to drive",
                clip(&scene.name)
            ),
        )?;
        Ok(routes)
    }
}

/// The point a `fraction` of the way along a polyline (by arc length).
/// A closed route on the streets for one distractor: from a drawn street node to another drawn
/// one along the shortest path and back (up to 20 draws for a pair the streets connect).
fn street_loop(
    network: &StreetNetwork,
    rng: &mut rand::rngs::StdRng,
) -> Result<Vec<Vector2<f64>>, Invalid> {
    let nodes = network.nodes();
    for _ in 0..20 {
        let (a, b) = (
            rng.random_range(0..nodes.len()),
            rng.random_range(0..nodes.len()),
        );
        if let Ok(path) = network.route(&[nodes[a], nodes[b]], true)
            && path.len() >= 2
        {
            return Ok(path);
        }
    }
    Err(Invalid::at(
        "streets",
        "20 draws of two street nodes found no pair the streets connect",
    ))
}

fn point_along(waypoints: &[Vector2<f64>], closed: bool, fraction: f64) -> Vector2<f64> {
    let mut points = waypoints.to_vec();
    if closed && let Some(&first) = waypoints.first() {
        points.push(first);
    }
    let total: f64 = points.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let mut left = fraction * total;
    for w in points.windows(2) {
        let len = (w[1] - w[0]).norm();
        if left <= len && len > 0.0 {
            return w[0] + (w[1] - w[0]) * (left / len);
        }
        left -= len;
    }
    points.last().copied().unwrap_or_default()
}
