//! The closed loops, as library calls without side effects: [`scenario`] and [`analytic`] take a
//! validated input and [`RunOptions`] and return a [`RunRecord`]; [`scenario::ScenarioRun`] and
//! [`analytic::AnalyticRun`] are the same loops held open and stepped one period at a time. They write no files; saved
//! frames go to the [`FrameSink`] the caller passes, progress to its callback, and a raised
//! cancel flag stops a run between steps.
//!
//! - [`copy`]: [`UavCopy`], one UAV flown by one tracker, advanced one step at a time;
//! - [`any_tracker`]: [`AnyTracker`](any_tracker::AnyTracker), every kind behind the trait;
//! - [`external`]: trackers and detectors written outside skytrack, and how records name them;
//! - [`scenario`]: the physics-backed loop as a sequence of named stages, over the copies of
//!   [`fleet`]; its measuring stage in [`measure`], its filming stage in [`film`];
//! - [`analytic`]: the loop without a world;
//! - [`any_run`]: either loop behind one type, stepped as sense (measure step k) then act;
//! - [`commanded`]: copies flown by actions written from outside, step by step;
//! - [`record`], [`summary`]: what a run records and what that says;
//! - [`budget`]: the resource budget checked before a run starts;
//! - [`options`], [`frames`], [`error`]: how a run is asked for, what it hands over, how it fails;
//! - [`noise`]: the random draws both loops share;
//! - [`scene_render`], [`contact_sheet`]: the world as render input, and frames for a person.

pub mod analytic;
pub mod any_run;
pub mod any_tracker;
pub mod budget;
pub mod commanded;
pub mod contact_sheet;
pub mod copy;
pub mod error;
pub mod external;
pub mod film;
pub mod fleet;
pub mod frames;
pub mod measure;
pub mod noise;
pub mod options;
pub mod record;
pub mod scenario;
pub mod scene_render;
pub mod summary;

pub use analytic::analytic;
pub use any_run::{AnyRun, RunInput};
pub use budget::{Budget, BudgetError, Cost, FrameRateError};
pub use commanded::{Action, Actions, COMMANDED, CommandedFactory};
pub use copy::{CopyOf, UavCopy};
pub use error::{Diverged, RunError};
pub use external::{
    CopyInfo, ExternalDetection, ExternalDetector, ExternalFault, ExternalTracker, TrackerChoice,
    TrackerFactory, TrackerId,
};
pub use frames::{
    FrameKinds, FrameMeta, FrameRequest, FrameSink, MAX_FRAME_RATE_HZ, SinkError, TargetInFrame,
};
pub use options::RunOptions;
pub use record::{CopyRecord, GapReason, RunRecord, SensedStep, StepRecord};
pub use scenario::scenario;
