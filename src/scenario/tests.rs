//! Loading scenarios: defaults, located refusals, the shipped files.

use super::*;
use crate::config::{KeyPath, Origin};

const MINIMAL: &str = r#"
scene = "open"
[[targets]]
motion = { class = "cv", start_m = [0.0, 0.0], velocity_mps = [5.0, 0.0] }
[[uavs]]
altitude_m = 50.0
start = [0.0, -30.0, 0.0, 0.0]
"#;

fn err(text: &str) -> ConfigError {
    load("s.toml", text, Path::new(".")).unwrap_err()
}

fn position(e: &ConfigError) -> (usize, usize) {
    match e.origin() {
        Some(Origin::File { line, column, .. }) => (*line, *column),
        _ => (0, 0),
    }
}

#[test]
fn minimal_scenario_loads_with_defaults() {
    let s = load("s.toml", MINIMAL, Path::new(".")).unwrap();
    assert_eq!(s.ts_s(), 2.0);
    assert_eq!(s.models(), [MeasurementModel::LineOfSight]);
    assert_eq!(s.echo().uavs[0].camera, CameraSpec::default());
    assert_eq!(s.scene.name, "open");
    assert_eq!((s.steps(), s.physics_steps_per_period()), (30, 120));
    // c(h) = 50 tan 30° and β = 0.2: ε = 0.2 · 28.8675… m.
    let eps = s.uavs[0].trackers.residual_threshold_m;
    assert!((eps - 0.2 * 50.0 / 3f64.sqrt()).abs() < 1e-12, "{eps}");
}

#[test]
fn unknown_field_is_located() {
    let e = err(&MINIMAL.replace("altitude_m = 50.0", "altitude_m = 50.0\nwingspan_m = 2.0"));
    assert_eq!(position(&e), (7, 1), "{e}");
    assert!(e.to_string().contains("wingspan_m"), "{e}");
}

#[test]
fn wrong_type_is_located() {
    let e = err(&MINIMAL.replace("altitude_m = 50.0", "altitude_m = \"high\""));
    assert_eq!(position(&e), (6, 14), "{e}");
}

#[test]
fn out_of_range_value_is_located() {
    let e = err(&MINIMAL.replace("altitude_m = 50.0", "altitude_m = -5.0"));
    assert_eq!(position(&e), (6, 14), "{e}");
    assert!(
        e.to_string().starts_with("s.toml:6:14: uavs[0].altitude_m"),
        "{e}"
    );
    let e = err(&MINIMAL
        .replace("start_m = [0.0, 0.0], ", "")
        .replace(
            "class = \"cv\"",
            "class = \"route\", route = \"nowhere\", speed_mps = 5.0",
        )
        .replace(", velocity_mps = [5.0, 0.0]", ""));
    assert!(e.to_string().contains("no route `nowhere`"), "{e}");
    assert_eq!(e.line(), Some(4), "{e}");
}

#[test]
fn a_car_inside_a_building_is_refused() {
    // The city's blocks are 40 m squares centred at 0 and ±55 m: (0, 0) is inside the
    // central block, (27.5, 0) is on a street (half the 15 m street minus the car's 0.9 m
    // half width leaves 6.6 m to each kerb).
    let text = MINIMAL.replace("scene = \"open\"", "scene = \"city\"");
    let e = err(&text);
    assert!(e.to_string().contains("inside building 4"), "{e}");
    assert_eq!(e.line(), Some(4));
    let street = text
        .replace("start_m = [0.0, 0.0]", "start_m = [27.5, 0.0]")
        .replace("velocity_mps = [5.0, 0.0]", "velocity_mps = [0.0, 5.0]");
    load("s.toml", &street, Path::new(".")).unwrap();
}

#[test]
fn overrides_are_the_same_edit_as_in_the_file() {
    let set = |a: &str| Override::parse_assignment(a).unwrap();
    let doc = Document::parse("s.toml", MINIMAL).unwrap();
    let s = from_document(
        doc,
        Path::new("."),
        &[
            set("uavs[0].altitude_m=70"),
            set("render.msaa=true"),
            set("uavs[0].camera.distortion=[0.05, 0, 0, 0]"),
            set("tracking.rho=0.9"),
            set("trackers=[\"lqr\", \"dg2\"]"),
        ],
    )
    .unwrap();
    let camera = "camera = { width_px = 640, height_px = 480, vertical_fov_deg = 60.0, \
                  distortion = [0.05, 0.0, 0.0, 0.0] }";
    let edited = format!(
        "trackers = [\"lqr\", \"dg2\"]\n{}[render]\nmsaa = true\n[tracking]\nrho = 0.9\n",
        MINIMAL.replace("altitude_m = 50.0", &format!("altitude_m = 70.0\n{camera}"))
    );
    let by_hand = load("s.toml", &edited, Path::new(".")).unwrap();
    assert_eq!(s.echo(), by_hand.echo());
    assert_eq!(s.uavs[0].altitude_m, 70.0);
    // A refused override names itself, not the file.
    let doc = Document::parse("s.toml", MINIMAL).unwrap();
    let e = from_document(doc, Path::new("."), &[set("uavs[0].altitude_m=-1")]).unwrap_err();
    assert_eq!(
        e.origin(),
        Some(&Origin::Argument("--set uavs[0].altitude_m=-1".into()))
    );
    assert_eq!(e.key(), "uavs[0].altitude_m".parse::<KeyPath>().unwrap());
}

