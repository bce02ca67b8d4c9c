//! [`StudyError`]: why a study could not be planned, run, resumed or merged.

use std::path::{Path, PathBuf};

use super::{runs, spec};
use crate::output::OutputError;

/// Why a study could not be run, resumed or merged.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The study file.
    #[error(transparent)]
    Spec(#[from] spec::SpecError),
    /// A folder that is not empty, without `--resume`.
    #[error(
        "{}: the study folder is not empty; pass --resume to continue the study in it, or \
         choose another --out",
        .0.display()
    )]
    NotEmpty(PathBuf),
    /// A folder that holds another study.
    #[error("{}: {what}", dir.display())]
    DifferentStudy {
        /// The folder.
        dir: PathBuf,
        /// How it differs.
        what: String,
    },
    /// The same run in two shard folders.
    #[error(
        "point {point}, seed {seed} is in both {} and {}: shards must be disjoint",
        first.display(),
        second.display()
    )]
    Overlap {
        /// Point.
        point: usize,
        /// Seed.
        seed: u64,
        /// One folder.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
    /// A journal that cannot be read.
    #[error(transparent)]
    Journal(#[from] runs::RunsCsvError),
    /// A file that cannot be read or written.
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// An output file.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The thread pool could not start.
    #[error("starting the worker threads")]
    Threads(#[source] rayon::ThreadPoolBuildError),
    /// A worker thread panicked while it held the journal.
    #[error("a worker thread panicked while recording a run; the journal may lack its last run")]
    WorkerPanicked,
    /// The cancel flag was raised; what finished is in the journal.
    #[error(
        "interrupted with {done} of {total} runs done; they are in {}/runs.csv — continue with --resume",
        dir.display()
    )]
    Interrupted {
        /// Runs done.
        done: usize,
        /// Runs in this folder's share of the study.
        total: usize,
        /// The study folder.
        dir: PathBuf,
    },
    /// A run could not run on this machine (no graphics adapter): the study stops, and the run is
    /// not recorded as failed, so `--resume` runs it where it can.
    #[error(
        "the study stopped: run {point}/{seed} (point/seed) cannot run on this machine, which \
         every run would share — it is not recorded as failed; continue with --resume where it \
         can run"
    )]
    Environment {
        /// The point.
        point: usize,
        /// The seed.
        seed: u64,
        /// Why.
        #[source]
        source: Box<crate::run::RunError>,
    },
    /// `merge` without folders.
    #[error("merge: name at least one shard folder")]
    NothingToMerge,
}

/// An error and its causes on one line, `a: b: c`.
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(c) = source {
        s = format!("{s}: {c}");
        source = c.source();
    }
    s
}

pub(super) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    }
}
