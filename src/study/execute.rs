//! Running a plan: the runs of this shard that are not yet in `runs.csv`, in parallel on a rayon
//! pool, each run's rows appended (and flushed) the moment it finishes. A run is a pure function
//! of its point and seed, so neither the thread count nor the shard changes a row.

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use rayon::prelude::*;
use skytrack_render::AdapterChoice;

use super::error::{StudyError, error_chain, io_err};
use super::folder;
use super::folder::{FAILED_CSV, PLAN_JSON, RUNS_CSV, SHARD_TXT, StudyOutcome, finalize};
use super::runs::{self, RunRow};
use super::spec::{Plan, PlanEcho, PointInput};
use super::stats::FailedRun;
use crate::output::write_atomic;
use crate::run::summary::{TrackerSummary, summaries};
use crate::run::{Budget, RunError, RunOptions, TrackerChoice, TrackerFactory};

/// The I-th of N disjoint slices of a study (1 ≤ I ≤ N, as Slurm's `--array=1-N` numbers them):
/// run j belongs to slice (j mod N) + 1, so every slice gets every point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// I, 1-based.
    pub index: usize,
    /// N.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || {
            format!(
                "`{}`: expected I/N with 1 ≤ I ≤ N, e.g. 2/8",
                crate::config::source::clip(s)
            )
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// Whether run `j` is in this slice.
    pub fn holds(&self, j: usize) -> bool {
        j % self.count == self.index - 1
    }
}

/// Where a study stands, for a progress display.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Runs finished (this invocation and before it).
    pub done: usize,
    /// Runs this folder will hold when finished.
    pub total: usize,
    /// Runs that failed.
    pub failed: usize,
}

/// How to run a study.
pub struct StudyOptions<'a> {
    /// Threads (≥ 1).
    pub jobs: usize,
    /// The slice to run; `None`: all of it.
    pub shard: Option<Shard>,
    /// Continue the study already in the folder.
    pub resume: bool,
    /// With `resume`: run again the runs its `failed.csv` records (their failures are dropped).
    pub retry_failed: bool,
    /// The graphics adapter for rendered runs.
    pub adapter: AdapterChoice,
    /// Per-run limits.
    pub budget: Budget,
    /// Raised: no new run starts, runs in flight stop, the study returns
    /// [`StudyError::Interrupted`] with everything finished kept.
    pub cancel: Arc<AtomicBool>,
    /// Called after each run finishes (from the worker threads).
    pub progress: &'a (dyn Fn(Progress) + Sync),
    /// External trackers every run flies after its built-in ones (named in `plan.json`).
    pub external: Vec<Arc<dyn TrackerFactory>>,
}

/// The two journals, appended under a lock.
struct Journal {
    runs: File,
    failed: File,
    done: usize,
    failed_runs: usize,
    error: Option<StudyError>,
}

impl Journal {
    /// Records a finished run — its rows, or its failure — and reports the progress; a journal
    /// that cannot be written stops every worker.
    fn record(
        &mut self,
        dir: &Path,
        echo: &PlanEcho,
        (point, seed): (usize, u64),
        result: Result<Vec<TrackerSummary>, RunError>,
        total: usize,
        options: &StudyOptions,
    ) {
        if self.error.is_some() {
            return;
        }
        let result = match result {
            Err(source) if source.is_environmental() => {
                // Not a result of the run: stop, recording nothing for it.
                options.cancel.store(true, Ordering::Relaxed);
                self.error = Some(StudyError::Environment {
                    point,
                    seed,
                    source: Box::new(source),
                });
                return;
            }
            other => other,
        };
        self.done += 1;
        let written = match result {
            Ok(summaries) => {
                let n = summaries.len();
                let rows: Vec<RunRow> = summaries
                    .iter()
                    .enumerate()
                    .map(|(c, t)| RunRow::new(point, seed, n, c, t))
                    .collect();
                let text = runs::format_rows(echo, &rows);
                append(&mut self.runs, &dir.join(RUNS_CSV), &text)
            }
            Err(e) => {
                self.failed_runs += 1;
                let line = folder::failed_line(&FailedRun {
                    point,
                    seed,
                    error: error_chain(&e),
                });
                append(&mut self.failed, &dir.join(FAILED_CSV), &line)
            }
        };
        match written {
            Ok(()) => (options.progress)(Progress {
                done: self.done,
                total,
                failed: self.failed_runs,
            }),
            Err(e) => {
                self.error = Some(e);
                // Stop the other workers: nothing more can be recorded.
                options.cancel.store(true, Ordering::Relaxed);
            }
        }
    }
}

