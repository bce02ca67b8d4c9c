//! Buildings and streets from GeoJSON (RFC 7946): a FeatureCollection whose Polygon and
//! MultiPolygon features are building footprints (holes included) and whose LineString and
//! MultiLineString features tagged `highway` are streets — the form OpenStreetMap extracts take
//! after the usual converters (osmtogeojson, ogr2ogr). Other features (points, untagged lines,
//! null geometries) are not part of the city and are skipped.
//!
//! Heights, in order: the `height` property (metres; a number or a string such as "12.5" or
//! "12.5 m"), else `building:levels` × the storey height, else the default height.
//!
//! Coordinates are either metres in the scene's east-north frame already, or WGS84
//! longitude/latitude (degrees), projected onto the plane tangent at an origin (stated, else the
//! centre of the data's bounding box) by the local equirectangular projection
//! x = N(φ₀) cos φ₀ (λ − λ₀), y = M(φ₀) (φ − φ₀), with M and N the ellipsoid's meridional and
//! prime-vertical radii of curvature at φ₀. Its error is second order in the extent: at a point
//! (x, y) from the origin the east scale is off by about tan φ₀ · y / R, so positions are off by
//! up to |x| |y| tan φ₀ / R — under 0.2 m at 1 km × 1 km at 50° latitude. [`City::projection_error_m`]
//! gives the bound over the loaded extent, and extents over [`MAX_LONLAT_EXTENT_M`] are refused.
//!
//! Every refusal names the feature by its index and the member at fault, e.g.
//! `features[12].properties.height` or `features[3].geometry.coordinates[0]`.

use nalgebra::Vector2;
use serde_json::{Map, Value};

use crate::footprint::{Footprint, FootprintError, Prism};

/// WGS84 semi-major axis (m).
const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 flattening.
const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// Largest distance of any lon/lat point from the origin (m): the projection's error stays
/// under a metre within it at 60° latitude.
pub const MAX_LONLAT_EXTENT_M: f64 = 20_000.0;
/// Most street vertices in all.
pub const MAX_STREET_VERTICES: usize = 200_000;

/// How the file's coordinates read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Coordinates {
    /// WGS84 longitude, latitude (degrees), projected about this origin, or about the centre of
    /// the data's bounding box when `None`.
    LonLat {
        /// [longitude, latitude] of the scene's origin (degrees).
        origin_deg: Option<[f64; 2]>,
    },
    /// East, north in metres, in the scene's frame already.
    Metres,
}

/// How to read heights and coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// The coordinates' kind.
    pub coordinates: Coordinates,
    /// Height of a storey, for `building:levels` (m).
    pub storey_height_m: f64,
    /// Height of a building with neither `height` nor `building:levels` (m).
    pub default_height_m: f64,
    /// Range every building height must fall in (m).
    pub height_range_m: [f64; 2],
}

/// A street: a polyline in the scene's frame, with its name when the feature has one.
#[derive(Debug, Clone, PartialEq)]
pub struct Street {
    /// The `name` property, if any.
    pub name: Option<String>,
    /// Vertices [east, north] (m).
    pub points_m: Vec<Vector2<f64>>,
}

/// What a GeoJSON file holds for a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct City {
    /// The buildings, in file order (a MultiPolygon gives one per polygon).
    pub buildings: Vec<Prism>,
    /// The streets, in file order.
    pub streets: Vec<Street>,
    /// The origin the lon/lat coordinates were projected about, [lon, lat] (degrees).
    pub origin_lonlat_deg: Option<[f64; 2]>,
    /// Bound on the projection's position error over the loaded extent (m); 0 for metres.
    pub projection_error_m: f64,
}

/// A refusal, located in the file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{at}: {reason}")]
pub struct GeoJsonError {
    /// Where, e.g. `features[3].geometry.coordinates[0]`.
    pub at: String,
    /// What was expected.
    pub reason: String,
}

