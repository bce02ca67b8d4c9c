//! City scenes: the ground, the buildings and the street routes, as read from
//! `assets/scenes/*.toml`.
//!
//! Buildings are boxes standing on the ground (footprint centre and size in metres, height,
//! yaw). A `city_grid` table generates a block grid of buildings with streets between them,
//! heights drawn from a seeded generator. Routes are named waypoint polylines (vehicles follow
//! them with `MotionClass::Route`).

use nalgebra::Vector2;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use serde::{Deserialize, Serialize};

/// A scene as written in its TOML file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name for logs.
    pub name: String,
    /// Ground extent [east, north] (m), centred on the origin.
    pub ground_size_m: [f64; 2],
    /// Explicit buildings.
    #[serde(default)]
    pub buildings: Vec<Building>,
    /// A generated block grid, added to the explicit buildings.
    #[serde(default)]
    pub city_grid: Option<CityGrid>,
    /// Street routes.
    #[serde(default)]
    pub routes: Vec<Route>,
}

/// A box-shaped building.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Building {
    /// Footprint centre [east, north] (m).
    pub centre_m: [f64; 2],
    /// Footprint size [along its x, along its y] (m).
    pub size_m: [f64; 2],
    /// Height (m).
    pub height_m: f64,
    /// Rotation of the footprint, counter-clockwise from east (deg).
    #[serde(default)]
    pub yaw_deg: f64,
}

/// A generated grid of city blocks, one building per block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CityGrid {
    /// South-west corner of the first block [east, north] (m).
    pub origin_m: [f64; 2],
    /// Number of blocks [east, north].
    pub blocks: [usize; 2],
    /// Block footprint [east, north] (m).
    pub block_size_m: [f64; 2],
    /// Street width between blocks (m).
    pub street_width_m: f64,
    /// Building heights are drawn uniformly from [min, max] (m).
    pub height_range_m: [f64; 2],
    /// Seed of the height draw.
    pub seed: u64,
}

/// A named street route.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Route {
    /// Name that scenarios refer to.
    pub name: String,
    /// Waypoints [east, north] (m), in driving order.
    pub waypoints_m: Vec<[f64; 2]>,
    /// Drive back to the first waypoint and go round again.
    #[serde(default)]
    pub closed: bool,
}

/// A scene that makes no sense, with the offending field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {reason}")]
pub struct SceneError {
    /// Field path, e.g. `buildings[2].height_m`.
    pub field: String,
    /// What was expected.
    pub reason: String,
}

