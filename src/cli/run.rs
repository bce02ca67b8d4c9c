//! `skytrack run`: a scenario in the physics world (the embedded default without a file), or
//! the analytic loop (`--analytic`, its Table 3.1 defaults or a spec file), edited by `--set`;
//! the run folder's life, and the table it prints.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use skytrack::config::{self, ConfigError, Document, KeyPath, Origin, Override, clip};
use skytrack::output::frames::FrameWriter;
use skytrack::output::{RunFolder, RunOf, table::table};
use skytrack::run::record::LearnerOutcome;
use skytrack::run::summary::TrackerSummary;
use skytrack::run::{Budget, Cost, FrameKinds, FrameRequest, RunError, RunOptions, RunRecord};
use skytrack::scenario::analytic::{self, ANALYTIC_DEFAULTS_NAME};
use skytrack::scenario::{self, TargetClass, TrackerKind};
use skytrack_render::AdapterChoice;

use super::failure::{Failure, refused};
use super::limits::BudgetArgs;
use super::progress;
use super::signals::Signals;

/// Run a closed-loop tracking experiment (a scenario, or `--analytic`) and write steps.csv,
/// summary.json and plots.
#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct RunArgs {
    /// Scenario file (TOML); without one, the embedded default scenario runs.
    scenario: Option<PathBuf>,
    /// The analytic closed loop instead of a scenario (no physics world; truth + Gaussian noise
    /// with an optional gap mask): its Table 3.1 defaults, or an analytic spec file.
    #[arg(long, num_args = 0..=1, value_name = "FILE.toml", conflicts_with = "scenario")]
    analytic: Option<Option<PathBuf>>,
    /// Set a value by key path, as the file would (repeatable; later ones win):
    /// `--set uavs[0].altitude_m=70`, `--set tracking.rho=0.9`, `--set 'trackers=["lqr","dg2"]'`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// The run's seed (default: the file's `seed`, or 1).
    #[arg(long)]
    seed: Option<u64>,
    /// Trackers to compare, e.g. `lqr,kf,dg2` (lqr, kf, imm, dg1, dg2, dg2-line8, qlearning,
    /// qlearning-ez, dg2-team); the same as `--set trackers=[…]`.
    #[arg(long, value_delimiter = ',')]
    trackers: Option<Vec<TrackerKind>>,
    /// Simulated time, s; the same as `--set duration_s=…`.
    #[arg(long)]
    duration: Option<f64>,
    /// Analytic: target motion class (cv, linear, nonlinear, aggressive, spiral).
    #[arg(long)]
    class: Option<TargetClass>,
    /// Analytic: measurement noise variance σ² per axis, m².
    #[arg(long)]
    noise_var: Option<f64>,
    /// Analytic: steps without measurement, e.g. `10-14,20` (inclusive step indices).
    #[arg(long, value_parser = parse_gaps)]
    gaps: Option<Gaps>,
    /// Output folder; each run gets its own sub-folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Save each UAV's camera frames as frames/uav{j}/{k:06}.png; `--frames ids` also saves the
    /// per-object id images (16-bit PNG) under frames/uav{j}/ids/; `--frames depth` also saves
    /// those and the depth along the optical axis (m, 32-bit float TIFF) under
    /// frames/uav{j}/depth/.
    #[arg(long, num_args = 0..=1, default_missing_value = "colour", conflicts_with = "analytic")]
    frames: Option<FrameKinds>,
    /// Frames per second of simulated time, in (0, 1000] (default: one per control period).
    #[arg(long, requires = "frames")]
    frame_rate: Option<f64>,
    /// Graphics adapter: auto, vulkan, gl, or part of an adapter's name (e.g. llvmpipe).
    #[arg(long, env = "SKYTRACK_ADAPTER", default_value = "auto")]
    adapter: AdapterChoice,
    #[command(flatten)]
    budget: BudgetArgs,
}