#[test]
fn shipped_scenarios_load() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            load_file(&path).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 4);
    load_default().unwrap();
}

#[test]
fn the_district_routes_follow_its_streets() {
    // The street nodes, in metres, as make_district.py generates them (rounded to 1 cm): the
    // loop round the four central blocks and the middle avenue.
    let inner_loop = [
        [-53.84, -95.52],
        [9.56, -76.03],
        [97.15, -56.88],
        [81.6, 14.71],
        [66.38, 85.44],
        [-14.86, 64.6],
        [-84.55, 55.51],
        [-62.0, -15.66],
    ];
    let crosstown = [
        [54.58, -221.69],
        [31.86, -152.42],
        [9.56, -76.03],
        [8.0, -7.44],
        [-14.86, 64.6],
        [-34.59, 133.28],
        [-47.94, 216.89],
    ];
    let text = MINIMAL
        .replace("scene = \"open\"", "scene = \"district\"")
        .replace("start_m = [0.0, 0.0]", "start_m = [-53.84, -95.52]");
    let s = load("s.toml", &text, Path::new(".")).unwrap();
    assert_eq!(s.scene.prisms.len(), 54);
    for (name, want) in [
        ("inner-loop", &inner_loop[..]),
        ("crosstown", &crosstown[..]),
    ] {
        let got = &s.scene.route(name).unwrap().waypoints_m;
        assert_eq!(got.len(), want.len(), "{name}: {got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!(
                (g[0] - w[0]).abs() < 0.01 && (g[1] - w[1]).abs() < 0.01,
                "{name}: {g:?} vs {w:?}"
            );
        }
    }
}

#[test]
fn a_route_along_streets_needs_streets_and_connected_points() {
    let dir = std::env::temp_dir().join(format!("skytrack-streets-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let geojson = r#"{"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"highway": "residential"},
         "geometry": {"type": "LineString", "coordinates": [[0, 0], [100, 0], [100, 100]]}},
        {"type": "Feature", "properties": {"highway": "residential"},
         "geometry": {"type": "LineString", "coordinates": [[300, 300], [400, 300]]}}]}"#;
    std::fs::write(dir.join("streets.geojson"), geojson).unwrap();
    let scene = |routes: &str| {
        format!(
            "name = \"s\"\nground_size_m = [1000.0, 1000.0]\n[geojson]\nfile = \"streets.geojson\"\n\
             coordinates = \"metres\"\n{routes}"
        )
    };
    let load_scene = |text: String| {
        std::fs::write(dir.join("scene.toml"), text).unwrap();
        let doc = crate::config::read_document(&dir.join("scene.toml")).unwrap();
        scene::scene_from_document(&doc, &scene::AssetDir::Folder(dir.clone()))
    };
    let ok = load_scene(scene(
        "[[routes]]\nname = \"r\"\nalong_streets = [[1.0, 1.0], [99.0, 98.0]]\n",
    ))
    .unwrap();
    assert_eq!(
        ok.routes[0].waypoints_m,
        [[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]
    );
    let e = load_scene(scene(
        "[[routes]]\nname = \"r\"\nalong_streets = [[0.0, 0.0], [390.0, 300.0]]\n",
    ))
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("routes[0].along_streets: the streets do not connect point 0 to point 1"),
        "{e}"
    );
    let e = load_scene(scene(
        "[[routes]]\nname = \"r\"\nwaypoints_m = [[0.0, 0.0], [1.0, 0.0]]\nalong_streets = [[0.0, 0.0], [100.0, 0.0]]\n",
    ))
    .unwrap_err();
    assert!(e.to_string().contains("not both"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn street_traffic_drives_the_district_network() {
    let text = MINIMAL
        .replace("scene = \"open\"", "scene = \"district\"")
        .replace("start_m = [0.0, 0.0]", "start_m = [-53.84, -95.52]")
        + "[distractors]\ncount = 12\nstreets = true\n";
    let s = load("s.toml", &text, Path::new(".")).unwrap();
    let network = skytrack_sim::streets::StreetNetwork::new(&s.scene.streets);
    assert_eq!(s.distractors.len(), 12);
    for d in &s.distractors {
        let skytrack_sim::motion::MotionClass::Route {
            waypoints, closed, ..
        } = &d.motion.class
        else {
            panic!("a distractor drives a route");
        };
        assert!(*closed && waypoints.len() >= 2);
        // Every waypoint is a street node.
        assert!(
            waypoints.iter().all(|w| network.nodes().contains(w)),
            "{waypoints:?}"
        );
    }
    // Not every distractor drives the same loop.
    let first = &s.distractors[0].motion.start;
    assert!(
        s.distractors
            .iter()
            .any(|d| (d.motion.start - first).norm() > 1.0)
    );
    let e = err(&MINIMAL.replace(
        "velocity_mps = [5.0, 0.0] }",
        "velocity_mps = [5.0, 0.0] }\n[distractors]\ncount = 2\nstreets = true",
    ));
    assert!(
        e.to_string()
            .contains("distractors.streets: the scene has no streets"),
        "{e}"
    );
}
