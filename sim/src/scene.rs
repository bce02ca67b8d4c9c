//! City scenes: the ground, the buildings and the street routes, as read from
//! `assets/scenes/*.toml`.
//!
//! Buildings are boxes standing on the ground (footprint centre and size in metres, height,
//! yaw). A `city_grid` table generates a block grid of buildings with streets between them,
//! heights drawn from a seeded generator. Routes are named waypoint polylines (vehicles follow
//! them with `MotionClass::Route`). A `[geojson]` table names a GeoJSON file of footprints and
//! streets ([`crate::geojson`]); whoever loads the scene reads that file and hands its text to
//! [`Scene::add_geojson`], which adds its buildings as prisms ([`crate::footprint`]).

use nalgebra::Vector2;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use serde::{Deserialize, Serialize};

use crate::footprint::Prism;
use crate::geojson::{self, Coordinates, GeoJsonError, Reading, Street};
use crate::mesh::{ObjError, Placement, TriMesh};
use crate::streets::StreetNetwork;

/// A scene as written in its TOML file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name for logs.
    pub name: String,
    /// Ground extent [east, north] (m), centred on the origin.
    #[serde(deserialize_with = "crate::fixed_array::exact")]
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
    /// Buildings (and streets) from a GeoJSON file.
    #[serde(default)]
    pub geojson: Option<GeoJsonSource>,
    /// The GeoJSON file's buildings, once [`Scene::add_geojson`] read it.
    #[serde(skip)]
    pub prisms: Vec<Prism>,
    /// The GeoJSON file's streets, once [`Scene::add_geojson`] read it.
    #[serde(skip)]
    pub streets: Vec<Street>,
    /// Static triangle meshes from OBJ files.
    #[serde(default)]
    pub meshes: Vec<MeshSource>,
    /// The meshes, once [`Scene::add_mesh`] read them, in the order of `meshes`.
    #[serde(skip)]
    pub mesh_models: Vec<TriMesh>,
}

/// A `[[meshes]]` entry: a Wavefront OBJ file of a static mesh, and where it goes.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSource {
    /// The file, relative to the scene file.
    pub file: String,
    /// File units to metres.
    #[serde(default = "unit_scale")]
    pub scale: f64,
    /// The file's up axis: `z` (default) or `y` (Blender's and glTF's exports).
    #[serde(default)]
    pub up: UpAxis,
    /// Rotation about the vertical, counter-clockwise from east (deg), after scaling.
    #[serde(default)]
    pub yaw_deg: f64,
    /// Offset [east, north, up] (m), applied last.
    #[serde(default, deserialize_with = "crate::fixed_array::exact")]
    pub offset_m: [f64; 3],
}

/// Which axis of a mesh file points up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum UpAxis {
    /// z up, as the scene.
    #[default]
    Z,
    /// y up.
    Y,
}

fn unit_scale() -> f64 {
    1.0
}

/// The `[geojson]` table: a GeoJSON file of building footprints and streets, and how to read it.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GeoJsonSource {
    /// The file, relative to the scene file.
    pub file: String,
    /// `lonlat` (WGS84 degrees, projected about the origin) or `metres` (the scene's frame).
    #[serde(default)]
    pub coordinates: CoordinateKind,
    /// [longitude, latitude] of the scene origin (degrees); the centre of the data's bounding
    /// box when left out. Only with `coordinates = "lonlat"`.
    #[serde(default, deserialize_with = "crate::fixed_array::exact_option")]
    pub origin_lonlat_deg: Option<[f64; 2]>,
    /// Storey height for `building:levels` (m).
    #[serde(default = "default_storey_height_m")]
    pub storey_height_m: f64,
    /// Height of a building with neither `height` nor `building:levels` (m).
    #[serde(default = "default_building_height_m")]
    pub default_height_m: f64,
}

/// How a GeoJSON file's coordinates read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CoordinateKind {
    /// WGS84 longitude and latitude (degrees), as RFC 7946 says.
    #[default]
    Lonlat,
    /// East and north (m) in the scene's frame.
    Metres,
}

