//! [`ResultsError`]: why a results page could not be made.

use std::path::PathBuf;

use crate::config::ConfigError;
use crate::study::StudyError;

/// Why a results page could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// The results file itself.
    #[error(transparent)]
    File(#[from] ConfigError),
    /// A study folder it names.
    #[error("study `{name}` in {}", dir.display())]
    Study {
        /// The study's name in the results file.
        name: String,
        /// Its folder.
        dir: PathBuf,
        /// Why.
        #[source]
        source: Box<StudyError>,
    },
    /// A study folder made from another version of its study file (or with other defaults).
    #[error(
        "study `{name}`: {}/plan.json is not the plan of {} as it and its inputs stand now \
         ({what}): run the study again into an empty folder",
        dir.display(),
        file.display()
    )]
    Stale {
        /// The study's name.
        name: String,
        /// Its folder.
        dir: PathBuf,
        /// Its study file.
        file: PathBuf,
        /// What changed: the input file, or the first key that differs.
        what: String,
    },
    /// A study folder that lacks runs.
    #[error(
        "study `{name}`: {} holds {have} of its {want} runs — finish it with `skytrack study {} \
         --out {} --resume` (runs its failed.csv records run again only with --retry-failed)",
        dir.display(),
        file.display(),
        dir.display()
    )]
    Incomplete {
        /// The study's name.
        name: String,
        /// Its folder.
        dir: PathBuf,
        /// Its study file.
        file: PathBuf,
        /// Runs present.
        have: usize,
        /// Runs planned.
        want: usize,
    },
    /// A study folder with every run whose summary files were not all written.
    #[error(
        "study `{name}`: {} has every run but no study.json — its final writes did not finish \
         (a full disk?): finish it with `skytrack study {} --out {} --resume`",
        dir.display(),
        file.display(),
        dir.display()
    )]
    NotSummarised {
        /// The study's name.
        name: String,
        /// Its folder.
        dir: PathBuf,
        /// Its study file.
        file: PathBuf,
    },
    /// An entry that does not fit the studies (unknown study, axis, tracker or metric; no rows).
    #[error("{file}: {entry}: {message}")]
    Entry {
        /// The results file.
        file: String,
        /// Which entry (`claims[3]`, `tables[0]`, `tuning`).
        entry: String,
        /// What is wrong.
        message: String,
    },
}
