//! The `skytrack` command line: `run` (closed-loop experiments), `study` and `merge` (many
//! runs as one experiment), `results` (a results page from studies) and `fit` (learn a target's operator from a recorded track). Only the CLI lives here: parsing options, signals, the run
//! folder's life, progress lines and the exit code; everything else is the library's.
//!
//! Exit codes: 0 done; 1 the run failed (renderer, disk, …); 2 the input or an option was
//! refused (nothing was run or written); 130 interrupted by SIGINT; 143 by SIGTERM.

use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use skytrack::fit::{FitOptions, Track, fit_track};
use skytrack::output::frames::FrameWriter;
use skytrack::output::summary::{AnalyticSummary, ScenarioSummary};
use skytrack::output::{RunFolder, table::table, write_run};
use skytrack::run::summary::{TrackerSummary, summaries};
use skytrack::run::{Budget, Cost, FrameKinds, FrameRequest, RunError, RunOptions, RunRecord};
use skytrack::scenario::analytic::{AnalyticConfig, TargetClass};
use skytrack::scenario::{self, FusionSpec, GraphSpec, MethodSpec, QEstimatorSpec, TrackerKind};
use skytrack::study::{self, Progress, Shard, StudyError, StudyOptions, StudyOutcome};
use skytrack_render::AdapterChoice;

#[derive(Parser)]
#[command(
    name = "skytrack",
    version,
    about = "UAV target tracking: simulator and data-guided trackers"
)]
struct Cli {
    /// What to do; without a command, `run` on the embedded default scenario.
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a closed-loop tracking experiment (a scenario, or `--analytic`) and write
    /// steps.csv, summary.json and plots.
    Run(Box<RunArgs>),
    /// Learn a target's linear operator from a recorded track (CSV `t,x,y`).
    Fit(FitArgs),
    /// Run a study: a scenario or the analytic loop swept over axes × seeds, in parallel, into
    /// a study folder (runs.csv, study.json with 95 % intervals, plots, report.html).
    Study(StudyArgs),
    /// Combine the folders of a sharded study into the folder one machine would have written.
    Merge(MergeArgs),
    /// Generate a results page (Markdown) from finished study folders: tuning ranking,
    /// tables and one verdict per claim, every number read from the studies' runs.csv.
    Results(ResultsArgs),
}

#[derive(Args)]
struct ResultsArgs {
    /// The results file (TOML), e.g. assets/results/ch3.toml.
    spec: PathBuf,
    /// The folder holding one study folder per study the results file names.
    #[arg(long, default_value = "out")]
    studies: PathBuf,
    /// The page to write (default: print it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// First run every study the file names into --studies, finishing (--resume) those that
    /// are part done; a folder of another plan is refused.
    #[arg(long)]
    run: bool,
    /// Worker threads for --run (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
}

#[derive(Args)]
struct StudyArgs {
    /// The study file (TOML).
    spec: PathBuf,
    /// The study folder itself (made if missing; default out/<study file name>). A folder with
    /// anything in it is refused unless --resume.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only the I-th of N disjoint slices, 1 ≤ I ≤ N (for a Slurm job array:
    /// `--shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT`); `skytrack merge` combines them.
    #[arg(long)]
    shard: Option<Shard>,
    /// Continue the study in --out: the runs already in its runs.csv are skipped.
    #[arg(long)]
    resume: bool,
    /// Graphics adapter for rendered runs: auto, vulkan, gl, or part of an adapter's name.
    #[arg(long, env = "SKYTRACK_ADAPTER", default_value = "auto")]
    adapter: AdapterChoice,
    #[command(flatten)]
    budget: BudgetArgs,
}

#[derive(Args)]
struct MergeArgs {
    /// The shard folders of one study.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// The merged study folder (missing or empty).
    #[arg(long)]
    out: PathBuf,
}

/// Limits a run may not exceed (checked before it starts).
#[derive(Args, Clone)]
struct BudgetArgs {
    /// Most logged copy-steps (control steps × UAV copies).
    #[arg(long, default_value_t = Budget::default().copy_steps)]
    max_copy_steps: u64,
    /// Most physics steps.
    #[arg(long, default_value_t = Budget::default().physics_steps)]
    max_physics_steps: u64,
    /// Most rendered camera images (measurements and saved frames).
    #[arg(long, default_value_t = Budget::default().images)]
    max_images: u64,
    /// Most frame files saved.
    #[arg(long, default_value_t = Budget::default().frame_files)]
    max_frame_files: u64,
}

