//! The `skytrack` command line: `run` (closed-loop experiments) and `fit` (learn a target's
//! operator from a recorded track).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use skytrack::analytic::{AnalyticConfig, TargetClass, TrackerKind, run_analytic};
use skytrack::fit::{FitOptions, Track, fit_track};
use skytrack::output::create_run_dir;

#[derive(Parser)]
#[command(
    name = "skytrack",
    version,
    about = "UAV target tracking: simulator and data-guided trackers"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a closed-loop tracking experiment and write steps.csv, summary.json and plots.
    Run(RunArgs),
    /// Learn a target's linear operator from a recorded track (CSV `t,x,y`).
    Fit(FitArgs),
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
struct RunArgs {
    /// Analytic measurement mode: truth + Gaussian noise, no physics, no rendering.
    #[arg(long)]
    analytic: bool,
    /// Target motion class.
    #[arg(long, value_enum, default_value = "cv")]
    class: TargetClass,
    /// Measurement noise variance σ² per axis, m² (default 1).
    #[arg(long)]
    noise_var: Option<f64>,
    /// Steps without measurement, e.g. `10-14,20` (inclusive step indices).
    #[arg(long, value_parser = parse_gaps)]
    gaps: Option<Gaps>,
    /// Seed of the noise stream (default 1).
    #[arg(long)]
    seed: Option<u64>,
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
    /// Output folder; each run gets its own sub-folder.
    #[arg(long, default_value = "out")]
    out: PathBuf,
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run(args),
        Command::Fit(args) => fit(args),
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
        bail!(
            "scenario runs need the physics world, which is not built yet; \
             run the analytic closed loop with `skytrack run --analytic`"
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
        class: args.class,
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
    let stem = format!(
        "analytic-{}-seed{}",
        serde_json::to_value(config.class)?
            .as_str()
            .unwrap_or("run"),
        config.seed
    );
    let dir = create_run_dir(&args.out, &stem)
        .with_context(|| format!("creating a run folder under {}", args.out.display()))?;
    let files = result.write(&dir)?;
    println!("{}", result.table());
    println!("outputs in {}:", dir.display());
    for f in files {
        println!(
            "  {}",
            f.file_name()
                .map(|n| n.to_string_lossy())
                .unwrap_or_default()
        );
    }
    Ok(())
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
