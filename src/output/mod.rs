//! Everything a run leaves on disk, made from its record: the run folder, `steps.csv`,
//! `summary.json`, the plots, the contact sheet and the image sequences.
//!
//! - [`RunFolder`]: a run writes into `NAME.incomplete/`, which becomes `NAME/` only once every
//!   file is written; a failed or interrupted run leaves `NAME.incomplete/` with `INCOMPLETE.txt`
//!   saying why (or nothing, if nothing was written);
//! - [`write_atomic`]: every file through a temporary file and a rename, the temporary removed on
//!   failure;
//! - [`steps_csv`], [`summary`], [`plot`], [`table`], [`frames`]: the files and the printed table;
//!   [`coco`], [`mot`]: a frame sequence's labels for detection (COCO) and tracking (MOTChallenge);
//! - [`report`]: `report.html`, the self-contained page of a run;
//! - [`outputs`]: [`RunOf`], a finished run's title, summary and files for either loop.

pub mod coco;
pub mod error;
pub mod files;
pub mod folder;
pub mod frames;
pub mod mot;
pub mod outputs;
pub mod plot;
pub mod report;
pub mod steps_csv;
pub mod summary;
pub mod table;

pub use error::{OutputError, PlotError};
pub use files::{encode_png, encode_rgb_png, write_atomic};
pub use folder::{INCOMPLETE_MARKER, INCOMPLETE_SUFFIX, RunFolder, write_run};
pub use outputs::RunOf;