impl BudgetArgs {
    fn budget(&self) -> Budget {
        Budget {
            copy_steps: self.max_copy_steps,
            physics_steps: self.max_physics_steps,
            images: self.max_images,
            frame_files: self.max_frame_files,
        }
    }
}

#[derive(Parser)]
#[command(allow_negative_numbers = true)]
struct RunArgs {
    /// Scenario file (TOML); without one, the embedded default scenario runs.
    scenario: Option<PathBuf>,
    /// The analytic closed loop instead of a scenario: no physics world, truth + Gaussian noise
    /// with an optional gap mask. The options below the seed apply to it only.
    #[arg(long, conflicts_with = "scenario")]
    analytic: bool,
    /// Seed of the noise streams (default: the scenario's, or 1).
    #[arg(long)]
    seed: Option<u64>,
    /// Output folder; each run gets its own sub-folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Save each UAV's camera frames as frames/uav{j}/{k:06}.png; `--frames ids` also saves the
    /// per-object id images (16-bit PNG) under frames/uav{j}/ids/.
    #[arg(long, value_enum, num_args = 0..=1, default_missing_value = "colour", conflicts_with = "analytic")]
    frames: Option<FrameKinds>,
    /// Frames per second of simulated time, in (0, 1000] (default: one per control period).
    #[arg(long, requires = "frames")]
    frame_rate: Option<f64>,
    /// Graphics adapter: auto, vulkan, gl, or part of an adapter's name (e.g. llvmpipe).
    #[arg(long, env = "SKYTRACK_ADAPTER", default_value = "auto")]
    adapter: AdapterChoice,
    #[command(flatten)]
    budget: BudgetArgs,
    /// Target motion class (default cv).
    #[arg(long, value_enum)]
    class: Option<TargetClass>,
    /// Measurement noise variance σ² per axis, m² (default 1).
    #[arg(long)]
    noise_var: Option<f64>,
    /// Steps without measurement, e.g. `10-14,20` (inclusive step indices).
    #[arg(long, value_parser = parse_gaps)]
    gaps: Option<Gaps>,
    /// Measure only while the target is inside the camera footprint c(h) (default: every step).
    #[arg(long)]
    fov_gating: bool,
    /// Control period Ts, s (default 2).
    #[arg(long)]
    ts: Option<f64>,
    /// Simulated time, s (default 60).
    #[arg(long)]
    duration: Option<f64>,
    /// UAV altitude h, m (default 50).
    #[arg(long)]
    altitude: Option<f64>,
    /// Camera half-angle θ for c(h) = h tan θ, degrees (default 30).
    #[arg(long)]
    fov_half_angle_deg: Option<f64>,
    /// m: snapshots before the data-guided law takes over (default 3, tuned on training seeds;
    /// 4 with --affine, the least it allows).
    #[arg(long)]
    snapshots: Option<usize>,
    /// Forgetting factor ρ in (0, 1] (default 0.3, tuned on training seeds).
    #[arg(long)]
    rho: Option<f64>,
    /// β of Algorithm 1's threshold ε = β c(h) (default 0.2).
    #[arg(long)]
    beta: Option<f64>,
    /// Constrain the learned operator to spectral radius ≤ 1 (constraint generation, 3.9–3.13).
    #[arg(long)]
    stable: bool,
    /// Skip the noise-bias correction (3.8).
    #[arg(long)]
    no_noise_correction: bool,
    /// Learn on the affine observable [p; 1].
    #[arg(long)]
    affine: bool,
    /// UAV acceleration limit per axis ū, m/s² (default 5).
    #[arg(long)]
    max_accel: Option<f64>,
    /// UAV speed limit v̄_a, m/s (default 10).
    #[arg(long)]
    max_speed: Option<f64>,
    /// No UAV acceleration or speed limit (the dissertation's unconstrained model).
    #[arg(long, conflicts_with_all = ["max_accel", "max_speed"])]
    unsaturated: bool,
    /// Target speed limit v̄_t, m/s (default 8).
    #[arg(long)]
    target_max_speed: Option<f64>,
    /// Kalman filter's acceleration noise spectral density, m²/s³ (default 2, tuned on training
    /// seeds).
    #[arg(long)]
    kf_process_noise: Option<f64>,
    /// Q-learning: N, samples per estimation interval (default 80; at least the Q-function's
    /// parameters, 21 for qlearning and 36 for qlearning-ez).
    #[arg(long)]
    qlearning_samples: Option<usize>,
    /// Q-learning: run with N below the parameter count anyway, to see it fail.
    #[arg(long)]
    qlearning_allow_underdetermined: bool,
    /// Q-learning: interval estimator, rls (4.12, as printed) or lstd (LSTD-Q, unbiased under
    /// noise) (default lstd).
    #[arg(long, value_enum)]
    qlearning_estimator: Option<QEstimatorSpec>,
    /// Q-learning: β of S₀ = β I (default 1e6).
    #[arg(long)]
    qlearning_rls_scale: Option<f64>,
    /// Q-learning: exploration σ_e per input, divided by √j, m/s² (default 1).
    #[arg(long)]
    qlearning_exploration_std: Option<f64>,
    /// Q-learning: discount factor γ in (0, 1] (default 0.99).
    #[arg(long)]
    qlearning_discount: Option<f64>,
    /// Q-learning: steps with a reference before the learner takes samples (default 10).
    #[arg(long)]
    qlearning_settle_steps: Option<usize>,
    /// Q-learning: the reference Kalman filter's acceleration noise spectral density, m²/s³
    /// (default 1e-8: a constant-velocity target).
    #[arg(long)]
    qlearning_reference_noise: Option<f64>,
    /// A team: one UAV per σ² (m²), e.g. `1,4,9`; every UAV flies every tracker and the
    /// `dg2-team` copies agree on the target model.
    #[arg(long, value_delimiter = ',', value_name = "S2,…")]
    team_noise_var: Option<Vec<f64>>,
    /// Share of steps each team UAV misses, independently per UAV and step (default 0).
    #[arg(long)]
    team_gap_share: Option<f64>,
    /// How the team agrees: average (5.4), static, dynamic (5.9), edge (default average).
    #[arg(long, value_enum)]
    consensus_method: Option<MethodSpec>,
    /// What the team agrees on: operators or data (the DMD sums) (default operators).
    #[arg(long, value_enum)]
    consensus_fusion: Option<FusionSpec>,
    /// The team's graph: path, ring, complete, star (default path).
    #[arg(long, value_enum)]
    consensus_graph: Option<GraphSpec>,
    /// N_h: an exchange every this many steps (default 1).
    #[arg(long)]
    consensus_horizon: Option<usize>,
    /// Hold the agreed law between exchanges instead of refining it.
    #[arg(long)]
    consensus_hold: bool,
    /// Trackers to compare (default lqr,kf,imm,dg1,dg2; also dg2-line8, qlearning,
    /// qlearning-ez, dg2-team).
    #[arg(long, value_enum, value_delimiter = ',')]
    trackers: Option<Vec<TrackerKind>>,
    /// UAV start relative to the target's start, `DX,DY,VX,VY` in m and m/s (default
    /// 0,-15,0,0: the target inside the camera footprint at t = 0).
    #[arg(long, value_parser = parse_array::<4>, value_name = "DX,DY,VX,VY")]
    uav_start: Option<[f64; 4]>,
    /// Diagonal of the state weight Q, `QX,QY,QVX,QVY` (default 1,1,0.1,0.1).
    #[arg(long, value_parser = parse_array::<4>, value_name = "QX,QY,QVX,QVY")]
    q_diag: Option<[f64; 4]>,
    /// Diagonal of the input weight R, `RX,RY` (default 0.5,0.5).
    #[arg(long, value_parser = parse_array::<2>, value_name = "RX,RY")]
    r_diag: Option<[f64; 2]>,
    /// Translate the whole world (target and UAV) by `DX,DY` m: shows which trackers depend on
    /// where the origin is.
    #[arg(long, value_parser = parse_array::<2>, value_name = "DX,DY")]
    world_offset: Option<[f64; 2]>,
}

