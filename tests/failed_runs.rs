//! Runs that fail or are stopped halfway: each ends with its exit code and one error line, and
//! leaves either nothing or a folder named `*.incomplete` with `INCOMPLETE.txt` saying why, what
//! was written so far, no `steps.csv` or `summary.json`, and no temporary file.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::{ROOT, temp_dir};

fn skytrack(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skytrack"));
    c.current_dir(dir).args(args);
    c
}

fn entries(dir: &Path) -> Vec<PathBuf> {
    std::fs::read_dir(dir)
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default()
}

/// The one folder a failed run left under `out`, checked: named `*.incomplete`, marked, no
/// final outputs, no temporary files.
fn incomplete_folder(out: &Path) -> PathBuf {
    let runs = entries(out);
    assert_eq!(runs.len(), 1, "{runs:?}");
    let run = runs[0].clone();
    assert!(run.to_string_lossy().ends_with(".incomplete"), "{run:?}");
    assert!(run.join("INCOMPLETE.txt").is_file());
    for f in ["steps.csv", "summary.json", "trajectories.png"] {
        assert!(!run.join(f).exists(), "{f}");
    }
    let mut stack = vec![run.clone()];
    while let Some(d) = stack.pop() {
        for e in entries(&d) {
            assert!(!e.to_string_lossy().ends_with(".tmp"), "{e:?}");
            if e.is_dir() {
                stack.push(e);
            }
        }
    }
    run
}

/// A long rendered run that saves frames: the default scenario at 10 frames/s.
fn start_long_run(dir: &Path) -> Child {
    skytrack(
        dir,
        &["run", "--frames", "--frame-rate", "10", "--out", "out"],
    )
    .stdout(Stdio::null())
    .stderr(Stdio::piped())
    .spawn()
    .unwrap()
}

