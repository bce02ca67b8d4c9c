//! `skytrack`: the wiring of the simulator, the vision and the controllers, behind the CLI.
//!
//! - [`analytic`]: the analytic closed loop — a target from a motion class, noisy measurements
//!   with optional gaps, one UAV per tracker, every tracker on the same measurement stream;
//! - [`contact_sheet`]: a grid of rendered frames with the detections drawn on;
//! - [`fit`]: learning a target operator from a recorded track (`skytrack fit`);
//! - [`frames`]: image sequences — the world as render instances and a PNG writer thread;
//! - [`metrics`]: tracking-error statistics, gaps and the realised-cost ratio η;
//! - [`output`]: run directories and atomic file writes;
//! - [`plot`]: the PNG figures of a run;
//! - [`record`]: what a run records and the files made from it;
//! - [`scenario`]: scenario files (TOML) with located errors;
//! - [`scenario_run`]: the physics-backed closed loop of a scenario.

pub mod analytic;
pub mod contact_sheet;
pub mod fit;
pub mod frames;
pub mod metrics;
pub mod output;
pub mod plot;
pub mod record;
pub mod scenario;
pub mod scenario_run;