fn default_storey_height_m() -> f64 {
    3.0
}

fn default_building_height_m() -> f64 {
    10.0
}

/// A box-shaped building.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Building {
    /// Footprint centre [east, north] (m).
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub centre_m: [f64; 2],
    /// Footprint size [along its x, along its y] (m).
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub size_m: [f64; 2],
    /// Height (m).
    pub height_m: f64,
    /// Rotation of the footprint, counter-clockwise from east (deg); `yaw_deg` in scene files.
    #[serde(default, rename = "yaw_deg")]
    pub yaw_ccw_from_east_deg: f64,
}

/// A generated grid of city blocks, one building per block.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CityGrid {
    /// South-west corner of the first block [east, north] (m).
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub origin_m: [f64; 2],
    /// Number of blocks [east, north].
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub blocks: [usize; 2],
    /// Block footprint [east, north] (m).
    #[serde(deserialize_with = "crate::fixed_array::exact")]
    pub block_size_m: [f64; 2],
    /// Street width between blocks (m).
    pub street_width_m: f64,
    /// Building heights are drawn uniformly from [min, max] (m).
    #[serde(deserialize_with = "crate::fixed_array::exact")]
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
    /// Waypoints [east, north] (m), in driving order; filled in from `along_streets` when that
    /// is given instead.
    #[serde(default, deserialize_with = "crate::fixed_array::exact_each")]
    pub waypoints_m: Vec<[f64; 2]>,
    /// Points [east, north] (m) to drive through in order along the scene's GeoJSON streets,
    /// by the shortest path between consecutive ones, each snapped to its nearest street node
    /// ([`Scene::route_along_streets`]); instead of `waypoints_m`.
    #[serde(default, deserialize_with = "crate::fixed_array::exact_each")]
    pub along_streets: Vec<[f64; 2]>,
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

/// Largest coordinate magnitude anywhere in a scene (m): a world 200 km across.
pub const MAX_COORDINATE_M: f64 = 100_000.0;
/// Most buildings a scene may hold, explicit and generated together.
pub const MAX_BUILDINGS: usize = 10_000;
/// Most waypoints a route may have.
pub const MAX_ROUTE_WAYPOINTS: usize = 10_000;
/// Smallest building footprint side and height (m): thinner boxes are modelling mistakes that
/// still block rays.
pub const MIN_BUILDING_SIZE_M: f64 = 0.5;
/// Largest building footprint side (m).
pub const MAX_BUILDING_SIDE_M: f64 = 10_000.0;
/// Largest building height (m).
pub const MAX_BUILDING_HEIGHT_M: f64 = 2_000.0;
/// Ground extent per side (m).
pub const GROUND_SIZE_RANGE_M: [f64; 2] = [10.0, 2.0 * MAX_COORDINATE_M];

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

fn within(v: f64, [lo, hi]: [f64; 2]) -> bool {
    v.is_finite() && (lo..=hi).contains(&v)
}

fn coordinates(v: &[f64]) -> bool {
    v.iter()
        .all(|x| within(*x, [-MAX_COORDINATE_M, MAX_COORDINATE_M]))
}