/// The analytic options that went away, and how `--set` spells them now.
pub const REMOVED_FLAGS: [(&str, &str); 34] = [
    ("--ts", "--set ts_s=…"),
    ("--altitude", "--set altitude_m=…"),
    ("--fov-half-angle-deg", "--set fov_half_angle_deg=…"),
    ("--fov-gating", "--set fov_gating=true"),
    ("--snapshots", "--set tracking.snapshots=…"),
    ("--rho", "--set tracking.rho=…"),
    ("--beta", "--set tracking.beta=…"),
    ("--stable", "--set tracking.stable=true"),
    (
        "--no-noise-correction",
        "--set tracking.noise_correction=false",
    ),
    (
        "--affine",
        "--set tracking.affine=true (with tracking.snapshots ≥ 4)",
    ),
    ("--max-accel", "--set max_accel_mps2=…"),
    ("--max-speed", "--set max_speed_mps=…"),
    (
        "--unsaturated",
        "--set max_accel_mps2=inf --set max_speed_mps=inf",
    ),
    ("--target-max-speed", "--set target_max_speed_mps=…"),
    ("--kf-process-noise", "--set tracking.kf_process_noise=…"),
    ("--qlearning-samples", "--set tracking.qlearning_samples=…"),
    (
        "--qlearning-allow-underdetermined",
        "--set tracking.qlearning_allow_underdetermined=true",
    ),
    (
        "--qlearning-estimator",
        "--set tracking.qlearning_estimator=rls|lstd",
    ),
    (
        "--qlearning-rls-scale",
        "--set tracking.qlearning_rls_scale=…",
    ),
    (
        "--qlearning-exploration-std",
        "--set tracking.qlearning_exploration_std=…",
    ),
    (
        "--qlearning-discount",
        "--set tracking.qlearning_discount=…",
    ),
    (
        "--qlearning-settle-steps",
        "--set tracking.qlearning_settle_steps=…",
    ),
    (
        "--qlearning-reference-noise",
        "--set tracking.qlearning_reference_noise=…",
    ),
    ("--team-noise-var", "--set team_noise_var_m2=[1, 4, 9]"),
    ("--team-gap-share", "--set team_gap_share=…"),
    (
        "--consensus-method",
        "--set consensus.method=average|static|dynamic|edge",
    ),
    (
        "--consensus-fusion",
        "--set consensus.fusion=operators|data",
    ),
    (
        "--consensus-graph",
        "--set consensus.graph=path|ring|complete|star",
    ),
    ("--consensus-horizon", "--set consensus.horizon_steps=…"),
    ("--consensus-hold", "--set consensus.hold=true"),
    ("--uav-start", "--set uav_start=[DX, DY, VX, VY]"),
    ("--q-diag", "--set tracking.q_diag=[QX, QY, QVX, QVY]"),
    ("--r-diag", "--set tracking.r_diag=[RX, RY]"),
    ("--world-offset", "--set world_offset_m=[DX, DY]"),
];

/// A removed option of `skytrack run` among the command line `args`, with its `--set`
/// spelling (checked before clap, which would only say the option is unknown).
pub fn removed_flag(args: &[String]) -> Option<String> {
    if args.get(1).map(String::as_str) != Some("run") {
        return None;
    }
    args.iter().skip(2).find_map(|a| {
        let flag = a.split('=').next().unwrap_or(a);
        REMOVED_FLAGS
            .iter()
            .find(|(old, _)| *old == flag)
            .map(|(old, new)| format!("{old} is no longer an option of `skytrack run`: use {new}"))
    })
}

/// `--gaps`: inclusive step ranges.
#[derive(Clone)]
pub struct Gaps(Vec<(usize, usize)>);

fn parse_gaps(s: &str) -> Result<Gaps, String> {
    s.split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|part| {
            let num = |x: &str| {
                x.trim().parse::<usize>().map_err(|_| {
                    format!(
                        "`{}`: expected a step index or a range like 10-14",
                        clip(part)
                    )
                })
            };
            match part.split_once('-') {
                Some((a, b)) => Ok((num(a)?, num(b)?)),
                None => num(part).map(|k| (k, k)),
            }
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Gaps)
}

/// An override from a shorthand option.
fn shorthand(flag: &str, key: &str, value: impl serde::Serialize) -> Result<Override, Failure> {
    let value = toml::Value::try_from(value)
        .map_err(|e| refused(anyhow::anyhow!("{flag}: cannot be written as a value: {e}")))?;
    Ok(Override {
        key: KeyPath::root().key(key),
        value,
        origin: Origin::Argument(flag.to_string()),
    })
}

impl RunArgs {
    /// The analytic-only options that were given.
    fn analytic_options_given(&self) -> Vec<&'static str> {
        [
            ("--class", self.class.is_some()),
            ("--noise-var", self.noise_var.is_some()),
            ("--gaps", self.gaps.is_some()),
        ]
        .into_iter()
        .filter_map(|(name, given)| given.then_some(name))
        .collect()
    }

    /// The shorthand options as overrides, then every `--set`, in the order given.
    fn overrides(&self) -> Result<Vec<Override>, Failure> {
        let mut out = Vec::new();
        if let Some(t) = &self.trackers {
            out.push(shorthand("--trackers", "trackers", t)?);
        }
        if let Some(d) = self.duration {
            out.push(shorthand("--duration", "duration_s", d)?);
        }
        if let Some(c) = self.class {
            out.push(shorthand("--class", "class", c)?);
        }
        if let Some(v) = self.noise_var {
            out.push(shorthand("--noise-var", "noise_var_m2", v)?);
        }
        if let Some(g) = &self.gaps {
            out.push(shorthand("--gaps", "gaps", &g.0)?);
        }
        for s in &self.set {
            out.push(Override::parse_assignment(s).map_err(refused)?);
        }
        Ok(out)
    }

    fn budget(&self) -> Budget {
        self.budget.budget()
    }
}

