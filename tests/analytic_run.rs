//! End-to-end tests of `skytrack run --analytic`: the files it writes, their content, determinism,
//! and the design reference run (the statistical comparisons of the trackers are unit tests of
//! `run::analytic` and the studies of docs/results.md).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

mod common;

use std::path::{Path, PathBuf};

use common::summary;

/// A base folder for a test's runs (created by the first run).
fn out_base(tag: &str) -> PathBuf {
    let dir = common::temp_dir(&format!("analytic-{tag}"));
    std::fs::remove_dir_all(&dir).unwrap();
    dir
}

/// Runs the analytic loop into `base`; returns the run folder it created.
fn run(base: &Path, args: &[&str]) -> PathBuf {
    let mut all = vec!["run", "--analytic", "--out", base.to_str().unwrap()];
    all.extend_from_slice(args);
    common::run(Path::new(common::ROOT), &all)
}

#[test]
fn writes_all_outputs_and_never_overwrites() {
    let base = out_base("files");
    let a = run(&base, &["--class", "cv", "--gaps", "12-15,20"]);
    let b = run(&base, &["--class", "cv", "--gaps", "12-15,20"]);
    assert_ne!(a, b, "two runs get two folders");
    for f in ["steps.csv", "summary.json", "trajectories.png", "error.png"] {
        assert!(a.join(f).is_file(), "{f} missing");
    }
    // Same seed ⇒ byte-identical logs.
    let csv_a = std::fs::read_to_string(a.join("steps.csv")).unwrap();
    assert_eq!(csv_a, std::fs::read_to_string(b.join("steps.csv")).unwrap());
    // 30 steps (60 s / 2 s) × 5 default trackers + header; gap steps have no measurement.
    let lines: Vec<&str> = csv_a.lines().collect();
    assert_eq!(lines.len(), 1 + 30 * 5);
    let header: Vec<&str> = lines[0].split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for row in &lines[1..] {
        let f: Vec<&str> = row.split(',').collect();
        let k: usize = f[col("k")].parse().unwrap();
        let gap = (12..=15).contains(&k) || k == 20;
        assert_eq!(f[col("measured")], if gap { "0" } else { "1" }, "step {k}");
        assert_eq!(f[col("meas_x")].is_empty(), gap);
        // d_k is the distance between the logged UAV and target positions.
        let num = |c: &str| f[col(c)].parse::<f64>().unwrap();
        let d = (num("uav_x") - num("target_x")).hypot(num("uav_y") - num("target_y"));
        assert!((d - num("error_m")).abs() < 1e-5);
    }
    let s = summary(&a);
    assert_eq!(s["steps"], 30);
    let m = &s["trackers"][0]["measurements"];
    assert_eq!(m["count"], 2);
    assert_eq!(m["max_length_steps"], 4);
    assert_eq!(m["measured_steps"], 25);
    assert_eq!(s["config"]["seed"], 1);
    // The PNGs decode and have the sizes drawn.
    for (f, w, h) in [("trajectories.png", 900, 800), ("error.png", 1000, 560)] {
        let img = image::open(a.join(f)).unwrap();
        assert_eq!((img.width(), img.height()), (w, h));
        let rgb = img.to_rgb8();
        let non_white = rgb.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        assert!(non_white > 1000, "{f} is not blank");
    }
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn unsaturated_exact_run_reproduces_the_design_reference() {
    // DESIGN.md §10: no saturation, no noise, constant-velocity target — the position-feedback
    // LQR settles ~17.6 m behind, the data-guided tracker (after its warm-up) converges.
    let base = out_base("reference");
    let dir = run(
        &base,
        &[
            "--class",
            "cv",
            "--unsaturated",
            "--noise-var",
            "0",
            "--duration",
            "120",
        ],
    );
    let s = summary(&dir);
    let final_of = |name: &str| {
        s["trackers"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["name"] == name)
            .unwrap()["error"]["final_m"]
            .as_f64()
            .unwrap()
    };
    // The closed-form lag −K_p⁻¹K_v v with scipy's gain (DESIGN.md §10 rounds it to 17.6 m).
    let lag = 17.626_706_587_705_05;
    assert!((final_of("lqr") - lag).abs() < 1e-6, "{}", final_of("lqr"));
    assert!(final_of("dg-alg2") < 1e-3, "{}", final_of("dg-alg2"));
    std::fs::remove_dir_all(&base).unwrap();
}

#[test]
fn qlearning_prints_its_parameter_count_and_warns_below_twice_it() {
    let base = out_base("qlearning");
    let out = common::skytrack_in(
        Path::new(common::ROOT),
        &[
            "run",
            "--analytic",
            "--out",
            base.to_str().unwrap(),
            "--ts",
            "1",
            "--duration",
            "400",
            "--unsaturated",
            "--noise-var",
            "0",
            "--trackers",
            "lqr,qlearning",
            "--qlearning-samples",
            "30",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(
        stdout.contains("qlearning: p = 21 parameters and LSTD-Q's constant, N = 30 samples"),
        "{stdout}"
    );
    assert!(
        stderr.contains("warning: qlearning: N = 30 is below twice the 22 unknowns"),
        "{stderr}"
    );
    let s = summary(&common::run_dir(Path::new(common::ROOT), &out));
    let q = &s["trackers"][1]["qlearning"];
    assert_eq!(q["parameters"], 21);
    assert_eq!(q["unknowns"], 22);
    assert_eq!(q["few_samples"], true);
    assert_eq!(q["estimator"], "lstd");
    std::fs::remove_dir_all(&base).unwrap();
}