impl Scene {
    /// Checks every value against its documented range, naming the field at fault.
    pub fn validate(&self) -> Result<(), SceneError> {
        let m = MAX_COORDINATE_M;
        check(
            !self.name.trim().is_empty() && self.name.chars().count() <= 64,
            "name",
            "expected a name of 1 to 64 characters",
        )?;
        let [g0, g1] = GROUND_SIZE_RANGE_M;
        check(
            self.ground_size_m
                .iter()
                .all(|s| within(*s, GROUND_SIZE_RANGE_M)),
            "ground_size_m",
            format!("expected two sizes in [{g0}, {g1}] m"),
        )?;
        let side = [MIN_BUILDING_SIZE_M, MAX_BUILDING_SIDE_M];
        let height = [MIN_BUILDING_SIZE_M, MAX_BUILDING_HEIGHT_M];
        for (i, b) in self.buildings.iter().enumerate() {
            let f = |name: &str| format!("buildings[{i}].{name}");
            check(
                coordinates(&b.centre_m),
                f("centre_m"),
                format!("expected coordinates within ±{m} m"),
            )?;
            check(
                b.size_m.iter().all(|s| within(*s, side)),
                f("size_m"),
                format!("expected two sizes in [{}, {}] m", side[0], side[1]),
            )?;
            check(
                within(b.height_m, height),
                f("height_m"),
                format!("expected a height in [{}, {}] m", height[0], height[1]),
            )?;
            check(
                within(b.yaw_ccw_from_east_deg, [-360.0, 360.0]),
                f("yaw_deg"),
                "expected an angle in [-360, 360] degrees",
            )?;
        }
        self.validate_geojson()?;
        self.validate_meshes()?;
        let mut count = self.buildings.len() + self.prisms.len();
        if let Some(g) = &self.city_grid {
            check(
                coordinates(&g.origin_m),
                "city_grid.origin_m",
                format!("expected coordinates within ±{m} m"),
            )?;
            let blocks = g.blocks[0].saturating_mul(g.blocks[1]);
            check(
                g.blocks.iter().all(|n| *n > 0) && blocks <= MAX_BUILDINGS,
                "city_grid.blocks",
                format!(
                    "expected at least one block each way and at most {MAX_BUILDINGS} in all, got \
                     {} × {}",
                    g.blocks[0], g.blocks[1]
                ),
            )?;
            count = count.saturating_add(blocks);
            check(
                g.block_size_m.iter().all(|s| within(*s, side)),
                "city_grid.block_size_m",
                format!("expected two sizes in [{}, {}] m", side[0], side[1]),
            )?;
            check(
                within(g.street_width_m, [1.0, 1_000.0]),
                "city_grid.street_width_m",
                "expected a width in [1, 1000] m",
            )?;
            let [lo, hi] = g.height_range_m;
            check(
                within(lo, height) && within(hi, height) && lo <= hi,
                "city_grid.height_range_m",
                format!(
                    "expected [min, max] with {} ≤ min ≤ max ≤ {} m",
                    height[0], height[1]
                ),
            )?;
            // The far corner of the grid must stay in the world too.
            let far = [0, 1].map(|a| {
                g.origin_m[a] + g.blocks[a] as f64 * (g.block_size_m[a] + g.street_width_m)
            });
            check(
                coordinates(&far),
                "city_grid",
                format!("the grid reaches beyond ±{m} m"),
            )?;
        }
        check(
            count <= MAX_BUILDINGS,
            "buildings",
            format!("{count} buildings in all; the limit is {MAX_BUILDINGS}"),
        )?;
        self.validate_routes()
    }

    fn validate_routes(&self) -> Result<(), SceneError> {
        let m = MAX_COORDINATE_M;
        for (i, r) in self.routes.iter().enumerate() {
            check(
                !r.name.trim().is_empty(),
                format!("routes[{i}].name"),
                "expected a non-empty name",
            )?;
            if !r.along_streets.is_empty() {
                check(
                    (2..=MAX_ROUTE_WAYPOINTS).contains(&r.along_streets.len())
                        && r.along_streets.iter().all(|w| coordinates(w)),
                    format!("routes[{i}].along_streets"),
                    format!(
                        "expected 2 to {MAX_ROUTE_WAYPOINTS} points within ±{m} m to drive through"
                    ),
                )?;
                // Not yet routed along the streets: nothing more to check.
                if r.waypoints_m.is_empty() {
                    continue;
                }
            }
            check(
                (2..=MAX_ROUTE_WAYPOINTS).contains(&r.waypoints_m.len()),
                format!("routes[{i}].waypoints_m"),
                format!("a route needs 2 to {MAX_ROUTE_WAYPOINTS} waypoints (or `along_streets`)"),
            )?;
            check(
                r.waypoints_m.iter().all(|w| coordinates(w)),
                format!("routes[{i}].waypoints_m"),
                format!("expected coordinates within ±{m} m"),
            )?;
            check(
                r.waypoints_m.windows(2).all(|w| w[0] != w[1]),
                format!("routes[{i}].waypoints_m"),
                "consecutive waypoints must differ",
            )?;
            check(
                self.routes[..i].iter().all(|o| o.name != r.name),
                format!("routes[{i}].name"),
                format!("route name `{}` is used twice", r.name),
            )?;
        }
        Ok(())
    }

