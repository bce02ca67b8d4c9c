//! The limits a user sets on the command line: the run budget ([`BudgetArgs`]) and worker
//! threads.

use clap::Args;
use skytrack::run::Budget;
use skytrack::study::MAX_JOBS;

use super::failure::{Failure, refused};

/// Limits a run may not exceed (checked before it starts).
#[derive(Args, Clone)]
pub struct BudgetArgs {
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
    /// The limits given.
    pub fn budget(&self) -> Budget {
        Budget {
            copy_steps: self.max_copy_steps,
            physics_steps: self.max_physics_steps,
            images: self.max_images,
            frame_files: self.max_frame_files,
        }
    }
}

/// `--jobs`: 1 to [`MAX_JOBS`] threads; default all cores.
pub fn worker_threads(jobs: Option<usize>) -> Result<usize, Failure> {
    match jobs {
        Some(0) => Err(refused(anyhow::anyhow!(
            "--jobs: expected at least 1 thread"
        ))),
        Some(n) if n > MAX_JOBS => Err(refused(anyhow::anyhow!(
            "--jobs {n}: at most {MAX_JOBS} threads (this machine has {} cores; a study uses no \
             more threads than it has runs)",
            std::thread::available_parallelism().map_or(1, |c| c.get())
        ))),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}