/// `skytrack run`.
pub fn run(args: &RunArgs, signals: &Signals) -> Result<(), Failure> {
    if let Some(file) = &args.analytic {
        return run_analytic(args, file.as_deref(), signals);
    }
    let given = args.analytic_options_given();
    if !given.is_empty() {
        return Err(refused(anyhow::anyhow!(
            "{} only apply to the analytic loop (`--analytic`); a scenario sets these in its file \
             (or by --set)",
            given.join(", ")
        )));
    }
    run_scenario(args.scenario.as_deref(), args, signals)
}

/// Runs `body` in a fresh run folder: the folder becomes final when `body` succeeds, and is
/// left marked incomplete (or removed when empty) when it fails; returns the final folder and
/// the files written.
fn in_run_folder<T>(
    out: &Path,
    stem: &str,
    signals: &Signals,
    body: impl FnOnce(&Path) -> Result<T, Failure>,
) -> Result<(PathBuf, T), Failure> {
    let folder = RunFolder::create(out, stem)
        .with_context(|| format!("creating a run folder under {}", out.display()))?;
    match body(folder.path()) {
        Ok(value) => Ok((folder.complete()?, value)),
        Err(mut f) => {
            if f.error
                .downcast_ref::<RunError>()
                .is_some_and(|e| matches!(e, RunError::Interrupted { .. }))
            {
                f.code = signals.exit_code();
            }
            if let Some(kept) = folder.abandon(&format!("{:#}", f.error)) {
                // One line: the cause, then where what was written is.
                f.error = anyhow::anyhow!(
                    "{:#}; what was written is in {} (marked incomplete)",
                    f.error,
                    kept.display()
                );
            }
            Err(f)
        }
    }
}

fn run_analytic(args: &RunArgs, file: Option<&Path>, signals: &Signals) -> Result<(), Failure> {
    let doc = match file {
        Some(path) => config::read_document(path).map_err(refused)?,
        None => Document::defaults(ANALYTIC_DEFAULTS_NAME),
    };
    let (mut setup, doc) =
        analytic::from_document_kept(doc, &args.overrides()?).map_err(refused)?;
    if let Some(seed) = args.seed {
        setup = setup.with_seed(seed);
    }
    let budget = args.budget();
    budget
        .check(&Cost::of_analytic(&setup))
        .map_err(|e| over_budget(&doc, e))?;
    let spec = &setup.spec;
    let stem = format!(
        "analytic-{}-seed{}",
        spec.class.name(),
        setup.streams.seed()
    );
    let (dir, (trackers, files)) = in_run_folder(&args.out, &stem, signals, |dir| {
        let options = RunOptions {
            budget,
            cancel: Some(std::sync::Arc::clone(&signals.cancel)),
            ..RunOptions::default()
        };
        let record = skytrack::run::analytic(&setup, &options)?;
        Ok(RunOf::Analytic(&setup).write(dir, &record)?)
    })?;
    print_outputs(&trackers, &dir, &files);
    Ok(())
}

/// The scenario of the file (or the embedded default) with `overrides`, and its document.
fn load_scenario(
    path: Option<&Path>,
    overrides: &[Override],
) -> Result<(scenario::Scenario, Document), ConfigError> {
    match path {
        Some(p) => scenario::from_document_kept(
            config::read_document(p)?,
            p.parent().unwrap_or(Path::new(".")),
            overrides,
        ),
        None => {
            scenario::from_document_kept(scenario::default_document()?, Path::new("."), overrides)
        }
    }
}

/// A budget refusal that also says where the values deciding the cost were set: the run's
/// length and period (and the physics step, for physics steps).
fn over_budget(doc: &Document, e: skytrack::run::BudgetError) -> Failure {
    let keys: &[&str] = if e.option == "max-physics-steps" {
        &["duration_s", "physics_dt_s"]
    } else {
        &["duration_s", "ts_s"]
    };
    let set: Vec<String> = keys
        .iter()
        .map(|k| match doc.table().get(*k) {
            Some(value) => format!("`{k} = {value}` ({})", doc.locate(&KeyPath::root().key(k))),
            None => format!("`{k}` at its default"),
        })
        .collect();
    refused(anyhow::Error::new(e).context(format!("the run as set: {}", set.join(", "))))
}

