//! A results page (`docs/results.md`) generated from study folders, never written by hand.
//!
//! A results file (TOML, e.g. `assets/results/ch3.toml`) names the studies, and says
//! what to compute from their `runs.csv`:
//!
//! - `[tuning]`: rank configurations (combinations of some keys) by the mean, over every cell
//!   of the other axes, of a tracker's metric divided by a baseline's in the same cell (or the
//!   metric itself, without a baseline), optionally among the configurations that meet a
//!   requirement in every cell — the rule that chose the defaults, applied to training seeds.
//!   The page says whether the shipped defaults are the winner.
//! - `[[tables]]`: a statistic of a metric per tracker (columns) and axis value (rows), one
//!   table per value of a split axis: the mean and 95 % interval, the count of a 0/1 metric
//!   ("k / n"), or the median.
//! - `[[claims]]`: one row per claim of the text: what the dissertation says, what was measured
//!   (a paired difference between two trackers or two settings — or its ratio to the second,
//!   `relative` — or one metric against zero or a threshold, optionally for one UAV) with n and
//!   its 95 % interval, and the verdict that follows from the interval
//!   alone: *reproduced*, *refuted*, or *not reproduced in this setting* (the interval straddles
//!   the claim's boundary).
//!
//! - `[[figures]]`: a study's plots, copied beside the page; `[[run_figures]]`: a plot of one
//!   analytic run the page makes itself (trajectories, which studies do not keep).
//!
//! Every number on the page comes from the rows read back; the page holds no clock or path, so
//! the same study folders always give the same bytes.

pub mod claim;
pub mod error;
pub mod page;
pub mod run_figures;
pub mod select;
pub mod spec;
pub mod table;
pub mod text;
pub mod tuning;

pub use error::ResultsError;
pub use page::{Page, generate};
pub use spec::study_files;