/// Waits until the run has written its first frame.
fn wait_for_frames(dir: &Path, child: &mut Child) {
    let started = Instant::now();
    loop {
        let written = entries(&dir.join("out"))
            .first()
            .is_some_and(|r| r.join("frames/uav0/000001.png").is_file());
        if written {
            return;
        }
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no frame written"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[cfg(unix)]
#[test]
fn sigterm_and_sigint_stop_a_run_cleanly() {
    for (signal, code) in [("TERM", 143), ("INT", 130)] {
        let dir = temp_dir(&format!("signal-{signal}"));
        let mut child = start_long_run(&dir);
        wait_for_frames(&dir, &mut child);
        let sent = Instant::now();
        let status = Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let out = child.wait_with_output().unwrap();
        assert!(sent.elapsed() < Duration::from_secs(5), "slow to stop");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "SIG{signal}: {stderr}");
        let last = stderr.lines().last().unwrap();
        assert!(
            last.starts_with("error: interrupted before step") && last.contains(".incomplete"),
            "{last}"
        );
        let run = incomplete_folder(&dir.join("out"));
        let marker = std::fs::read_to_string(run.join("INCOMPLETE.txt")).unwrap();
        assert!(marker.contains("interrupted"), "{marker}");
        // What was written is valid: every frame file decodes, and the labels name only
        // frames that are there.
        let all = entries(&run.join("frames/uav0"));
        let labels: Vec<_> = all
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "json"))
            .cloned()
            .collect();
        let frames: Vec<_> = all
            .iter()
            .filter(|f| f.extension().is_some_and(|e| e == "png"))
            .cloned()
            .collect();
        // The MOTChallenge lines name only frames that are there too (frame n is image n − 1).
        let gt = std::fs::read_to_string(run.join("frames/uav0/gt/gt.txt")).unwrap();
        for line in gt.lines() {
            let n: usize = line.split(',').next().unwrap().parse().unwrap();
            assert!(
                run.join(format!("frames/uav0/{:06}.png", n - 1)).is_file(),
                "{line}"
            );
        }
        assert!(frames.len() >= 2);
        for f in frames {
            image::open(&f).unwrap_or_else(|e| panic!("{f:?}: {e}"));
        }
        for l in labels {
            let coco: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&l).unwrap()).unwrap();
            for img in coco["images"].as_array().unwrap() {
                let name = img["file_name"].as_str().unwrap();
                assert!(run.join("frames/uav0").join(name).is_file(), "{name}");
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

/// Runs `skytrack ARGS` (shell words) in `dir` with files limited to 16 KiB.
#[cfg(unix)]
fn with_16_kib_files(dir: &Path, args: &str) -> std::process::Output {
    let bin = env!("CARGO_BIN_EXE_skytrack");
    Command::new("sh")
        .current_dir(dir)
        .args([
            "-c",
            &format!("trap '' XFSZ; ulimit -f 16; exec '{bin}' {args}"),
        ])
        .output()
        .unwrap()
}

#[cfg(unix)]
#[test]
fn a_full_disk_is_one_line_and_leaves_no_temporary_file() {
    // RLIMIT_FSIZE stands in for a full disk: writes beyond 16 KiB fail with EFBIG (SIGXFSZ is
    // ignored, as a full disk sends no signal either). steps.csv is larger than that.
    let dir = temp_dir("disk-full");
    let scenario = format!("{ROOT}/assets/scenarios/open-cv.toml");
    let out = with_16_kib_files(&dir, &format!("run '{scenario}' --out out"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let errors: Vec<&str> = stderr.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(
        errors[0].contains("steps.csv") && errors[0].contains("File too large"),
        "{stderr}"
    );
    assert!(!stderr.contains("Os {"), "{stderr}");
    // The outputs written before the failure are removed again; nothing else was written.
    assert!(
        entries(&dir.join("out")).is_empty(),
        "{:?}",
        entries(&dir.join("out"))
    );
    // The same when the frame writer meets the full disk: the frame's error, nothing left.
    let out = with_16_kib_files(&dir, "run --frames --out out");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let last = stderr.lines().last().unwrap();
    assert!(
        last.starts_with("error: saving frames: writing ")
            && last.contains("000000.png: File too large"),
        "{stderr}"
    );
    assert!(
        entries(&dir.join("out")).is_empty(),
        "{:?}",
        entries(&dir.join("out"))
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn failures_during_a_run_name_what_failed() {
    let dir = temp_dir("run-failures");
    // No such adapter: the renderer's error, with the packages that provide one.
    let out = skytrack(
        &dir,
        &[
            "run",
            &format!("{ROOT}/assets/scenarios/open-cv.toml"),
            "--frames",
            "--adapter",
            "no-such-gpu",
            "--out",
            "out",
        ],
    )
    .output()
    .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    // Adapters exist here, just none of that name: the message says which option asked for it
    // and what there is to choose from.
    assert!(
        stderr.contains("error: renderer: no graphics adapter matches \"no-such-gpu\"")
            && stderr.contains("`--adapter` or SKYTRACK_ADAPTER")
            && stderr.contains("the adapters found:"),
        "{stderr}"
    );
    assert!(entries(&dir.join("out")).is_empty(), "nothing was written");
    // A target that drives off the edge of the world mid-run.
    let text = std::fs::read_to_string(format!("{ROOT}/assets/scenarios/open-cv.toml"))
        .unwrap()
        .replace(
            "motion = { class = \"cv\", start_m = [100.0, 40.0], velocity_mps = [6.0, 3.0] }",
            "motion = { class = \"aggressive\", start_m = [900.0, 0.0], heading_deg = 0.0, initial_speed_mps = 8.0, phases = [] }",
        );
    let path = dir.join("off-edge.toml");
    std::fs::write(&path, text).unwrap();
    let out = skytrack(&dir, &["run", path.to_str().unwrap(), "--out", "out"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("error: targets[0] drove off the ground at t = "),
        "{stderr}"
    );
    assert!(entries(&dir.join("out")).is_empty());
    // An output folder that is a file.
    std::fs::write(dir.join("taken"), "a file").unwrap();
    let out = skytrack(&dir, &["run", "--analytic", "--out", "taken"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("creating a run folder under taken"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
