#!/usr/bin/env python3
"""Writes district.geojson: a procedurally generated city district that is not a grid.

    python3 assets/scenes/make_district.py > assets/scenes/district.geojson

The method (standard library only, seeded, so the file is reproducible byte for byte):

1. Street intersections: a 7 × 7 lattice with irregular spacing (columns and rows 48–86 m
   apart), each node moved by up to ±9 m, the whole turned by 14° about the origin.
2. Streets: the lattice edges, less 7 interior edges that are dropped so that their two
   blocks merge into one — T-junctions and blocks of six corners, not a grid. Each street is a
   LineString tagged `highway` (primary on the middle row and column, residential elsewhere).
3. Blocks: each face of the remaining network, its ring pulled in by 7 m (half a 14 m street)
   by offsetting every edge and intersecting neighbours.
4. Buildings per block, by a seeded draw:
   - perimeter block with a courtyard (a hole 11 m in from the block's ring), 14–32 m;
   - two or three row buildings split across the block with 3 m alleys, 6–18 m, their height
     given as `building:levels` (3 m storeys);
   - an L-shaped building (the block's ring with one corner quarter cut away), 10–26 m;
   - a tower, a small octagon in a plaza, 60–110 m, beside a low podium on the block's edge.
   Heights are written in the three forms OpenStreetMap uses: a number, a string with a unit,
   or `building:levels`; a few buildings have none and take the scene's default.
5. Coordinates: WGS84 longitude/latitude about the origin (8.0° E, 47.0° N — a made-up place),
   by the inverse of the loader's local equirectangular projection, rounded to 1e-8 degrees
   (about 1 mm), so that the scene reads as an OpenStreetMap extract does.
"""

import json
import math
import random
import sys

SEED = 2026
ORIGIN = (8.0, 47.0)
A, F = 6378137.0, 1.0 / 298.257223563
STREET_HALF_WIDTH = 7.0


def radii(lat_deg):
    e2 = F * (2.0 - F)
    s = math.sin(math.radians(lat_deg))
    w = math.sqrt(1.0 - e2 * s * s)
    return A / w, A * (1.0 - e2) / w**3


N0, M0 = radii(ORIGIN[1])
EAST_M_PER_DEG = N0 * math.cos(math.radians(ORIGIN[1])) * math.pi / 180.0
NORTH_M_PER_DEG = M0 * math.pi / 180.0


def lonlat(p):
    return [round(ORIGIN[0] + p[0] / EAST_M_PER_DEG, 8), round(ORIGIN[1] + p[1] / NORTH_M_PER_DEG, 8)]


def area(ring):
    return 0.5 * sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(ring, ring[1:] + ring[:1]))


def ccw(ring):
    return ring if area(ring) > 0 else ring[::-1]


def inset(ring, d):
    """The counter-clockwise ring with every edge moved d inward, neighbours intersected."""
    n = len(ring)
    lines = []
    for i in range(n):
        a, b = ring[i], ring[(i + 1) % n]
        dx, dy = b[0] - a[0], b[1] - a[1]
        L = math.hypot(dx, dy)
        nx, ny = -dy / L, dx / L  # left of travel: inward for a ccw ring
        lines.append(((a[0] + nx * d, a[1] + ny * d), (dx / L, dy / L)))
    out = []
    for i in range(n):
        (p, u), (q, v) = lines[i - 1], lines[i]
        den = u[0] * v[1] - u[1] * v[0]
        if abs(den) < 1e-9:
            out.append(q)
            continue
        t = ((q[0] - p[0]) * v[1] - (q[1] - p[1]) * v[0]) / den
        out.append((p[0] + u[0] * t, p[1] + u[1] * t))
    return out


def convex(ring):
    n = len(ring)
    for i in range(n):
        a, b, c = ring[i], ring[(i + 1) % n], ring[(i + 2) % n]
        if (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]) < 0:
            return False
    return True


def clip(ring, p, n):
    """Sutherland-Hodgman: the part of the convex ring where (x − p)·n ≥ 0."""
    out = []
    side = lambda x: (x[0] - p[0]) * n[0] + (x[1] - p[1]) * n[1]
    for i in range(len(ring)):
        a, b = ring[i], ring[(i + 1) % len(ring)]
        sa, sb = side(a), side(b)
        if sa >= 0:
            out.append(a)
        if (sa >= 0) != (sb >= 0):
            t = sa / (sa - sb)
            out.append((a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t))
    return out