impl RunArgs {
    /// The analytic-only options that were given.
    fn analytic_options_given(&self) -> Vec<&'static str> {
        [
            ("--class", self.class.is_some()),
            ("--noise-var", self.noise_var.is_some()),
            ("--gaps", self.gaps.is_some()),
            ("--fov-gating", self.fov_gating),
            ("--ts", self.ts.is_some()),
            ("--duration", self.duration.is_some()),
            ("--altitude", self.altitude.is_some()),
            ("--fov-half-angle-deg", self.fov_half_angle_deg.is_some()),
            ("--snapshots", self.snapshots.is_some()),
            ("--rho", self.rho.is_some()),
            ("--beta", self.beta.is_some()),
            ("--stable", self.stable),
            ("--no-noise-correction", self.no_noise_correction),
            ("--affine", self.affine),
            ("--max-accel", self.max_accel.is_some()),
            ("--max-speed", self.max_speed.is_some()),
            ("--unsaturated", self.unsaturated),
            ("--target-max-speed", self.target_max_speed.is_some()),
            ("--kf-process-noise", self.kf_process_noise.is_some()),
            ("--qlearning-samples", self.qlearning_samples.is_some()),
            (
                "--qlearning-allow-underdetermined",
                self.qlearning_allow_underdetermined,
            ),
            ("--qlearning-estimator", self.qlearning_estimator.is_some()),
            ("--qlearning-rls-scale", self.qlearning_rls_scale.is_some()),
            (
                "--qlearning-exploration-std",
                self.qlearning_exploration_std.is_some(),
            ),
            ("--qlearning-discount", self.qlearning_discount.is_some()),
            (
                "--qlearning-settle-steps",
                self.qlearning_settle_steps.is_some(),
            ),
            (
                "--qlearning-reference-noise",
                self.qlearning_reference_noise.is_some(),
            ),
            ("--trackers", self.trackers.is_some()),
            ("--team-noise-var", self.team_noise_var.is_some()),
            ("--team-gap-share", self.team_gap_share.is_some()),
            ("--consensus-method", self.consensus_method.is_some()),
            ("--consensus-fusion", self.consensus_fusion.is_some()),
            ("--consensus-graph", self.consensus_graph.is_some()),
            ("--consensus-horizon", self.consensus_horizon.is_some()),
            ("--consensus-hold", self.consensus_hold),
            ("--uav-start", self.uav_start.is_some()),
            ("--q-diag", self.q_diag.is_some()),
            ("--r-diag", self.r_diag.is_some()),
            ("--world-offset", self.world_offset.is_some()),
        ]
        .into_iter()
        .filter_map(|(name, given)| given.then_some(name))
        .collect()
    }

    /// The analytic configuration: the defaults with the options given.
    fn analytic_config(&self) -> AnalyticConfig {
        let d = AnalyticConfig::default();
        let (max_accel, max_speed) = if self.unsaturated {
            (f64::INFINITY, f64::INFINITY)
        } else {
            (
                self.max_accel.unwrap_or(d.max_accel_mps2),
                self.max_speed.unwrap_or(d.max_speed_mps),
            )
        };
        AnalyticConfig {
            class: self.class.unwrap_or(d.class),
            ts_s: self.ts.unwrap_or(d.ts_s),
            duration_s: self.duration.unwrap_or(d.duration_s),
            altitude_m: self.altitude.unwrap_or(d.altitude_m),
            fov_half_angle_deg: self.fov_half_angle_deg.unwrap_or(d.fov_half_angle_deg),
            noise_var_m2: self.noise_var.unwrap_or(d.noise_var_m2),
            gaps: self.gaps.clone().map(|g| g.0).unwrap_or_default(),
            fov_gating: self.fov_gating,
            seed: self.seed.unwrap_or(d.seed),
            // The affine observable needs m ≥ 4: with --affine alone, the least it allows.
            snapshots: self.snapshots.unwrap_or(if self.affine {
                d.snapshots.max(4)
            } else {
                d.snapshots
            }),
            rho: self.rho.unwrap_or(d.rho),
            stable: self.stable,
            noise_correction: !self.no_noise_correction,
            affine: self.affine,
            beta: self.beta.unwrap_or(d.beta),
            max_accel_mps2: max_accel,
            max_speed_mps: max_speed,
            target_max_speed_mps: self.target_max_speed.unwrap_or(d.target_max_speed_mps),
            kf_process_noise: self.kf_process_noise.unwrap_or(d.kf_process_noise),
            qlearning_samples: self.qlearning_samples.unwrap_or(d.qlearning_samples),
            qlearning_allow_underdetermined: self.qlearning_allow_underdetermined,
            qlearning_estimator: self.qlearning_estimator.unwrap_or(d.qlearning_estimator),
            qlearning_rls_scale: self.qlearning_rls_scale.unwrap_or(d.qlearning_rls_scale),
            qlearning_exploration_std: self
                .qlearning_exploration_std
                .unwrap_or(d.qlearning_exploration_std),
            qlearning_discount: self.qlearning_discount.unwrap_or(d.qlearning_discount),
            qlearning_settle_steps: self
                .qlearning_settle_steps
                .unwrap_or(d.qlearning_settle_steps),
            qlearning_reference_noise: self
                .qlearning_reference_noise
                .unwrap_or(d.qlearning_reference_noise),
            trackers: self.trackers.clone().unwrap_or(d.trackers.clone()),
            team_noise_var_m2: self.team_noise_var.clone().unwrap_or_default(),
            team_gap_share: self.team_gap_share.unwrap_or(d.team_gap_share),
            consensus: scenario::ConsensusSpec {
                method: self.consensus_method.unwrap_or(d.consensus.method),
                fusion: self.consensus_fusion.unwrap_or(d.consensus.fusion),
                graph: self.consensus_graph.unwrap_or(d.consensus.graph),
                horizon_steps: self.consensus_horizon.unwrap_or(d.consensus.horizon_steps),
                hold: self.consensus_hold,
                ..d.consensus.clone()
            },
            uav_start: self.uav_start.unwrap_or(d.uav_start),
            q_diag: self.q_diag.unwrap_or(d.q_diag),
            r_diag: self.r_diag.unwrap_or(d.r_diag),
            world_offset_m: self.world_offset.unwrap_or(d.world_offset_m),
            ..d
        }
    }
}

