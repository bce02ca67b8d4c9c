//! `skytrack fit`: learn a target's linear operator from a recorded track.

use std::path::PathBuf;

use clap::Args;
use skytrack::config::clip;
use skytrack::fit::{FitOptions, Track, fit_track};

use super::failure::{Failure, refused};

/// Learn a target's linear operator from a recorded track (CSV `t,x,y`).
#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct FitArgs {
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

/// Fits the track and prints the report.
pub fn run(args: FitArgs) -> Result<(), Failure> {
    let name = clip(&args.track.display().to_string());
    let track = Track::read(&args.track, &name).map_err(refused)?;
    let options = FitOptions {
        ts_s: args.ts,
        rho: args.rho,
        online: args.online,
        noise_var: args.noise_var,
        stable: args.stable,
        affine: args.affine,
    };
    let report = fit_track(&track, &name, &options).map_err(refused)?;
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        println!("{}", report.text());
    }
    Ok(())
}
