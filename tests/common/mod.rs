//! Helpers shared by the end-to-end tests: fresh temporary folders, running the CLI, and reading
//! what a run wrote. (Each test crate uses a subset, hence the dead-code allowance.)
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// The repository root.
pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// A fresh, empty folder for one test.
pub fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skytrack-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `skytrack` with `args` in `cwd`.
pub fn skytrack_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_skytrack"))
        .current_dir(cwd)
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The run folder a successful run reports (absolute).
pub fn run_dir(cwd: &Path, out: &Output) -> PathBuf {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    cwd.join(
        stdout
            .lines()
            .find_map(|l| l.strip_prefix("outputs in "))
            .expect("the run says where its files are")
            .trim_end_matches(':'),
    )
}

/// Runs `skytrack` in `cwd` and returns its run folder.
pub fn run(cwd: &Path, args: &[&str]) -> PathBuf {
    run_dir(cwd, &skytrack_in(cwd, args))
}

/// The run's summary.json.
pub fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The run's steps.csv as a header and rows of fields.
pub fn steps(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let csv = std::fs::read_to_string(dir.join("steps.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    (
        header,
        lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect(),
    )
}