fn check(ok: bool, field: impl Into<String>, reason: impl Into<String>) -> Result<(), SceneError> {
    if ok {
        Ok(())
    } else {
        Err(SceneError {
            field: field.into(),
            reason: reason.into(),
        })
    }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Scene {
    /// Checks every value, naming the field at fault.
    pub fn validate(&self) -> Result<(), SceneError> {
        check(
            finite(&self.ground_size_m) && self.ground_size_m.iter().all(|s| *s > 0.0),
            "ground_size_m",
            "expected two positive sizes in metres",
        )?;
        for (i, b) in self.buildings.iter().enumerate() {
            let f = |name: &str| format!("buildings[{i}].{name}");
            check(
                finite(&b.centre_m),
                f("centre_m"),
                "expected finite coordinates",
            )?;
            check(
                finite(&b.size_m) && b.size_m.iter().all(|s| *s > 0.0),
                f("size_m"),
                "expected two positive sizes in metres",
            )?;
            check(
                b.height_m.is_finite() && b.height_m > 0.0,
                f("height_m"),
                "expected a positive height in metres",
            )?;
            check(
                b.yaw_deg.is_finite(),
                f("yaw_deg"),
                "expected a finite angle in degrees",
            )?;
        }
        if let Some(g) = &self.city_grid {
            check(
                finite(&g.origin_m),
                "city_grid.origin_m",
                "expected finite coordinates",
            )?;
            check(
                g.blocks.iter().all(|n| *n > 0),
                "city_grid.blocks",
                "expected at least one block each way",
            )?;
            check(
                finite(&g.block_size_m) && g.block_size_m.iter().all(|s| *s > 0.0),
                "city_grid.block_size_m",
                "expected two positive sizes in metres",
            )?;
            check(
                g.street_width_m.is_finite() && g.street_width_m > 0.0,
                "city_grid.street_width_m",
                "expected a positive width in metres",
            )?;
            let [lo, hi] = g.height_range_m;
            check(
                lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi,
                "city_grid.height_range_m",
                "expected [min, max] with 0 < min ≤ max",
            )?;
        }
        for (i, r) in self.routes.iter().enumerate() {
            check(
                r.waypoints_m.len() >= 2,
                format!("routes[{i}].waypoints_m"),
                "a route needs at least two waypoints",
            )?;
            check(
                r.waypoints_m.iter().all(|w| finite(w)),
                format!("routes[{i}].waypoints_m"),
                "expected finite coordinates",
            )?;
            check(
                self.routes[..i].iter().all(|o| o.name != r.name),
                format!("routes[{i}].name"),
                format!("route name `{}` is used twice", r.name),
            )?;
        }
        Ok(())
    }

    /// The explicit buildings followed by the generated grid.
    pub fn all_buildings(&self) -> Vec<Building> {
        let mut out = self.buildings.clone();
        if let Some(g) = &self.city_grid {
            let mut rng = StdRng::seed_from_u64(g.seed);
            let pitch = [
                g.block_size_m[0] + g.street_width_m,
                g.block_size_m[1] + g.street_width_m,
            ];
            for j in 0..g.blocks[1] {
                for i in 0..g.blocks[0] {
                    let [lo, hi] = g.height_range_m;
                    let h = if hi > lo {
                        rng.random_range(lo..=hi)
                    } else {
                        lo
                    };
                    out.push(Building {
                        centre_m: [
                            g.origin_m[0] + i as f64 * pitch[0] + g.block_size_m[0] / 2.0,
                            g.origin_m[1] + j as f64 * pitch[1] + g.block_size_m[1] / 2.0,
                        ],
                        size_m: g.block_size_m,
                        height_m: h,
                        yaw_deg: 0.0,
                    });
                }
            }
        }
        out
    }

    /// The route of that name.
    pub fn route(&self, name: &str) -> Option<&Route> {
        self.routes.iter().find(|r| r.name == name)
    }
}

impl Building {
    /// The footprint's corners [east, north] (m), counter-clockwise.
    pub fn corners(&self) -> [Vector2<f64>; 4] {
        let (s, c) = self.yaw_deg.to_radians().sin_cos();
        let (hx, hy) = (self.size_m[0] / 2.0, self.size_m[1] / 2.0);
        let centre = Vector2::new(self.centre_m[0], self.centre_m[1]);
        [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
            .map(|(x, y)| centre + Vector2::new(c * x - s * y, s * x + c * y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_scene() -> Scene {
        Scene {
            name: "grid".into(),
            ground_size_m: [400.0, 400.0],
            buildings: vec![],
            city_grid: Some(CityGrid {
                origin_m: [-100.0, -100.0],
                blocks: [3, 2],
                block_size_m: [40.0, 30.0],
                street_width_m: 15.0,
                height_range_m: [10.0, 60.0],
                seed: 3,
            }),
            routes: vec![],
        }
    }

    #[test]
    fn grid_places_blocks_with_streets_between() {
        let b = grid_scene().all_buildings();
        assert_eq!(b.len(), 6);
        assert_eq!(b[0].centre_m, [-80.0, -85.0]);
        // Next block east: one block plus one street further.
        assert_eq!(b[1].centre_m, [-80.0 + 55.0, -85.0]);
        assert_eq!(b[3].centre_m, [-80.0, -85.0 + 45.0]);
        assert!(b.iter().all(|x| (10.0..=60.0).contains(&x.height_m)));
        // Same seed, same city.
        assert_eq!(b, grid_scene().all_buildings());
    }

    #[test]
    fn rotated_footprint_corners() {
        let b = Building {
            centre_m: [10.0, 0.0],
            size_m: [4.0, 2.0],
            height_m: 5.0,
            yaw_deg: 90.0,
        };
        let c = b.corners();
        assert!((c[0] - Vector2::new(11.0, -2.0)).norm() < 1e-12);
        assert!((c[2] - Vector2::new(9.0, 2.0)).norm() < 1e-12);
    }

    #[test]
    fn validation_names_the_field() {
        let mut s = grid_scene();
        s.buildings.push(Building {
            centre_m: [0.0, 0.0],
            size_m: [1.0, 1.0],
            height_m: -3.0,
            yaw_deg: 0.0,
        });
        assert_eq!(s.validate().unwrap_err().field, "buildings[0].height_m");
        let mut s = grid_scene();
        s.city_grid.as_mut().unwrap().height_range_m = [50.0, 10.0];
        assert_eq!(s.validate().unwrap_err().field, "city_grid.height_range_m");
    }
}

#[cfg(test)]
mod shipped_scenes {
    use super::*;

    #[test]
    fn shipped_scenes_parse_and_validate() {
        for text in [
            include_str!("../../assets/scenes/open.toml"),
            include_str!("../../assets/scenes/city.toml"),
        ] {
            let s: Scene = toml::from_str(text).unwrap();
            s.validate().unwrap();
        }
        let city: Scene = toml::from_str(include_str!("../../assets/scenes/city.toml")).unwrap();
        let b = city.all_buildings();
        assert_eq!(b.len(), 9);
        assert!(b.iter().all(|x| (10.0..=60.0).contains(&x.height_m)));
        assert!(city.route("inner-loop").is_some() && city.route("crosstown").is_some());
    }
}
