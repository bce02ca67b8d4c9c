//! A study folder and its files: `plan.json`, the journals `runs.csv` and `failed.csv`, and
//! once finished `study.json`, the plots, `report.html` and `timing.json` — read back
//! (`load`), written from the rows (`finalize`) and merged from shards (`merge`).

use std::fs;
use std::path::{Path, PathBuf};

use serde::Serialize;

use super::error::{StudyError, io_err};
use super::runs::{self, RunRow};
use super::spec::PlanEcho;
use super::stats::{self, FailedRun, StudyStats};
use super::{figures, report};
use crate::output::{OutputError, write_atomic};

/// What the study is (compared on resume and merge).
pub const PLAN_JSON: &str = "plan.json";
/// One row per run and copy.
pub const RUNS_CSV: &str = "runs.csv";
/// One row per failed run.
pub const FAILED_CSV: &str = "failed.csv";
/// The slice a shard folder holds.
pub const SHARD_TXT: &str = "shard.txt";
/// The statistics.
pub const STUDY_JSON: &str = "study.json";
/// Wall-clock figures of the last invocation (kept out of `study.json`).
pub const TIMING_JSON: &str = "timing.json";
pub(super) const FAILED_HEADER: &str = "point,seed,error\n";
/// Largest journal read back (bytes).
const MAX_JOURNAL_BYTES: u64 = 4 << 30;
/// Largest `plan.json` read back (bytes): a plan of a million points over a few axes is tens
/// of MiB.
const MAX_PLAN_BYTES: u64 = 256 << 20;

/// What a finished study (or merge) left.
#[derive(Debug)]
pub struct StudyOutcome {
    /// The study folder.
    pub dir: PathBuf,
    /// The statistics written to `study.json`.
    pub stats: StudyStats,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// Wall-clock figures of one invocation (`timing.json`).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Timing {
    /// Worker threads.
    pub threads: usize,
    /// Runs this invocation ran.
    pub runs: usize,
    /// Seconds it took, outputs included.
    pub wall_s: f64,
}

/// The text of `plan.json`.
pub fn plan_json(echo: &PlanEcho) -> Result<String, StudyError> {
    serde_json::to_string_pretty(echo)
        .map(|s| s + "\n")
        .map_err(|source| {
            StudyError::Output(OutputError::Json {
                path: PLAN_JSON.into(),
                source,
            })
        })
}

pub(super) fn read_small(path: &Path) -> Result<String, StudyError> {
    read_at_most(path, MAX_JOURNAL_BYTES)
}

/// The text of `dir/plan.json`, refused by its size before it is read when it is larger than
/// any plan of [`MAX_STUDY_RUNS`](super::spec::MAX_STUDY_RUNS) runs.
pub(super) fn read_plan(dir: &Path) -> Result<String, StudyError> {
    read_at_most(&dir.join(PLAN_JSON), MAX_PLAN_BYTES)
}

fn read_at_most(path: &Path, limit: u64) -> Result<String, StudyError> {
    crate::config::source::read_text(path, limit).map_err(|e| StudyError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })
}

pub(super) fn failed_line(f: &FailedRun) -> String {
    format!(
        "{},{},{}\n",
        f.point,
        f.seed,
        runs::field(&f.error.replace(['\n', '\r'], " "))
    )
}

/// The plan `text` read from `dir/plan.json`.
pub(super) fn parse_plan(dir: &Path, text: &str) -> Result<PlanEcho, StudyError> {
    serde_json::from_str(text).map_err(|e| StudyError::DifferentStudy {
        dir: dir.to_path_buf(),
        what: format!("{PLAN_JSON} is not a study plan: {e}"),
    })
}

/// The plan and the rows of whole runs of the study folder `dir` (finished or not).
pub fn load(dir: &Path) -> Result<(PlanEcho, Vec<RunRow>), StudyError> {
    let echo = parse_plan(dir, &read_plan(dir)?)?;
    let (mut rows, _) = read_folder(dir, &echo)?;
    runs::sort(&echo, &mut rows);
    Ok((echo, rows))
}

/// The rows of whole runs in `dir/runs.csv` and the failures in `dir/failed.csv` (absent:
/// none).
pub(super) fn read_folder(
    dir: &Path,
    echo: &PlanEcho,
) -> Result<(Vec<RunRow>, Vec<FailedRun>), StudyError> {
    let path = dir.join(RUNS_CSV);
    let text = read_small(&path)?;
    let rows = runs::parse(&path.display().to_string(), &text, echo)?.rows;
    let path = dir.join(FAILED_CSV);
    let mut failed = Vec::new();
    if path.exists() {
        let text = read_small(&path)?;
        for (i, line) in text.split_inclusive('\n').enumerate().skip(1) {
            let bad = |message: String| runs::RunsCsvError {
                file: path.display().to_string(),
                line: i + 1,
                message,
            };
            if !line.ends_with('\n') {
                break; // cut by a crash: that failure is run again
            }
            let f = runs::split(line.trim_end_matches(['\n', '\r']))
                .filter(|f| f.len() == 3)
                .ok_or_else(|| bad("expected point,seed,error".into()))?;
            let point = f[0]
                .parse()
                .map_err(|_| bad("point: expected a whole number".into()))?;
            let seed = f[1]
                .parse()
                .map_err(|_| bad("seed: expected a whole number".into()))?;
            if point >= echo.points.len() || echo.seed_index(seed).is_none() {
                return Err(bad(format!(
                    "point {point}, seed {seed} is not a run of this study"
                ))
                .into());
            }
            failed.push(FailedRun {
                point,
                seed,
                error: f[2].clone(),
            });
        }
    }
    // A run that failed and later succeeded (a resumed transient failure) counts as done.
    let done: std::collections::HashSet<(usize, u64)> = rows.iter().map(RunRow::run).collect();
    failed.retain(|f| !done.contains(&(f.point, f.seed)));
    Ok((rows, failed))
}