fn refuse<T>(at: impl Into<String>, reason: impl Into<String>) -> Result<T, GeoJsonError> {
    Err(GeoJsonError {
        at: at.into(),
        reason: reason.into(),
    })
}

/// One feature's geometry before projection: its rings or lines in the file's coordinates.
enum Shape {
    Polygons(Vec<Vec<Vec<[f64; 2]>>>),
    Lines(Vec<Vec<[f64; 2]>>),
}

struct Parsed {
    feature: usize,
    shape: Shape,
    height_m: f64,
    name: Option<String>,
}

/// Reads `text` as a GeoJSON FeatureCollection for a scene.
pub fn read(text: &str, reading: &Reading) -> Result<City, GeoJsonError> {
    let root: Value = serde_json::from_str(text).or_else(|e| {
        refuse(
            format!("line {}, column {}", e.line(), e.column()),
            format!("not JSON: {e}"),
        )
    })?;
    let Some(kind) = root.get("type").and_then(Value::as_str) else {
        return refuse("type", "expected \"FeatureCollection\"");
    };
    if kind != "FeatureCollection" {
        return refuse(
            "type",
            format!("expected \"FeatureCollection\", got {kind:?}"),
        );
    }
    let Some(features) = root.get("features").and_then(Value::as_array) else {
        return refuse("features", "expected an array of features");
    };
    let mut parsed = Vec::new();
    for (i, f) in features.iter().enumerate() {
        if let Some(p) = feature(f, i, reading)? {
            parsed.push(p);
        }
    }
    let projection = Projection::of(&reading.coordinates, &parsed)?;
    let mut city = City {
        buildings: Vec::new(),
        streets: Vec::new(),
        origin_lonlat_deg: projection.origin_deg(),
        projection_error_m: 0.0,
    };
    let mut street_vertices = 0usize;
    for p in parsed {
        let at = format!("features[{}].geometry.coordinates", p.feature);
        match p.shape {
            Shape::Polygons(polygons) => {
                for (k, rings) in polygons.iter().enumerate() {
                    let at = if polygons.len() > 1 {
                        format!("{at}[{k}]")
                    } else {
                        at.clone()
                    };
                    let footprint =
                        footprint(&rings.iter().map(|r| projection.ring(r)).collect::<Vec<_>>())
                            .or_else(|e| refuse(ring_path(&at, &e), e.to_string()))?;
                    city.buildings.push(Prism {
                        footprint,
                        height_m: p.height_m,
                    });
                }
            }
            Shape::Lines(lines) => {
                for line in lines {
                    street_vertices += line.len();
                    city.streets.push(Street {
                        name: p.name.clone(),
                        points_m: projection
                            .ring(&line)
                            .into_iter()
                            .map(|[x, y]| Vector2::new(x, y))
                            .collect(),
                    });
                }
            }
        }
    }
    if street_vertices > MAX_STREET_VERTICES {
        return refuse(
            "features",
            format!("{street_vertices} street vertices; at most {MAX_STREET_VERTICES}"),
        );
    }
    city.projection_error_m = projection.error_bound_m(&city);
    Ok(city)
}

/// The member a footprint error points at: the ring's index within the polygon.
fn ring_path(at: &str, e: &FootprintError) -> String {
    let ring = match e {
        FootprintError::TooFewVertices { ring, .. }
        | FootprintError::NotFinite { ring, .. }
        | FootprintError::TooSmall { ring, .. }
        | FootprintError::SelfIntersecting { ring, .. }
        | FootprintError::BadHole { ring, .. } => Some(*ring),
        FootprintError::TooManyVertices(_) => None,
    };
    ring.map_or_else(|| at.to_string(), |r| format!("{at}[{r}]"))
}

fn footprint(rings: &[Vec<[f64; 2]>]) -> Result<Footprint, FootprintError> {
    Footprint::new(&rings[0], &rings[1..])
}