def dedupe(ring):
    """The ring without consecutive repeats (the clip leaves one where a vertex is on its line)."""
    out = [p for i, p in enumerate(ring) if i == 0 or ring[i - 1] != p]
    while len(out) > 1 and out[0] == out[-1]:
        out.pop()
    return out


def centroid(ring):
    return (sum(p[0] for p in ring) / len(ring), sum(p[1] for p in ring) / len(ring))


def lattice(rng):
    def spacing():
        xs = [0.0]
        for _ in range(6):
            xs.append(xs[-1] + rng.uniform(48.0, 86.0))
        mid = xs[-1] / 2.0
        return [x - mid for x in xs]

    xs, ys = spacing(), spacing()
    turn = math.radians(14.0)
    c, s = math.cos(turn), math.sin(turn)
    nodes = {}
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            jx, jy = x + rng.uniform(-9, 9), y + rng.uniform(-9, 9)
            nodes[(i, j)] = (c * jx - s * jy, s * jx + c * jy)
    return nodes


def network(rng, nodes):
    edges = set()
    for i in range(7):
        for j in range(7):
            if i < 6:
                edges.add(((i, j), (i + 1, j)))
            if j < 6:
                edges.add(((i, j), (i, j + 1)))
    # Drop interior edges (not on the border, not on the primary middle row/column, at most one
    # per cell) so that pairs of blocks merge.
    interior = sorted(e for e in edges if all(0 < k[0] < 6 and 0 < k[1] < 6 for k in e)
                      and e[0][0] != 3 and e[0][1] != 3 and e[1][0] != 3 and e[1][1] != 3)
    rng.shuffle(interior)
    dropped, used = [], set()
    for (a, b) in interior:
        cells = cells_of((a, b))
        if used.isdisjoint(cells):
            dropped.append((a, b))
            used.update(cells)
        if len(dropped) == 7:
            break
    return edges - set(dropped), dropped


def cells_of(edge):
    (i0, j0), (i1, j1) = edge
    if j0 == j1:  # east-west edge at row j0: cells below and above
        i = min(i0, i1)
        return {(i, j0 - 1), (i, j0)}
    j = min(j0, j1)
    return {(i0 - 1, j), (i0, j)}


