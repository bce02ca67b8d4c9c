//! The `skytrack` command line: one file per subcommand ([`run`], [`study`], [`merge`],
//! [`results`], [`fit`]) with its arguments and its `run()`, signals and progress in their own
//! files. Only the CLI lives here — parsing options, the run folder's life, progress lines and
//! exit codes; everything else is the library's.
//!
//! Exit codes: 0 done; 1 the run failed (renderer, disk, …); 2 the input or an option was
//! refused (nothing was run or written); 130 interrupted by SIGINT; 143 by SIGTERM.

pub mod fit;
pub mod merge;
pub mod progress;
pub mod results;
pub mod run;
pub mod signals;
pub mod study;

use clap::{Args, Parser, Subcommand};
use skytrack::run::Budget;

/// The command line.
#[derive(Parser)]
#[command(
    name = "skytrack",
    version,
    about = "UAV target tracking: simulator and data-guided trackers"
)]
pub struct Cli {
    /// What to do; without a command, `run` on the embedded default scenario.
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// Run a closed-loop tracking experiment (a scenario, or `--analytic`) and write
    /// steps.csv, summary.json and plots.
    Run(Box<run::RunArgs>),
    /// Learn a target's linear operator from a recorded track (CSV `t,x,y`).
    Fit(fit::FitArgs),
    /// Run a study: a scenario or the analytic loop swept over axes × seeds, in parallel, into
    /// a study folder (runs.csv, study.json with 95 % intervals, plots, report.html).
    Study(study::StudyArgs),
    /// Combine the folders of a sharded study into the folder one machine would have written.
    Merge(merge::MergeArgs),
    /// Generate a results page (Markdown) from finished study folders: tuning ranking,
    /// tables and one verdict per claim, every number read from the studies' runs.csv.
    Results(results::ResultsArgs),
}

/// A failure and the exit code it gets.
pub struct Failure {
    /// What went wrong (printed with its causes).
    pub error: anyhow::Error,
    /// The exit code.
    pub code: u8,
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure {
            error: e.into(),
            code: 1,
        }
    }
}

/// The input or an option was refused: exit code 2.
pub fn refused(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        error: e.into(),
        code: 2,
    }
}

/// Limits a run may not exceed (checked before it starts).
#[derive(Args, Clone)]
pub struct BudgetArgs {
    /// Most logged copy-steps (control steps × UAV copies).
    #[arg(long, default_value_t = Budget::default().copy_steps)]
    max_copy_steps: u64,
    /// Most physics steps.
    #[arg(long, default_value_t = Budget::default().physics_steps)]
    max_physics_steps: u64,
    /// Most rendered camera images (measurements and saved frames).
    #[arg(long, default_value_t = Budget::default().images)]
    max_images: u64,
    /// Most frame files saved.
    #[arg(long, default_value_t = Budget::default().frame_files)]
    max_frame_files: u64,
}

impl BudgetArgs {
    /// The limits given.
    pub fn budget(&self) -> Budget {
        Budget {
            copy_steps: self.max_copy_steps,
            physics_steps: self.max_physics_steps,
            images: self.max_images,
            frame_files: self.max_frame_files,
        }
    }
}

/// `--jobs`: at least one thread; default all cores.
pub fn worker_threads(jobs: Option<usize>) -> Result<usize, Failure> {
    match jobs {
        Some(0) => Err(refused(anyhow::anyhow!(
            "--jobs: expected at least 1 thread"
        ))),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

/// Runs the command line `cli`.
pub fn dispatch(cli: Cli, signals: &signals::Signals) -> Result<(), Failure> {
    match cli.command {
        Some(Command::Run(args)) => run::run(&args, signals),
        Some(Command::Fit(args)) => fit::run(args),
        Some(Command::Study(args)) => study::run(&args, signals),
        Some(Command::Merge(args)) => merge::run(&args),
        Some(Command::Results(args)) => results::run(&args, signals),
        None => match Cli::try_parse_from(["skytrack", "run"]) {
            Ok(Cli {
                command: Some(Command::Run(args)),
            }) => run::run(&args, signals),
            _ => Err(anyhow::anyhow!("the default command `run` does not parse").into()),
        },
    }
}