/// One feature: its shape and height, or `None` when it is not part of the city.
fn feature(f: &Value, i: usize, reading: &Reading) -> Result<Option<Parsed>, GeoJsonError> {
    let at = format!("features[{i}]");
    if f.get("type").and_then(Value::as_str) != Some("Feature") {
        return refuse(format!("{at}.type"), "expected \"Feature\"");
    }
    let empty = Map::new();
    let properties = match f.get("properties") {
        None | Some(Value::Null) => &empty,
        Some(Value::Object(m)) => m,
        Some(_) => return refuse(format!("{at}.properties"), "expected an object or null"),
    };
    let geometry = match f.get("geometry") {
        None | Some(Value::Null) => return Ok(None),
        Some(g) => g,
    };
    let gat = format!("{at}.geometry");
    let Some(kind) = geometry.get("type").and_then(Value::as_str) else {
        return refuse(format!("{gat}.type"), "expected a geometry type");
    };
    let coords = || {
        geometry.get("coordinates").ok_or_else(|| GeoJsonError {
            at: format!("{gat}.coordinates"),
            reason: "missing".into(),
        })
    };
    let cat = format!("{gat}.coordinates");
    let shape = match kind {
        "Polygon" => Shape::Polygons(vec![rings(coords()?, &cat)?]),
        "MultiPolygon" => Shape::Polygons(each(coords()?, &cat, rings)?),
        "LineString" | "MultiLineString" if !properties.contains_key("highway") => return Ok(None),
        "LineString" => Shape::Lines(vec![line(coords()?, &cat)?]),
        "MultiLineString" => Shape::Lines(each(coords()?, &cat, line)?),
        _ => return Ok(None),
    };
    let height_m = match shape {
        Shape::Polygons(_) => height(properties, &format!("{at}.properties"), reading)?,
        Shape::Lines(_) => 0.0,
    };
    let name = properties
        .get("name")
        .and_then(Value::as_str)
        .map(str::to_string);
    Ok(Some(Parsed {
        feature: i,
        shape,
        height_m,
        name,
    }))
}

/// `read` of every member of the array `v` at `at`, each located at `at[k]`.
fn each<T>(
    v: &Value,
    at: &str,
    read: fn(&Value, &str) -> Result<T, GeoJsonError>,
) -> Result<Vec<T>, GeoJsonError> {
    array(v, at)?
        .iter()
        .enumerate()
        .map(|(k, m)| read(m, &format!("{at}[{k}]")))
        .collect()
}

fn array<'v>(v: &'v Value, at: &str) -> Result<&'v Vec<Value>, GeoJsonError> {
    v.as_array().ok_or_else(|| GeoJsonError {
        at: at.to_string(),
        reason: "expected an array".into(),
    })
}

fn position(v: &Value, at: &str) -> Result<[f64; 2], GeoJsonError> {
    let p = array(v, at)?;
    match (
        p.first().and_then(Value::as_f64),
        p.get(1).and_then(Value::as_f64),
    ) {
        (Some(x), Some(y)) if p.len() <= 3 && x.is_finite() && y.is_finite() => Ok([x, y]),
        _ => refuse(
            at,
            "expected a position [x, y] (or [x, y, z]) of finite numbers",
        ),
    }
}

fn line(v: &Value, at: &str) -> Result<Vec<[f64; 2]>, GeoJsonError> {
    let points = array(v, at)?
        .iter()
        .enumerate()
        .map(|(k, p)| position(p, &format!("{at}[{k}]")))
        .collect::<Result<Vec<_>, _>>()?;
    if points.len() < 2 {
        return refuse(at, "a LineString needs at least 2 positions");
    }
    Ok(points)
}

/// A polygon's rings, each closed as RFC 7946 requires.
fn rings(v: &Value, at: &str) -> Result<Vec<Vec<[f64; 2]>>, GeoJsonError> {
    let rings = array(v, at)?;
    if rings.is_empty() {
        return refuse(at, "a Polygon needs an outer ring");
    }
    rings
        .iter()
        .enumerate()
        .map(|(r, ring)| {
            let rat = format!("{at}[{r}]");
            let points = line(ring, &rat)?;
            if points.len() < 4 || points.first() != points.last() {
                return refuse(
                    rat,
                    "expected a closed ring: at least 4 positions, the last equal to the first",
                );
            }
            Ok(points)
        })
        .collect()
}