/// Runs `plan` into the study folder `dir`: made if missing; a folder with anything in it is
/// refused unless `resume`, which requires it to hold the same study (and shard) and skips the
/// runs already in its `runs.csv`. On success `dir` holds `plan.json`, `runs.csv` (rewritten in
/// plan order), `failed.csv` when a run failed, `study.json`, `timing.json`, the plots and
/// `report.html`.
pub fn run_study(
    plan: &Plan,
    dir: &Path,
    options: &StudyOptions,
) -> Result<StudyOutcome, StudyError> {
    let started = Instant::now();
    // External trackers are part of what the study is (plan.json, --resume).
    let echo = &PlanEcho {
        external_trackers: options.external.iter().map(|f| f.name().into()).collect(),
        ..plan.echo.clone()
    };
    let shard_text = options.shard.map(|s| s.to_string());
    let (done_rows, done_failed) = prepare_folder(dir, echo, shard_text.as_deref(), options)?;

    let mine: Vec<usize> = (0..echo.runs())
        .filter(|&j| options.shard.is_none_or(|s| s.holds(j)))
        .collect();
    let finished: std::collections::HashSet<(usize, u64)> = done_rows
        .iter()
        .map(RunRow::run)
        .chain(done_failed.iter().map(|f| (f.point, f.seed)))
        .collect();
    let todo: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|&j| !finished.contains(&echo.run(j)))
        .collect();
    let before = mine.len() - todo.len();

    let open = |name: &str| {
        let path = dir.join(name);
        OpenOptions::new()
            .append(true)
            .create(true)
            .open(&path)
            .map_err(io_err(&path))
    };
    let journal = Mutex::new(Journal {
        runs: open(RUNS_CSV)?,
        failed: open(FAILED_CSV)?,
        done: before,
        failed_runs: done_failed.len(),
        error: None,
    });
    (options.progress)(Progress {
        done: before,
        total: mine.len(),
        failed: done_failed.len(),
    });

    // No more threads than runs to do: a thread without a run is only a cost to start. The
    // pool is scoped, and each thread destroys its graphics device before it ends, so that no
    // device is torn down while the process exits: a pool that outlived its work did that, and
    // the drivers' exit handlers then corrupted the heap in about one 2-thread rendered study
    // in 25.
    let threads = options.jobs.clamp(1, todo.len().clamp(1, MAX_JOBS));
    let scoped = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .exit_handler(|_| skytrack_render::Gpu::release_this_thread())
        .build_scoped(rayon::ThreadBuilder::run, |pool| {
            pool.install(|| {
                todo.par_iter().for_each(|&j| {
                    if options.cancel.load(Ordering::Relaxed) {
                        return;
                    }
                    let (point, seed) = echo.run(j);
                    let run_options = RunOptions {
                        adapter: options.adapter.clone(),
                        budget: options.budget,
                        cancel: Some(Arc::clone(&options.cancel)),
                        ..RunOptions::default()
                    };
                    let result =
                        run_one(&plan.inputs[point], seed, &run_options, &options.external);
                    if matches!(result, Err(RunError::Interrupted { .. })) {
                        return;
                    }
                    let Ok(mut journal) = journal.lock() else {
                        return;
                    };
                    journal.record(dir, echo, (point, seed), result, mine.len(), options);
                });
            })
        });
    scoped.map_err(StudyError::Threads)?;
    let journal = journal
        .into_inner()
        .map_err(|_| StudyError::WorkerPanicked)?;
    if let Some(e) = journal.error {
        return Err(e);
    }
    if options.cancel.load(Ordering::Relaxed) {
        return Err(StudyError::Interrupted {
            done: journal.done,
            total: mine.len(),
            dir: dir.to_path_buf(),
        });
    }
    drop(journal);
    let (rows, failed) = folder::read_folder(dir, echo)?;
    let ran = todo.len();
    finalize(
        dir,
        echo,
        rows,
        failed,
        shard_text,
        Some(folder::Timing {
            threads,
            runs: ran,
            wall_s: started.elapsed().as_secs_f64(),
        }),
    )
}

fn append(file: &mut File, path: &Path, text: &str) -> Result<(), StudyError> {
    file.write_all(text.as_bytes())
        .and_then(|()| file.flush())
        .map_err(io_err(path))
}

