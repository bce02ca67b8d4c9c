//! End-to-end tests of `skytrack run --analytic`: the files it writes, their content, determinism,
//! the design reference run, and the statistical relations between the trackers that the
//! results pages rest on (checked here on seeds no study uses).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

mod common;

use std::path::{Path, PathBuf};

use common::summary;
use skytrack::run::{RunOptions, RunRecord, analytic};
use skytrack::scenario::{AnalyticSetup, AnalyticSpec, TargetClass, TrackerKind, TrackingSpec};
use skytrack::study::stats::Interval;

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
    // docs/design.md, "Reference numbers": no saturation, no noise, constant-velocity target —
    // the position-feedback LQR settles ~17.6 m behind, the data-guided tracker (after its
    // warm-up) converges.
    let base = out_base("reference");
    let dir = run(
        &base,
        &[
            "--class",
            "cv",
            "--set",
            "max_accel_mps2=inf",
            "--set",
            "max_speed_mps=inf",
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
    // The closed-form lag −K_p⁻¹K_v v with scipy's gain (17.6 m rounded).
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
            "--set",
            "ts_s=1",
            "--duration",
            "400",
            "--set",
            "max_accel_mps2=inf",
            "--set",
            "max_speed_mps=inf",
            "--noise-var",
            "0",
            "--trackers",
            "lqr,qlearning",
            "--set",
            "tracking.qlearning_samples=30",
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

/// The 95 % t-interval of the paired differences a − b of the whole-run mean errors of two
/// trackers over `seeds`.
fn paired_interval(
    config: &AnalyticSpec,
    seeds: std::ops::RangeInclusive<u64>,
    a: usize,
    b: usize,
) -> [f64; 2] {
    let diffs: Vec<f64> = seeds
        .map(|seed| {
            let rec = run_seed(config, seed);
            let mean = |c: usize| {
                let s = &rec.copies[c].steps;
                s.iter().map(|s| s.error_m).sum::<f64>() / s.len() as f64
            };
            mean(a) - mean(b)
        })
        .collect();
    Interval::of(&diffs).and_then(|i| i.ci95).unwrap()
}

#[test]
fn with_noise_data_guided_beats_the_lqr_and_loses_to_the_kalman_filter() {
    // Seeds 2001–2030 (neither the tuning's nor the reported studies'), σ² = 1 m², every
    // class: the paired 95 % interval of dg-alg2 − lqr lies below zero, and on the cv target
    // the one of dg-alg2 − kf lies above zero (docs/results.md: the data-guided tracker beats
    // the LQR everywhere and the Kalman filter nowhere). A 95 % interval excludes the true
    // mean 5 % of the time; the effects here are 10–100 standard errors wide.
    for class in TargetClass::ALL {
        let config = AnalyticSpec {
            class,
            noise_var_m2: 1.0,
            trackers: vec![TrackerKind::Lqr, TrackerKind::Kf, TrackerKind::Dg2],
            ..AnalyticSpec::default()
        };
        let [_, hi] = paired_interval(&config, 2001..=2030, 2, 0);
        assert!(hi < 0.0, "{}: dg-alg2 − lqr up to {hi} m", class.name());
        if class == TargetClass::Cv {
            let [lo, _] = paired_interval(&config, 2001..=2030, 2, 1);
            assert!(lo > 0.0, "cv: dg-alg2 − kf from {lo} m");
        }
    }
}

/// One run of `config` with `seed`.
fn run_seed(config: &AnalyticSpec, seed: u64) -> RunRecord {
    let setup = AnalyticSetup::try_from(AnalyticSpec {
        seed,
        ..config.clone()
    })
    .unwrap();
    analytic(&setup, &RunOptions::default()).unwrap()
}

/// Per seed, 1 − (team mean error over the UAVs of `dg2-team`) ÷ (that of `dg2` alone):
/// the relative cut consensus makes.
fn team_cuts(config: &AnalyticSpec, seeds: std::ops::RangeInclusive<u64>) -> Vec<f64> {
    seeds
        .map(|seed| {
            let rec = run_seed(config, seed);
            let team_mean = |kind: TrackerKind| {
                let copies: Vec<_> = rec.copies.iter().filter(|c| c.tracker.is(kind)).collect();
                copies
                    .iter()
                    .map(|c| c.steps.iter().map(|s| s.error_m).sum::<f64>() / c.steps.len() as f64)
                    .sum::<f64>()
                    / copies.len() as f64
            };
            1.0 - team_mean(TrackerKind::Dg2Team) / team_mean(TrackerKind::Dg2)
        })
        .collect()
}

/// Mean and 95 % interval.
fn interval(xs: &[f64]) -> (f64, [f64; 2]) {
    let i = Interval::of(xs).unwrap();
    (i.mean, i.ci95.unwrap())
}

#[test]
fn a_team_that_averages_its_operators_cuts_the_error_where_measurements_have_gaps() {
    // 200 seeds (3001–3200, used by no study), three UAVs with σ² = 1, 4, 9 m², the
    // chapter's speeds (v̄_a = 20, v̄_t = 18 m/s), a cv target, (5.4) with 1/σ² weights
    // every step. Relations with paired intervals, not the dissertation's percentages:
    let team = AnalyticSpec {
        team_noise_var_m2: vec![1.0, 4.0, 9.0],
        max_speed_mps: 20.0,
        target_max_speed_mps: 18.0,
        trackers: vec![TrackerKind::Dg2, TrackerKind::Dg2Team],
        ..AnalyticSpec::default()
    };
    // - in the chapter's learning setting (m = 8, ρ = 1), all measurements present, the
    //   team is no worse than each UAV alone (measured on training seeds: +4.8 %);
    let chapter = AnalyticSpec {
        tracking: TrackingSpec {
            snapshots: 8,
            rho: 1.0,
            ..TrackingSpec::default()
        },
        ..team.clone()
    };
    let (mean, [lo, _]) = interval(&team_cuts(&chapter, 3001..=3200));
    assert!(lo > 0.0, "chapter's setting: cut {mean} [{lo}, …]");
    // - with 30 % of each UAV's measurements missing, at the tuned m = 3, ρ = 0.3, it cuts
    //   the team mean by at least 8 % (training seeds: 19.7 %);
    let gaps = AnalyticSpec {
        team_gap_share: 0.3,
        ..team.clone()
    };
    let on_operators = team_cuts(&gaps, 3001..=3200);
    let (mean, [lo, _]) = interval(&on_operators);
    assert!(lo > 0.08, "30 % gaps: cut {mean} [{lo}, …]");
    // - and agreeing on the data sums cuts it further than agreeing on the operators.
    let data = AnalyticSpec {
        consensus: skytrack::scenario::ConsensusSpec {
            fusion: skytrack::scenario::FusionSpec::Data,
            ..Default::default()
        },
        ..gaps.clone()
    };
    let gain: Vec<f64> = team_cuts(&data, 3001..=3200)
        .iter()
        .zip(&on_operators)
        .map(|(d, o)| d - o)
        .collect();
    let (more, [lo, _]) = interval(&gain);
    assert!(lo > 0.0, "data sums cut more by {more} [{lo}, …]");
}