/// A number, or a string holding one with an optional trailing unit `m`.
fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => s.trim().trim_end_matches('m').trim().parse().ok(),
        _ => None,
    }
}

fn height(p: &Map<String, Value>, at: &str, reading: &Reading) -> Result<f64, GeoJsonError> {
    let [lo, hi] = reading.height_range_m;
    let checked = |key: &str, h: Option<f64>| match h {
        Some(h) if h.is_finite() && (lo..=hi).contains(&h) => Ok(h),
        Some(h) => refuse(
            format!("{at}.{key}"),
            format!("gives a height of {h} m; expected {lo} to {hi} m"),
        ),
        None => refuse(
            format!("{at}.{key}"),
            "expected a number (metres for `height`)",
        ),
    };
    if let Some(v) = p.get("height") {
        return checked("height", number(v));
    }
    if let Some(v) = p.get("building:levels") {
        return checked(
            "building:levels",
            number(v).map(|n| n * reading.storey_height_m),
        );
    }
    Ok(reading.default_height_m)
}

/// From the file's coordinates to the scene's metres.
enum Projection {
    Identity,
    /// The local equirectangular projection about (λ₀, φ₀) (degrees), with its scales (m/°).
    Tangent {
        origin_deg: [f64; 2],
        east_m_per_deg: f64,
        north_m_per_deg: f64,
    },
}