/// One run's per-copy summaries.
fn run_one(
    input: &PointInput,
    seed: u64,
    options: &RunOptions,
    external: &[Arc<dyn TrackerFactory>],
) -> Result<Vec<TrackerSummary>, RunError> {
    let mut options = options.clone();
    let input = input.with_seed(seed);
    if !external.is_empty() {
        let builtin = match &input {
            PointInput::Scenario(s) => s.trackers(),
            PointInput::Analytic(a) => &a.trackers,
        };
        let mut trackers: Vec<TrackerChoice> =
            builtin.iter().map(|&k| TrackerChoice::Builtin(k)).collect();
        trackers.extend(external.iter().cloned().map(TrackerChoice::External));
        options.trackers = Some(trackers);
    }
    let record = match input {
        PointInput::Scenario(s) => crate::run::scenario(&s, &options)?,
        PointInput::Analytic(a) => crate::run::analytic(&a, &options)?,
    };
    Ok(summaries(&record))
}

/// The most worker threads a study may be asked for (`--jobs`, `jobs=`).
pub const MAX_JOBS: usize = 1024;

/// Makes or checks the study folder; returns the rows and failures already recorded.
fn prepare_folder(
    dir: &Path,
    echo: &PlanEcho,
    shard: Option<&str>,
    options: &StudyOptions,
) -> Result<(Vec<RunRow>, Vec<FailedRun>), StudyError> {
    let plan_json = folder::plan_json(echo)?;
    let empty = match fs::read_dir(dir) {
        Ok(mut entries) => entries.next().is_none(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            fs::create_dir_all(dir).map_err(io_err(dir))?;
            true
        }
        Err(e) => return Err(io_err(dir)(e)),
    };
    if empty {
        write_atomic(&dir.join(PLAN_JSON), plan_json.as_bytes())?;
        if let Some(s) = shard {
            write_atomic(&dir.join(SHARD_TXT), format!("{s}\n").as_bytes())?;
        }
        write_atomic(
            &dir.join(RUNS_CSV),
            format!("{}\n", runs::header(echo)).as_bytes(),
        )?;
        write_atomic(&dir.join(FAILED_CSV), folder::FAILED_HEADER.as_bytes())?;
        return Ok((Vec::new(), Vec::new()));
    }
    if !(options.resume || options.retry_failed) {
        return Err(StudyError::NotEmpty(dir.to_path_buf()));
    }
    let existing = folder::read_plan(dir)?;
    if existing != plan_json {
        let then = folder::parse_plan(dir, &existing)?;
        return Err(StudyError::DifferentStudy {
            dir: dir.to_path_buf(),
            what: format!(
                "its plan.json is not this study file's plan: {}",
                then.difference(echo)
                    .unwrap_or_else(|| "the program writes it differently".into())
            ),
        });
    }
    let have = match fs::read_to_string(dir.join(SHARD_TXT)) {
        Ok(s) => Some(s.trim().to_string()),
        Err(_) => None,
    };
    // Stopped before its journals were written (plan.json alone, perhaps without shard.txt):
    // nothing ran, so the study simply starts.
    let started = dir.join(RUNS_CSV).exists();
    if !started && have.is_none() {
        if let Some(s) = shard {
            write_atomic(&dir.join(SHARD_TXT), format!("{s}\n").as_bytes())?;
        }
    } else if have.as_deref() != shard {
        return Err(StudyError::DifferentStudy {
            dir: dir.to_path_buf(),
            what: format!(
                "it holds shard {}, this is shard {}",
                have.as_deref().unwrap_or("(none: the whole study)"),
                shard.unwrap_or("(none: the whole study)")
            ),
        });
    }
    let (rows, mut failed) = if started {
        folder::read_folder(dir, echo)?
    } else {
        (Vec::new(), Vec::new())
    };
    if options.retry_failed {
        failed.clear();
    }
    // Rewrite the journals with whole runs only, so appending continues after a clean line.
    let mut text = format!("{}\n", runs::header(echo));
    text.push_str(&runs::format_rows(echo, &rows));
    write_atomic(&dir.join(RUNS_CSV), text.as_bytes())?;
    let mut text = folder::FAILED_HEADER.to_string();
    for f in &failed {
        text.push_str(&folder::failed_line(f));
    }
    write_atomic(&dir.join(FAILED_CSV), text.as_bytes())?;
    Ok((rows, failed))
}
