//! Cities from GeoJSON, end to end: the shipped district runs rendered with frames and labels,
//! its line of sight and rendered detection agree, and bad geometry or a bad file is refused
//! with the file, the feature and the member at fault.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

mod common;

use std::path::Path;

use common::{ROOT, run, skytrack_in, summary, temp_dir};

#[test]
fn the_district_runs_rendered_with_frames_and_labels() {
    let dir = temp_dir("district");
    let scenario = Path::new(ROOT).join("assets/scenarios/district-occlusion.toml");
    let folder = run(
        &dir,
        &[
            "run",
            scenario.to_str().unwrap(),
            "--set",
            "duration_s=40",
            "--frames",
            "ids",
            "--out",
            ".",
        ],
    );
    let s = summary(&folder);
    assert_eq!(s["buildings"], 54, "the district's 54 footprints");
    let frames = folder.join("frames/uav0");
    for f in [
        "000000.png",
        "ids/000000.png",
        "coco.json",
        "gt/gt.txt",
        "seqinfo.ini",
    ] {
        assert!(frames.join(f).is_file(), "{f} missing");
    }
    // Line of sight and the rendered frame judge the same steps the same way; the ideal disc
    // claims the car in steps a building hides it.
    let trackers = s["trackers"].as_array().unwrap();
    let lqr_rendered = trackers
        .iter()
        .find(|t| t["name"] == "lqr" && t["gating"] == "rendered")
        .unwrap();
    let agreement = lqr_rendered["visibility"]["agreement"].as_array().unwrap();
    let los_rendered = agreement
        .iter()
        .find(|a| a["a"] == "line_of_sight" && a["b"] == "rendered")
        .unwrap();
    let agree = los_rendered["both"].as_f64().unwrap() + los_rendered["neither"].as_f64().unwrap();
    assert!(
        agree >= 0.9,
        "line of sight and rendered agree on {agree} of the steps"
    );
}

#[test]
fn the_helsinki_extract_runs_rendered_along_its_streets() {
    // A real OpenStreetMap extract: every building of the file loads (courtyard blocks
    // included), the route is found on its streets, and every copy sees the car in its first
    // frame.
    let dir = temp_dir("helsinki");
    let scenario = Path::new(ROOT).join("assets/scenarios/helsinki.toml");
    let folder = run(
        &dir,
        &[
            "run",
            scenario.to_str().unwrap(),
            "--set",
            "duration_s=20",
            "--out",
            ".",
        ],
    );
    let s = summary(&folder);
    assert_eq!(s["buildings"], 446, "the extract's 446 buildings");
    for t in s["trackers"].as_array().unwrap() {
        assert_eq!(t["target_loss"]["acquired_step"], 0, "{}", t["name"]);
        if t["name"] == "lqr" {
            assert_eq!(
                t["measurements"]["measured_share"], 1.0,
                "the LQR copy never loses it"
            );
        }
    }
}