impl Projection {
    fn of(coordinates: &Coordinates, parsed: &[Parsed]) -> Result<Self, GeoJsonError> {
        let Coordinates::LonLat { origin_deg } = coordinates else {
            return Ok(Self::Identity);
        };
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in parsed {
            let at = format!("features[{}].geometry.coordinates", p.feature);
            for [lon, lat] in points(&p.shape) {
                if !((-180.0..=180.0).contains(&lon) && (-85.0..=85.0).contains(&lat)) {
                    return refuse(
                        at,
                        format!(
                            "({lon}, {lat}) is not a longitude in [−180, 180] and a latitude in [−85, 85] degrees"
                        ),
                    );
                }
                b = [b[0].min(lon), b[1].min(lat), b[2].max(lon), b[3].max(lat)];
            }
        }
        let origin = match origin_deg {
            Some(o) => *o,
            None if b[0].is_finite() => [(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0],
            None => [0.0, 0.0],
        };
        let phi = origin[1].to_radians();
        let e2 = WGS84_F * (2.0 - WGS84_F);
        let w = (1.0 - e2 * phi.sin().powi(2)).sqrt();
        let prime_vertical_m = WGS84_A_M / w;
        let meridional_m = WGS84_A_M * (1.0 - e2) / w.powi(3);
        let deg = std::f64::consts::PI / 180.0;
        let projection = Self::Tangent {
            origin_deg: origin,
            east_m_per_deg: prime_vertical_m * phi.cos() * deg,
            north_m_per_deg: meridional_m * deg,
        };
        for p in parsed {
            for q in points(&p.shape) {
                let [x, y] = projection.point(q);
                if x.hypot(y) > MAX_LONLAT_EXTENT_M {
                    return refuse(
                        format!("features[{}].geometry.coordinates", p.feature),
                        format!(
                            "a point {:.0} m from the origin; lon/lat data must lie within {MAX_LONLAT_EXTENT_M} m of it",
                            x.hypot(y)
                        ),
                    );
                }
            }
        }
        Ok(projection)
    }

    fn origin_deg(&self) -> Option<[f64; 2]> {
        match self {
            Self::Identity => None,
            Self::Tangent { origin_deg, .. } => Some(*origin_deg),
        }
    }

    fn point(&self, [a, b]: [f64; 2]) -> [f64; 2] {
        match self {
            Self::Identity => [a, b],
            Self::Tangent {
                origin_deg,
                east_m_per_deg,
                north_m_per_deg,
            } => [
                (a - origin_deg[0]) * east_m_per_deg,
                (b - origin_deg[1]) * north_m_per_deg,
            ],
        }
    }

    fn ring(&self, ring: &[[f64; 2]]) -> Vec<[f64; 2]> {
        ring.iter().map(|p| self.point(*p)).collect()
    }

    /// |x| |y| tan φ₀ / R over the data's extent, with R the mean radius: the first-order error
    /// of holding the east scale at its origin value.
    fn error_bound_m(&self, city: &City) -> f64 {
        let Self::Tangent { origin_deg, .. } = self else {
            return 0.0;
        };
        let tan = origin_deg[1].to_radians().tan().abs();
        let corners = city
            .buildings
            .iter()
            .flat_map(|b| b.footprint.outer().iter().copied())
            .chain(city.streets.iter().flat_map(|s| s.points_m.iter().copied()));
        corners.fold(0.0, |m: f64, p| {
            m.max(p[0].abs() * p[1].abs() * tan / 6_371_008.8)
        })
    }
}

fn points(shape: &Shape) -> Box<dyn Iterator<Item = [f64; 2]> + '_> {
    match shape {
        Shape::Polygons(p) => Box::new(p.iter().flatten().flatten().copied()),
        Shape::Lines(l) => Box::new(l.iter().flatten().copied()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(coordinates: Coordinates) -> Reading {
        Reading {
            coordinates,
            storey_height_m: 3.0,
            default_height_m: 10.0,
            height_range_m: [0.5, 2000.0],
        }
    }

    fn collection(features: &str) -> String {
        format!(r#"{{"type": "FeatureCollection", "features": [{features}]}}"#)
    }

    const SQUARE: &str = r#"{"type": "Feature", "properties": PROPS,
        "geometry": {"type": "Polygon", "coordinates": [[[0,0],[20,0],[20,20],[0,20],[0,0]],
                                                        [[5,5],[5,15],[15,15],[15,5],[5,5]]]}}"#;

    fn square(props: &str) -> String {
        SQUARE.replace("PROPS", props)
    }

    #[test]
    fn heights_come_from_height_then_levels_then_the_default() {
        let text = collection(
            &[
                square(r#"{"height": "12.5 m", "building:levels": 9}"#),
                square(r#"{"building:levels": "4"}"#),
                square("{}"),
            ]
            .join(","),
        );
        let city = read(&text, &reading(Coordinates::Metres)).unwrap();
        let h: Vec<f64> = city.buildings.iter().map(|b| b.height_m).collect();
        assert_eq!(h, [12.5, 12.0, 10.0]);
        // 400 m² less the 100 m² courtyard.
        assert!((city.buildings[0].footprint.area_m2() - 300.0).abs() < 1e-9);
        assert_eq!(city.projection_error_m, 0.0);
    }

    #[test]
    fn streets_are_tagged_lines_and_the_rest_is_skipped() {
        let text = collection(
            r#"{"type": "Feature", "properties": {"highway": "residential", "name": "Main"},
                "geometry": {"type": "LineString", "coordinates": [[0,0],[100,0],[100,50]]}},
               {"type": "Feature", "properties": {"waterway": "river"},
                "geometry": {"type": "LineString", "coordinates": [[0,0],[1,1]]}},
               {"type": "Feature", "properties": null, "geometry": {"type": "Point", "coordinates": [3,4]}},
               {"type": "Feature", "properties": {}, "geometry": null}"#,
        );
        let city = read(&text, &reading(Coordinates::Metres)).unwrap();
        assert!(city.buildings.is_empty());
        assert_eq!(city.streets.len(), 1);
        assert_eq!(city.streets[0].name.as_deref(), Some("Main"));
        assert_eq!(city.streets[0].points_m[2], Vector2::new(100.0, 50.0));
    }

    #[test]
    fn lonlat_is_projected_about_the_origin_with_wgs84_radii() {
        // At the equator one degree of longitude is a·π/180 = 111 319.49 m and one degree of
        // latitude M(0)·π/180 = a(1 − e²)·π/180 = 110 574.27 m (textbook values).
        let text = collection(
            r#"{"type": "Feature", "properties": {},
                "geometry": {"type": "Polygon", "coordinates": [[[0,0],[0.001,0],[0.001,0.001],[0,0.001],[0,0]]]}}"#,
        );
        let city = read(
            &text,
            &reading(Coordinates::LonLat {
                origin_deg: Some([0.0, 0.0]),
            }),
        )
        .unwrap();
        let b = city.buildings[0].footprint.bounds();
        assert!((b[2] - 111.319_49).abs() < 1e-3, "{}", b[2]);
        assert!((b[3] - 110.574_27).abs() < 1e-3, "{}", b[3]);
        // Without an origin: the centre of the bounding box.
        let city = read(&text, &reading(Coordinates::LonLat { origin_deg: None })).unwrap();
        assert_eq!(city.origin_lonlat_deg, Some([0.0005, 0.0005]));
        let b = city.buildings[0].footprint.bounds();
        assert!((b[0] + b[2]).abs() < 1e-9 && (b[1] + b[3]).abs() < 1e-9);
    }

    fn refusal(text: &str) -> GeoJsonError {
        read(text, &reading(Coordinates::Metres)).unwrap_err()
    }

    #[test]
    fn bad_input_is_refused_at_the_feature_and_member() {
        let bow = r#"{"type": "Feature", "properties": {},
            "geometry": {"type": "Polygon", "coordinates": [[[0,0],[2,2],[2,0],[0,2],[0,0]]]}}"#;
        let e = refusal(&collection(&[square("{}"), bow.into()].join(",")));
        assert_eq!(e.at, "features[1].geometry.coordinates[0]", "{e}");
        assert!(e.reason.contains("intersects itself"), "{e}");
        let open = r#"{"type": "Feature", "properties": {},
            "geometry": {"type": "Polygon", "coordinates": [[[0,0],[2,0],[2,2],[0,2]]]}}"#;
        let e = refusal(&collection(open));
        assert_eq!(e.at, "features[0].geometry.coordinates[0]");
        assert!(e.reason.contains("closed ring"), "{e}");
        let e = refusal(&collection(&square(r#"{"height": 5000}"#)));
        assert_eq!(e.at, "features[0].properties.height", "{e}");
        let e = refusal(&collection(&square(r#"{"height": "tall"}"#)));
        assert_eq!(e.at, "features[0].properties.height", "{e}");
        let e = refusal(&collection(&square(r#"{"building:levels": -2}"#)));
        assert_eq!(e.at, "features[0].properties.building:levels", "{e}");
        let e = refusal(
            r#"{"type": "FeatureCollection", "features": [{"type": "Feature", "geometry":
            {"type": "Polygon", "coordinates": [[[0,0],[1e400,0],[1,1],[0,0]]]}}]}"#,
        );
        assert!(e.at.starts_with("line 2"), "{e}");
        let e = refusal(&collection(
            r#"{"type": "Feature", "properties": {},
            "geometry": {"type": "Polygon", "coordinates": [[[0,0],["a",0],[1,1],[0,0]]]}}"#,
        ));
        assert_eq!(e.at, "features[0].geometry.coordinates[0][1]", "{e}");
        let e = refusal(r#"{"type": "Feature"}"#);
        assert_eq!(e.at, "type");
        let far = collection(
            r#"{"type": "Feature", "properties": {},
            "geometry": {"type": "Polygon", "coordinates": [[[0,0],[1,0],[1,1],[0,1],[0,0]]]}}"#,
        );
        let e = read(&far, &reading(Coordinates::LonLat { origin_deg: None })).unwrap_err();
        assert_eq!(e.at, "features[0].geometry.coordinates", "{e}");
    }
}
