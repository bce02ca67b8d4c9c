//! `skytrack merge`: the shard folders of one study into the folder one machine would have
//! written.

use std::path::PathBuf;

use clap::Args;
use skytrack::study::{self, StudyError};

use super::failure::Failure;

/// Combine the folders of a sharded study into the folder one machine would have written.
#[derive(Args)]
pub struct MergeArgs {
    /// The shard folders of one study.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// The merged study folder (missing or empty).
    #[arg(long)]
    out: PathBuf,
}

/// Merges and prints the merged study's table.
pub fn run(args: &MergeArgs) -> Result<(), Failure> {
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
    super::study::print(&outcome);
    Ok(())
}
