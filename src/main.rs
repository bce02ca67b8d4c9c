//! The `skytrack` binary: the command line of [`cli`] over the library.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    cli::signals::ensure_runtime_dir();
    let signals = cli::signals::Signals::install();
    let args: Vec<String> = std::env::args().collect();
    if let Some(message) = cli::run::removed_flag(&args) {
        eprintln!("error: {message}");
        return ExitCode::from(2);
    }
    let result = cli::dispatch(cli::Cli::parse(), &signals);
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}
