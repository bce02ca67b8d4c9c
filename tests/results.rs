//! `skytrack results` end to end: a small study, a results file with claims of each kind, the
//! verdicts and numbers on the page checked against a computation from the study's runs.csv
//! written out here, and a located refusal of a claim that names no metric.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test failure

mod common;

use std::collections::HashMap;
use std::path::Path;

use common::{skytrack_in, temp_dir};

const STUDY: &str = r#"
description = "results test"
seeds = 8
[analytic]
noise_var_m2 = 1.0
trackers = ["lqr", "kf", "dg2"]
[[axes]]
key = "class"
values = ["cv", "aggressive"]
[[axes]]
key = "rho"
values = [0.3, 1.0]
"#;

const RESULTS: &str = r#"
title = "Test results"
min_effects = { mean_error_m = 0.1 }
[studies]
s = "s.toml"

[[headline]]
claim = "dg-lqr"
reproduced = "the data-guided tracker beats the LQR"
refuted = "the data-guided tracker loses to the LQR"
mixed = "the data-guided tracker beats the LQR in {reproduced} of {cells} cells"
no_practical_effect = "the data-guided tracker and the LQR do equally well"
not_reproduced = "the data-guided tracker and the LQR cannot be told apart"

[[headline]]
claim = "lqr-dg"
reproduced = "the LQR beats the data-guided tracker"
refuted = "the LQR never beats it"
mixed = "the LQR beats it in {reproduced} of {cells} cells"
no_practical_effect = "the LQR does as well"
not_reproduced = "the LQR cannot be told apart"

[[tuning]]
studies = ["s"]
tracker = "dg-alg2"
baseline = "lqr"
metric = "mean_error_m"
configuration = ["rho"]
defaults = { rho = 0.3 }

[[tables]]
study = "s"
title = "Errors"
metric = "mean_error_m"
rows = "class"
trackers = ["lqr", "dg-alg2"]
where = { rho = 0.3 }

[[claims]]
id = "dg-lqr"
section = "c1"
claim = "dg beats lqr"
dissertation = "yes"
study = "s"
where = { class = "cv", rho = 0.3 }
metric = "mean_error_m"
tracker = "dg-alg2"
versus = "lqr"
expect = "lower"

[[claims]]
id = "lqr-dg"
section = "c2"
claim = "lqr beats dg"
dissertation = "no"
study = "s"
where = { class = "cv", rho = 0.3 }
metric = "mean_error_m"
tracker = "lqr"
versus = "dg-alg2"
expect = "lower"

[[claims]]
section = "c3"
claim = "forgetting helps"
dissertation = "?"
study = "s"
where = { rho = 0.3 }
each = "class"
metric = "mean_error_m"
tracker = "dg-alg2"
versus_where = { rho = 1.0 }
expect = "lower"

[[claims]]
section = "c4"
claim = "the baseline's eta is zero"
after_held_out = true
dissertation = "by definition"
study = "s"
metric = "eta_vs_lqr"
tracker = "lqr"
expect = "nonnegative"

[[claims]]
section = "c5"
claim = "dg beats lqr by more than a kilometre"
dissertation = "no one says so"
study = "s"
where = { class = "cv", rho = 0.3 }
metric = "mean_error_m"
tracker = "dg-alg2"
versus = "lqr"
expect = "lower"
min_effect = 1000.0

[[figures]]
study = "s"
plot = "mean_error_m-vs-class.png"
file = "errors.png"
caption = "Errors by class"

[[run_figures]]
analytic = { class = "linear", noise_var_m2 = 1.0, seed = 3, trackers = ["lqr", "dg2"] }
plot = "trajectories.png"
file = "one-run.png"
caption = "One run"
"#;