/// Writes a study folder's outputs from its rows: `runs.csv` and `failed.csv` in plan order,
/// the plots, `report.html`, `timing.json` when timing is given, and last `study.json`, which an
/// earlier `study.json` is removed for first: a folder with `study.json` has every summary
/// file, one whose final writes failed (a full disk) has none and is finished by `--resume`.
pub(super) fn finalize(
    dir: &Path,
    echo: &PlanEcho,
    mut rows: Vec<RunRow>,
    mut failed: Vec<FailedRun>,
    shard: Option<String>,
    timing: Option<Timing>,
) -> Result<StudyOutcome, StudyError> {
    let summary = dir.join(STUDY_JSON);
    match fs::remove_file(&summary) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io_err(&summary)(e)),
        _ => {}
    }
    runs::sort(echo, &mut rows);
    failed.sort_by_key(|f| (f.point, echo.seed_index(f.seed)));
    let mut files = Vec::new();
    let mut text = format!("{}\n", runs::header(echo));
    text.push_str(&runs::format_rows(echo, &rows));
    files.push(write_file(dir, RUNS_CSV, text.as_bytes())?);
    let mut text = FAILED_HEADER.to_string();
    for f in &failed {
        text.push_str(&failed_line(f));
    }
    files.push(write_file(dir, FAILED_CSV, text.as_bytes())?);
    let stats = stats::study_stats(echo, &rows, &failed, shard);
    let plots = figures::plots(&dir.join("plots"), echo, &stats)?;
    let report = dir.join(crate::output::report::REPORT_HTML);
    report::write(&report, echo, &stats, &plots)?;
    files.extend(plots);
    files.push(report);
    if let Some(t) = timing {
        let json = serde_json::json!({
            "threads": t.threads,
            "runs_this_invocation": t.runs,
            "wall_s": t.wall_s,
            "runs_per_s": t.runs as f64 / t.wall_s.max(1e-9),
        });
        files.push(write_file(
            dir,
            TIMING_JSON,
            format!("{json:#}\n").as_bytes(),
        )?);
    }
    let json = serde_json::to_string_pretty(&stats).map_err(|source| OutputError::Json {
        path: summary.clone(),
        source,
    })?;
    files.insert(2, write_file(dir, STUDY_JSON, (json + "\n").as_bytes())?);
    Ok(StudyOutcome {
        dir: dir.to_path_buf(),
        stats,
        files,
    })
}

/// Writes `dir/name` whole or not at all; returns its path.
fn write_file(dir: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, StudyError> {
    let path = dir.join(name);
    write_atomic(&path, bytes)?;
    Ok(path)
}

/// Whether the study folder `dir` has its summary files (`study.json` is written last).
pub fn summarised(dir: &Path) -> bool {
    dir.join(STUDY_JSON).is_file()
}

/// Combines shard folders of one study into `out` (missing or empty): the same `runs.csv`,
/// `study.json`, plots and report the study run on one machine writes. Refuses folders of
/// different studies and runs that two folders both hold.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<StudyOutcome, StudyError> {
    let first = dirs.first().ok_or(StudyError::NothingToMerge)?;
    let plan_text = read_plan(first)?;
    let echo = parse_plan(first, &plan_text)?;
    let mut rows = Vec::new();
    let mut failed = Vec::new();
    let mut owner: std::collections::HashMap<(usize, u64), &PathBuf> = Default::default();
    for dir in dirs {
        let text = read_plan(dir)?;
        if text != plan_text {
            let why = echo
                .difference(&parse_plan(dir, &text)?)
                .unwrap_or_else(|| "written differently".into());
            return Err(StudyError::DifferentStudy {
                dir: dir.clone(),
                what: format!(
                    "its plan.json differs from {}'s ({why}): a shard of another study, or \
                     of the same study run on other inputs",
                    first.display()
                ),
            });
        }
        let (r, f) = read_folder(dir, &echo)?;
        let mut runs: Vec<(usize, u64)> = r
            .iter()
            .map(RunRow::run)
            .chain(f.iter().map(|f| (f.point, f.seed)))
            .collect();
        runs.dedup();
        for run in runs {
            if let Some(other) = owner.insert(run, dir) {
                return Err(StudyError::Overlap {
                    point: run.0,
                    seed: run.1,
                    first: other.clone(),
                    second: dir.clone(),
                });
            }
        }
        rows.extend(r);
        failed.extend(f);
    }
    match fs::read_dir(out).map(|mut e| e.next().is_some()) {
        Ok(true) => return Err(StudyError::NotEmpty(out.to_path_buf())),
        Ok(false) => {}
        Err(_) => fs::create_dir_all(out).map_err(io_err(out))?,
    }
    write_atomic(&out.join(PLAN_JSON), plan_text.as_bytes())?;
    let mut outcome = finalize(out, &echo, rows, failed, None, None)?;
    outcome.files.insert(0, out.join(PLAN_JSON));
    Ok(outcome)
}