def blocks(nodes, dropped):
    cell_ring = lambda i, j: [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
    merged = {}
    for e in dropped:
        a, b = sorted(cells_of(e))
        merged[a], merged[b] = (a, b), None
    out = []
    for i in range(6):
        for j in range(6):
            m = merged.get((i, j), "alone")
            if m is None:
                continue
            if m == "alone":
                keys = cell_ring(i, j)
            else:
                (ai, aj), (bi, bj) = m
                if aj == bj:  # side by side east-west: a 2 × 1 ring
                    keys = [(ai, aj), (ai + 1, aj), (ai + 2, aj), (ai + 2, aj + 1), (ai + 1, aj + 1), (ai, aj + 1)]
                else:
                    keys = [(ai, aj), (ai + 1, aj), (ai + 1, aj + 1), (ai + 1, aj + 2), (ai, aj + 2), (ai, aj + 1)]
            out.append(inset(ccw([nodes[k] for k in keys]), STREET_HALF_WIDTH))
    return out


def octagon(c, r, phase):
    return [(c[0] + r * math.cos(phase + k * math.pi / 4), c[1] + r * math.sin(phase + k * math.pi / 4))
            for k in range(8)]


def height_props(rng, h, style):
    if style == "levels":
        return {"building:levels": max(2, round(h / 3.0))}
    if style == "string":
        return {"height": f"{h:.1f} m"}
    if style == "none":
        return {}
    return {"height": round(h, 1)}


def buildings(rng, ring):
    """The buildings of one block: (ring, holes, properties) triples."""
    kind = rng.choices(["courtyard", "rows", "ell", "tower"], weights=[3, 4, 3, 1.3])[0]
    big = area(ring) > 2400
    if kind == "courtyard" and big:
        hole = inset(ring, 11.0)
        h = rng.uniform(14, 32)
        return [(ring, [hole[::-1]], {"building": "apartments", **height_props(rng, h, "number")})]
    if kind == "tower" and big:
        c = centroid(ring)
        r = rng.uniform(8, 12)
        tower = octagon(c, r, rng.uniform(0, math.pi / 4))
        # A low podium along the block's first edge.
        a, b = ring[0], ring[1]
        d = (b[0] - a[0], b[1] - a[1])
        L = math.hypot(*d)
        u = (d[0] / L, d[1] / L)
        nrm = (-u[1], u[0])
        depth = 9.0
        pod = [(a[0] + u[0] * 4, a[1] + u[1] * 4), (b[0] - u[0] * 4, b[1] - u[1] * 4),
               (b[0] - u[0] * 4 + nrm[0] * depth, b[1] - u[1] * 4 + nrm[1] * depth),
               (a[0] + u[0] * 4 + nrm[0] * depth, a[1] + u[1] * 4 + nrm[1] * depth)]
        return [(tower, [], {"building": "office", **height_props(rng, rng.uniform(60, 110), "number")}),
                (pod, [], {"building": "retail", **height_props(rng, rng.uniform(5, 9), "none")})]
    if kind == "ell" and convex(ring):
        k = rng.randrange(len(ring))
        ring = ring[k:] + ring[:k]
        m01 = ((ring[0][0] + ring[1][0]) / 2, (ring[0][1] + ring[1][1]) / 2)
        mlast = ((ring[-1][0] + ring[0][0]) / 2, (ring[-1][1] + ring[0][1]) / 2)
        ell = [m01] + ring[1:] + [mlast, centroid(ring)]
        return [(ell, [], {"building": "yes", **height_props(rng, rng.uniform(10, 26), "string")})]
    if not convex(ring):
        return [(ring, [], {"building": "yes", **height_props(rng, rng.uniform(8, 20), "none")})]
    # Rows: split across the block's longest edge direction, 3 m alleys.
    pieces = rng.choice([2, 3])
    n = len(ring)
    i = max(range(n), key=lambda i: math.dist(ring[i], ring[(i + 1) % n]))
    a, b = ring[i], ring[(i + 1) % n]
    L = math.dist(a, b)
    u = ((b[0] - a[0]) / L, (b[1] - a[1]) / L)
    proj = [(p[0] - a[0]) * u[0] + (p[1] - a[1]) * u[1] for p in ring]
    lo, hi = min(proj), max(proj)
    out = []
    for k in range(pieces):
        s0 = lo + (hi - lo) * k / pieces + (1.5 if k > 0 else 0.0)
        s1 = lo + (hi - lo) * (k + 1) / pieces - (1.5 if k < pieces - 1 else 0.0)
        piece = clip(clip(ring, (a[0] + u[0] * s0, a[1] + u[1] * s0), u),
                     (a[0] + u[0] * s1, a[1] + u[1] * s1), (-u[0], -u[1]))
        if len(piece) >= 3 and area(piece) > 20:
            out.append((piece, [], {"building": "residential",
                                    **height_props(rng, rng.uniform(6, 18), "levels")}))
    return out


def ring_coords(ring):
    pts = dedupe([lonlat(p) for p in ring])
    return pts + [pts[0]]


def main():
    rng = random.Random(SEED)
    nodes = lattice(rng)
    edges, dropped = network(rng, nodes)
    features = []
    for a, b in sorted(edges):
        primary = (a[0] == b[0] == 3) or (a[1] == b[1] == 3)
        name = f"{'Avenue' if a[0] == b[0] else 'Street'} {a[0] if a[0] == b[0] else a[1]}"
        features.append({"type": "Feature",
                         "properties": {"highway": "primary" if primary else "residential", "name": name},
                         "geometry": {"type": "LineString", "coordinates": [lonlat(nodes[a]), lonlat(nodes[b])]}})
    for ring in blocks(nodes, dropped):
        for outer, holes, props in buildings(rng, ring):
            features.append({"type": "Feature", "properties": props,
                             "geometry": {"type": "Polygon",
                                          "coordinates": [ring_coords(ccw(outer))] + [ring_coords(h) for h in holes]}})
    json.dump({"type": "FeatureCollection",
               "name": "skytrack procedural district (seed 2026)",
               "features": features}, sys.stdout, indent=None, separators=(",", ":"))
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
