//! `skytrack results`: a results page (Markdown) from finished study folders, optionally
//! running or finishing the studies first.

use std::path::PathBuf;

use clap::Args;
use skytrack::run::Budget;
use skytrack::study::{self, StudyOptions};
use skytrack_render::AdapterChoice;

use super::failure::{Failure, refused};
use super::limits::worker_threads;
use super::progress;
use super::signals::Signals;

/// Generate a results page (Markdown) from finished study folders: tuning ranking, tables and
/// one verdict per claim, every number read from the studies' runs.csv.
#[derive(Args)]
pub struct ResultsArgs {
    /// The results file (TOML), e.g. assets/results/ch3.toml.
    spec: PathBuf,
    /// The folder holding one study folder per study the results file names.
    #[arg(long, default_value = "out")]
    studies: PathBuf,
    /// The page to write (default: print it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// First run every study the file names into --studies, finishing (--resume) those that
    /// are part done; a folder of another plan is refused.
    #[arg(long)]
    run: bool,
    /// Worker threads for --run (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
}

/// Runs every study of the results file into `--studies`, resuming those begun.
fn run_studies(args: &ResultsArgs, signals: &Signals) -> Result<(), Failure> {
    let jobs = worker_threads(args.jobs)?;
    let files = skytrack::results::study_files(&args.spec).map_err(refused)?;
    for (name, file) in files {
        let budget = Budget::default();
        let plan = study::spec::load_file(&file, &budget)
            .map_err(|e| super::study::failure(e.into(), signals))?;
        let out = args.studies.join(&name);
        let resume = out.join(study::PLAN_JSON).exists();
        eprintln!(
            "study {name}: {} runs into {}{}",
            plan.echo.runs(),
            out.display(),
            if resume { " (resuming)" } else { "" }
        );
        let progress = progress::study();
        let options = StudyOptions {
            jobs,
            shard: None,
            resume,
            retry_failed: false,
            adapter: AdapterChoice::Auto,
            budget,
            cancel: std::sync::Arc::clone(&signals.cancel),
            progress: &*progress,
            external: Vec::new(),
        };
        study::run_study(&plan, &out, &options).map_err(|e| super::study::failure(e, signals))?;
    }
    Ok(())
}

/// Generates the page, writing it to `--out` or printing it.
pub fn run(args: &ResultsArgs, signals: &Signals) -> Result<(), Failure> {
    if args.run {
        run_studies(args, signals)?;
    }
    let page = skytrack::results::generate(&args.spec, &args.studies).map_err(refused)?;
    match &args.out {
        Some(path) => {
            write_figures(path, &page.figures)?;
            skytrack::output::write_atomic(path, page.markdown.as_bytes()).map_err(|e| {
                Failure {
                    error: e.into(),
                    code: 1,
                }
            })?;
            eprintln!("wrote {}", path.display());
        }
        None => {
            if !page.figures.is_empty() {
                eprintln!(
                    "the page shows {} figure(s): give --out to write them beside it",
                    page.figures.len()
                );
            }
            print!("{}", page.markdown);
        }
    }
    Ok(())
}

/// Copies the page's figures to `figures/` beside `page`.
fn write_figures(
    page: &std::path::Path,
    figures: &[(std::path::PathBuf, String)],
) -> Result<(), Failure> {
    let dir = page
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join("figures");
    let failed = |error: anyhow::Error| Failure { error, code: 1 };
    if !figures.is_empty() {
        std::fs::create_dir_all(&dir).map_err(|e| {
            failed(anyhow::Error::new(e).context(format!("creating {}", dir.display())))
        })?;
    }
    for (source, name) in figures {
        let bytes = std::fs::read(source).map_err(|e| {
            failed(anyhow::Error::new(e).context(format!("reading {}", source.display())))
        })?;
        skytrack::output::write_atomic(&dir.join(name), &bytes).map_err(|e| failed(e.into()))?;
    }
    Ok(())
}
