//! `skytrack`: the wiring of the simulator, the renderer, the vision and the controllers, as a
//! library behind the CLI. The module trees import one way, each only those above it here:
//!
//! - [`config`]: configuration as data — one [`config::KeyPath`] per value, documents edited by
//!   overrides, every error located where its value came from; [`streams`]: every seed
//!   derivation;
//! - [`scenario`]: scenario files and the analytic spec — each table's format, defaults and
//!   ranges, converted into the domain types a run takes;
//! - [`run`]: the closed loops as side-effect-free calls (`run::scenario`, `run::analytic`) that
//!   return a record;
//! - [`output`]: what a record becomes on disk — run folders, `steps.csv`, `summary.json`, plots,
//!   the contact sheet, image sequences;
//! - [`study`]: many runs as one experiment — sweeps × seeds, journalled, sharded, with
//!   confidence intervals, figures and a report;
//! - [`results`]: the results pages generated from study folders (`skytrack results`);
//! - [`fit`]: learning a target operator from a recorded track (`skytrack fit`);
//! - [`fuzzing`]: the parsers' fuzz entry points (`fuzz/`), replayed by `tests/fuzz_corpus.rs`.
//!
//! The conventions (frames, units, the method's choices, the studies' rules) are in
//! `docs/design.md`; the layout in `ARCHITECTURE.md`.

pub mod config;
pub mod fit;
pub mod fuzzing;
pub mod learn;
pub mod output;
pub mod results;
pub mod run;
pub mod scenario;
pub mod streams;
pub mod study;
