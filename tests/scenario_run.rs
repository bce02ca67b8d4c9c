//! End-to-end tests of `skytrack run SCENARIO`: the physics-backed loop's visibility models
//! against hand-computed geometry, and determinism of a short rendered run.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

mod common;

use std::path::Path;

use common::{ROOT, run, steps, summary, temp_dir};

/// A tower between a parked car and UAV 0; UAV 1 hovers on the car's side.
///
/// Geometry by hand: the tower spans x ∈ [10, 30] m, y ∈ [−20, 20] m, 40 m tall; the car is
/// parked at (35, 0) facing east, so its five sample points (centre at 0.75 m, top corners at
/// 1.5 m) lie in x ∈ [32.75, 37.25], |y| ≤ 0.9. From UAV 0 at (0, 0, 50) the ray to the nearest
/// point, (32.75, ±0.9, 1.5), is at height 50 − 48.5·10/32.75 = 35.2 m < 40 m where it enters the
/// tower at x = 10, and every other point's ray is lower still there: line of sight is blocked
/// for all five. From UAV 1 at (45, 0, 50) no ray reaches x ≤ 30: all five are visible. Both UAVs
/// are within the ideal-FOV disc: d = 35 m and 10 m < c(50 m) = 50 tan 45° = 50 m. The UAVs'
/// acceleration limit (0.01 m/s²) keeps them within 0.5 m of their start for the 10 s run, and
/// the gimbals (perfect pointing, 60°/s) reach the car in the first period.
const TOWER_SCENE: &str = r#"name = "tower"
ground_size_m = [400.0, 400.0]

[[buildings]]
centre_m = [20.0, 0.0]
size_m = [20.0, 40.0]
height_m = 40.0
"#;

fn tower_scenario(measurement: &str) -> String {
    format!(
        r#"scene = "tower.toml"
ts_s = 2.0
duration_s = 10.0
measurement = {measurement}
trackers = ["lqr"]

[[targets]]
motion = {{ class = "cv", start_m = [35.0, 0.0], velocity_mps = [0.0, 0.0] }}

[[uavs]]
altitude_m = 50.0
start = [0.0, 0.0, 0.0, 0.0]
fov_half_angle_deg = 45.0
max_accel_mps2 = 0.01
perfect_pointing = true

[[uavs]]
altitude_m = 50.0
start = [45.0, 0.0, 0.0, 0.0]
fov_half_angle_deg = 45.0
max_accel_mps2 = 0.01
perfect_pointing = true
"#
    )
}

#[test]
fn visibility_models_match_hand_computed_geometry() {
    let base = temp_dir("tower");
    std::fs::write(base.join("tower.toml"), TOWER_SCENE).unwrap();
    let path = base.join("los.toml");
    std::fs::write(&path, tower_scenario(r#"["line_of_sight", "ideal_fov"]"#)).unwrap();
    let dir = run(&base, &["run", path.to_str().unwrap(), "--out", "out"]);
    let s = summary(&dir);
    assert_eq!(s["buildings"], 1);
    let copies = s["trackers"].as_array().unwrap();
    assert_eq!(copies.len(), 4, "2 models × 2 UAVs × 1 tracker");
    for c in copies {
        let (uav, gating) = (c["uav"].as_u64().unwrap(), c["gating"].as_str().unwrap());
        let v = &c["visibility"];
        // UAV 0: in the disc every step, never in sight; UAV 1: both, every step.
        let (los, blocked) = if uav == 0 { (0.0, 1.0) } else { (1.0, 0.0) };
        assert_eq!(v["ideal_fov_share"], 1.0, "uav {uav}");
        assert_eq!(v["line_of_sight_share"], los, "uav {uav}");
        assert_eq!(v["fov_visible_los_blocked_share"], blocked, "uav {uav}");
        // What the tracker got follows the copy's own gating model.
        let measured = c["measurements"]["measured_share"].as_f64().unwrap();
        let want = if gating == "ideal_fov" { 1.0 } else { los };
        assert_eq!(measured, want, "uav {uav} under {gating}");
    }
    // Per step: all five sample points hidden from UAV 0, all visible from UAV 1; a gap says why.
    let (h, rows) = steps(&dir);
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    assert_eq!(rows.len(), 5 * 4);
    for r in &rows {
        let frac: f64 = r[col("los_fraction")].parse().unwrap();
        let (want_frac, want_gap) = if r[col("uav")] == "0" {
            (0.0, "not_visible")
        } else {
            (1.0, "")
        };
        assert_eq!(frac, want_frac, "{r:?}");
        if r[col("gating")] == "line_of_sight" {
            assert_eq!(r[col("gap_reason")], want_gap, "{r:?}");
        }
        // The UAVs barely move: d_k stays within 0.5 m of the start distance.
        let d: f64 = r[col("error_m")].parse().unwrap();
        let d0 = if r[col("uav")] == "0" { 35.0 } else { 10.0 };
        assert!((d - d0).abs() < 0.5, "{r:?}");
    }
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn a_short_rendered_run_is_deterministic() {
    let base = temp_dir("determinism");
    let text = std::fs::read_to_string(format!("{ROOT}/assets/scenarios/default.toml"))
        .unwrap()
        .replace("duration_s = 90.0", "duration_s = 20.0");
    let path = base.join("short.toml");
    std::fs::write(&path, text).unwrap();
    let scenario = path.to_str().unwrap();
    let a = run(&base, &["run", scenario, "--out", "a"]);
    let b = run(&base, &["run", scenario, "--out", "b"]);
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    assert!(read(&a, "steps.csv") == read(&b, "steps.csv"));
    assert!(read(&a, "summary.json") == read(&b, "summary.json"));
    let s = summary(&a);
    assert_eq!(s["steps"], 20);
    let measured = s["trackers"][0]["measurements"]["measured_steps"]
        .as_u64()
        .unwrap();
    assert!(measured >= 10, "{measured} measurements: the noise matters");
    // A different seed changes the noise, hence the log.
    let c = run(&base, &["run", scenario, "--out", "c", "--seed", "2"]);
    assert!(read(&a, "steps.csv") != read(&c, "steps.csv"));
    assert_eq!(summary(&c)["scenario"]["seed"], 2);
    std::fs::remove_dir_all(&base).unwrap();
}
