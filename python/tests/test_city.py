"""The GeoJSON cities checked against libraries written by others — the procedural district and
the OpenStreetMap extract of central Helsinki: shapely for the footprints (areas, validity) and
for line of sight through the prisms on random segments (100 000 in the district, 20 000 through
Helsinki's courtyard blocks), geographiclib for the longitude/latitude projection."""

import json
import math

import numpy as np
import pytest

shapely = pytest.importorskip("shapely")
from shapely.geometry import LineString, Polygon  # noqa: E402

import skytrack  # noqa: E402
from conftest import REPO  # noqa: E402

GEOJSON = REPO / "assets" / "scenes" / "district.geojson"


@pytest.fixture(scope="module")
def district():
    scenario = skytrack.Scenario.load(REPO / "assets" / "scenarios" / "district-occlusion.toml")
    return scenario, scenario.footprints()


def polygons(footprints):
    return [Polygon(f["outer"], [h for h in f["holes"]]) for f in footprints]


def geodesic_area_m2(rings):
    """geographiclib's WGS84 geodesic area of a polygon's lon/lat rings: the outer ring's less
    its holes'."""
    from geographiclib.geodesic import Geodesic

    area = 0.0
    for k, ring in enumerate(rings):
        poly = Geodesic.WGS84.Polygon()
        for lon, lat in ring[:-1]:
            poly.AddPoint(lat, lon)
        _, _, a = poly.Compute(False, True)
        area += abs(a) if k == 0 else -abs(a)
    return area


def test_footprints_are_valid_and_their_areas_match_shapely(district):
    _, footprints = district
    shapes = polygons(footprints)
    assert len(shapes) == 54
    assert all(p.is_valid for p in shapes)
    # Areas in the scene's frame against geographiclib's geodesic areas of the file's own rings
    # on WGS84. The projection holds the east scale at the origin's latitude, so an area y
    # metres north of it is off by about tan φ₀ · y / R: 4.5e-5 at the district's 270 m.
    features = [f for f in json.loads(GEOJSON.read_text())["features"]
                if f["geometry"]["type"] == "Polygon"]
    assert len(features) == len(shapes)
    for f, shape in zip(features, shapes):
        area = geodesic_area_m2(f["geometry"]["coordinates"])
        assert shape.area == pytest.approx(area, rel=6e-5), f["properties"]


def test_projected_distances_match_geodesics(district):
    # Every footprint's first corner against every other's: distances in the scene's frame vs
    # WGS84 geodesic distances between the same lon/lat points. The projection's stated bound
    # over the district (about 260 m from the origin at 47° N) is |x||y| tan φ₀ / R ≈ 1 cm.
    from geographiclib.geodesic import Geodesic

    _, footprints = district
    features = [f for f in json.loads(GEOJSON.read_text())["features"]
                if f["geometry"]["type"] == "Polygon"]
    # The projection is affine, so it maps the planar centroid of a footprint in degrees onto
    # the centroid of its projection: compare the centroids' distances.
    lonlat = [np.array(Polygon(f["geometry"]["coordinates"][0], f["geometry"]["coordinates"][1:]).centroid.coords[0])
              for f in features]
    metres = [np.array(p.centroid.coords[0]) for p in polygons(footprints)]
    worst = 0.0
    for i in range(len(lonlat)):
        for j in range(i + 1, len(lonlat)):
            g = Geodesic.WGS84.Inverse(lonlat[i][1], lonlat[i][0], lonlat[j][1], lonlat[j][0])["s12"]
            worst = max(worst, abs(np.linalg.norm(metres[i] - metres[j]) - g))
    assert worst < 0.05, worst


def blocked_by_shapely(shapes, heights, a, b):
    """Whether the segment a → b meets a prism: clipped to 0 ≤ z ≤ h, its ground track meets the
    footprint (shapely's intersects: boundaries count, as ours)."""
    d = b - a
    for shape, h in zip(shapes, heights):
        if abs(d[2]) < 1e-12:
            if not 0.0 <= a[2] <= h:
                continue
            t0, t1 = 0.0, 1.0
        else:
            lo, hi = sorted(((0.0 - a[2]) / d[2], (h - a[2]) / d[2]))
            t0, t1 = max(0.0, lo), min(1.0, hi)
            if t0 > t1:
                continue
        p, q = a + t0 * d, a + t1 * d
        track = LineString([(p[0], p[1]), (q[0], q[1])]) if t1 > t0 else shapely.Point(p[0], p[1])
        if shape.intersects(track):
            return True
    return False


def assert_line_of_sight_agrees_with_shapely(scenario, footprints, starts, ends):
    """Our `segments_blocked` against shapely on every segment, with between 10 % and 90 % of
    them blocked."""
    shapes = polygons(footprints)
    heights = [f["height_m"] for f in footprints]
    n = len(starts)
    ours = scenario.segments_blocked(starts, ends)
    assert ours.shape == (n,) and ours.dtype == bool
    # Ours stops 1 mm short of the end (so a target's own surface never counts): give shapely
    # the same segment.
    d = ends - starts
    length = np.linalg.norm(d, axis=1, keepdims=True)
    ends_short = starts + d * (length - 1e-3) / length
    # Shapely's prepared polygons, tested per segment, over a spatial index for speed.
    tree = shapely.STRtree(shapes)
    disagree = []
    for i in range(n):
        box = shapely.box(min(starts[i, 0], ends[i, 0]), min(starts[i, 1], ends[i, 1]),
                          max(starts[i, 0], ends[i, 0]), max(starts[i, 1], ends[i, 1]))
        near = tree.query(box)
        theirs = blocked_by_shapely([shapes[k] for k in near], [heights[k] for k in near],
                                    starts[i], ends_short[i])
        if theirs != ours[i]:
            disagree.append(i)
    assert 0.1 * n < ours.sum() < 0.9 * n, ours.sum()
    assert not disagree, f"{len(disagree)} of {n} disagree, e.g. {starts[disagree[0]]} → {ends[disagree[0]]}"


