//! A synthetic city for benchmarks and tests at scale: `side`² irregular footprints on a 25 m
//! lattice, as GeoJSON text in metres — jittered pentagons (one vertex pushed in, so most are
//! not convex), every third an L-shaped hexagon, heights 4–80 m, from a fixed LCG so that every
//! call gives the same bytes.

/// A fixed pseudo-random sequence in [0, 1) from `seed` (Knuth's 64-bit LCG, its top 53
/// bits): the same numbers on every machine, for benchmarks and tests that need no statistics.
pub fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A GeoJSON FeatureCollection (metres) of `side`² irregular footprints on a 25 m lattice:
/// jittered pentagons, every third an L-shaped hexagon, heights 4–80 m.
pub fn lattice_city_geojson(side: usize) -> String {
    let mut next = lcg(0x2545_F491_4F6C_DD1D);
    let mut features = Vec::with_capacity(side * side);
    let half = side as f64 * 12.5;
    for i in 0..side {
        for j in 0..side {
            let (x, y) = (i as f64 * 25.0 - half, j as f64 * 25.0 - half);
            let mut r = || 4.0 + next() * 5.0;
            let ring: Vec<[f64; 2]> = if (i + j) % 3 == 0 {
                let (a, b) = (r(), r());
                vec![
                    [x - a, y - b],
                    [x + a, y - b],
                    [x + a, y],
                    [x, y],
                    [x, y + b],
                    [x - a, y + b],
                ]
            } else {
                vec![
                    [x - r(), y - r()],
                    [x + r(), y - r()],
                    [x + r() * 0.3 + 2.0, y],
                    [x + r(), y + r()],
                    [x - r(), y + r()],
                ]
            };
            let mut coords: Vec<String> = ring
                .iter()
                .map(|p| format!("[{:.3},{:.3}]", p[0], p[1]))
                .collect();
            coords.push(coords[0].clone());
            features.push(format!(
                r#"{{"type":"Feature","properties":{{"height":{:.1}}},"geometry":{{"type":"Polygon","coordinates":[[{}]]}}}}"#,
                4.0 + next() * 76.0,
                coords.join(",")
            ));
        }
    }
    format!(
        r#"{{"type":"FeatureCollection","features":[{}]}}"#,
        features.join(",")
    )
}