    fn validate_meshes(&self) -> Result<(), SceneError> {
        let m = MAX_COORDINATE_M;
        check(self.meshes.len() <= 64, "meshes", "at most 64 meshes")?;
        for (i, mesh) in self.meshes.iter().enumerate() {
            let f = |name: &str| format!("meshes[{i}].{name}");
            check(
                !mesh.file.trim().is_empty(),
                f("file"),
                "expected a file name",
            )?;
            check(
                within(mesh.scale, [1e-6, 1e6]),
                f("scale"),
                "expected a scale in [1e-6, 1e6]",
            )?;
            check(
                within(mesh.yaw_deg, [-360.0, 360.0]),
                f("yaw_deg"),
                "expected an angle in [-360, 360] degrees",
            )?;
            check(
                coordinates(&mesh.offset_m),
                f("offset_m"),
                format!("expected an offset within ±{m} m"),
            )?;
        }
        for (i, model) in self.mesh_models.iter().enumerate() {
            let inside = model
                .bounds()
                .is_none_or(|(lo, hi)| coordinates(&lo) && coordinates(&hi));
            check(
                inside,
                format!("meshes[{i}].file"),
                format!("the placed mesh reaches beyond ±{m} m"),
            )?;
        }
        Ok(())
    }

    /// Reads mesh `i` of `[[meshes]]`, given its file's `text`, and places it.
    pub fn add_mesh(&mut self, i: usize, text: &str) -> Result<(), ObjError> {
        let Some(source) = self.meshes.get(i) else {
            return Ok(());
        };
        let placement = Placement {
            scale: source.scale,
            y_up: source.up == UpAxis::Y,
            yaw_rad: source.yaw_deg.to_radians(),
            offset_m: source.offset_m,
        };
        let model = crate::mesh::read_obj(text, &placement)?;
        self.mesh_models.truncate(i);
        self.mesh_models.push(model);
        Ok(())
    }

    fn validate_geojson(&self) -> Result<(), SceneError> {
        let Some(g) = &self.geojson else {
            return Ok(());
        };
        check(
            !g.file.trim().is_empty(),
            "geojson.file",
            "expected a file name",
        )?;
        check(
            within(g.storey_height_m, [1.0, 10.0]),
            "geojson.storey_height_m",
            "expected a storey height in [1, 10] m",
        )?;
        check(
            within(
                g.default_height_m,
                [MIN_BUILDING_SIZE_M, MAX_BUILDING_HEIGHT_M],
            ),
            "geojson.default_height_m",
            format!("expected a height in [{MIN_BUILDING_SIZE_M}, {MAX_BUILDING_HEIGHT_M}] m"),
        )?;
        if let Some([lon, lat]) = g.origin_lonlat_deg {
            check(
                g.coordinates == CoordinateKind::Lonlat,
                "geojson.origin_lonlat_deg",
                "an origin is for `coordinates = \"lonlat\"` only",
            )?;
            check(
                (-180.0..=180.0).contains(&lon) && (-85.0..=85.0).contains(&lat),
                "geojson.origin_lonlat_deg",
                "expected [longitude in [-180, 180], latitude in [-85, 85]] degrees",
            )?;
        }
        let m = MAX_COORDINATE_M;
        for (i, p) in self.prisms.iter().enumerate() {
            let b = p.footprint.bounds();
            check(
                coordinates(&b),
                "geojson.file",
                format!("building {i} of the file reaches beyond ±{m} m of the origin"),
            )?;
        }
        Ok(())
    }

