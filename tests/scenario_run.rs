//! End-to-end tests of `skytrack run SCENARIO`: the physics-backed loop with its visibility
//! models, the embedded default, determinism, and located errors for bad scenario files.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

mod common;

use std::path::Path;

use common::{ROOT, run_dir, skytrack_in as skytrack, summary, temp_dir};

#[test]
fn city_occlusion_shows_fov_and_line_of_sight_disagreeing() {
    let base = temp_dir("occlusion");
    let scenario = format!("{ROOT}/assets/scenarios/city-occlusion.toml");
    let dir = run_dir(
        &base,
        &skytrack(&base, &["run", &scenario, "--out", base.to_str().unwrap()]),
    );
    let s = summary(&dir);
    assert_eq!(s["mode"], "scenario");
    assert_eq!(s["scene"], "city");
    assert_eq!(s["buildings"], 9);
    let trackers = s["trackers"].as_array().unwrap();
    assert_eq!(trackers.len(), 2 * 3, "2 UAVs × 3 trackers");
    let disagreement: f64 = trackers
        .iter()
        .map(|t| {
            t["visibility"]["fov_visible_los_blocked_share"]
                .as_f64()
                .unwrap()
        })
        .sum();
    assert!(
        disagreement > 0.0,
        "the ideal FOV claims a car a building hides at least once"
    );
    // Under ideal-FOV gating the measured share is the ideal-FOV share.
    for t in trackers {
        let measured = t["measurements"]["measured_share"].as_f64().unwrap();
        let fov = t["visibility"]["ideal_fov_share"].as_f64().unwrap();
        assert!((measured - fov).abs() < 1e-12);
    }
    // steps.csv carries the visibility columns for every row; `rendered` waits for the renderer.
    let csv = std::fs::read_to_string(dir.join("steps.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let mut rows = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        assert!(["0", "1"].contains(&f[col("ideal_fov")]));
        assert!(["0", "1"].contains(&f[col("line_of_sight")]));
        assert_eq!(f[col("rendered")], "");
        let frac: f64 = f[col("los_fraction")].parse().unwrap();
        assert!((0.0..=1.0).contains(&frac));
        assert_eq!(f[col("line_of_sight")] == "1", frac >= 0.2 - 1e-9);
        assert_eq!(f[col("measured")], f[col("ideal_fov")]);
        rows += 1;
    }
    assert_eq!(rows, 60 * 6);
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn same_seed_gives_byte_identical_steps() {
    let base = temp_dir("determinism");
    let scenario = format!("{ROOT}/assets/scenarios/default.toml");
    let a = run_dir(&base, &skytrack(&base, &["run", &scenario, "--out", "a"]));
    let b = run_dir(&base, &skytrack(&base, &["run", &scenario, "--out", "b"]));
    let read = |d: &Path| std::fs::read(d.join("steps.csv")).unwrap();
    assert_eq!(read(&a), read(&b));
    // A different seed changes the noise, hence the log.
    let c = run_dir(
        &base,
        &skytrack(&base, &["run", &scenario, "--out", "c", "--seed", "2"]),
    );
    assert_ne!(read(&a), read(&c));
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn embedded_default_runs_from_any_folder() {
    let base = temp_dir("default");
    let out = skytrack(&base, &["run"]);
    let dir = run_dir(&base, &out);
    for f in ["steps.csv", "summary.json", "trajectories.png", "error.png"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let s = summary(&dir);
    assert_eq!(s["scenario_file"], "<embedded default scenario>");
    // Progress went to stderr, the table to stdout.
    assert!(String::from_utf8_lossy(&out.stderr).contains("step 45/45"));
    assert!(String::from_utf8_lossy(&out.stdout).contains("dg-alg2"));
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn bad_scenarios_are_located_by_file_line_and_column() {
    let base = temp_dir("bad");
    let good = std::fs::read_to_string(format!("{ROOT}/assets/scenarios/open-cv.toml")).unwrap();
    let cases = [
        (
            good.replace("seed = 1", "seed = 1\nsede = 2"),
            "unknown field",
            "sede",
        ),
        (
            good.replace("altitude_m = 50.0", "altitude_m = \"fifty\""),
            "invalid type",
            "altitude_m",
        ),
        (
            good.replace("altitude_m = 50.0", "altitude_m = -50.0"),
            "uavs[0].altitude_m",
            "altitude_m",
        ),
        (
            good.replace("ts_s = 2.0", "ts_s = 2.005"),
            "physics steps",
            "ts_s",
        ),
        (
            good.replace("scene = \"open\"", "scene = \"nowhere.toml\""),
            "cannot read scene file",
            "scene",
        ),
    ];
    for (i, (text, needle, key)) in cases.iter().enumerate() {
        let path = base.join(format!("bad{i}.toml"));
        std::fs::write(&path, text).unwrap();
        let out = skytrack(&base, &["run", path.to_str().unwrap()]);
        assert!(!out.status.success(), "case {i} accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        // file:line:column where the line is the one holding the key.
        let line = text
            .lines()
            .position(|l| l.trim_start().starts_with(key))
            .unwrap()
            + 1;
        let prefix = format!("{}:{line}:", path.display());
        assert!(
            err.contains(&prefix) && err.contains(needle),
            "case {i}: {err}"
        );
    }
    // Analytic-only options are refused for scenarios rather than ignored.
    let out = skytrack(&base, &["run", "--rho", "0.9"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--analytic"));
    std::fs::remove_dir_all(&base).unwrap();
}
