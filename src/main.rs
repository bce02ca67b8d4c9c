//! The `skytrack` command line: `run` (closed-loop experiments) and `fit` (learn a target's
//! operator from a recorded track).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use skytrack::analytic::{AnalyticConfig, TargetClass, TrackerKind, run_analytic};
use skytrack::fit::{FitOptions, Track, fit_track};
use skytrack::frames::FrameKinds;
use skytrack::output::create_run_dir;
use skytrack::record::RunRecord;
use skytrack::scenario_run::FrameOptions;
use skytrack::{scenario, scenario_run};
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
}

#[derive(Args)]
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
    /// Frames per second of simulated time (default: one per control period).
    #[arg(long, requires = "frames")]
    frame_rate: Option<f64>,
    /// Graphics adapter: auto, vulkan, gl, or part of an adapter's name (e.g. llvmpipe).
    #[arg(long, env = "SKYTRACK_ADAPTER", default_value = "auto")]
    adapter: AdapterChoice,
    /// Target motion class (default cv).
    #[arg(long, value_enum)]
    class: Option<TargetClass>,
    /// Measurement noise variance σ² per axis, m² (default 1).
    #[arg(long)]
    noise_var: Option<f64>,
    /// Steps without measurement, e.g. `10-14,20` (inclusive step indices).
    #[arg(long, value_parser = parse_gaps)]
    gaps: Option<Gaps>,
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
    /// m: snapshots before the data-guided law takes over (default 10).
    #[arg(long)]
    snapshots: Option<usize>,
    /// Forgetting factor ρ in (0, 1] (default 1).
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
    /// Kalman filter's acceleration noise spectral density, m²/s³ (default 0.5).
    #[arg(long)]
    kf_process_noise: Option<f64>,
    /// Trackers to compare (default all: lqr,kf,dg1,dg2).
    #[arg(long, value_enum, value_delimiter = ',')]
    trackers: Option<Vec<TrackerKind>>,
}

impl RunArgs {
    /// The analytic-only options that were given.
    fn analytic_options_given(&self) -> Vec<&'static str> {
        [
            ("--class", self.class.is_some()),
            ("--noise-var", self.noise_var.is_some()),
            ("--gaps", self.gaps.is_some()),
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
            ("--trackers", self.trackers.is_some()),
        ]
        .into_iter()
        .filter_map(|(name, given)| given.then_some(name))
        .collect()
    }
}

#[derive(Clone)]
struct Gaps(Vec<(usize, usize)>);