    /// Reads the `[geojson]` table's file, given as `text`: its buildings become
    /// [`Scene::prisms`] and its streets [`Scene::streets`]. A scene without the table takes
    /// nothing.
    pub fn add_geojson(&mut self, text: &str) -> Result<(), GeoJsonError> {
        let Some(g) = &self.geojson else {
            return Ok(());
        };
        let reading = Reading {
            coordinates: match g.coordinates {
                CoordinateKind::Lonlat => Coordinates::LonLat {
                    origin_deg: g.origin_lonlat_deg,
                },
                CoordinateKind::Metres => Coordinates::Metres,
            },
            storey_height_m: g.storey_height_m,
            default_height_m: g.default_height_m,
            height_range_m: [MIN_BUILDING_SIZE_M, MAX_BUILDING_HEIGHT_M],
        };
        let city = geojson::read(text, &reading)?;
        if city.buildings.len() > MAX_BUILDINGS {
            return Err(GeoJsonError {
                at: "features".into(),
                reason: format!(
                    "{} buildings; a scene may hold at most {MAX_BUILDINGS}",
                    city.buildings.len()
                ),
            });
        }
        self.prisms = city.buildings;
        self.streets = city.streets;
        Ok(())
    }

    /// Fills in the waypoints of every route given `along_streets`, by shortest paths on the
    /// GeoJSON streets. A route given both is refused, as is one the streets do not connect.
    pub fn route_along_streets(&mut self) -> Result<(), SceneError> {
        let network = StreetNetwork::new(&self.streets);
        for (i, r) in self.routes.iter_mut().enumerate() {
            if r.along_streets.is_empty() {
                continue;
            }
            let field = format!("routes[{i}].along_streets");
            check(
                r.waypoints_m.is_empty(),
                &field,
                "give `waypoints_m` or `along_streets`, not both",
            )?;
            check(
                !network.is_empty(),
                &field,
                "the scene has no streets (LineStrings tagged `highway` in its GeoJSON file)",
            )?;
            let via: Vec<Vector2<f64>> = r
                .along_streets
                .iter()
                .map(|p| Vector2::new(p[0], p[1]))
                .collect();
            let path = network.route(&via, r.closed).map_err(|leg| SceneError {
                field: field.clone(),
                reason: format!(
                    "the streets do not connect point {leg} to point {}",
                    (leg + 1) % via.len()
                ),
            })?;
            check(
                path.len() >= 2,
                &field,
                "the points snap to one street node; give points further apart",
            )?;
            r.waypoints_m = path.iter().map(|p| [p[0], p[1]]).collect();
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
                        yaw_ccw_from_east_deg: 0.0,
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
    /// Whether the footprint overlaps the rectangle centred at `centre_m` with half sides
    /// `half_extents_m` (along its own axes) turned `yaw_rad` counter-clockwise from east.
    /// Separating-axis test on the four edge normals; touching counts as overlap.
    pub fn overlaps_rectangle(
        &self,
        centre_m: Vector2<f64>,
        half_extents_m: [f64; 2],
        yaw_ccw_from_east_rad: f64,
    ) -> bool {
        let (s, c) = yaw_ccw_from_east_rad.sin_cos();
        let (sb, cb) = self.yaw_ccw_from_east_deg.to_radians().sin_cos();
        let axes_a = [Vector2::new(cb, sb), Vector2::new(-sb, cb)];
        let axes_b = [Vector2::new(c, s), Vector2::new(-s, c)];
        let half_a = [self.size_m[0] / 2.0, self.size_m[1] / 2.0];
        let d = centre_m - Vector2::new(self.centre_m[0], self.centre_m[1]);
        axes_a.iter().chain(&axes_b).all(|n| {
            let reach = |axes: &[Vector2<f64>; 2], half: [f64; 2]| {
                half[0] * axes[0].dot(n).abs() + half[1] * axes[1].dot(n).abs()
            };
            d.dot(n).abs() <= reach(&axes_a, half_a) + reach(&axes_b, half_extents_m)
        })
    }

    /// The footprint's corners [east, north] (m), counter-clockwise.
    pub fn corners(&self) -> [Vector2<f64>; 4] {
        let (s, c) = self.yaw_ccw_from_east_deg.to_radians().sin_cos();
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
            geojson: None,
            prisms: vec![],
            streets: vec![],
            meshes: vec![],
            mesh_models: vec![],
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
            yaw_ccw_from_east_deg: 90.0,
        };
        let c = b.corners();
        assert!((c[0] - Vector2::new(11.0, -2.0)).norm() < 1e-12);
        assert!((c[2] - Vector2::new(9.0, 2.0)).norm() < 1e-12);
    }

    #[test]
    fn rectangle_overlap_by_hand() {
        // A 10 × 10 m block at the origin, a 4.5 × 1.8 m car.
        let b = Building {
            centre_m: [0.0, 0.0],
            size_m: [10.0, 10.0],
            height_m: 5.0,
            yaw_ccw_from_east_deg: 0.0,
        };
        let car = [2.25, 0.9];
        assert!(
            b.overlaps_rectangle(Vector2::new(0.0, 0.0), car, 0.0),
            "inside"
        );
        // East edge at x = 5; the car's west end reaches x − 2.25.
        assert!(b.overlaps_rectangle(Vector2::new(7.2, 0.0), car, 0.0));
        assert!(!b.overlaps_rectangle(Vector2::new(7.3, 0.0), car, 0.0));
        // Turned 90°, the car reaches only 0.9 m west.
        assert!(!b.overlaps_rectangle(Vector2::new(6.0, 0.0), car, std::f64::consts::FRAC_PI_2));
        assert!(b.overlaps_rectangle(Vector2::new(5.8, 0.0), car, std::f64::consts::FRAC_PI_2));
        // Diagonal: a block turned 45° has its corner at x = 5√2 ≈ 7.071 on the axis; a car
        // facing east reaches 2.25 m west of its centre.
        let d = Building {
            yaw_ccw_from_east_deg: 45.0,
            ..b
        };
        assert!(d.overlaps_rectangle(Vector2::new(9.3, 0.0), car, 0.0));
        assert!(!d.overlaps_rectangle(Vector2::new(9.4, 0.0), car, 0.0));
        // Separated only along the car's own axis (the SAT needs all four normals): a car turned
        // 45° near the block's corner.
        let q = std::f64::consts::FRAC_PI_4;
        assert!(!b.overlaps_rectangle(Vector2::new(6.8, 6.8), car, -q));
        assert!(b.overlaps_rectangle(Vector2::new(5.5, 5.5), car, -q));
    }

    #[test]
    fn validation_names_the_field() {
        let mut s = grid_scene();
        s.buildings.push(Building {
            centre_m: [0.0, 0.0],
            size_m: [1.0, 1.0],
            height_m: -3.0,
            yaw_ccw_from_east_deg: 0.0,
        });
        assert_eq!(s.validate().unwrap_err().field, "buildings[0].height_m");
        let mut s = grid_scene();
        s.city_grid.as_mut().unwrap().height_range_m = [50.0, 10.0];
        assert_eq!(s.validate().unwrap_err().field, "city_grid.height_range_m");
        let mut s = grid_scene();
        s.city_grid.as_mut().unwrap().blocks = [1000, 1000];
        let e = s.validate().unwrap_err();
        assert_eq!(e.field, "city_grid.blocks", "{e}");
        let mut s = grid_scene();
        s.buildings.push(Building {
            centre_m: [0.0, 0.0],
            size_m: [1.0, 0.0],
            height_m: 3.0,
            yaw_ccw_from_east_deg: 0.0,
        });
        assert_eq!(s.validate().unwrap_err().field, "buildings[0].size_m");
        let mut s = grid_scene();
        s.routes.push(Route {
            name: "r".into(),
            waypoints_m: vec![[0.0, 0.0], [0.0, 0.0]],
            along_streets: vec![],
            closed: false,
        });
        assert_eq!(s.validate().unwrap_err().field, "routes[0].waypoints_m");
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
