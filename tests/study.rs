//! Studies end to end: the same study.json whatever the thread count, sharded + merged =
//! unsharded byte for byte, resumed = uninterrupted (after a cut journal and after a real
//! SIGINT), and refusals with exit code 2.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test failure

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{ROOT, skytrack_in, temp_dir};

/// An analytic study of 2 × 2 points × 6 seeds = 24 runs of four trackers.
const ANALYTIC: &str = r#"
description = "test study"
seeds = 6
[analytic]
duration_s = 40.0
trackers = ["lqr", "kf", "dg1", "dg2"]
[[axes]]
key = "noise_var_m2"
values = [0.5, 2]
[[axes]]
key = "class"
values = ["cv", "aggressive"]
"#;

fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn study(cwd: &Path, args: &[&str]) {
    let out = skytrack_in(cwd, args);
    assert!(
        out.status.success(),
        "{:?}: {}",
        args,
        String::from_utf8_lossy(&out.stderr)
    );
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file))
        .unwrap_or_else(|e| panic!("{}/{file}: {e}", dir.display()))
}

#[test]
fn threads_and_shards_do_not_change_a_byte() {
    let dir = temp_dir("study-shards");
    write_spec(&dir, "s.toml", ANALYTIC);
    study(&dir, &["study", "s.toml", "--out", "one", "--jobs", "1"]);
    study(&dir, &["study", "s.toml", "--out", "two", "--jobs", "2"]);
    // More threads than runs: as many threads as runs.
    study(
        &dir,
        &["study", "s.toml", "--out", "many", "--jobs", "1000"],
    );
    let one = dir.join("one");
    let json = read(&one, "study.json");
    assert_eq!(json, read(&dir.join("two"), "study.json"));
    assert_eq!(json, read(&dir.join("many"), "study.json"));
    assert_eq!(read(&one, "runs.csv"), read(&dir.join("two"), "runs.csv"));

    // The numbers are what they say: 24 runs × 4 copies, and the η of the baseline is 0.
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(
        (v["runs_planned"].as_u64(), v["runs_done"].as_u64()),
        (Some(24), Some(24))
    );
    assert_eq!(v["complete"], true);
    assert_eq!(read(&one, "runs.csv").lines().count(), 1 + 24 * 4);
    let lqr = &v["points"][0]["copies"][0];
    assert_eq!(lqr["tracker"], "lqr");
    assert_eq!(lqr["metrics"]["mean_error_m"]["n"], 6);
    assert_eq!(lqr["metrics"]["eta_vs_lqr"]["mean"], 0.0);
    assert!(lqr.get("vs_baseline").is_none());
    statistics_are_those_of_runs_csv(&one, &v);
    assert!(!json.contains("wall") && !json.contains(dir.to_str().unwrap()));

    for i in 1..=3 {
        let shard = format!("{i}/3");
        study(
            &dir,
            &[
                "study",
                "s.toml",
                "--out",
                &format!("shard{i}"),
                "--shard",
                &shard,
            ],
        );
        let part: serde_json::Value =
            serde_json::from_str(&read(&dir.join(format!("shard{i}")), "study.json")).unwrap();
        assert_eq!(
            (part["runs_done"].as_u64(), part["complete"].as_bool()),
            (Some(8), Some(false))
        );
        assert_eq!(part["shard"], shard.as_str());
    }
    study(
        &dir,
        &["merge", "shard1", "shard2", "shard3", "--out", "merged"],
    );
    let merged = dir.join("merged");
    assert_eq!(read(&merged, "study.json"), json, "merged = unsharded");
    assert_eq!(read(&merged, "runs.csv"), read(&one, "runs.csv"));
    assert_eq!(read(&merged, "plan.json"), read(&one, "plan.json"));

    // Overlapping shards and shards of another study are refused.
    let out = skytrack_in(&dir, &["merge", "shard1", "shard1", "--out", "bad"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("in both"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    write_spec(
        &dir,
        "other.toml",
        &ANALYTIC.replace("seeds = 6", "seeds = 5"),
    );
    study(
        &dir,
        &["study", "other.toml", "--out", "other", "--shard", "2/3"],
    );
    let out = skytrack_in(&dir, &["merge", "shard1", "other", "--out", "bad2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("another study"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn resuming_a_cut_journal_gives_the_uninterrupted_result() {
    let dir = temp_dir("study-resume");
    write_spec(&dir, "s.toml", ANALYTIC);
    study(&dir, &["study", "s.toml", "--out", "full"]);
    let full = dir.join("full");
    // A study that died after 9 whole runs and half a line of the 10th.
    let cut = dir.join("cut");
    std::fs::create_dir_all(&cut).unwrap();
    std::fs::copy(full.join("plan.json"), cut.join("plan.json")).unwrap();
    let runs = read(&full, "runs.csv");
    let lines: Vec<&str> = runs.lines().collect();
    let mut journal = lines[..1 + 9 * 4 + 2].join("\n");
    journal.push('\n');
    journal.push_str(&lines[1 + 9 * 4 + 2][..10]);
    std::fs::write(cut.join("runs.csv"), journal).unwrap();

    // Without --resume the folder is refused.
    let out = skytrack_in(&dir, &["study", "s.toml", "--out", "cut"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--resume"));
    let out = skytrack_in(&dir, &["study", "s.toml", "--out", "cut", "--resume"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("runs 9/24"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(read(&cut, "study.json"), read(&full, "study.json"));
    assert_eq!(read(&cut, "runs.csv"), runs);
    // A study stopped before its journals were written — plan.json alone — simply starts.
    let early = dir.join("early");
    std::fs::create_dir_all(&early).unwrap();
    std::fs::copy(full.join("plan.json"), early.join("plan.json")).unwrap();
    study(&dir, &["study", "s.toml", "--out", "early", "--resume"]);
    assert_eq!(read(&early, "study.json"), read(&full, "study.json"));
    assert_eq!(read(&early, "runs.csv"), runs);
    // A run recorded as failed stays failed on --resume, and runs again with --retry-failed.
    let failed = dir.join("failed");
    std::fs::create_dir_all(&failed).unwrap();
    std::fs::copy(full.join("plan.json"), failed.join("plan.json")).unwrap();
    let header: Vec<&str> = lines[0].split(',').collect();
    let seed_col = header.iter().position(|c| *c == "seed").unwrap();
    let last: Vec<&str> = lines[lines.len() - 1].split(',').collect();
    std::fs::write(
        failed.join("runs.csv"),
        lines[..lines.len() - 4].join("\n") + "\n",
    )
    .unwrap();
    let failed_csv = read(&full, "failed.csv");
    std::fs::write(
        failed.join("failed.csv"),
        format!(
            "{failed_csv}{},{},a transient fault\n",
            last[0], last[seed_col]
        ),
    )
    .unwrap();
    study(&dir, &["study", "s.toml", "--out", "failed", "--resume"]);
    assert_eq!(read(&failed, "failed.csv").lines().count(), 2);
    study(
        &dir,
        &["study", "s.toml", "--out", "failed", "--retry-failed"],
    );
    assert_eq!(read(&failed, "failed.csv"), failed_csv);
    assert_eq!(read(&failed, "runs.csv"), runs);
    assert_eq!(read(&failed, "study.json"), read(&full, "study.json"));
    // A changed study file does not resume into the old folder.
    write_spec(&dir, "s.toml", &ANALYTIC.replace("0.5, 2", "0.5, 3"));
    let out = skytrack_in(&dir, &["study", "s.toml", "--out", "cut", "--resume"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("`axes[0].values[1]` is 2 in the folder's plan, 3 in the study's plan now"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_interrupted_study_keeps_its_runs_and_resumes_to_the_same_result() {
    let dir = temp_dir("study-sigint");
    let spec = format!(
        "seeds = 6\nscenario = \"{}/assets/scenarios/open-cv.toml\"\n[[axes]]\nkey = \"uavs[0].altitude_m\"\nvalues = [40.0, 60.0]\n",
        ROOT
    );
    write_spec(&dir, "s.toml", &spec);
    study(&dir, &["study", "s.toml", "--out", "full", "--jobs", "2"]);

    let child = Command::new(env!("CARGO_BIN_EXE_skytrack"))
        .current_dir(&dir)
        .args(["study", "s.toml", "--out", "cut", "--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for two finished runs in the journal, then interrupt.
    let journal = dir.join("cut/runs.csv");
    let start = Instant::now();
    while std::fs::read_to_string(&journal).map_or(0, |t| t.lines().count()) < 1 + 2 * 4 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no runs finished"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    let kept = std::fs::read_to_string(&journal).unwrap();
    if out.status.success() {
        // The study finished before the signal arrived: nothing to resume.
        eprintln!("the study finished before SIGINT; resume tested on the cut journal only");
    } else {
        assert_eq!(out.status.code(), Some(130), "{stderr}");
        assert!(stderr.contains("--resume"), "{stderr}");
        assert!(kept.ends_with('\n'), "only whole lines are written");
        assert!(!dir.join("cut/study.json").exists());
        study(&dir, &["study", "s.toml", "--out", "cut", "--resume"]);
    }
    assert_eq!(
        read(&dir.join("cut"), "study.json"),
        read(&dir.join("full"), "study.json")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_study_files_are_refused_with_their_place() {
    let dir = temp_dir("study-bad");
    for (text, place, what) in [
        (
            "seeds = 3\n[analytic]\n[[axes]]\nkey = \"altitud_m\"\nvalues = [1.0]\n",
            "s.toml:4:",
            "did you mean `altitude_m`",
        ),
        (
            "seeds = 3\n[analytic]\n[[axes]]\nkey = \"altitude_m\"\nvalues = [\"high\"]\n",
            "s.toml:5:11",
            "expected a number",
        ),
        (
            "seeds = 3\n[analytic]\n[[axes]]\nkey = \"altitude_m\"\nvalues = [50.0, -1.0]\n",
            "s.toml:5:17",
            "point 1",
        ),
        ("seeds = \"many\"\n[analytic]\n", "s.toml:1:9", "seed"),
        (
            "seeds = 3\nscenario = \"missing.toml\"\n",
            "missing.toml",
            "cannot read",
        ),
        (
            "seeds = 3\n[analytic]\nwobble = 1\n",
            "s.toml:3:1",
            "wobble",
        ),
    ] {
        write_spec(&dir, "s.toml", text);
        let out = skytrack_in(&dir, &["study", "s.toml", "--out", "o"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text}: {stderr}");
        assert!(
            stderr.contains(place) && stderr.contains(what),
            "{text}: {stderr}"
        );
        assert!(!stderr.contains("panicked"));
        assert!(
            !dir.join("o").exists(),
            "nothing is written for a refused study"
        );
    }
    write_spec(&dir, "s.toml", "seeds = 2\n[analytic]\n");
    for shard in ["0/3", "4/3", "x", "1/0"] {
        let out = skytrack_in(&dir, &["study", "s.toml", "--shard", shard]);
        assert_eq!(out.status.code(), Some(2), "{shard}");
    }
    let out = skytrack_in(&dir, &["study", "s.toml", "--jobs", "0"]);
    assert_eq!(out.status.code(), Some(2));
    // A thread count past the limit is refused at once, naming the limit.
    let started = Instant::now();
    let out = skytrack_in(&dir, &["study", "s.toml", "--jobs", "100000"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("at most 1024 threads"));
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "{:?}",
        started.elapsed()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The statistics against a computation of our own from runs.csv: point 0's six seeds of
/// mean_error_m for lqr and kf, their mean, the 95 % interval with t(0.975, 5) = 2.5706 from a
/// statistics table, and the mean of the per-seed differences kf − lqr.
fn statistics_are_those_of_runs_csv(one: &Path, v: &serde_json::Value) {
    let lqr = &v["points"][0]["copies"][0];
    let csv = read(one, "runs.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (c_point, c_seed, c_tracker, c_err) = (
        col("point"),
        col("seed"),
        col("tracker"),
        col("mean_error_m"),
    );
    let mut by_tracker: std::collections::BTreeMap<(String, u64), f64> = Default::default();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        if f[c_point] == "0" {
            by_tracker.insert(
                (f[c_tracker].to_string(), f[c_seed].parse().unwrap()),
                f[c_err].parse().unwrap(),
            );
        }
    }
    let sample = |tracker: &str| -> Vec<f64> {
        (1..=6)
            .map(|s| by_tracker[&(tracker.to_string(), s)])
            .collect()
    };
    let (lqr_e, kf_e) = (sample("lqr"), sample("kf"));
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let half = |x: &[f64]| {
        let m = mean(x);
        2.5706 * (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / 5.0).sqrt() / 6f64.sqrt()
    };
    assert!(half(&lqr_e) > 0.0, "the seeds differ");
    let lqr_mean = lqr["metrics"]["mean_error_m"]["mean"].as_f64().unwrap();
    assert!(
        (lqr_mean - mean(&lqr_e)).abs() < 1e-9,
        "{lqr_mean} vs {}",
        mean(&lqr_e)
    );
    let ci = &lqr["metrics"]["mean_error_m"]["ci95"];
    let got_half = (ci[1].as_f64().unwrap() - ci[0].as_f64().unwrap()) / 2.0;
    assert!(
        (got_half - half(&lqr_e)).abs() <= 1e-4 * half(&lqr_e) + 1e-12,
        "{got_half} vs {}",
        half(&lqr_e)
    );
    let kf = &v["points"][0]["copies"][1];
    assert_eq!(kf["tracker"], "kf");
    let d = kf["vs_baseline"]["mean_error_m"]["mean"].as_f64().unwrap();
    let diffs: Vec<f64> = kf_e.iter().zip(&lqr_e).map(|(k, l)| k - l).collect();
    let diff = mean(&diffs);
    assert!((d - diff).abs() < 1e-9, "{d} vs {diff}");
}

/// A machine that cannot run a study's runs (no such adapter) stops the study with exit 1 and
/// records nothing as done or failed; `--resume` where the runs can run finishes it.
#[test]
fn an_environment_failure_stops_the_study_and_records_nothing() {
    let dir = temp_dir("study-environment");
    write_spec(
        &dir,
        "s.toml",
        &format!(
            "description = \"rendered\"\nscenario = \"{ROOT}/assets/scenarios/default.toml\"\n\
             seeds = 2\n[[axes]]\nkey = \"duration_s\"\nvalues = [10.0]\n[[axes]]\n\
             key = \"trackers\"\nvalues = [[\"lqr\"]]\n"
        ),
    );
    let out = skytrack_in(
        &dir,
        &["study", "s.toml", "--out", "o", "--adapter", "no-such-gpu"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot run on this machine") && err.contains("no-such-gpu"),
        "{err}"
    );
    assert_eq!(read(&dir.join("o"), "runs.csv").lines().count(), 1);
    assert_eq!(read(&dir.join("o"), "failed.csv").lines().count(), 1);
    study(&dir, &["study", "s.toml", "--out", "o", "--resume"]);
    assert_eq!(read(&dir.join("o"), "runs.csv").lines().count(), 1 + 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A study over a scene file: the scenario and the scene are pinned in `plan.json` by the
/// SHA-256 of their bytes; once the scene changes, `--resume`, `merge` and `results` refuse the
/// folder, naming the scene file as the study file's folder reaches it.
#[test]
fn a_changed_scene_is_refused_by_resume_merge_and_results_naming_it() {
    let dir = temp_dir("study-pinned");
    for sub in ["studies", "scenarios", "scenes"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    let scene = std::fs::read_to_string(format!("{ROOT}/assets/scenes/open.toml")).unwrap();
    write_spec(&dir.join("scenes"), "field.toml", &scene);
    let scenario = std::fs::read_to_string(format!("{ROOT}/assets/scenarios/open-cv.toml"))
        .unwrap()
        .replace("scene = \"open\"", "scene = \"../scenes/field.toml\"")
        .replace("duration_s = 60.0", "duration_s = 8.0");
    write_spec(&dir.join("scenarios"), "field.toml", &scenario);
    write_spec(
        &dir.join("studies"),
        "s.toml",
        "scenario = \"../scenarios/field.toml\"\nseeds = 2\n[[axes]]\nkey = \"trackers\"\n\
         values = [[\"lqr\"]]\n",
    );
    write_spec(
        &dir,
        "results.toml",
        "title = \"t\"\n[studies]\ns = \"studies/s.toml\"\n",
    );
    study(&dir, &["study", "studies/s.toml", "--out", "o/s"]);
    study(
        &dir,
        &[
            "study",
            "studies/s.toml",
            "--out",
            "shard1",
            "--shard",
            "1/2",
        ],
    );
    let plan: serde_json::Value =
        serde_json::from_str(&read(&dir.join("o/s"), "plan.json")).unwrap();
    let pinned: Vec<&str> = plan["inputs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["file"].as_str().unwrap())
        .collect();
    assert_eq!(pinned, ["../scenarios/field.toml", "../scenes/field.toml"]);
    let results = skytrack_in(&dir, &["results", "results.toml", "--studies", "o"]);
    assert!(
        results.status.success(),
        "{}",
        String::from_utf8_lossy(&results.stderr)
    );

    // One building more: a different city, though no key of the scenario changed.
    write_spec(
        &dir.join("scenes"),
        "field.toml",
        &format!(
            "{scene}\n[[buildings]]\ncentre_m = [150.0, 150.0]\nsize_m = [10.0, 10.0]\nheight_m = 20.0\n"
        ),
    );
    let named = |args: &[&str], code: i32| {
        let out = skytrack_in(&dir, args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
        assert!(
            err.contains("`../scenes/field.toml` changed since the study was planned"),
            "{args:?}: {err}"
        );
    };
    named(&["study", "studies/s.toml", "--out", "o/s", "--resume"], 2);
    named(&["results", "results.toml", "--studies", "o"], 2);
    study(
        &dir,
        &[
            "study",
            "studies/s.toml",
            "--out",
            "shard2",
            "--shard",
            "2/2",
        ],
    );
    named(&["merge", "shard1", "shard2", "--out", "merged"], 2);
    assert!(!dir.join("merged").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Final writes that fail (here the plots folder cannot be made, as on a full disk) leave no
/// `study.json`: `results` refuses the folder as unfinished, and `--resume` finishes it.
#[test]
fn a_study_whose_final_writes_fail_has_no_summary_until_resumed() {
    let dir = temp_dir("study-final-writes");
    write_spec(&dir, "s.toml", ANALYTIC);
    write_spec(&dir, "r.toml", "title = \"t\"\n[studies]\ns = \"s.toml\"\n");
    study(&dir, &["study", "s.toml", "--out", "o/s"]);
    let finished = read(&dir.join("o/s"), "study.json");
    let plots = dir.join("o/s/plots");
    std::fs::remove_dir_all(&plots).unwrap();
    std::fs::write(&plots, "in the way").unwrap();
    let out = skytrack_in(&dir, &["study", "s.toml", "--out", "o/s", "--resume"]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!dir.join("o/s/study.json").exists());
    let out = skytrack_in(&dir, &["results", "r.toml", "--studies", "o"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("has every run but no study.json") && err.contains("--resume"),
        "{err}"
    );
    std::fs::remove_file(&plots).unwrap();
    study(&dir, &["study", "s.toml", "--out", "o/s", "--resume"]);
    assert_eq!(read(&dir.join("o/s"), "study.json"), finished);
    let out = skytrack_in(&dir, &["results", "r.toml", "--studies", "o"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A `plan.json` larger than any plan (here a sparse 3 GiB file) is refused by its size
/// before it is read, by `--resume` and by `merge`.
#[test]
fn a_huge_plan_json_is_refused_by_its_size() {
    let dir = temp_dir("study-huge-plan");
    write_spec(&dir, "s.toml", ANALYTIC);
    std::fs::create_dir_all(dir.join("o")).unwrap();
    let plan = std::fs::File::create(dir.join("o/plan.json")).unwrap();
    plan.set_len(3 << 30).unwrap();
    for args in [
        &["study", "s.toml", "--out", "o", "--resume"][..],
        &["merge", "o", "--out", "m"][..],
    ] {
        let out = skytrack_in(&dir, args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(
            err.contains("plan.json: 3221225472 bytes; files of this kind are limited to"),
            "{args:?}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
