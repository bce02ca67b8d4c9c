//! The `skytrack` command line: one file per subcommand ([`run`], [`study`], [`merge`],
//! [`results`], [`fit`]) with its arguments and its `run()`, signals and progress in their own
//! files. Only the CLI lives here — parsing options, the run folder's life, progress lines and
//! exit codes; everything else is the library's.
//!
//! Exit codes: 0 done; 1 the run failed (renderer, disk, …); 2 the input or an option was
//! refused (nothing was run or written); 130 interrupted by SIGINT; 143 by SIGTERM.

pub mod failure;
pub mod fit;
pub mod limits;
pub mod merge;
pub mod progress;
pub mod results;
pub mod run;
pub mod signals;
pub mod study;

use clap::{Parser, Subcommand};

use failure::Failure;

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
