//! `--set KEY=VALUE` on scenario files: every kind of value (number, array, string, boolean,
//! a table entry the file does not write, a nested index, a whole table) does what the same edit
//! in the file does, and every kind of refusal names the override, the key and what exists there.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test failure

mod common;

use std::path::Path;

use common::{skytrack_in, summary, temp_dir};

/// A short city scenario: a car on a route, one UAV, no rendering.
const SCENARIO: &str = r#"
scene = "city"
duration_s = 8.0
measurement = "line_of_sight"
trackers = ["lqr"]

[[targets]]
motion = { class = "route", route = "inner-loop", speed_mps = 6.0 }

[[uavs]]
altitude_m = 50.0
start = [27.5, -30.0, 0.0, 0.0]
"#;

/// Runs `skytrack run s.toml` with `args` in `dir`; returns the summary's scenario echo.
fn echo(dir: &Path, args: &[&str]) -> serde_json::Value {
    let mut all = vec!["run", "s.toml", "--out", "out"];
    all.extend_from_slice(args);
    summary(&common::run(dir, &all))["scenario"].clone()
}

/// Runs `skytrack run s.toml` with `args`; it must be refused (exit 2) with every needle in
/// the error.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) {
    let mut all = vec!["run", "s.toml", "--out", "out"];
    all.extend_from_slice(args);
    let out = skytrack_in(dir, &all);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn every_kind_of_value_is_the_same_edit_as_in_the_file() {
    let dir = temp_dir("overrides");
    std::fs::write(dir.join("s.toml"), SCENARIO).unwrap();
    let e = echo(
        &dir,
        &[
            // A number, an array, a string, a boolean.
            "--set",
            "uavs[0].altitude_m=70",
            "--set",
            "uavs[0].start=[27.5, -20, 0, 0]",
            "--set",
            "targets[0].motion.route=crosstown",
            "--set",
            "uavs[0].perfect_pointing=true",
            // Table entries the file does not write (defaults included).
            "--set",
            "tracking.rho=0.9",
            "--set",
            "render.msaa=true",
            "--set",
            "uavs[0].camera.distortion=[0.05, 0, 0, 0]",
            // A nested index.
            "--set",
            "tracking.q_diag[2]=0.5",
            // A whole table, and an array of strings.
            "--set",
            "consensus={ method = \"edge\", horizon_steps = 2 }",
            "--set",
            "trackers=[\"lqr\", \"kf\"]",
        ],
    );
    assert_eq!(e["uavs"][0]["altitude_m"], 70.0);
    assert_eq!(e["uavs"][0]["start"][1], -20.0);
    assert_eq!(e["targets"][0]["motion"]["route"], "crosstown");
    assert_eq!(e["uavs"][0]["perfect_pointing"], true);
    assert_eq!(e["tracking"]["rho"], 0.9);
    assert_eq!(e["render"]["msaa"], true);
    assert_eq!(
        e["uavs"][0]["camera"]["width_px"], 640,
        "the rest of the camera kept"
    );
    assert_eq!(e["uavs"][0]["camera"]["distortion"][0], 0.05);
    assert_eq!(
        e["tracking"]["q_diag"],
        serde_json::json!([1.0, 1.0, 0.5, 0.1])
    );
    assert_eq!(e["consensus"]["method"], "edge");
    assert_eq!(e["consensus"]["horizon_steps"], 2);
    assert_eq!(e["consensus"]["fusion"], "operators", "the rest defaulted");
    assert_eq!(e["trackers"], serde_json::json!(["lqr", "kf"]));

    // The same edits written into the file give the same scenario, so the same echo.
    let edited = SCENARIO
        .replace("trackers = [\"lqr\"]", "trackers = [\"lqr\", \"kf\"]\n[render]\nmsaa = true\n[tracking]\nrho = 0.9\nq_diag = [1.0, 1.0, 0.5, 0.1]\n[consensus]\nmethod = \"edge\"\nhorizon_steps = 2")
        .replace("route = \"inner-loop\"", "route = \"crosstown\"")
        .replace("altitude_m = 50.0", "altitude_m = 70.0\nperfect_pointing = true\ncamera = { width_px = 640, height_px = 480, vertical_fov_deg = 60.0, distortion = [0.05, 0.0, 0.0, 0.0] }")
        .replace("start = [27.5, -30.0, 0.0, 0.0]", "start = [27.5, -20.0, 0.0, 0.0]");
    std::fs::write(dir.join("s.toml"), edited).unwrap();
    assert_eq!(echo(&dir, &[]), e);
    // Later overrides win.
    std::fs::write(dir.join("s.toml"), SCENARIO).unwrap();
    let e = echo(
        &dir,
        &[
            "--set",
            "uavs[0].altitude_m=70",
            "--set",
            "uavs[0].altitude_m=60",
        ],
    );
    assert_eq!(e["uavs"][0]["altitude_m"], 60.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_overrides_are_refused_with_the_key_and_what_exists() {
    let dir = temp_dir("overrides-bad");
    std::fs::write(dir.join("s.toml"), SCENARIO).unwrap();
    // An unknown key: the fields of that table, the nearest first.
    refused(
        &dir,
        &["--set", "uavs[0].altitude=70"],
        &[
            "--set uavs[0].altitude=70",
            "uavs[0].altitude: unknown field `altitude`",
            "did you mean `altitude_m`",
            "The fields here:",
        ],
    );
    // An index out of range: how many there are.
    refused(
        &dir,
        &["--set", "uavs[3].altitude_m=70"],
        &[
            "uavs[3].altitude_m",
            "1 entries ([0]–[0]); index 3 is out of range",
        ],
    );
    // A value of the wrong kind, inside and outside a table the file writes.
    refused(
        &dir,
        &["--set", "uavs[0].altitude_m=high"],
        &["expected a number (as the value it replaces is), got a string"],
    );
    refused(
        &dir,
        &["--set", "render.msaa=4"],
        &["render.msaa", "integer `4`, expected a boolean"],
    );
    // A value out of its range: the override is blamed, not the file.
    refused(
        &dir,
        &["--set", "uavs[0].altitude_m=-5"],
        &["--set uavs[0].altitude_m=-5: uavs[0].altitude_m: expected an altitude"],
    );
    // An enum value that does not exist: the valid ones, the nearest first.
    refused(
        &dir,
        &["--set", "trackers=[\"kff\"]"],
        &["unknown variant `kff`", "did you mean `kf`"],
    );
    // A key path that does not parse, no `=`, a value that is not TOML.
    refused(
        &dir,
        &["--set", "uavs..x=1"],
        &["`uavs..x`: expected a key path"],
    );
    refused(&dir, &["--set", "tracking.rho"], &["expected KEY=VALUE"]);
    refused(
        &dir,
        &["--set", "uavs[0].start=[1, 2"],
        &["is not a TOML value"],
    );
    // Indexing into a number.
    refused(
        &dir,
        &["--set", "duration_s.x=1"],
        &[
            "duration_s.x",
            "the value above it is a number, not a table",
        ],
    );
    assert!(
        !dir.join("out").exists(),
        "nothing is written for a refusal"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