def test_line_of_sight_agrees_with_shapely_on_100000_segments(district):
    scenario, footprints = district
    rng = np.random.default_rng(23)
    n = 100_000
    starts = np.column_stack([rng.uniform(-300, 300, n), rng.uniform(-300, 300, n), rng.uniform(0.5, 130, n)])
    ends = np.column_stack([starts[:, 0] + rng.uniform(-150, 150, n), starts[:, 1] + rng.uniform(-150, 150, n),
                            rng.uniform(0.5, 40, n)])
    assert_line_of_sight_agrees_with_shapely(scenario, footprints, starts, ends)


def test_segments_blocked_refuses_bad_shapes(district):
    scenario, _ = district
    with pytest.raises(skytrack.ScenarioError):
        scenario.segments_blocked(np.zeros((3, 2)), np.zeros((3, 2)))


def test_mesh_line_of_sight_agrees_with_trimesh(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    import shutil

    for f in ["gate.obj", "gate.toml"]:
        shutil.copy(REPO / "assets" / "scenes" / f, tmp_path / f)
    (tmp_path / "s.toml").write_text(
        'scene = "gate.toml"\n[[targets]]\n'
        'motion = { class = "route", route = "through-the-gate", speed_mps = 5.0 }\n'
        "[[uavs]]\naltitude_m = 40.0\nstart = [45.0, -60.0, 0.0, 0.0]\n")
    scenario = skytrack.Scenario.load(tmp_path / "s.toml")
    # trimesh reads the same file; the scene places it turned 30° and 20 m east.
    mesh = trimesh.load(tmp_path / "gate.obj", force="mesh")
    turn = trimesh.transformations.rotation_matrix(np.radians(30.0), [0, 0, 1])
    turn[:3, 3] = [20.0, 0.0, 0.0]
    mesh.apply_transform(turn)
    rng = np.random.default_rng(5)
    n = 20_000
    starts = np.column_stack([rng.uniform(0, 40, n), rng.uniform(-20, 20, n), rng.uniform(0.5, 30, n)])
    ends = np.column_stack([rng.uniform(0, 40, n), rng.uniform(-20, 20, n), rng.uniform(0.5, 15, n)])
    ours = scenario.segments_blocked(starts, ends)
    d = ends - starts
    length = np.linalg.norm(d, axis=1)
    hits, rays, _ = mesh.ray.intersects_location(starts, d / length[:, None], multiple_hits=True)
    nearest = np.full(n, np.inf)
    np.minimum.at(nearest, rays, np.linalg.norm(hits - starts[rays], axis=1))
    # Ours stops 1 mm short of the end; grazing hits (within 1 mm of it) may go either way.
    theirs = nearest <= length - 1e-3
    unsure = np.abs(nearest - (length - 1e-3)) < 1e-6
    disagree = np.flatnonzero((ours != theirs) & ~unsure)
    assert 0.05 * n < ours.sum() < 0.95 * n, ours.sum()
    assert disagree.size <= n // 1000, f"{disagree.size} of {n} disagree"


HELSINKI = REPO / "assets" / "scenes" / "helsinki.geojson"


@pytest.fixture(scope="module")
def helsinki():
    scenario = skytrack.Scenario.load(REPO / "assets" / "scenarios" / "helsinki.toml")
    features = [f for f in json.loads(HELSINKI.read_text())["features"]
                if f["geometry"]["type"] in ("Polygon", "MultiPolygon")]
    return scenario, scenario.footprints(), features


def test_the_helsinki_extract_keeps_every_building_with_its_area_and_height(helsinki):
    _, footprints, features = helsinki
    # One prism per polygon, in file order (a MultiPolygon's members one after another).
    members = [(f, rings) for f in features
               for rings in ([f["geometry"]["coordinates"]] if f["geometry"]["type"] == "Polygon"
                             else f["geometry"]["coordinates"])]
    shapes = polygons(footprints)
    assert len(features) == 446 and len(shapes) == len(members)
    assert all(p.is_valid for p in shapes)
    assert sum(len(f["holes"]) for f in footprints) > 50, "courtyard blocks keep their courtyards"
    # The extract reaches about 830 m north of its centre at 60.17° N, where the projection's
    # area error is about tan φ₀ · y / R = 2.3e-4.
    for (f, rings), shape in zip(members, shapes):
        assert shape.area == pytest.approx(geodesic_area_m2(rings), rel=3e-4), f["properties"]
    # Heights: the `height` tag (metres, a unit allowed), else levels × 3.2 m, else 20 m.
    for (f, _), footprint in zip(members, footprints):
        p = f["properties"]
        if "height" in p:
            want = float(p["height"].split()[0])
        elif "building:levels" in p:
            want = 3.2 * float(p["building:levels"])
        else:
            want = 20.0
        assert footprint["height_m"] == pytest.approx(want, abs=1e-9), p


def test_line_of_sight_through_helsinki_courtyards_agrees_with_shapely(helsinki):
    scenario, footprints, _ = helsinki
    rng = np.random.default_rng(29)
    n = 20_000
    starts = np.column_stack([rng.uniform(-450, 450, n), rng.uniform(-750, 750, n), rng.uniform(0.5, 80, n)])
    ends = np.column_stack([starts[:, 0] + rng.uniform(-80, 80, n), starts[:, 1] + rng.uniform(-80, 80, n),
                            rng.uniform(0.5, 10, n)])
    assert_line_of_sight_agrees_with_shapely(scenario, footprints, starts, ends)