/// Writes a scene naming `district.geojson` (with `text`) into a fresh folder, and a scenario
/// on it; returns the CLI's stderr and whether it succeeded.
fn load_with_geojson(tag: &str, text: &str) -> (bool, String) {
    let dir = temp_dir(tag);
    std::fs::write(
        dir.join("scene.toml"),
        "name = \"t\"\nground_size_m = [400.0, 400.0]\n\n[geojson]\nfile = \"district.geojson\"\ncoordinates = \"metres\"\n",
    )
    .unwrap();
    if !text.is_empty() {
        std::fs::write(dir.join("district.geojson"), text).unwrap();
    }
    std::fs::write(
        dir.join("s.toml"),
        "scene = \"scene.toml\"\nduration_s = 4.0\n[[targets]]\nmotion = { class = \"cv\", start_m = [100.0, 100.0], velocity_mps = [1.0, 0.0] }\n[[uavs]]\naltitude_m = 50.0\nstart = [100.0, 90.0, 0.0, 0.0]\n",
    )
    .unwrap();
    let out = skytrack_in(&dir, &["run", "s.toml", "--out", "."]);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn polygon(ring: &str, props: &str) -> String {
    format!(
        r#"{{"type": "Feature", "properties": {props}, "geometry": {{"type": "Polygon", "coordinates": [{ring}]}}}}"#
    )
}

fn collection(features: &[String]) -> String {
    format!(
        r#"{{"type": "FeatureCollection", "features": [{}]}}"#,
        features.join(",")
    )
}

const SQUARE: &str = "[[0,0],[20,0],[20,20],[0,20],[0,0]]";

#[test]
fn a_valid_file_loads_and_the_car_may_not_start_inside_a_footprint() {
    let ok = collection(&[polygon(SQUARE, r#"{"height": 12}"#)]);
    let (success, stderr) = load_with_geojson("geojson-ok", &ok);
    assert!(success, "{stderr}");
    let inside = collection(&[polygon(
        "[[90,90],[110,90],[110,110],[90,110],[90,90]]",
        "{}",
    )]);
    let (success, stderr) = load_with_geojson("geojson-inside", &inside);
    assert!(!success);
    assert!(
        stderr.contains("inside building 0 of the scene's GeoJSON file"),
        "{stderr}"
    );
}

#[test]
fn bad_geometry_is_refused_with_the_feature_and_member() {
    let cases = [
        (
            collection(&[
                polygon(SQUARE, "{}"),
                polygon("[[0,0],[2,2],[2,0],[0,2],[0,0]]", "{}"),
            ]),
            "features[1].geometry.coordinates[0]: ring 0 intersects itself",
        ),
        (
            collection(&[polygon("[[0,0],[2,0],[2,2],[0,2]]", "{}")]),
            "features[0].geometry.coordinates[0]: expected a closed ring",
        ),
        (
            collection(&[polygon("[[0,0],[3,0],[0,0.1],[0,0]]", "{}")]),
            "features[0].geometry.coordinates[0]: ring 0 encloses 0.150 m²",
        ),
        (
            collection(&[polygon(SQUARE, r#"{"height": 1e5}"#)]),
            "features[0].properties.height: gives a height of 100000 m",
        ),
        (
            collection(&[polygon(
                &format!("{SQUARE},[[5,5],[5,30],[15,30],[15,5],[5,5]]"),
                "{}",
            )]),
            "features[0].geometry.coordinates[1]: hole ring 1 is not strictly inside",
        ),
        (
            r#"{"type": "FeatureCollection", "features": [NaN]}"#.to_string(),
            "line 1, column 44",
        ),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let (success, stderr) = load_with_geojson(&format!("geojson-bad-{i}"), text);
        assert!(!success, "case {i} loaded");
        assert!(
            stderr.contains("district.geojson"),
            "case {i} names no file: {stderr}"
        );
        assert!(stderr.contains(want), "case {i}: want {want:?} in {stderr}");
        assert!(
            stderr.contains("geojson.file"),
            "case {i} names no key: {stderr}"
        );
    }
    let (success, stderr) = load_with_geojson("geojson-missing", "");
    assert!(
        !success && stderr.contains("cannot read GeoJSON file"),
        "{stderr}"
    );
}

#[test]
fn a_file_over_the_limit_is_refused_before_it_is_read() {
    let dir = temp_dir("geojson-large");
    // A sparse 100 MB file: refused by its size, never parsed.
    let f = std::fs::File::create(dir.join("big.geojson")).unwrap();
    f.set_len(100 << 20).unwrap();
    std::fs::write(
        dir.join("scene.toml"),
        "name = \"t\"\nground_size_m = [400.0, 400.0]\n[geojson]\nfile = \"big.geojson\"\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("s.toml"),
        "scene = \"scene.toml\"\n[[targets]]\nmotion = { class = \"cv\", start_m = [0.0, 0.0], velocity_mps = [1.0, 0.0] }\n[[uavs]]\naltitude_m = 50.0\nstart = [0.0, -10.0, 0.0, 0.0]\n",
    )
    .unwrap();
    let out = skytrack_in(&dir, &["run", "s.toml", "--out", "."]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("big.geojson") && stderr.contains("geojson.file"),
        "{stderr}"
    );
}

#[test]
fn a_scene_with_a_mesh_runs_and_a_bad_mesh_is_refused_at_its_line() {
    let dir = temp_dir("mesh");
    let gate = std::fs::read_to_string(Path::new(ROOT).join("assets/scenes/gate.obj")).unwrap();
    std::fs::write(dir.join("gate.obj"), &gate).unwrap();
    std::fs::write(dir.join("bad.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 3\n").unwrap();
    let scene = std::fs::read_to_string(Path::new(ROOT).join("assets/scenes/gate.toml")).unwrap();
    std::fs::write(dir.join("gate.toml"), &scene).unwrap();
    std::fs::write(dir.join("bad.toml"), scene.replace("gate.obj", "bad.obj")).unwrap();
    let scenario = |scene: &str| {
        format!(
            "scene = \"{scene}\"\nduration_s = 20.0\nmeasurement = [\"line_of_sight\", \"rendered\"]\ntrackers = [\"kf\"]\n\
             [[targets]]\nmotion = {{ class = \"route\", route = \"through-the-gate\", speed_mps = 5.0 }}\n\
             [[uavs]]\naltitude_m = 40.0\nstart = [45.0, -60.0, 0.0, 0.0]\ninitial_aim_m = [45.0, -43.3]\n"
        )
    };
    std::fs::write(dir.join("ok.toml"), scenario("gate.toml")).unwrap();
    std::fs::write(dir.join("bad-run.toml"), scenario("bad.toml")).unwrap();
    let folder = run(&dir, &["run", "ok.toml", "--out", "."]);
    assert_eq!(
        summary(&folder)["buildings"],
        0,
        "a mesh is not a footprint"
    );
    let out = skytrack_in(&dir, &["run", "bad-run.toml", "--out", "."]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("meshes[0].file: in")
            && stderr.contains("bad.obj, line 3: vertex 3 does not exist"),
        "{stderr}"
    );
    // A car started in the eastern pillar (its centre (8, 0) m in the file, turned 30° and
    // moved 20 m east) is refused; one started in the opening, under the lintel, is not.
    let parked = |start: [f64; 2]| {
        format!(
            "scene = \"gate.toml\"\nduration_s = 4.0\nmeasurement = [\"line_of_sight\"]\ntrackers = [\"kf\"]\n\
             [[targets]]\nmotion = {{ class = \"cv\", start_m = [{}, {}], velocity_mps = [0.0, 1.0] }}\n\
             [[uavs]]\naltitude_m = 40.0\nstart = [20.0, -20.0, 0.0, 0.0]\n",
            start[0], start[1]
        )
    };
    std::fs::write(dir.join("pillar.toml"), parked([26.9, 4.0])).unwrap();
    std::fs::write(dir.join("opening.toml"), parked([20.0, 0.0])).unwrap();
    let out = skytrack_in(&dir, &["run", "pillar.toml", "--out", "."]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        stderr.contains("targets[0].motion") && stderr.contains("against mesh 0 of the scene"),
        "{stderr}"
    );
    run(&dir, &["run", "opening.toml", "--out", "."]);
}
