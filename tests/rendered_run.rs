//! End-to-end tests of rendered measurement mode: geolocation accuracy and noise consistency in
//! the open, agreement of rendered detection with the ray-traced line of sight in the city, the
//! colour-only detector, and the main job's outputs.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{ROOT, run, steps, summary, temp_dir};
use serde_json::Value;

/// An open-terrain rendered run: a car driving east at 4 m/s, a UAV at 50 m starting just
/// behind it (nearly overhead once tracking), a Kalman tracker.
fn open_scenario(dir: &Path, pixel_std: f64, attitude_std_deg: f64, detector: &str) -> PathBuf {
    let text = format!(
        r#"
scene = "open"
ts_s = 2.0
duration_s = 60.0
seed = 5
measurement = "rendered"
trackers = ["kf"]

[[targets]]
motion = {{ class = "cv", start_m = [0.0, 0.0], velocity_mps = [4.0, 0.0] }}

[[uavs]]
altitude_m = 50.0
start = [-5.0, -5.0, 0.0, 0.0]
pixel_noise_std_px = {pixel_std}
attitude_noise_std_deg = {attitude_std_deg}
noise_var_m2 = 0.0
detector = "{detector}"
initial_aim_m = [0.0, 0.0]
"#
    );
    let path = dir.join(format!("open-{pixel_std}-{detector}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn noiseless_rendered_geolocation_is_accurate_at_50_m() {
    let base = temp_dir("accuracy");
    let dir = run(
        &base,
        &[
            "run",
            open_scenario(&base, 0.0, 0.0, "ids").to_str().unwrap(),
        ],
    );
    let s = summary(&dir);
    let t = &s["trackers"][0];
    assert_eq!(t["gating"], "rendered");
    assert!(t["measurements"]["measured_share"].as_f64().unwrap() > 0.95);
    let err = t["measurement_error"]["mean_m"].as_f64().unwrap();
    assert!(err < 0.5, "mean geolocation error {err} m with zero noise");
    // Every rendered step agrees with the ray-traced line of sight in the open.
    let agree = &t["visibility"]["agreement"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["a"] == "line_of_sight" && a["b"] == "rendered")
        .unwrap()
        .clone();
    assert!(agree["both"].as_f64().unwrap() + agree["neither"].as_f64().unwrap() > 0.95);
    assert!(s["renderer"]["adapter"].as_str().is_some());
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn measurement_errors_are_consistent_with_their_covariance() {
    // With 3 px of centroid noise and 0.3° of attitude noise, the normalised squared error
    // eᵀ Σ⁻¹ e of each measurement is χ² with 2 degrees of freedom: mean 2.
    let base = temp_dir("nees");
    let dir = run(
        &base,
        &[
            "run",
            open_scenario(&base, 3.0, 0.3, "ids").to_str().unwrap(),
        ],
    );
    let (h, rows) = steps(&dir);
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let mut nees = Vec::new();
    for r in &rows {
        if r[col("measured")] != "1" {
            continue;
        }
        let f = |n: &str| r[col(n)].parse::<f64>().unwrap();
        let (ex, ey) = (f("meas_x") - f("target_x"), f("meas_y") - f("target_y"));
        let (a, b, c) = (f("cov_xx"), f("cov_xy"), f("cov_yy"));
        let det = a * c - b * b;
        nees.push((c * ex * ex - 2.0 * b * ex * ey + a * ey * ey) / det);
    }
    assert!(nees.len() >= 25, "{} measurements", nees.len());
    let mean = nees.iter().sum::<f64>() / nees.len() as f64;
    assert!(
        (1.0..3.5).contains(&mean),
        "mean NEES {mean} (χ²₂ mean is 2)"
    );
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn colour_only_detection_finds_the_car_like_the_id_image() {
    let base = temp_dir("colour");
    let ids = summary(&run(
        &base,
        &[
            "run",
            open_scenario(&base, 0.0, 0.0, "ids").to_str().unwrap(),
        ],
    ));
    let colour = summary(&run(
        &base,
        &[
            "run",
            open_scenario(&base, 0.0, 0.0, "colour").to_str().unwrap(),
        ],
    ));
    let share = |s: &Value| {
        s["trackers"][0]["measurements"]["measured_share"]
            .as_f64()
            .unwrap()
    };
    let err = |s: &Value| {
        s["trackers"][0]["measurement_error"]["mean_m"]
            .as_f64()
            .unwrap()
    };
    assert!((share(&ids) - share(&colour)).abs() < 0.05);
    assert!(err(&colour) < 0.5, "{}", err(&colour));
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn rendered_detection_agrees_with_line_of_sight_in_the_city() {
    let base = temp_dir("city");
    let dir = run(
        &base,
        &[
            "run",
            &format!("{ROOT}/assets/scenarios/occlusion-study.toml"),
        ],
    );
    let s = summary(&dir);
    let trackers = s["trackers"].as_array().unwrap();
    assert_eq!(
        trackers.len(),
        3 * 4,
        "three measurement models × four trackers"
    );
    let mut checked = 0;
    for t in trackers.iter().filter(|t| t["gating"] == "rendered") {
        let a = t["visibility"]["agreement"]
            .as_array()
            .unwrap()
            .iter()
            .find(|a| a["a"] == "line_of_sight" && a["b"] == "rendered")
            .unwrap();
        let agree = a["both"].as_f64().unwrap() + a["neither"].as_f64().unwrap();
        assert!(
            agree >= 0.9,
            "{}: rendered vs line of sight agree on {agree}",
            t["name"]
        );
        // There are occlusions: the rendered camera misses the car on some steps.
        assert!(t["visibility"]["rendered_share"].as_f64().unwrap() < 0.95);
        checked += 1;
    }
    assert_eq!(checked, 4);
    // The ideal FOV overstates visibility against the line of sight.
    let fov = trackers
        .iter()
        .find(|t| t["gating"] == "ideal_fov" && t["name"] == "lqr")
        .unwrap();
    let los = trackers
        .iter()
        .find(|t| t["gating"] == "line_of_sight" && t["name"] == "lqr")
        .unwrap();
    let measured = |t: &Value| t["measurements"]["measured_share"].as_f64().unwrap();
    assert!(measured(fov) > measured(los));
    std::fs::remove_dir_all(&base).unwrap();
}

/// The main job, run once for the whole suite: the embedded default scenario from an empty
/// folder, with no arguments at all.
#[test]
fn the_main_job_runs_from_any_folder_and_writes_its_pictures() {
    let base = temp_dir("main");
    let out = Command::new(env!("CARGO_BIN_EXE_skytrack"))
        .current_dir(&base)
        .output()
        .unwrap();
    let dir = common::run_dir(&base, &out);
    for f in [
        "steps.csv",
        "summary.json",
        "trajectories.png",
        "error.png",
        "contact_sheet.png",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let s = summary(&dir);
    assert_eq!(s["scenario_file"], "<embedded default scenario>");
    assert_eq!(s["steps"], 90);
    assert!(
        s["renderer"]["adapter"]
            .as_str()
            .is_some_and(|a| !a.is_empty())
    );
    // Progress went to stderr, the table to stdout.
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(String::from_utf8_lossy(&out.stderr).contains("step 90/90"));
    for tracker in ["lqr", "kf", "dg-alg1", "dg-alg2"] {
        assert!(stdout.contains(tracker), "{stdout}");
    }
    // The car is hidden behind buildings on some steps, and each such gap says why.
    let (h, rows) = steps(&dir);
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let gaps: Vec<&Vec<String>> = rows.iter().filter(|r| r[col("measured")] == "0").collect();
    assert!(!gaps.is_empty());
    assert!(gaps.iter().all(|r| r[col("gap_reason")] == "not_detected"));
    assert!(
        rows.iter()
            .filter(|r| r[col("measured")] == "1")
            .all(|r| r[col("gap_reason")].is_empty())
    );
    // What the scenario's header promises: every copy acquires the car in its first frame, the
    // LQR never loses it, and the Kalman filter and Algorithm 2 lose it behind a building
    // (inside the ideal field of view) and find it again.
    let measured = |tracker: &str| -> Vec<bool> {
        rows.iter()
            .filter(|r| r[col("tracker")] == tracker)
            .map(|r| r[col("measured")] == "1")
            .collect()
    };
    for tracker in ["lqr", "kf", "dg-alg1", "dg-alg2"] {
        assert!(measured(tracker)[0], "{tracker} misses the first frame");
    }
    assert!(measured("lqr").iter().all(|m| *m));
    for tracker in ["kf", "dg-alg2"] {
        let m = measured(tracker);
        let reacquired = m.windows(2).filter(|w| !w[0] && w[1]).count();
        assert!(reacquired >= 1, "{tracker}: {m:?}");
    }
    assert!(
        gaps.iter()
            .any(|r| r[col("ideal_fov")] == "1" && r[col("line_of_sight")] == "0")
    );
    let sheet = image::open(dir.join("contact_sheet.png")).unwrap();
    assert!(sheet.width() > 1000 && sheet.height() > 400);
    std::fs::remove_dir_all(&base).unwrap();
}
