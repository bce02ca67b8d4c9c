//! Studies: one base run swept over axes × seeds, run in parallel, journalled so that nothing
//! finished is lost, sliced into shards for a cluster's scheduler and merged back, and summed up
//! with confidence intervals.
//!
//! - [`spec`]: the study file and the validated [`Plan`](spec::Plan) it becomes;
//! - [`execute`]: running a plan into a study folder ([`run_study`]), resuming, sharding;
//! - [`runs`]: `runs.csv`, one row per run and tracker copy;
//! - [`stats`]: Student-t intervals and paired differences (`study.json`);
//! - [`folder`]: a study folder's files, read back, finalised, and merged from shards;
//! - [`pins`]: the input files pinned by content in `plan.json`, and how two plans differ;
//! - [`figures`], [`report`]: a study's plots and `report.html`;
//! - [`error`]: why a study cannot go on ([`StudyError`]).
//!
//! A study folder holds `plan.json` (what the study is), `runs.csv` and `failed.csv` (the
//! journals), `shard.txt` for a shard, and once finished `study.json`, `timing.json`,
//! `plots/*.png` and `report.html`.

pub mod error;
pub mod execute;
pub mod figures;
pub mod folder;
pub mod pins;
pub mod report;
pub mod runs;
pub mod spec;
pub mod stats;

pub use error::StudyError;
pub use execute::{MAX_JOBS, Progress, Shard, StudyOptions, run_study};
pub use folder::{
    FAILED_CSV, PLAN_JSON, RUNS_CSV, SHARD_TXT, STUDY_JSON, StudyOutcome, TIMING_JSON, Timing,
    load, merge, plan_json,
};