/// `a,b,…` with exactly N finite numbers.
fn parse_array<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let values = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("`{}` is not a finite number", scenario::source::clip(x)))
        })
        .collect::<Result<Vec<_>, _>>()?;
    <[f64; N]>::try_from(values)
        .map_err(|v| format!("expected {N} comma-separated numbers, got {}", v.len()))
}

#[derive(Clone)]
struct Gaps(Vec<(usize, usize)>);

fn parse_gaps(s: &str) -> Result<Gaps, String> {
    s.split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|part| {
            let num = |x: &str| {
                x.trim().parse::<usize>().map_err(|_| {
                    format!(
                        "`{}`: expected a step index or a range like 10-14",
                        scenario::source::clip(part)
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

#[derive(Args)]
#[command(allow_negative_numbers = true)]
struct FitArgs {
    /// The track: CSV with header `t,x,y`; empty x,y is a missing measurement.
    track: PathBuf,
    /// Sampling period, s (default: the track's smallest time step).
    #[arg(long)]
    ts: Option<f64>,
    /// Forgetting factor ρ in (0, 1].
    #[arg(long, default_value_t = 1.0)]
    rho: f64,
    /// Batch initialisation on the first M pairs, then online rank-1 updates.
    #[arg(long, value_name = "M")]
    online: Option<usize>,
    /// Measurement noise variance σ², m², for the bias correction (3.8).
    #[arg(long, value_name = "S2")]
    noise_var: Option<f64>,
    /// Constrain the operator to spectral radius ≤ 1 (constraint generation).
    #[arg(long)]
    stable: bool,
    /// Fit on the affine observable [p; 1] (3×3 operator).
    #[arg(long)]
    affine: bool,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// Mesa's lavapipe warns on every start when XDG_RUNTIME_DIR is unset; point it at a private
/// folder of our own then.
fn ensure_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::DirBuilderExt;
        let dir = std::env::temp_dir().join("skytrack-runtime");
        let made = std::fs::DirBuilder::new().mode(0o700).create(&dir);
        if made.is_ok() || dir.is_dir() {
            // SAFETY: called first thing in main, before any other thread exists.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
        }
    }
}

/// SIGINT and SIGTERM raise `cancel` (the run stops before its next step) and record which
/// arrived; a second signal while `cancel` is raised ends the process at once.
struct Signals {
    cancel: Arc<AtomicBool>,
    term: Arc<AtomicBool>,
}

impl Signals {
    fn install() -> Self {
        use signal_hook::consts::{SIGINT, SIGTERM};
        use signal_hook::flag;
        let cancel = Arc::new(AtomicBool::new(false));
        let term = Arc::new(AtomicBool::new(false));
        for (signal, code) in [(SIGINT, 130), (SIGTERM, 143)] {
            // Registration fails only for forbidden signals; these two are allowed.
            let _ = flag::register_conditional_shutdown(signal, code, Arc::clone(&cancel));
            let _ = flag::register(signal, Arc::clone(&cancel));
        }
        let _ = flag::register(SIGTERM, Arc::clone(&term));
        Self { cancel, term }
    }

    fn exit_code(&self) -> u8 {
        if self.term.load(Ordering::Relaxed) {
            143
        } else {
            130
        }
    }
}

/// A failure and the exit code it gets.
struct Failure {
    error: anyhow::Error,
    code: u8,
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure {
            error: e.into(),
            code: 1,
        }
    }
}

/// The input or an option was refused: exit code 2.
fn refused(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        error: e.into(),
        code: 2,
    }
}

fn main() -> ExitCode {
    ensure_runtime_dir();
    let signals = Signals::install();
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Run(args)) => run(&args, &signals),
        Some(Command::Fit(args)) => fit(args),
        Some(Command::Study(args)) => run_study(&args, &signals),
        Some(Command::Merge(args)) => merge(&args),
        Some(Command::Results(args)) => results(&args, &signals),
        None => run_scenario(None, &RunArgs::parse_from(["run"]), &signals),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}

fn run(args: &RunArgs, signals: &Signals) -> Result<(), Failure> {
    if args.analytic {
        return run_analytic(args, signals);
    }
    let given = args.analytic_options_given();
    if !given.is_empty() {
        return Err(refused(anyhow::anyhow!(
            "{} only apply to the analytic loop (`--analytic`); a scenario sets these in its file",
            given.join(", ")
        )));
    }
    run_scenario(args.scenario.as_deref(), args, signals)
}

/// Progress on stderr: a line per tenth of the run.
fn progress_lines() -> impl Fn(usize, usize) {
    let last_tenth = Cell::new(0);
    move |k: usize, n: usize| {
        let tenth = k * 10 / n.max(1);
        if tenth > last_tenth.get() {
            last_tenth.set(tenth);
            eprintln!("  step {k}/{n}");
        }
    }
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

fn run_analytic(args: &RunArgs, signals: &Signals) -> Result<(), Failure> {
    let setup = args.analytic_config().setup().map_err(refused)?;
    let budget = args.budget.budget();
    budget.check(&Cost::of_analytic(&setup)).map_err(refused)?;
    let stem = format!(
        "analytic-{}-seed{}",
        setup.config.class.name(),
        setup.config.seed
    );
    let (dir, (trackers, files)) = in_run_folder(&args.out, &stem, signals, |dir| {
        let options = RunOptions {
            budget,
            cancel: Some(&signals.cancel),
            ..RunOptions::default()
        };
        let record = skytrack::run::analytic(&setup, &options)?;
        let title = format!(
            "{} target, σ² = {} m², seed {}",
            setup.config.class.name(),
            setup.config.noise_var_m2,
            setup.config.seed
        );
        let trackers = summaries(&record);
        let summary = AnalyticSummary::new(&setup, &record, &trackers);
        let files = write_run(dir, &record, &summary, &trackers, &title)?;
        Ok((trackers, files))
    })?;
    print_outputs(&trackers, &dir, &files);
    Ok(())
}

fn run_scenario(path: Option<&Path>, args: &RunArgs, signals: &Signals) -> Result<(), Failure> {
    let mut s = match path {
        Some(p) => scenario::load_file(p),
        None => scenario::load_default(),
    }
    .map_err(refused)?;
    if let Some(seed) = args.seed {
        s = s.with_seed(seed);
    }
    let budget = args.budget.budget();
    let frames = args.frames.map(|kinds| (kinds, args.frame_rate));
    Cost::of_scenario(&s, frames)
        .and_then(|cost| Ok(budget.check(&cost)?))
        .map_err(refused)?;
    let stem = match path.and_then(|p| p.file_stem()) {
        Some(stem) => scenario::source::clip(&stem.to_string_lossy()),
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
    let (dir, (trackers, files)) = in_run_folder(
        &args.out,
        &format!("{stem}-seed{}", s.seed()),
        signals,
        |dir| {
            let writer = args.frames.map(|_| FrameWriter::new(&dir.join("frames")));
            let progress = progress_lines();
            let options = RunOptions {
                adapter: args.adapter.clone(),
                frames: writer
                    .as_ref()
                    .zip(args.frames)
                    .map(|(w, kinds)| FrameRequest {
                        kinds,
                        rate_hz: args.frame_rate,
                        sink: w,
                    }),
                budget,
                progress: Some(&progress),
                cancel: Some(&signals.cancel),
            };
            let result = skytrack::run::scenario(&s, &options);
            // Every queued frame is written (or the writer's failure known) before going on.
            let written = writer.map(FrameWriter::finish).transpose();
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
            let gating: Vec<&str> = s.models().iter().map(|m| m.name()).collect();
            let title = format!(
                "{} scene, {} measurements, seed {}",
                s.scene.name,
                gating.join(" / "),
                s.seed()
            );
            let trackers = summaries(&record);
            let summary = ScenarioSummary::new(&s, &record, &trackers);
            let files = write_run(dir, &record, &summary, &trackers, &title)?;
            Ok((trackers, files))
        },
    )?;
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

/// The results table and where the files went.
fn print_outputs(trackers: &[TrackerSummary], dir: &Path, files: &[PathBuf]) {
    println!("{}", table(trackers));
    for t in trackers {
        let Some(q) = &t.qlearning else { continue };
        let outcome = match q.divergence {
            Some(reason) => format!(
                "diverged in interval {} ({reason}), back to K₁",
                q.iteration
            ),
            None if q.status == "learning" => format!("still learning in interval {}", q.iteration),
            None => format!("{} after {} improvements", q.status, q.improvements),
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

fn fit(args: FitArgs) -> Result<(), Failure> {
    let name = scenario::source::clip(&args.track.display().to_string());
    let track = Track::read(&args.track, &name).map_err(refused)?;
    let report = fit_track(
        &track,
        &name,
        &FitOptions {
            ts_s: args.ts,
            rho: args.rho,
            online: args.online,
            noise_var: args.noise_var,
            stable: args.stable,
            affine: args.affine,
        },
    )
    .map_err(refused)?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", report.text());
    }
    Ok(())
}

/// The exit code of a study error: 2 for what the user gave, 130/143 for a signal, else 1.
fn study_failure(e: StudyError, signals: &Signals) -> Failure {
    let code = match &e {
        StudyError::Spec(_)
        | StudyError::NotEmpty(_)
        | StudyError::DifferentStudy { .. }
        | StudyError::Overlap { .. }
        | StudyError::NothingToMerge => 2,
        StudyError::Interrupted { .. } => signals.exit_code(),
        _ => 1,
    };
    Failure {
        error: e.into(),
        code,
    }
}

/// Study progress on stderr: a bar with rate and ETA on a terminal, else a line per 5 %.
fn study_progress() -> Box<dyn Fn(Progress) + Sync> {
    use std::io::IsTerminal;
    use std::sync::Mutex;
    use std::sync::atomic::AtomicUsize;
    if std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::new(0);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs · {per_sec} · ETA {eta} {msg}",
        ) {
            bar.set_style(style);
        }
        return Box::new(move |p: Progress| {
            bar.set_length(p.total as u64);
            bar.set_position(p.done as u64);
            if p.failed > 0 {
                bar.set_message(format!("· {} failed", p.failed));
            }
            if p.done == p.total {
                bar.finish();
            }
        });
    }
    let last = AtomicUsize::new(usize::MAX);
    let start: Mutex<Option<(std::time::Instant, usize)>> = Mutex::new(None);
    Box::new(move |p: Progress| {
        let Ok(mut start) = start.lock() else { return };
        let (t0, done0) = *start.get_or_insert((std::time::Instant::now(), p.done));
        let bucket = p.done * 20 / p.total.max(1);
        if last.swap(bucket, Ordering::Relaxed) == bucket {
            return;
        }
        let rate = (p.done - done0) as f64 / t0.elapsed().as_secs_f64().max(1e-9);
        let eta = if rate > 0.0 {
            format!(", ETA {:.0} s", (p.total - p.done) as f64 / rate)
        } else {
            String::new()
        };
        eprintln!(
            "  runs {}/{} ({}%){}, {rate:.1} runs/s{eta}",
            p.done,
            p.total,
            p.done * 100 / p.total.max(1),
            if p.failed > 0 {
                format!(", {} failed", p.failed)
            } else {
                String::new()
            }
        );
    })
}

/// `--jobs`: at least one thread; default all cores.
fn worker_threads(jobs: Option<usize>) -> Result<usize, Failure> {
    match jobs {
        Some(0) => Err(refused(anyhow::anyhow!(
            "--jobs: expected at least 1 thread"
        ))),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

fn run_study(args: &StudyArgs, signals: &Signals) -> Result<(), Failure> {
    let budget = args.budget.budget();
    let plan = study::spec::load_file(&args.spec, &budget)
        .map_err(|e| study_failure(e.into(), signals))?;
    let jobs = worker_threads(args.jobs)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(args.spec.file_stem().unwrap_or_default()));
    let e = &plan.echo;
    eprintln!(
        "study {}: {} point(s) × {} seed(s) = {} runs{}, {jobs} thread(s), into {}",
        scenario::source::clip(&args.spec.display().to_string()),
        e.points.len(),
        e.seeds.len(),
        e.runs(),
        args.shard
            .map_or(String::new(), |s| format!(" (shard {s})")),
        out.display()
    );
    let progress = study_progress();
    let outcome = study::run_study(
        &plan,
        &out,
        &StudyOptions {
            jobs,
            shard: args.shard,
            resume: args.resume,
            adapter: args.adapter.clone(),
            budget,
            cancel: &signals.cancel,
            progress: &*progress,
        },
    )
    .map_err(|e| study_failure(e, signals))?;
    print_study(&outcome);
    Ok(())
}

fn merge(args: &MergeArgs) -> Result<(), Failure> {
    let outcome = study::merge(&args.shards, &args.out).map_err(|e| {
        let code = if matches!(e, StudyError::Io { .. } | StudyError::Output(_)) {
            1
        } else {
            2
        };
        Failure {
            error: e.into(),
            code,
        }
    })?;
    print_study(&outcome);
    Ok(())
}

fn results(args: &ResultsArgs, signals: &Signals) -> Result<(), Failure> {
    if args.run {
        let jobs = worker_threads(args.jobs)?;
        let files = skytrack::results::study_files(&args.spec).map_err(refused)?;
        for (name, file) in files {
            let budget = Budget::default();
            let plan = study::spec::load_file(&file, &budget)
                .map_err(|e| study_failure(e.into(), signals))?;
            let out = args.studies.join(&name);
            let resume = out.join(study::PLAN_JSON).exists();
            eprintln!(
                "study {name}: {} runs into {}{}",
                plan.echo.runs(),
                out.display(),
                if resume { " (resuming)" } else { "" }
            );
            let progress = study_progress();
            study::run_study(
                &plan,
                &out,
                &StudyOptions {
                    jobs,
                    shard: None,
                    resume,
                    adapter: AdapterChoice::Auto,
                    budget,
                    cancel: &signals.cancel,
                    progress: &*progress,
                },
            )
            .map_err(|e| study_failure(e, signals))?;
        }
    }
    let page = skytrack::results::generate(&args.spec, &args.studies).map_err(refused)?;
    match &args.out {
        Some(path) => {
            skytrack::output::write_atomic(path, page.as_bytes()).map_err(|e| Failure {
                error: e.into(),
                code: 1,
            })?;
            eprintln!("wrote {}", path.display());
        }
        None => print!("{page}"),
    }
    Ok(())
}

/// Mean d with its interval per point and copy, then where the files are.
fn print_study(outcome: &StudyOutcome) {
    let s = &outcome.stats;
    println!(
        "{:<6} {:<4} {:<14} {:<9} {:>4} {:>26} {:>26}",
        "point",
        "uav",
        "measurement",
        "tracker",
        "n",
        "mean d [m] (95% CI)",
        "Δ vs lqr [m] (95% CI)"
    );
    let ci = |iv: Option<&study::stats::Interval>| match iv {
        Some(study::stats::Interval {
            mean,
            ci95: Some([lo, hi]),
            ..
        }) => {
            format!("{mean:.2} [{lo:.2}, {hi:.2}]")
        }
        Some(iv) => format!("{:.2}", iv.mean),
        None => "-".into(),
    };
    for p in &s.points {
        for c in &p.copies {
            let m = c.metrics.get("mean_error_m");
            println!(
                "{:<6} {:<4} {:<14} {:<9} {:>4} {:>26} {:>26}",
                p.point,
                c.uav,
                c.measurement,
                c.tracker,
                m.map_or(0, |iv| iv.n),
                ci(m),
                ci(c.vs_baseline.as_ref().and_then(|v| v.get("mean_error_m")))
            );
        }
    }
    println!(
        "{} of {} runs done, {} failed; outputs in {}:",
        s.runs_done,
        s.runs_planned,
        s.runs_failed,
        outcome.dir.display()
    );
    for f in &outcome.files {
        if let Ok(rel) = f.strip_prefix(&outcome.dir) {
            println!("  {}", rel.display());
        }
    }
}
