//! `skytrack study`: a scenario or the analytic loop swept over axes × seeds, in parallel, into
//! a study folder; and the table it prints.

use std::path::{Path, PathBuf};

use clap::Args;
use skytrack::config::clip;
use skytrack::study::{self, Shard, StudyError, StudyOptions, StudyOutcome};
use skytrack_render::AdapterChoice;

use super::failure::Failure;
use super::limits::{BudgetArgs, worker_threads};
use super::progress;
use super::signals::Signals;

/// Run a study: a scenario or the analytic loop swept over axes × seeds, in parallel, into a
/// study folder (runs.csv, study.json with 95 % intervals, plots, report.html).
#[derive(Args)]
pub struct StudyArgs {
    /// The study file (TOML).
    spec: PathBuf,
    /// The study folder itself (made if missing; default out/<study file name>). A folder with
    /// anything in it is refused unless --resume.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only the I-th of N disjoint slices, 1 ≤ I ≤ N (for a Slurm job array:
    /// `--shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT`); `skytrack merge` combines them.
    #[arg(long)]
    shard: Option<Shard>,
    /// Continue the study in --out: the runs already in its runs.csv (and failed.csv) are
    /// skipped.
    #[arg(long)]
    resume: bool,
    /// Continue the study in --out as --resume does, and run again the runs its failed.csv
    /// records.
    #[arg(long)]
    retry_failed: bool,
    /// Graphics adapter for rendered runs: auto, vulkan, gl, or part of an adapter's name.
    #[arg(long, env = "SKYTRACK_ADAPTER", default_value = "auto")]
    adapter: AdapterChoice,
    #[command(flatten)]
    budget: BudgetArgs,
}

/// The exit code of a study error: 2 for what the user gave, 130/143 for a signal, else 1.
pub fn failure(e: StudyError, signals: &Signals) -> Failure {
    let code = match &e {
        StudyError::Spec(_)
        | StudyError::NotEmpty(_)
        | StudyError::DifferentStudy { .. }
        | StudyError::Overlap { .. }
        | StudyError::NothingToMerge => 2,
        StudyError::Interrupted { .. } => signals.exit_code(),
        _ => 1,
    };
    Failure {
        error: e.into(),
        code,
    }
}

/// Plans and runs the study, then prints its table.
pub fn run(args: &StudyArgs, signals: &Signals) -> Result<(), Failure> {
    let budget = args.budget.budget();
    let plan =
        study::spec::load_file(&args.spec, &budget).map_err(|e| failure(e.into(), signals))?;
    let jobs = worker_threads(args.jobs)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(args.spec.file_stem().unwrap_or_default()));
    let e = &plan.echo;
    eprintln!(
        "study {}: {} point(s) × {} seed(s) = {} runs{}, {jobs} thread(s), into {}",
        clip(&args.spec.display().to_string()),
        e.points.len(),
        e.seeds.len(),
        e.runs(),
        args.shard
            .map_or(String::new(), |s| format!(" (shard {s})")),
        out.display()
    );
    let progress = progress::study();
    let options = StudyOptions {
        jobs,
        shard: args.shard,
        resume: args.resume,
        retry_failed: args.retry_failed,
        adapter: args.adapter.clone(),
        budget,
        cancel: std::sync::Arc::clone(&signals.cancel),
        progress: &*progress,
        external: Vec::new(),
    };
    let outcome = study::run_study(&plan, &out, &options).map_err(|e| failure(e, signals))?;
    print(&outcome);
    Ok(())
}

fn ci(iv: Option<&study::stats::Interval>) -> String {
    match iv {
        Some(study::stats::Interval {
            mean,
            ci95: Some([lo, hi]),
            ..
        }) => format!("{mean:.2} [{lo:.2}, {hi:.2}]"),
        Some(iv) => format!("{:.2}", iv.mean),
        None => "-".into(),
    }
}

/// Mean d with its interval per point and copy, then where the files are.
pub fn print(outcome: &StudyOutcome) {
    let s = &outcome.stats;
    println!(
        "{:<6} {:<4} {:<14} {:<9} {:>4} {:>26} {:>26}",
        "point",
        "uav",
        "measurement",
        "tracker",
        "n",
        "mean d [m] (95% CI)",
        "Δ vs lqr [m] (95% CI)"
    );
    for p in &s.points {
        for c in &p.copies {
            let m = c.metrics.get("mean_error_m");
            println!(
                "{:<6} {:<4} {:<14} {:<9} {:>4} {:>26} {:>26}",
                p.point,
                c.uav,
                c.measurement,
                c.tracker,
                m.map_or(0, |iv| iv.n),
                ci(m),
                ci(c.vs_baseline.as_ref().and_then(|v| v.get("mean_error_m")))
            );
        }
    }
    println!(
        "{} of {} runs done, {} failed; outputs in {}:",
        s.runs_done,
        s.runs_planned,
        s.runs_failed,
        outcome.dir.display()
    );
    for f in &outcome.files {
        if let Ok(rel) = f.strip_prefix(&outcome.dir) {
            println!("  {}", rel.display());
        }
    }
}
