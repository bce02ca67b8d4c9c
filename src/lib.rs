//! `skytrack`: the wiring of the simulator, the renderer, the vision and the controllers, as a
//! library behind the CLI. Three module trees point one way, input → run → output:
//!
//! - [`scenario`]: scenario files and analytic options — format, defaults, reading with located
//!   errors, validation, and the domain types a run takes;
//! - [`run`]: the closed loops as side-effect-free calls (`run::scenario`, `run::analytic`) that
//!   return a record;
//! - [`output`]: what a record becomes on disk — run folders, `steps.csv`, `summary.json`, plots,
//!   the contact sheet, image sequences;
//!
//! [`study`], many runs as one experiment — sweeps × seeds, journalled, sharded, with confidence
//! intervals — [`results`], the results page generated from study folders (`skytrack
//! results`), and [`fit`], learning a target operator from a recorded track (`skytrack fit`).

pub mod config;
pub mod fit;
pub mod output;
pub mod results;
pub mod run;
pub mod scenario;
pub mod streams;
pub mod study;