fn parse_gaps(s: &str) -> Result<Gaps, String> {
    s.split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .map(|part| {
            let num = |x: &str| {
                x.trim()
                    .parse::<usize>()
                    .map_err(|_| format!("`{part}`: expected a step index or a range like 10-14"))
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

fn main() -> ExitCode {
    ensure_runtime_dir();
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Run(args)) => run(*args),
        Some(Command::Fit(args)) => fit(args),
        None => run_scenario_file(
            None,
            None,
            Path::new("out"),
            None,
            AdapterChoice::from_env(),
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: RunArgs) -> Result<()> {
    if !args.analytic {
        let given = args.analytic_options_given();
        if !given.is_empty() {
            bail!(
                "{} only apply to the analytic loop (`--analytic`); a scenario sets these in its file",
                given.join(", ")
            );
        }
        return run_scenario_file(
            args.scenario.as_deref(),
            args.seed,
            &args.out,
            args.frames.map(|kinds| (kinds, args.frame_rate)),
            args.adapter.clone(),
        );
    }
    let d = AnalyticConfig::default();
    let (max_accel, max_speed) = if args.unsaturated {
        (f64::INFINITY, f64::INFINITY)
    } else {
        (
            args.max_accel.unwrap_or(d.max_accel_mps2),
            args.max_speed.unwrap_or(d.max_speed_mps),
        )
    };
    let config = AnalyticConfig {
        class: args.class.unwrap_or(d.class),
        ts_s: args.ts.unwrap_or(d.ts_s),
        duration_s: args.duration.unwrap_or(d.duration_s),
        altitude_m: args.altitude.unwrap_or(d.altitude_m),
        fov_half_angle_deg: args.fov_half_angle_deg.unwrap_or(d.fov_half_angle_deg),
        noise_var_m2: args.noise_var.unwrap_or(d.noise_var_m2),
        gaps: args.gaps.map(|g| g.0).unwrap_or_default(),
        seed: args.seed.unwrap_or(d.seed),
        snapshots: args.snapshots.unwrap_or(d.snapshots),
        rho: args.rho.unwrap_or(d.rho),
        stable: args.stable,
        noise_correction: !args.no_noise_correction,
        affine: args.affine,
        beta: args.beta.unwrap_or(d.beta),
        max_accel_mps2: max_accel,
        max_speed_mps: max_speed,
        target_max_speed_mps: args.target_max_speed.unwrap_or(d.target_max_speed_mps),
        kf_process_noise: args.kf_process_noise.unwrap_or(d.kf_process_noise),
        trackers: args.trackers.unwrap_or(d.trackers.clone()),
        ..d
    };
    let result = run_analytic(&config)?;
    let stem = format!("analytic-{}-seed{}", config.class.name(), config.seed);
    let dir = create_run_dir(&args.out, &stem)
        .with_context(|| format!("creating a run folder under {}", args.out.display()))?;
    let files = result.write(&dir)?;
    print_outputs(&result.record, &dir, &files);
    Ok(())
}

fn run_scenario_file(
    path: Option<&Path>,
    seed: Option<u64>,
    out: &Path,
    frames: Option<(FrameKinds, Option<f64>)>,
    adapter: AdapterChoice,
) -> Result<()> {
    let mut loaded = match path {
        Some(p) => scenario::load_file(p)?,
        None => scenario::load(
            scenario::DEFAULT_SCENARIO_NAME,
            scenario::DEFAULT_SCENARIO,
            Path::new("."),
        )?,
    };
    if let Some(seed) = seed {
        loaded.scenario.seed = seed;
    }
    let stem = match path.and_then(|p| p.file_stem()) {
        Some(s) => s.to_string_lossy().into_owned(),
        None => "default".into(),
    };
    eprintln!(
        "running {} ({} scene, {} s, {} UAV(s) × {} tracker(s))",
        loaded.source_name,
        loaded.scene.name,
        loaded.scenario.duration_s,
        loaded.scenario.uavs.len(),
        loaded.scenario.trackers.len()
    );
    let dir = create_run_dir(out, &format!("{stem}-seed{}", loaded.scenario.seed))
        .with_context(|| format!("creating a run folder under {}", out.display()))?;
    let frames = frames.map(|(kinds, rate_hz)| FrameOptions {
        dir: dir.join("frames"),
        kinds,
        rate_hz,
    });
    let mut last_tenth = 0;
    let started = std::time::Instant::now();
    let result = scenario_run::run_scenario(&loaded, &adapter, frames, |k: usize, n: usize| {
        let tenth = k * 10 / n.max(1);
        if tenth > last_tenth {
            last_tenth = tenth;
            eprintln!("  step {k}/{n}");
        }
    })?;
    let seconds = started.elapsed().as_secs_f64();
    if let Some(a) = &result.adapter {
        eprintln!(
            "rendered {} image(s) on {} ({}) in a {:.2} s run ({:.0} images/s end to end); {} frame file(s) written",
            result.images_rendered,
            a.name,
            a.backend,
            seconds,
            result.images_rendered as f64 / seconds.max(1e-9),
            result.frames_written
        );
    }
    let files = result.write(&dir)?;
    print_outputs(&result.record, &dir, &files);
    Ok(())
}

/// The results table and where the files went.
fn print_outputs(record: &RunRecord, dir: &Path, files: &[PathBuf]) {
    println!("{}", record.table());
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

fn fit(args: FitArgs) -> Result<()> {
    let name = args.track.display().to_string();
    let text = std::fs::read_to_string(&args.track).with_context(|| format!("reading {name}"))?;
    let track = Track::parse(&text, &name)?;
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
    )?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", report.text());
    }
    Ok(())
}