/// mean_error_m per (class, rho, seed, tracker) from runs.csv.
fn errors(csv: &str) -> HashMap<(String, String, String, String), f64> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                (
                    f[col("class")].to_string(),
                    f[col("rho")].to_string(),
                    f[col("seed")].to_string(),
                    f[col("tracker")].to_string(),
                ),
                f[col("mean_error_m")].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn verdicts_follow_from_the_paired_intervals() {
    let dir = temp_dir("results");
    let page = study_and_page(&dir);
    // The cells of section `section`'s claim: the rows of its table under its bold title.
    let row = |section: &str| {
        page.lines()
            .skip_while(|l| !l.starts_with(&format!("**{section} — ")))
            .skip(4)
            .take_while(|l| l.starts_with('|'))
            .collect::<Vec<_>>()
    };
    // The claim's row in the table of claims (the tally's row comes first).
    let summary = |section: &str| {
        page.lines()
            .filter(|l| l.starts_with(&format!("| {section} | ")))
            .nth(1)
            .unwrap_or_else(|| panic!("no summary row of {section}: {page}"))
    };
    // The tally counts claims, one verdict each: §, claims, reproduced, refuted, no practical
    // effect, not reproduced, mixed.
    for tally in [
        "| c1 | 1 | 1 | 0 | 0 | 0 | 0 |",
        "| c2 | 1 | 0 | 1 | 0 | 0 | 0 |",
        "| c4 | 1 | 1 | 0 | 0 | 0 | 0 |",
        "| c5 | 1 | 0 | 0 | 1 | 0 | 0 |",
    ] {
        assert!(page.contains(tally), "{tally} missing: {page}");
    }
    // One verdict per claim, with its number of cells.
    assert!(
        summary("c1").ends_with("| 1 | reproduced |"),
        "{}",
        summary("c1")
    );
    // A claim added after the held-out numbers were seen is marked, and the mark explained.
    assert!(summary("c4").contains("the baseline's eta is zero † |"));
    assert!(!summary("c1").contains('†'));
    assert!(page.contains("Claims marked † were added"));
    // The minimum effect moves the claimed boundary; a difference inside it is no effect.
    assert!(
        row("c1")[0].contains("(claimed < -0.100)"),
        "{}",
        row("c1")[0]
    );
    assert!(
        row("c5")[0].ends_with("| 8 | no practical effect |"),
        "{}",
        row("c5")[0]
    );
    // The figure is the study's plot, copied beside the page and shown there.
    assert!(
        page.contains("![Errors by class](figures/errors.png)"),
        "{page}"
    );
    assert_eq!(
        std::fs::read(dir.join("figures/errors.png")).unwrap(),
        std::fs::read(dir.join("studies/s/plots/mean_error_m-vs-class.png")).unwrap()
    );
    // The summary sentence is chosen by the verdicts, the loss first.
    assert!(
        page.contains(
            "**In short:** The LQR never beats it; the data-guided tracker beats the LQR.\n"
        ),
        "{page}"
    );
    // dg-alg2 beats the LQR by far on a cv target: reproduced, and its mirror image refuted.
    assert!(
        row("c1")[0].ends_with("| 8 | reproduced |"),
        "{}",
        row("c1")[0]
    );
    assert!(
        row("c2")[0].ends_with("| 8 | **refuted** |"),
        "{}",
        row("c2")[0]
    );
    // The LQR's η against itself is exactly 0 on every run: the interval is [0, 0] ≥ 0.
    assert!(
        row("c4")[0].contains("lqr: 0 [0, 0] (claimed ≥ 0)"),
        "{}",
        row("c4")[0]
    );
    assert!(
        row("c4")[0].ends_with("| 32 | reproduced |"),
        "{}",
        row("c4")[0]
    );
    // One row per class for `each`, and the paired mean is the one computed here from runs.csv.
    let e = errors(&std::fs::read_to_string(dir.join("studies/s/runs.csv")).unwrap());
    let rows = row("c3");
    assert_eq!(rows.len(), 2);
    for (class, line) in ["cv", "aggressive"].iter().zip(&rows) {
        let diffs: Vec<f64> = (1..=8)
            .map(|seed| {
                let k = |rho: &str| {
                    (
                        class.to_string(),
                        rho.to_string(),
                        seed.to_string(),
                        "dg-alg2".to_string(),
                    )
                };
                e[&k("0.3")] - e[&k("1.0")]
            })
            .collect();
        let mean = diffs.iter().sum::<f64>() / 8.0;
        let shown = format!("{mean:.2}");
        assert!(line.starts_with(&format!("| class = {class} |")), "{line}");
        assert!(
            line.contains(&format!("with rho = 1.0: {shown}")),
            "{line} vs {shown}"
        );
    }
    // The tuning section ranks both ρ and names the shipped value's rank.
    assert!(page.contains("2 configurations ranked"), "{page}");
    assert!(page.contains("Shipped defaults: rho = 0.3"), "{page}");
    // The table has the two classes.
    assert!(
        page.contains("| cv | ") && page.contains("| aggressive | "),
        "{page}"
    );

    the_run_figure_is_the_plot_of_the_same_run(&dir, &page);
    // (Before the stale-study checks, which change the study file.)
    bad_run_figures_are_refused(&dir);
    bad_entries_and_stale_studies_are_refused(&dir);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run figure is the very plot `skytrack run --analytic` draws for the same spec.
fn the_run_figure_is_the_plot_of_the_same_run(dir: &Path, page: &str) {
    assert!(page.contains("![One run](figures/one-run.png)"), "{page}");
    let by_hand = skytrack_in(
        dir,
        &[
            "run",
            "--analytic",
            "--set",
            "class=linear",
            "--set",
            "noise_var_m2=1",
            "--seed",
            "3",
            "--trackers",
            "lqr,dg2",
            "--out",
            "by-hand",
        ],
    );
    assert!(by_hand.status.success());
    let run_dir = std::fs::read_dir(dir.join("by-hand"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    assert_eq!(
        std::fs::read(dir.join("figures/one-run.png")).unwrap(),
        std::fs::read(run_dir.join("trajectories.png")).unwrap()
    );
}

/// `skytrack results r.toml --studies studies --run --out page.md` in `dir`; the page.
fn run_page(dir: &std::path::Path) -> String {
    let out = skytrack_in(
        dir,
        &[
            "results",
            "r.toml",
            "--studies",
            "studies",
            "--run",
            "--out",
            "page.md",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::read_to_string(dir.join("page.md")).unwrap()
}

/// The rows of `dir`/studies/`study`/runs.csv as (column lookup, fields).
fn runs_csv(dir: &std::path::Path, study: &str) -> (HashMap<String, usize>, Vec<Vec<String>>) {
    let csv = std::fs::read_to_string(dir.join(format!("studies/{study}/runs.csv"))).unwrap();
    let mut lines = csv.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .enumerate()
        .map(|(i, h)| (h.to_string(), i))
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

const QLEARNING_STUDY: &str = r#"
description = "results test: counts, medians, feasibility"
seeds = 4
[analytic]
class = "cv"
ts_s = 1.0
duration_s = 300.0
noise_var_m2 = 0.0
max_accel_mps2 = inf
max_speed_mps = inf
qlearning_allow_underdetermined = true
trackers = ["lqr", "qlearning"]
[[axes]]
key = "qlearning_samples"
values = [15, 40]
"#;

const QLEARNING_RESULTS: &str = r#"
title = "Q-learning test results"
[studies]
q = "q.toml"

[[tuning]]
studies = ["q"]
tracker = "qlearning"
metric = "mean_error_m"
feasible = { metric = "qlearning_converged", at_least = 1.0 }
configuration = ["qlearning_samples"]
defaults = { qlearning_samples = 40 }

[[tables]]
study = "q"
title = "Converged"
metric = "qlearning_converged"
statistic = "count"
rows = "qlearning_samples"
trackers = ["qlearning"]

[[tables]]
study = "q"
title = "Improvements"
metric = "qlearning_improvements"
statistic = "median"
rows = "qlearning_samples"
trackers = ["qlearning"]

[[claims]]
section = "d1"
claim = "too short an interval diverges"
dissertation = "yes"
study = "q"
each = "qlearning_samples"
metric = "qlearning_diverged"
tracker = "qlearning"
expect = "above"
threshold = 0.5
"#;

#[test]
fn counts_medians_feasibility_and_thresholds_above() {
    let dir = temp_dir("results-q");
    std::fs::write(dir.join("q.toml"), QLEARNING_STUDY).unwrap();
    std::fs::write(dir.join("r.toml"), QLEARNING_RESULTS).unwrap();
    let page = run_page(&dir);
    // Per N from runs.csv: how many seeds converged, and the median of the improvements.
    let (cols, all) = runs_csv(&dir, "q");
    let col = |n: &str| cols[n];
    let rows: Vec<&Vec<String>> = all
        .iter()
        .filter(|f| f[col("tracker")] == "qlearning")
        .collect();
    for n in ["15", "40"] {
        let at: Vec<&&Vec<String>> = rows
            .iter()
            .filter(|f| f[col("qlearning_samples")] == n)
            .collect();
        assert_eq!(at.len(), 4);
        let converged = at
            .iter()
            .filter(|f| f[col("qlearning_converged")] == "1")
            .count();
        assert!(
            page.contains(&format!("| {n} | {converged} / 4 | 4 |")),
            "N = {n}: {page}"
        );
        let mut improvements: Vec<f64> = at
            .iter()
            .map(|f| f[col("qlearning_improvements")].parse().unwrap())
            .collect();
        improvements.sort_by(f64::total_cmp);
        let median = (improvements[1] + improvements[2]) / 2.0;
        let shown: f64 = page
            .split("### Improvements")
            .nth(1)
            .and_then(|t| t.lines().find(|l| l.starts_with(&format!("| {n} | "))))
            .and_then(|l| l.split('|').nth(2))
            .and_then(|v| v.trim().parse().ok())
            .unwrap();
        assert_eq!(shown, median, "N = {n}");
    }
    // N = 15 < 21 diverges on every seed, N = 40 on none: `above 0.5` reproduced, then refuted.
    assert!(page.contains("| d1 | 1 | 0 | 0 | 0 | 0 | 1 |"), "{page}");
    assert!(
        page.contains("| mixed: 1 reproduced, 1 **refuted** |"),
        "{page}"
    );
    // Only N = 40 converges on every seed: the one feasible configuration, and the default.
    assert!(
        page.contains("(1 of 2). 1 configurations ranked")
            && page.contains("Shipped defaults: qlearning_samples = 40 — the winner"),
        "{page}"
    );
    // `above` without a threshold is refused, naming the entry.
    std::fs::write(
        dir.join("bad.toml"),
        QLEARNING_RESULTS.replace("threshold = 0.5\n", ""),
    )
    .unwrap();
    let out = skytrack_in(&dir, &["results", "bad.toml", "--studies", "studies"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("claims[0]") && err.contains("threshold"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

const TEAM_STUDY: &str = r#"
description = "results test: relative, per-UAV claims"
seeds = 6
[analytic]
team_noise_var_m2 = [1.0, 4.0, 9.0]
team_gap_share = 0.3
trackers = ["dg2", "dg2-team"]
[[axes]]
key = "consensus.fusion"
values = ["operators", "data"]
"#;

const TEAM_RESULTS: &str = r#"
title = "Team test results"
relative_min_effect = 0.02
[studies]
t = "t.toml"

[[claims]]
section = "r1"
claim = "the team helps UAV 2"
dissertation = "?"
study = "t"
where = { "consensus.fusion" = "data" }
uav = 2
metric = "mean_error_m"
tracker = "dg-alg2-team"
versus = "dg2-missing"
relative = true
expect = "lower"
"#;

#[test]
fn relative_claims_for_one_uav_are_the_mean_ratio_of_its_pairs() {
    let dir = temp_dir("results-team");
    std::fs::write(dir.join("t.toml"), TEAM_STUDY).unwrap();
    std::fs::write(
        dir.join("r.toml"),
        TEAM_RESULTS.replace("dg2-missing", "dg-alg2"),
    )
    .unwrap();
    let page = run_page(&dir);
    // By hand from runs.csv: mean over seeds of (team − alone)/alone for UAV 2, data sums.
    let (cols, rows) = runs_csv(&dir, "t");
    let col = |n: &str| cols[n];
    let mut by_seed: HashMap<(String, String), f64> = HashMap::new();
    for f in &rows {
        if f[col("consensus.fusion")] == "data" && f[col("uav")] == "2" {
            by_seed.insert(
                (f[col("seed")].clone(), f[col("tracker")].clone()),
                f[col("mean_error_m")].parse().unwrap(),
            );
        }
    }
    let ratios: Vec<f64> = (1..=6)
        .map(|s| {
            let get = |t: &str| by_seed[&(s.to_string(), t.to_string())];
            (get("dg-alg2-team") - get("dg-alg2")) / get("dg-alg2")
        })
        .collect();
    let mean = ratios.iter().sum::<f64>() / 6.0;
    let line = page
        .lines()
        .skip_while(|l| !l.starts_with("**r1 — the team"))
        .find(|l| l.contains("(claimed"))
        .unwrap();
    assert!(
        line.contains("(dg-alg2-team − dg-alg2) / dg-alg2, uav 2: "),
        "{line}"
    );
    let shown: f64 = line
        .split("uav 2: ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    assert!(
        (shown - mean).abs() < 5e-3 * mean.abs().max(1e-3),
        "{shown} vs {mean}"
    );
    assert!(line.contains("| 6 |"), "one pair per seed: {line}");
    // A relative claim without anything to compare with is refused.
    std::fs::write(
        dir.join("bad.toml"),
        TEAM_RESULTS
            .replace("versus = \"dg2-missing\"\n", "")
            .replace("expect = \"lower\"", "expect = \"below\"\nthreshold = 1.0"),
    )
    .unwrap();
    let out = skytrack_in(&dir, &["results", "bad.toml", "--studies", "studies"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`relative` compares"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs the study of `STUDY` in `dir` and the results page of `RESULTS` from it.
fn study_and_page(dir: &Path) -> String {
    std::fs::write(dir.join("s.toml"), STUDY).unwrap();
    std::fs::write(dir.join("r.toml"), RESULTS).unwrap();
    run_page(dir)
}

/// A claim naming no metric, a study file changed after its folder was made, and `--run` into
/// a folder of its own: refused, refused, run.
fn bad_entries_and_stale_studies_are_refused(dir: &Path) {
    // A claim naming no metric: exit code 2, the file, the entry and the metrics there are.
    std::fs::write(
        dir.join("bad.toml"),
        RESULTS.replace("metric = \"eta_vs_lqr\"", "metric = \"eta\""),
    )
    .unwrap();
    let out = skytrack_in(dir, &["results", "bad.toml", "--studies", "studies"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml")
            && err.contains("claims[3]")
            && err.contains("no metric `eta`")
            && err.contains("mean_error_m"),
        "{err}"
    );
    // A table or claim that would print nothing, or an empty verdict: refused with what there
    // is (a tracker typo, a `where` matching no point, a UAV or model the study lacks, NaN).
    let table = "rows = \"class\"\ntrackers = [\"lqr\", \"dg-alg2\"]\nwhere = { rho = 0.3 }";
    for (name, (from, to), needles) in [
        (
            "tracker",
            (table, table.replace("dg-alg2", "dg-alg9")),
            &["tables[0]", "`dg-alg9` is not a tracker", "dg-alg2"][..],
        ),
        (
            "where",
            (table, table.replace("0.3", "0.77")),
            &["tables[0]", "`where` matches no point"][..],
        ),
        (
            "uav",
            (table, format!("{table}\nuav = 99")),
            &["tables[0]", "uav = 99", "its UAVs: 0"][..],
        ),
        (
            "figure",
            (
                "plot = \"mean_error_m-vs-class.png\"",
                "plot = \"mean_error_m-vs-nothing.png\"".to_string(),
            ),
            &[
                "figures[0]",
                "has no plot `mean_error_m-vs-nothing.png`",
                "mean_error_m-vs-rho.png",
            ][..],
        ),
        (
            "threshold",
            (
                "expect = \"nonnegative\"",
                "expect = \"below\"\nthreshold = nan".to_string(),
            ),
            &[
                "claims[3]",
                "`threshold`: expected a finite number, got NaN",
            ][..],
        ),
    ] {
        refused_with(dir, name, from, &to, needles);
    }
    // A study named like a path out of --studies is refused before anything runs.
    std::fs::write(
        dir.join("bad.toml"),
        RESULTS.replace("s = \"s.toml\"", "\"../x\" = \"s.toml\""),
    )
    .unwrap();
    let out = skytrack_in(
        dir,
        &["results", "bad.toml", "--studies", "studies", "--run"],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("studies.\"../x\"") && err.contains("folder name"),
        "{err}"
    );
    assert!(!dir.join("x").exists());
    // A study file changed after its folder was made: the folder is stale and refused.
    std::fs::write(dir.join("s.toml"), STUDY.replace("seeds = 8", "seeds = 9")).unwrap();
    let out = skytrack_in(dir, &["results", "r.toml", "--studies", "studies"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("study `s`") && err.contains("not the plan"),
        "{err}"
    );
    // --run into a folder of its own runs the changed study, and the page follows it (9 seeds).
    let out = skytrack_in(
        dir,
        &[
            "results",
            "r.toml",
            "--studies",
            "fresh",
            "--run",
            "--jobs",
            "1",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("| 9 | reproduced |"));
    // A study folder that is not there: named.
    let out = skytrack_in(dir, &["results", "r.toml", "--studies", "nowhere"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("study `s`"));
}

/// A run figure with a plot runs do not draw, or a spec with a bad key: refused, naming the
/// entry and what was expected.
fn bad_run_figures_are_refused(dir: &Path) {
    for (name, (from, to), needles) in [
        (
            "run figure plot",
            (
                "plot = \"trajectories.png\"",
                "plot = \"cost.png\"".to_string(),
            ),
            &[
                "run_figures[0]",
                "expected one of trajectories.png, error.png",
            ][..],
        ),
        (
            "run figure spec",
            (
                "class = \"linear\"",
                "class = \"linear\", altitud_m = 3".to_string(),
            ),
            &["run_figures[0]", "altitud_m"][..],
        ),
        (
            "run figure budget",
            (
                "class = \"linear\"",
                "class = \"linear\", duration_s = 10000000.0".to_string(),
            ),
            &["run_figures[0]", "copy-steps"][..],
        ),
    ] {
        refused_with(dir, name, from, &to, needles);
    }
}

/// The results file with `from` replaced by `to` is refused (exit 2) with every needle in its
/// message (case `name`).
fn refused_with(dir: &Path, name: &str, from: &str, to: &str, needles: &[&str]) {
    assert!(RESULTS.contains(from), "{name}");
    std::fs::write(dir.join("bad.toml"), RESULTS.replace(from, to)).unwrap();
    let out = skytrack_in(dir, &["results", "bad.toml", "--studies", "studies"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    for n in needles {
        assert!(err.contains(n), "{name}: {n} not in {err}");
    }
}
