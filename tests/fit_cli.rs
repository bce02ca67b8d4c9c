//! End-to-end tests of `skytrack fit`: every option, against values computed here independently.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

use std::path::{Path, PathBuf};
use std::process::Command;

use nalgebra::{Matrix2, Vector2};
use serde_json::Value;

fn skytrack(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_skytrack"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn temp_csv(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skytrack-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Writes a track; `None` rows have empty x, y.
fn track_csv(name: &str, rows: &[(f64, Option<Vector2<f64>>)]) -> PathBuf {
    let mut s = String::from("t,x,y\n");
    for (t, p) in rows {
        match p {
            Some(p) => s.push_str(&format!("{t},{:.12},{:.12}\n", p[0], p[1])),
            None => s.push_str(&format!("{t},,\n")),
        }
    }
    temp_csv(name, &s)
}

fn fit_json(path: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["fit", path.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    let out = skytrack(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        stdout.trim().lines().count(),
        1,
        "exactly one JSON object: {stdout}"
    );
    serde_json::from_str(&stdout).unwrap()
}

fn operator(v: &Value) -> Vec<Vec<f64>> {
    v["operator"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

fn spiral_matrix(factor: f64, angle: f64) -> Matrix2<f64> {
    let (s, c) = angle.sin_cos();
    Matrix2::new(c, -s, s, c) * factor
}

fn spiral_points(a: Matrix2<f64>, start: Vector2<f64>, n: usize) -> Vec<Vector2<f64>> {
    let mut p = start;
    (0..n)
        .map(|_| {
            let out = p;
            p = a * p;
            out
        })
        .collect()
}

/// A deterministic pseudo-noise in [-1, 1] (no RNG needed for these checks).
fn wiggle(k: usize, axis: usize) -> f64 {
    ((k * 7919 + axis * 104_729) as f64 * 0.618_033_988_75).fract() * 2.0 - 1.0
}

fn noisy_spiral(n: usize) -> Vec<(f64, Option<Vector2<f64>>)> {
    spiral_points(spiral_matrix(0.99, 0.08), Vector2::new(150.0, 20.0), n)
        .into_iter()
        .enumerate()
        .map(|(k, p)| {
            (
                2.0 * k as f64,
                Some(p + Vector2::new(wiggle(k, 0), wiggle(k, 1)) * 1.5),
            )
        })
        .collect()
}

fn pairs_of(rows: &[(f64, Option<Vector2<f64>>)]) -> Vec<(Vector2<f64>, Vector2<f64>)> {
    rows.windows(2)
        .filter_map(|w| match (w[0].1, w[1].1) {
            (Some(x), Some(y)) => Some((x, y)),
            _ => None,
        })
        .collect()
}

/// The weighted least-squares operator written out from the normal equations.
fn weighted_fit(pairs: &[(Vector2<f64>, Vector2<f64>)], rho: f64) -> (Matrix2<f64>, Matrix2<f64>) {
    let n = pairs.len();
    let mut q = Matrix2::zeros();
    let mut s = Matrix2::zeros();
    for (j, (x, y)) in pairs.iter().enumerate() {
        let w = rho.powi((n - 1 - j) as i32);
        q += y * x.transpose() * w;
        s += x * x.transpose() * w;
    }
    (q * s.try_inverse().unwrap(), s)
}

fn assert_close(got: &[Vec<f64>], want: &Matrix2<f64>, tol: f64) {
    for i in 0..2 {
        for j in 0..2 {
            assert!(
                (got[i][j] - want[(i, j)]).abs() < tol,
                "({i},{j}): {} vs {}",
                got[i][j],
                want[(i, j)]
            );
        }
    }
}

#[test]
fn batch_fit_through_gaps_recovers_the_operator() {
    let truth = spiral_matrix(0.99, 0.08);
    let pts = spiral_points(truth, Vector2::new(150.0, 20.0), 20);
    // Gaps at rows 5, 6 and 12: pairs never span them.
    let rows: Vec<_> = pts
        .iter()
        .enumerate()
        .map(|(k, p)| (0.5 * k as f64, (![5, 6, 12].contains(&k)).then_some(*p)))
        .collect();
    let path = track_csv("gaps.csv", &rows);
    let v = fit_json(&path, &[]);
    assert_eq!(v["pairs"].as_u64().unwrap() as usize, pairs_of(&rows).len());
    assert_eq!(v["pairs"], 14);
    assert_eq!(v["missing"], 3);
    assert_eq!(v["ts_s"], 0.5);
    assert_close(&operator(&v), &truth, 1e-9);
    assert!((v["spectral_radius"].as_f64().unwrap() - 0.99).abs() < 1e-9);
    for e in v["eigenvalues"].as_array().unwrap() {
        let (re, im) = (e[0].as_f64().unwrap(), e[1].as_f64().unwrap());
        assert!(((re * re + im * im).sqrt() - 0.99).abs() < 1e-9);
        assert!((im.abs() - 0.99 * 0.08f64.sin()).abs() < 1e-9);
    }
    assert!(v["residual"].as_f64().unwrap() < 1e-8);
    // Without --json: readable text.
    let out = skytrack(&["fit", path.to_str().unwrap()]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("operator") && text.contains("spectral radius"),
        "{text}"
    );
}

#[test]
fn forgetting_factor_weights_pairs_as_designed() {
    let rows = noisy_spiral(25);
    let path = track_csv("rho.csv", &rows);
    let v = fit_json(&path, &["--rho", "0.8"]);
    let (want, _) = weighted_fit(&pairs_of(&rows), 0.8);
    assert_close(&operator(&v), &want, 1e-9);
    // The residual is the weighted Frobenius norm of Y − 𝒜X.
    let pairs = pairs_of(&rows);
    let n = pairs.len();
    let got = operator(&v);
    let a = Matrix2::new(got[0][0], got[0][1], got[1][0], got[1][1]);
    let res: f64 = pairs
        .iter()
        .enumerate()
        .map(|(j, (x, y))| 0.8f64.powi((n - 1 - j) as i32) * (y - a * x).norm_squared())
        .sum::<f64>()
        .sqrt();
    assert!((v["residual"].as_f64().unwrap() - res).abs() < 1e-9 * res.max(1.0));
}

#[test]
fn online_updates_equal_the_batch_fit() {
    let rows = noisy_spiral(40);
    let path = track_csv("online.csv", &rows);
    for rho in ["1", "0.9"] {
        let batch = fit_json(&path, &["--rho", rho]);
        let online = fit_json(&path, &["--rho", rho, "--online", "5"]);
        assert_eq!(online["method"], "online");
        assert_eq!(batch["method"], "batch");
        let (b, o) = (operator(&batch), operator(&online));
        for i in 0..2 {
            for j in 0..2 {
                assert!(
                    (b[i][j] - o[i][j]).abs() < 1e-9,
                    "rho {rho}: {b:?} vs {o:?}"
                );
            }
        }
    }
    let too_many = skytrack(&["fit", path.to_str().unwrap(), "--online", "500"]);
    assert!(!too_many.status.success());
    assert!(String::from_utf8_lossy(&too_many.stderr).contains("--online"));
}

#[test]
fn noise_correction_applies_eq_3_8() {
    let rows = noisy_spiral(30);
    let path = track_csv("noise.csv", &rows);
    let v = fit_json(&path, &["--noise-var", "4"]);
    assert_eq!(v["noise_corrected"], true);
    let pairs = pairs_of(&rows);
    let (raw, s) = weighted_fit(&pairs, 1.0);
    // (3.8): 𝒜 (I + n σ² (X Xᵀ)⁻¹).
    let want = raw * (Matrix2::identity() + s.try_inverse().unwrap() * (pairs.len() as f64 * 4.0));
    assert_close(&operator(&v), &want, 1e-9);
    let bad = skytrack(&["fit", path.to_str().unwrap(), "--noise-var", "-1"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--noise-var"));
}

#[test]
fn stable_option_bounds_the_spectral_radius() {
    let pts = spiral_points(spiral_matrix(1.04, 0.2), Vector2::new(30.0, -10.0), 15);
    let rows: Vec<_> = pts
        .iter()
        .enumerate()
        .map(|(k, p)| (k as f64, Some(*p)))
        .collect();
    let path = track_csv("unstable.csv", &rows);
    let free = fit_json(&path, &[]);
    assert!((free["spectral_radius"].as_f64().unwrap() - 1.04).abs() < 1e-9);
    let stable = fit_json(&path, &["--stable"]);
    assert!(stable["spectral_radius"].as_f64().unwrap() <= 1.0 + 1e-6);
    assert!(stable["stability_constraints"].as_u64().unwrap() >= 1);
    // Constraining cannot fit better than the unconstrained optimum.
    assert!(stable["residual"].as_f64().unwrap() >= free["residual"].as_f64().unwrap());
}

#[test]
fn affine_option_learns_a_lifted_operator_independent_of_the_origin() {
    let truth = spiral_matrix(0.99, 0.08);
    let centre = Vector2::new(-400.0, 250.0);
    let pts: Vec<_> = spiral_points(truth, Vector2::new(150.0, 20.0), 20)
        .into_iter()
        .map(|p| p + centre)
        .collect();
    let rows: Vec<_> = pts
        .iter()
        .enumerate()
        .map(|(k, p)| (2.0 * k as f64, Some(*p)))
        .collect();
    let path = track_csv("affine.csv", &rows);
    let v = fit_json(&path, &["--affine"]);
    assert_eq!(v["observable"], "affine");
    let a = operator(&v);
    assert_eq!(a.len(), 3);
    assert_eq!(a[2], vec![0.0, 0.0, 1.0]);
    assert_close(&a, &truth, 1e-8);
    // Translation t = (I − M) c for a spiral about c.
    let t = (Matrix2::identity() - truth) * centre;
    assert!((a[0][2] - t[0]).abs() < 1e-6 && (a[1][2] - t[1]).abs() < 1e-6);
    assert!((v["linear_spectral_radius"].as_f64().unwrap() - 0.99).abs() < 1e-9);
    assert!(v["residual"].as_f64().unwrap() < 1e-6);
}

#[test]
fn ts_option_sets_the_pairing_period() {
    // 1 s rows; with --ts 2 each sample pairs with the one two rows later.
    let truth = spiral_matrix(0.99, 0.04);
    let pts = spiral_points(truth, Vector2::new(150.0, 20.0), 12);
    let rows: Vec<_> = pts
        .iter()
        .enumerate()
        .map(|(k, p)| (k as f64, Some(*p)))
        .collect();
    let path = track_csv("ts.csv", &rows);
    let v = fit_json(&path, &["--ts", "2"]);
    assert_eq!(v["pairs"], 10);
    assert_close(&operator(&v), &(truth * truth), 1e-9);
    let none = skytrack(&["fit", path.to_str().unwrap(), "--ts", "0.3"]);
    assert!(!none.status.success());
    let err = String::from_utf8_lossy(&none.stderr);
    assert!(err.contains("0 usable snapshot pair"), "{err}");
}

#[test]
fn bad_tracks_get_errors_that_name_the_line() {
    let path = temp_csv("junk.csv", "t,x,y\n0,1,2\n1,2,oops\n2,3,4\n");
    let out = skytrack(&["fit", path.to_str().unwrap(), "--json"]);
    assert!(!out.status.success());
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("junk.csv:3") && err.contains("`y`"), "{err}");

    let path = temp_csv("short.csv", "t,x,y\n0,1,2\n1,,\n2,3,4\n3,5,1\n");
    let out = skytrack(&["fit", path.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("1 usable snapshot pair") && err.contains("at least 2"),
        "{err}"
    );

    let path = temp_csv("parked.csv", "t,x,y\n0,5,5\n1,5,5\n2,5,5\n3,5,5\n");
    let out = skytrack(&["fit", path.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("degenerate"));

    let out = skytrack(&["fit", "/nonexistent/track.csv"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/track.csv"));
}
