//! Nothing changes for users except what is added: the shipped scenarios that render nothing,
//! the analytic loop and the cheap shipped studies write the very bytes of
//! `tests/golden/hashes.toml` — made by the version before configuration became data, and
//! re-made only where a later version changed an output on purpose (the file says which). The
//! analytic runs are given three ways that must agree: as an analytic spec file, as the same
//! values by `--set`, and — through the hashes — as the flags of that version.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test failure

mod common;

use std::path::{Path, PathBuf};

use common::{ROOT, run, temp_dir};

/// FNV-1a, 64 bits: the hash the golden table holds.
fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

fn golden() -> toml::Table {
    let text = std::fs::read_to_string(Path::new(ROOT).join("tests/golden/hashes.toml")).unwrap();
    toml::from_str(&text).unwrap()
}

/// `file` has the size and hash the golden table gives `entry.key`.
fn check(golden: &toml::Table, entry: &str, key: &str, file: &Path) {
    let bytes = std::fs::read(file).unwrap();
    let want = &golden[entry][key];
    assert_eq!(
        (bytes.len() as i64, fnv1a(&bytes)),
        (
            want["bytes"].as_integer().unwrap(),
            want["fnv1a"].as_str().unwrap().to_string()
        ),
        "{entry}.{key}: {} differs from the bytes the earlier version wrote",
        file.display()
    );
}

fn check_run(golden: &toml::Table, entry: &str, dir: &Path) {
    check(golden, entry, "steps_csv", &dir.join("steps.csv"));
    check(golden, entry, "summary_json", &dir.join("summary.json"));
}

/// The `--set` arguments that say what each golden analytic file says.
const ANALYTIC: [(&str, &[&str]); 4] = [
    ("analytic-defaults", &["--set", "tracking.snapshots=3"]),
    (
        "analytic-nonlinear",
        &[
            "--class",
            "nonlinear",
            "--noise-var",
            "4",
            "--set",
            "seed=7",
            "--trackers",
            "lqr,kf,dg2",
            "--set",
            "uav_start=[0, -20, 0, 0]",
            "--set",
            "world_offset_m=[100, 50]",
            "--set",
            "tracking.rho=0.9",
            "--set",
            "tracking.snapshots=5",
            "--set",
            "tracking.stable=true",
            "--set",
            "tracking.affine=true",
            "--set",
            "tracking.kf_process_noise=1",
        ],
    ),
    (
        "analytic-team",
        &[
            "--class",
            "cv",
            "--set",
            "team_noise_var_m2=[1, 4, 9]",
            "--set",
            "team_gap_share=0.3",
            "--trackers",
            "dg2,dg2-team",
            "--set",
            "max_speed_mps=20",
            "--set",
            "target_max_speed_mps=18",
            "--set",
            "consensus.method=edge",
            "--set",
            "tracking.snapshots=3",
        ],
    ),
    (
        "analytic-aggressive",
        &[
            "--class",
            "aggressive",
            "--gaps",
            "5-8,12",
            "--set",
            "fov_gating=true",
            "--set",
            "max_accel_mps2=inf",
            "--set",
            "max_speed_mps=inf",
            "--trackers",
            "lqr,qlearning",
            "--set",
            "ts_s=1",
            "--duration",
            "300",
            "--set",
            "tracking.snapshots=3",
        ],
    ),
];

#[test]
fn analytic_files_and_their_overrides_write_the_earlier_bytes() {
    let golden = golden();
    let dir = temp_dir("identity-analytic");
    for (entry, sets) in ANALYTIC {
        let file = Path::new(ROOT).join(format!("tests/golden/{entry}.toml"));
        let out = dir.join(entry);
        let o = out.to_str().unwrap();
        let from_file = run(
            &dir,
            &["run", "--analytic", file.to_str().unwrap(), "--out", o],
        );
        check_run(&golden, entry, &from_file);
        let mut args = vec!["run", "--analytic", "--out", o];
        args.extend_from_slice(sets);
        let from_sets = run(&dir, &args);
        check_run(&golden, entry, &from_sets);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn shipped_scenarios_without_rendering_write_the_earlier_bytes() {
    let golden = golden();
    let dir = temp_dir("identity-scenarios");
    for name in ["open-cv", "city-occlusion", "city-team"] {
        // summary.json names the scenario as given: relative to the repository, as the golden
        // run gave it.
        let file = format!("assets/scenarios/{name}.toml");
        let out: PathBuf = dir.join(name);
        let done = run(
            Path::new(ROOT),
            &["run", &file, "--out", out.to_str().unwrap()],
        );
        check_run(&golden, &format!("scenario-{name}"), &done);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cheap_shipped_studies_write_the_earlier_bytes() {
    let golden = golden();
    let dir = temp_dir("identity-studies");
    for name in ["analytic-noise", "table-3-1", "consensus-methods"] {
        let file = Path::new(ROOT).join(format!("assets/studies/{name}.toml"));
        let out = dir.join(name);
        let status = common::skytrack_in(
            &dir,
            &[
                "study",
                file.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert!(
            status.status.success(),
            "{}",
            String::from_utf8_lossy(&status.stderr)
        );
        let entry = format!("study-{name}");
        check(&golden, &entry, "runs_csv", &out.join("runs.csv"));
        check(&golden, &entry, "study_json", &out.join("study.json"));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