fn run_scenario(path: Option<&Path>, args: &RunArgs, signals: &Signals) -> Result<(), Failure> {
    let (mut s, doc) = load_scenario(path, &args.overrides()?).map_err(refused)?;
    if let Some(seed) = args.seed {
        s = s.with_seed(seed);
    }
    let budget = args.budget();
    let frames = args.frames.map(|kinds| (kinds, args.frame_rate));
    let cost = Cost::of_scenario(&s, frames).map_err(refused)?;
    budget.check(&cost).map_err(|e| over_budget(&doc, e))?;
    let stem = match path.and_then(|p| p.file_stem()) {
        Some(stem) => clip(&stem.to_string_lossy()),
        None => "default".into(),
    };
    eprintln!(
        "running {} ({} scene, {} s, {} UAV(s) × {} tracker(s))",
        s.source_name,
        s.scene.name,
        s.duration_s(),
        s.uavs.len(),
        s.trackers().len()
    );
    let started = std::time::Instant::now();
    let stem = format!("{stem}-seed{}", s.seed());
    let (dir, (trackers, files)) = in_run_folder(&args.out, &stem, signals, |dir| {
        let writer = args
            .frames
            .map(|_| std::sync::Arc::new(FrameWriter::new(&dir.join("frames"))));
        let options = RunOptions {
            adapter: args.adapter.clone(),
            frames: writer
                .clone()
                .zip(args.frames)
                .map(|(w, kinds)| FrameRequest {
                    kinds,
                    rate_hz: args.frame_rate,
                    sink: w,
                }),
            budget,
            progress: Some(progress::run_lines()),
            cancel: Some(std::sync::Arc::clone(&signals.cancel)),
            ..RunOptions::default()
        };
        let result = skytrack::run::scenario(&s, &options);
        // Every queued frame is written (or the writer's failure known) before going on.
        let written = writer.as_deref().map(FrameWriter::finish).transpose();
        let record = result?;
        let written = written.context("saving frames")?.unwrap_or(0);
        if written != record.frame_images {
            return Err(anyhow::anyhow!(
                "saving frames: {written} file(s) written of {} handed over",
                record.frame_images
            )
            .into());
        }
        report_rendering(&record, started.elapsed().as_secs_f64());
        Ok(RunOf::Scenario(&s).write(dir, &record)?)
    })?;
    print_outputs(&trackers, &dir, &files);
    Ok(())
}

/// The rendering throughput line on stderr.
fn report_rendering(record: &RunRecord, seconds: f64) {
    if let Some(a) = &record.adapter {
        eprintln!(
            "rendered {} image(s) on {} ({}) in a {:.2} s run ({:.0} images/s end to end); {} frame file(s) written",
            record.images_rendered,
            a.name,
            a.backend,
            seconds,
            record.images_rendered as f64 / seconds.max(1e-9),
            record.frame_images
        );
    }
}

/// What each Q-learning copy did.
fn print_learners(trackers: &[TrackerSummary]) {
    for t in trackers {
        let Some(q) = &t.qlearning else { continue };
        let outcome = match (q.status, q.divergence) {
            (_, Some(reason)) => format!(
                "diverged in interval {} ({reason}), back to K₁",
                q.iteration
            ),
            (LearnerOutcome::Learning, None) => {
                format!("still learning in interval {}", q.iteration)
            }
            (status, None) => format!("{status} after {} improvements", q.improvements),
        };
        let error = q
            .gain_error_after(usize::MAX)
            .map(|e| format!(", ‖K − K*‖/‖K*‖ = {e:.2e}"))
            .unwrap_or_default();
        let constant = if q.unknowns > q.parameters {
            " and LSTD-Q's constant"
        } else {
            ""
        };
        println!(
            "{}: p = {} parameters{constant}, N = {} samples per interval ({} used, {} dropped \
             for saturation); {outcome}{error}",
            t.name, q.parameters, q.samples_per_interval, q.samples_used, q.dropped_saturated
        );
        if q.few_samples {
            eprintln!(
                "warning: {}: N = {} is below twice the {} unknowns: under noise its estimates \
                 will be poor",
                t.name, q.samples_per_interval, q.unknowns
            );
        }
    }
}

/// The results table and where the files went.
fn print_outputs(trackers: &[TrackerSummary], dir: &Path, files: &[PathBuf]) {
    println!("{}", table(trackers));
    print_learners(trackers);
    println!("outputs in {}:", dir.display());
    for f in files {
        println!(
            "  {}",
            f.file_name()
                .map(|n| n.to_string_lossy())
                .unwrap_or_default()
        );
    }
}
