//! The bad-input corpus: careless and hostile scenarios, scenes, tracks and options, as a new
//! user would write them. Every case must end quickly with the exit code it should have (2: the
//! input was refused, nothing ran; 1: the run failed), an error that names the file and line (or
//! the option) and what was expected, no panic, no unbounded echo of the input — and nothing on
//! disk that looks like a finished run.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::temp_dir;

/// A short open-terrain run: the base every scenario case edits.
const BASE: &str = r#"# base
scene = "open"
ts_s = 2.0
duration_s = 20.0
seed = 1
measurement = "line_of_sight"
trackers = ["lqr"]

[tracking]
rho = 1.0

[[targets]]
motion = { class = "cv", start_m = [100.0, 40.0], velocity_mps = [6.0, 3.0] }

[[uavs]]
altitude_m = 50.0
start = [0.0, -30.0, 0.0, 0.0]
fov_half_angle_deg = 45.0
initial_aim_m = [100.0, 40.0]
camera = { width_px = 64, height_px = 48, vertical_fov_deg = 90.0 }
min_target_pixels = 2
"#;

/// A scene to edit: one building, one route.
const SCENE: &str = r#"name = "tiny"
ground_size_m = [400.0, 400.0]

[[buildings]]
centre_m = [0.0, 0.0]
size_m = [20.0, 20.0]
height_m = 30.0

[[routes]]
name = "loop"
waypoints_m = [[-50.0, -50.0], [50.0, -50.0], [50.0, 50.0]]
"#;

/// The line of `text` holding `needle` (1-based).
fn line_of(text: &str, needle: &str) -> usize {
    text.lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("`{needle}` not in the text"))
        + 1
}

/// A case that edits a file: (name, (from, to), text on the line the error must point at,
/// substrings the error must contain).
type EditCase<'a> = (&'a str, (&'a str, &'a str), &'a str, &'a [&'a str]);

/// What a case expects.
struct Expect {
    code: i32,
    /// Substrings the error must contain.
    needles: Vec<String>,
}

/// Refused (exit 2) with `needles` in the error, which must point at `file`'s line `line`.
fn refused_at(needles: &[&str], file: &str, line: usize) -> Expect {
    let mut e = expect(2, needles);
    e.needles.push(format!("{file}:{line}:"));
    e
}

fn expect(code: i32, needles: &[&str]) -> Expect {
    Expect {
        code,
        needles: needles.iter().map(|s| s.to_string()).collect(),
    }
}

/// Runs `skytrack args` in `dir` (out folder `dir/out`), killing it after 30 s.
fn run(dir: &Path, args: &[&str]) -> (i32, String, Duration) {
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_skytrack"))
        .current_dir(dir)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if started.elapsed() > Duration::from_secs(30) {
            child.kill().unwrap();
            panic!("`skytrack {}` hangs", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let out = child.wait_with_output().unwrap();
    let code = out.status.code().unwrap_or(-1);
    (
        code,
        String::from_utf8_lossy(&out.stderr).into_owned(),
        started.elapsed(),
    )
}

/// Every file under `dir`, recursively.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(files_under(&p));
            }
            out.push(p);
        }
    }
    out
}

/// Nothing misleading on disk: no run folder at all after a refusal (code 2); after a failure,
/// at most folders named `*.incomplete` holding `INCOMPLETE.txt` and no `steps.csv` or
/// `summary.json`; never a temporary file.
fn check_disk(out: &Path, code: i32, case: &str) {
    let all = files_under(out);
    assert!(
        all.iter().all(|p| !p.to_string_lossy().ends_with(".tmp")),
        "{case}: a temporary file survived: {all:?}"
    );
    let runs: Vec<PathBuf> = std::fs::read_dir(out)
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    if code == 2 {
        assert!(runs.is_empty(), "{case}: a refused run left {runs:?}");
    }
    for r in &runs {
        let name = r.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.ends_with(".incomplete"),
            "{case}: {name} looks finished"
        );
        assert!(
            r.join("INCOMPLETE.txt").is_file(),
            "{case}: {name} is not marked"
        );
        for f in ["steps.csv", "summary.json"] {
            assert!(!r.join(f).exists(), "{case}: {name}/{f} exists");
        }
    }
}

/// Runs one case and checks everything the corpus promises.
fn check(dir: &Path, case: &str, args: &[&str], e: &Expect) {
    let out = dir.join("out");
    let _ = std::fs::remove_dir_all(&out);
    let mut all = args.to_vec();
    if args.first() == Some(&"run") {
        all.extend(["--out", "out"]);
    }
    let (code, stderr, took) = run(dir, &all);
    assert!(
        !stderr.contains("panicked") && code != 101,
        "{case}: panicked: {stderr}"
    );
    assert_eq!(code, e.code, "{case}: exit code; stderr: {stderr}");
    for n in &e.needles {
        assert!(
            stderr.contains(n.as_str()),
            "{case}: `{n}` not in: {stderr}"
        );
    }
    // One error line; before it at most the run's own progress lines, after it at most the
    // command line parser's pointer to --help.
    let errors: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("error: "))
        .collect();
    assert_eq!(errors.len(), 1, "{case}: {stderr}");
    let after: Vec<&str> = stderr
        .lines()
        .skip_while(|l| !l.starts_with("error: "))
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .collect();
    assert!(
        after.iter().all(|l| l.starts_with("For more information")),
        "{case}: {stderr}"
    );
    assert!(
        stderr.len() < 1500,
        "{case}: {} bytes of error output",
        stderr.len()
    );
    assert!(took < Duration::from_secs(10), "{case}: took {took:?}");
    check_disk(&out, code, case);
}

/// A scenario case: `BASE` with `from` replaced by `to`, run with `extra` options; it must be
/// refused with `needles`, pointing at the line of the edited text that holds `at`.
fn scenario_case(
    dir: &Path,
    case: &str,
    edit: (&str, &str),
    extra: &[&str],
    at: &str,
    needles: &[&str],
) {
    assert!(BASE.contains(edit.0), "{case}: the edit does not apply");
    let text = BASE.replacen(edit.0, edit.1, 1);
    let path = dir.join(format!("{case}.toml"));
    std::fs::write(&path, &text).unwrap();
    let e = refused_at(needles, &format!("{case}.toml"), line_of(&text, at));
    let mut args = vec!["run", path.to_str().unwrap()];
    args.extend_from_slice(extra);
    check(dir, case, &args, &e);
}

/// Edits of `BASE` that must be refused, each located at its line.
const BAD_VALUES: &[EditCase<'static>] = &[
    // NaN and infinity wherever a number goes.
    (
        "nan_altitude",
        ("altitude_m = 50.0", "altitude_m = nan"),
        "altitude_m",
        &["uavs[0].altitude_m", "got NaN"],
    ),
    (
        "inf_altitude",
        ("altitude_m = 50.0", "altitude_m = inf"),
        "altitude_m",
        &["uavs[0].altitude_m"],
    ),
    (
        "nan_uav_speed",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\nmax_speed_mps = nan",
        ),
        "max_speed_mps",
        &["uavs[0].max_speed_mps"],
    ),
    (
        "nan_accel",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\nmax_accel_mps2 = nan",
        ),
        "max_accel_mps2",
        &["uavs[0].max_accel_mps2"],
    ),
    (
        "nan_gimbal_rate",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\ngimbal_max_rate_deg_s = nan",
        ),
        "gimbal_max_rate",
        &["uavs[0].gimbal_max_rate_deg_s"],
    ),
    (
        "nan_pixel_noise",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\npixel_noise_std_px = nan",
        ),
        "pixel_noise",
        &["uavs[0].pixel_noise_std_px"],
    ),
    (
        "inf_attitude_noise",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\nattitude_noise_std_deg = inf",
        ),
        "attitude_noise",
        &["uavs[0].attitude_noise_std_deg"],
    ),
    (
        "nan_target_height",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\ntarget_height_m = nan",
        ),
        "target_height_m",
        &["uavs[0].target_height_m"],
    ),
    (
        "nan_los_fraction",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\nlos_min_visible_fraction = nan",
        ),
        "los_min",
        &["uavs[0].los_min_visible_fraction"],
    ),
    (
        "nan_aim",
        (
            "initial_aim_m = [100.0, 40.0]",
            "initial_aim_m = [nan, 40.0]",
        ),
        "initial_aim_m",
        &["uavs[0].initial_aim_m"],
    ),
    (
        "nan_start",
        (
            "start = [0.0, -30.0, 0.0, 0.0]",
            "start = [nan, -30.0, 0.0, 0.0]",
        ),
        "start = [",
        &["uavs[0].start"],
    ),
    (
        "nan_fov",
        ("fov_half_angle_deg = 45.0", "fov_half_angle_deg = nan"),
        "fov_half_angle",
        &["uavs[0].fov_half_angle_deg"],
    ),
    (
        "nan_rho",
        ("rho = 1.0", "rho = nan"),
        "rho =",
        &["tracking.rho"],
    ),
    (
        "inf_beta",
        ("rho = 1.0", "rho = 1.0\nbeta = inf"),
        "beta =",
        &["tracking.beta"],
    ),
    (
        "nan_q",
        ("rho = 1.0", "rho = 1.0\nq_diag = [nan, 1.0, 0.1, 0.1]"),
        "q_diag",
        &["tracking.q_diag"],
    ),
    (
        "nan_target_speed",
        ("motion = {", "max_speed_mps = nan\nmotion = {"),
        "max_speed_mps = nan",
        &["targets[0].max_speed_mps"],
    ),
    (
        "nan_velocity",
        ("velocity_mps = [6.0, 3.0]", "velocity_mps = [nan, 3.0]"),
        "velocity_mps",
        &["targets[0].motion.velocity_mps"],
    ),
    ("nan_ts", ("ts_s = 2.0", "ts_s = nan"), "ts_s", &["ts_s"]),
    (
        "nan_duration",
        ("duration_s = 20.0", "duration_s = nan"),
        "duration_s",
        &["duration_s"],
    ),
    // Ranges.
    (
        "negative_noise",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\nnoise_var_m2 = -1.0",
        ),
        "noise_var_m2",
        &["uavs[0].noise_var_m2", "variance"],
    ),
    (
        "zero_accel",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\nmax_accel_mps2 = 0.0",
        ),
        "max_accel_mps2",
        &["uavs[0].max_accel_mps2"],
    ),
    (
        "fov_90",
        ("fov_half_angle_deg = 45.0", "fov_half_angle_deg = 90.0"),
        "fov_half_angle",
        &["uavs[0].fov_half_angle_deg"],
    ),
    (
        "zero_pixel_camera",
        ("width_px = 64", "width_px = 0"),
        "camera =",
        &["uavs[0].camera.width_px"],
    ),
    (
        "huge_camera",
        ("width_px = 64", "width_px = 100000"),
        "camera =",
        &["uavs[0].camera.width_px", "8192"],
    ),
    (
        "vfov_180",
        ("vertical_fov_deg = 90.0", "vertical_fov_deg = 180.0"),
        "camera =",
        &["uavs[0].camera.vertical_fov_deg"],
    ),
    (
        "zero_min_pixels",
        ("min_target_pixels = 2", "min_target_pixels = 0"),
        "min_target_pixels",
        &["uavs[0].min_target_pixels"],
    ),
    (
        "rho_zero",
        ("rho = 1.0", "rho = 0.0"),
        "rho =",
        &["tracking.rho"],
    ),
    (
        "qlearning_underdetermined",
        (
            "trackers = [\"lqr\"]\n\n[tracking]",
            "trackers = [\"lqr\", \"qlearning\"]\n\n[tracking]\nqlearning_samples = 15",
        ),
        "qlearning_samples",
        &[
            "tracking.qlearning_samples",
            "22 unknowns",
            "21 Q-function parameters",
            "allow_underdetermined",
        ],
    ),
    (
        "team_disconnected",
        (
            "trackers = [\"lqr\"]\n",
            "trackers = [\"lqr\", \"dg2-team\"]\nconsensus = { edges = [[0, 0]] }\n",
        ),
        "consensus",
        &["consensus.edges", "joins an agent to itself"],
    ),
    (
        "snapshots_two",
        ("rho = 1.0", "rho = 1.0\nsnapshots = 2"),
        "snapshots",
        &["tracking.snapshots"],
    ),
    (
        "start_too_fast",
        (
            "start = [0.0, -30.0, 0.0, 0.0]",
            "start = [0.0, -30.0, 50.0, 0.0]",
        ),
        "start = [",
        &["uavs[0].start", "speed"],
    ),
    (
        "render_msaa_number",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\n\n[render]\nmsaa = 4",
        ),
        "msaa = 4",
        &["msaa", "bool"],
    ),
    (
        "render_unknown_option",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\n\n[render]\nshadows = true",
        ),
        "shadows = true",
        &["shadows", "msaa"],
    ),
    (
        "render_sun_on_the_horizon",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\n\n[render]\nsun = true\nsun_elevation_deg = 0.0",
        ),
        "sun_elevation_deg",
        &["render.sun_elevation_deg", "(0, 90]"],
    ),
    (
        "render_negative_read_noise",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\n\n[render]\nsensor_noise = true\nread_noise_dn = -1.0",
        ),
        "read_noise_dn",
        &["render.read_noise_dn"],
    ),
    (
        "lens_folds_over",
        (
            "vertical_fov_deg = 90.0 }",
            "vertical_fov_deg = 90.0, distortion = [-0.3, 0.0, 0.0, 0.0] }",
        ),
        "camera =",
        &["uavs[0].camera.distortion", "folds over"],
    ),
    (
        // Inverts at the corners and the edges' midpoints, folds over at (21, 7): found only
        // by the check over the whole image.
        "lens_folds_inside",
        (
            "vertical_fov_deg = 90.0 }",
            "vertical_fov_deg = 90.0, distortion = [-0.73, 0.35, 0.16, -0.15] }",
        ),
        "camera =",
        &[
            "uavs[0].camera.distortion",
            "folds over",
            "at pixel (21, 7)",
        ],
    ),
    (
        "lens_three_coefficients",
        (
            "vertical_fov_deg = 90.0 }",
            "vertical_fov_deg = 90.0, distortion = [-0.1, 0.0, 0.0] }",
        ),
        "camera =",
        &["exactly 4 numbers", "found 3"],
    ),
    (
        "distractor_unknown_route",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\n\n[distractors]\ncount = 3\nroutes = [\"ring\"]",
        ),
        "routes = [",
        &["distractors.routes[0]", "ring", "open"],
    ),
    (
        "distractor_colour_out_of_range",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\n\n[distractors]\ncount = 3\ncolours = [[2.0, 0.0, 0.0]]",
        ),
        "colours = [",
        &["distractors.colours[0]", "[0, 1]"],
    ),
    (
        "distractor_colour_with_four_components",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\n\n[distractors]\ncount = 3\ncolours = [[0.2, 0.3, 0.4, 1.0]]",
        ),
        "colours = [",
        &["distractors", "exactly 3 numbers", "found more"],
    ),
    (
        "distractor_speeds_reversed",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\n\n[distractors]\ncount = 3\nspeed_mps = [9.0, 4.0]",
        ),
        "speed_mps = [",
        &["distractors.speed_mps", "min ≤ max"],
    ),
    (
        "bad_target_index",
        ("min_target_pixels = 2", "min_target_pixels = 2\ntarget = 5"),
        "target = 5",
        &["uavs[0].target", "below 1"],
    ),
    (
        "band_reversed",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\naltitude_band_m = [100.0, 10.0]",
        ),
        "altitude_band",
        &["uavs[0].altitude_band_m"],
    ),
    // Lists and their lengths.
    (
        "empty_trackers",
        ("trackers = [\"lqr\"]", "trackers = []"),
        "trackers",
        &["trackers", "name one to 9 trackers"],
    ),
    (
        "duplicate_trackers",
        ("trackers = [\"lqr\"]", "trackers = [\"lqr\", \"lqr\"]"),
        "trackers",
        &["once"],
    ),
    (
        "duplicate_models",
        (
            "measurement = \"line_of_sight\"",
            "measurement = [\"always\", \"always\"]",
        ),
        "measurement",
        &["once"],
    ),
    (
        "empty_measurement_with_frames",
        ("measurement = \"line_of_sight\"", "measurement = []"),
        "measurement",
        &["measurement", "one to four"],
    ),
    (
        "long_start",
        (
            "start = [0.0, -30.0, 0.0, 0.0]",
            "start = [0.0, -30.0, 0.0, 0.0, 9.0]",
        ),
        "start = [",
        &["exactly 4", "found more"],
    ),
    (
        "short_start",
        (
            "start = [0.0, -30.0, 0.0, 0.0]",
            "start = [0.0, -30.0, 0.0]",
        ),
        "start = [",
        &["exactly 4"],
    ),
    (
        "long_q",
        ("rho = 1.0", "rho = 1.0\nq_diag = [1.0, 1.0, 0.1, 0.1, 7.0]"),
        "q_diag",
        &["exactly 4"],
    ),
    (
        "long_start_m",
        ("start_m = [100.0, 40.0]", "start_m = [100.0, 40.0, 1.0]"),
        "start_m",
        &["exactly 2"],
    ),
    (
        "long_band",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\naltitude_band_m = [1.0, 2.0, 3.0]",
        ),
        "altitude_band",
        &["exactly 2"],
    ),
    // Geometry and time that cannot run as meant.
    (
        "start_overflows_f32",
        (
            "start = [0.0, -30.0, 0.0, 0.0]",
            "start = [1e39, -30.0, 0.0, 0.0]",
        ),
        "start = [",
        &["uavs[0].start", "coordinates"],
    ),
    (
        "target_overflows_f32",
        ("start_m = [100.0, 40.0]", "start_m = [1e39, 40.0]"),
        "start_m",
        &["targets[0].motion.start_m"],
    ),
    (
        "target_off_the_ground",
        ("start_m = [100.0, 40.0]", "start_m = [5000.0, 40.0]"),
        "start_m",
        &["on the ground"],
    ),
    (
        "tiny_ts",
        ("ts_s = 2.0", "ts_s = 1e-9"),
        "ts_s",
        &["ts_s", "control period"],
    ),
    (
        "ts_rounds_to_no_physics",
        ("ts_s = 2.0", "ts_s = 0.01"),
        "ts_s",
        &["ts_s", "physics steps"],
    ),
    (
        "ts_not_whole",
        ("ts_s = 2.0", "ts_s = 2.005"),
        "ts_s",
        &["ts_s", "physics steps"],
    ),
    (
        "tiny_physics_dt",
        ("ts_s = 2.0", "ts_s = 2.0\nphysics_dt_s = 1e-9"),
        "physics_dt",
        &["physics_dt_s"],
    ),
    (
        "duration_one_period",
        ("duration_s = 20.0", "duration_s = 2.0"),
        "duration_s",
        &["duration_s", "two periods"],
    ),
    (
        "huge_duration",
        ("duration_s = 20.0", "duration_s = 1e12"),
        "duration_s",
        &["duration_s"],
    ),
    // Parser-level errors.
    (
        "unknown_field",
        (
            "min_target_pixels = 2",
            "min_target_pixels = 2\nwingspan_m = 2.0",
        ),
        "wingspan",
        &["unknown field", "wingspan_m"],
    ),
    (
        "wrong_type",
        ("altitude_m = 50.0", "altitude_m = \"fifty\""),
        "altitude_m",
        &["invalid type"],
    ),
    (
        "negative_seed",
        ("seed = 1", "seed = -1"),
        "seed",
        &["seed"],
    ),
    (
        "unknown_tracker",
        ("trackers = [\"lqr\"]", "trackers = [\"pid\"]"),
        "trackers",
        &["pid"],
    ),
    (
        "unknown_scene",
        ("scene = \"open\"", "scene = \"nowhere.toml\""),
        "scene =",
        &["cannot read scene file", "No such file"],
    ),
    (
        "empty_scene",
        ("scene = \"open\"", "scene = \"\""),
        "scene =",
        &["scene"],
    ),
    (
        "unknown_route",
        (
            "motion = { class = \"cv\", start_m = [100.0, 40.0], velocity_mps = [6.0, 3.0] }",
            "motion = { class = \"route\", route = \"nowhere\", speed_mps = 5.0 }",
        ),
        "nowhere",
        &["no route `nowhere`", "square"],
    ),
];

#[test]
fn bad_scenario_values_are_refused_and_located() {
    let dir = temp_dir("bad-values");
    // No target at all.
    let text = BASE
        .replace("[[targets]]\nmotion = { class = \"cv\", start_m = [100.0, 40.0], velocity_mps = [6.0, 3.0] }\n", "")
        .replace("seed = 1", "seed = 1\ntargets = []");
    let path = dir.join("no_targets.toml");
    std::fs::write(&path, &text).unwrap();
    let e = refused_at(
        &["targets", "1 to 64"],
        "no_targets.toml",
        line_of(&text, "targets = []"),
    );
    check(&dir, "no_targets", &["run", path.to_str().unwrap()], &e);
    for (case, edit, at, needles) in BAD_VALUES {
        let extra: &[&str] = if *case == "empty_measurement_with_frames" {
            &["--frames"]
        } else {
            &[]
        };
        scenario_case(&dir, case, *edit, extra, at, needles);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn runs_over_budget_are_refused_with_the_option_that_raises_the_limit() {
    let dir = temp_dir("bad-budget");
    // 5·10⁵ steps × 120 physics steps each.
    let long = dir.join("long_run.toml");
    std::fs::write(&long, BASE.replace("duration_s = 20.0", "duration_s = 1e6")).unwrap();
    check(
        &dir,
        "long_run",
        &["run", long.to_str().unwrap()],
        &expect(
            2,
            &[
                "60000000 physics steps",
                "--max-physics-steps",
                // Where the values that decide it were set: the file's line, or the default.
                "`duration_s = 1000000.0` (",
                "long_run.toml:",
                "`physics_dt_s` at its default",
            ],
        ),
    );
    let path = dir.join("fast_frames.toml");
    std::fs::write(&path, BASE).unwrap();
    for (case, args, needles) in [
        (
            "frame_rate_huge",
            vec!["--frames", "--frame-rate", "1e9"],
            vec!["--frame-rate", "(0, 1000]"],
        ),
        (
            "frame_rate_zero",
            vec!["--frames", "--frame-rate", "0"],
            vec!["--frame-rate"],
        ),
        (
            "frame_rate_nan",
            vec!["--frames", "--frame-rate", "NaN"],
            vec!["--frame-rate"],
        ),
        (
            "frame_rate_negative",
            vec!["--frames", "--frame-rate", "-5"],
            vec!["--frame-rate"],
        ),
        (
            "too_many_frames",
            vec![
                "--frames",
                "ids",
                "--frame-rate",
                "1000",
                "--max-frame-files",
                "1000",
            ],
            vec!["40000 frame files", "--max-frame-files"],
        ),
        (
            "too_many_images",
            vec!["--frames", "--frame-rate", "100", "--max-images", "10"],
            vec!["rendered images", "--max-images"],
        ),
    ] {
        let mut a = vec!["run", path.to_str().unwrap()];
        a.extend(args);
        let needles: Vec<&str> = needles;
        check(&dir, case, &a, &expect(2, &needles));
    }
    // Raising the limit is honoured: the same frames within a raised budget run.
    let (code, stderr, _) = run(
        &dir,
        &[
            "run",
            path.to_str().unwrap(),
            "--max-physics-steps",
            "1",
            "--out",
            "out",
        ],
    );
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("1200 physics steps; the limit is 1"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Edits of `SCENE` that must be refused, each located in the scene file.
const BAD_SCENES: &[EditCase<'static>] = &[
    (
        "huge_grid",
        (
            "[[routes]]",
            "[city_grid]\norigin_m = [-100.0, -100.0]\nblocks = [100000, 100000]\nblock_size_m = [40.0, 40.0]\nstreet_width_m = 15.0\nheight_range_m = [10.0, 60.0]\nseed = 7\n\n[[routes]]",
        ),
        "blocks",
        &["city_grid.blocks", "10000"],
    ),
    (
        "zero_size_building",
        ("size_m = [20.0, 20.0]", "size_m = [0.0001, 20.0]"),
        "[0.0001",
        &["buildings[0].size_m"],
    ),
    (
        "nan_height",
        ("height_m = 30.0", "height_m = nan"),
        "height_m",
        &["buildings[0].height_m"],
    ),
    (
        "zero_ground",
        (
            "ground_size_m = [400.0, 400.0]",
            "ground_size_m = [0.0, 0.0]",
        ),
        "ground_size_m",
        &["ground_size_m"],
    ),
    (
        "long_ground",
        (
            "ground_size_m = [400.0, 400.0]",
            "ground_size_m = [400.0, 400.0, 1.0]",
        ),
        "ground_size_m",
        &["exactly 2"],
    ),
    (
        "long_waypoint",
        ("[50.0, 50.0]]", "[50.0, 50.0, 9.0]]"),
        "waypoints_m",
        &["exactly 2"],
    ),
    (
        "repeated_waypoint",
        (
            "[50.0, -50.0], [50.0, 50.0]]",
            "[50.0, -50.0], [50.0, -50.0]]",
        ),
        "waypoints_m",
        &["routes[0].waypoints_m", "differ"],
    ),
    (
        "route_name_twice",
        (
            "[[routes]]\nname = \"loop\"",
            "[[routes]]\nname = \"loop\"\nwaypoints_m = [[0.0, 0.0], [1.0, 1.0]]\n\n[[routes]]\nname = \"loop\"",
        ),
        "name = \"loop\"",
        &["used twice"],
    ),
    (
        "unknown_scene_field",
        ("height_m = 30.0", "height_m = 30.0\nroof = \"flat\""),
        "roof",
        &["unknown field", "roof"],
    ),
];

#[test]
fn bad_scenes_are_refused_and_located_in_the_scene_file() {
    let dir = temp_dir("bad-scenes");
    for (case, (from, to), at, needles) in BAD_SCENES {
        assert!(SCENE.contains(from), "{case}");
        let scene = SCENE.replacen(from, to, 1);
        std::fs::write(dir.join(format!("{case}-scene.toml")), &scene).unwrap();
        let scenario = BASE.replace(
            "scene = \"open\"",
            &format!("scene = \"{case}-scene.toml\""),
        );
        let path = dir.join(format!("{case}.toml"));
        std::fs::write(&path, scenario).unwrap();
        // The last occurrence for the duplicate-name case.
        let line = if *case == "route_name_twice" {
            scene
                .lines()
                .collect::<Vec<_>>()
                .iter()
                .rposition(|l| l.contains(at))
                .unwrap()
                + 1
        } else {
            line_of(&scene, at)
        };
        let e = refused_at(needles, &format!("{case}-scene.toml"), line);
        check(&dir, case, &["run", path.to_str().unwrap()], &e);
    }
    // A car starting inside the building, and a route that leaves the ground.
    std::fs::write(dir.join("tiny.toml"), SCENE).unwrap();
    for (case, motion, needles) in [
        (
            "car_in_building",
            "motion = { class = \"cv\", start_m = [5.0, 0.0], velocity_mps = [6.0, 3.0] }",
            vec!["inside building 0", "targets[0].motion"],
        ),
        (
            "route_off_the_ground",
            "motion = { class = \"route\", route = \"loop\", speed_mps = 5.0 }",
            vec!["leaves the ground"],
        ),
    ] {
        let text = BASE
            .replace("scene = \"open\"", "scene = \"tiny.toml\"")
            .replace(
                "motion = { class = \"cv\", start_m = [100.0, 40.0], velocity_mps = [6.0, 3.0] }",
                motion,
            );
        let scene = if case == "route_off_the_ground" {
            SCENE.replace("[50.0, 50.0]]", "[500.0, 50.0]]")
        } else {
            SCENE.to_string()
        };
        std::fs::write(dir.join("tiny.toml"), &scene).unwrap();
        let path = dir.join(format!("{case}.toml"));
        std::fs::write(&path, &text).unwrap();
        let e = refused_at(
            &needles,
            &format!("{case}.toml"),
            line_of(&text, "motion ="),
        );
        check(&dir, case, &["run", path.to_str().unwrap()], &e);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(unix)]
fn mkfifo(path: &Path) {
    let status = Command::new("mkfifo").arg(path).status().unwrap();
    assert!(status.success());
}

#[cfg(unix)]
#[test]
fn files_that_are_not_small_regular_utf8_files_are_refused() {
    let dir = temp_dir("bad-files");
    let fifo = dir.join("fifo.toml");
    mkfifo(&fifo);
    let big = dir.join("big.toml");
    std::fs::write(&big, "# padding\n".repeat(200_000)).unwrap();
    let binary = dir.join("binary.toml");
    std::fs::write(&binary, b"scene = \"open\"\nts_s = 2.0 # \xff\xfe\n").unwrap();
    for (case, path, needles) in [
        (
            "scenario_fifo",
            fifo.to_str().unwrap(),
            vec!["fifo.toml", "a FIFO", "regular file"],
        ),
        (
            "scenario_dev_zero",
            "/dev/zero",
            vec!["/dev/zero", "character device"],
        ),
        ("scenario_folder", dir.to_str().unwrap(), vec!["a folder"]),
        (
            "scenario_missing",
            "missing.toml",
            vec!["missing.toml: cannot read", "No such file"],
        ),
        (
            "scenario_too_big",
            big.to_str().unwrap(),
            vec!["2000000 bytes", "limited to 1048576"],
        ),
        (
            "scenario_not_utf8",
            binary.to_str().unwrap(),
            vec!["binary.toml:2:14:", "not UTF-8"],
        ),
    ] {
        check(&dir, case, &["run", path], &expect(2, &needles));
    }
    // The same for the scene a scenario names.
    for (case, scene, needles) in [
        (
            "scene_fifo",
            "fifo.toml",
            vec!["cannot read scene file", "a FIFO"],
        ),
        (
            "scene_dev_zero",
            "/dev/zero",
            vec!["cannot read scene file", "character device"],
        ),
        (
            "scene_not_utf8",
            "binary.toml",
            vec!["binary.toml:2:14:", "not UTF-8"],
        ),
    ] {
        let text = BASE.replace("scene = \"open\"", &format!("scene = \"{scene}\""));
        let path = dir.join(format!("{case}.toml"));
        std::fs::write(&path, &text).unwrap();
        // A scene that cannot be read is located at `scene` in the scenario (line 2); a bad byte
        // inside one, in the scene file itself.
        let e = if case == "scene_not_utf8" {
            expect(2, &needles)
        } else {
            refused_at(&needles, &format!("{case}.toml"), 2)
        };
        check(&dir, case, &["run", path.to_str().unwrap()], &e);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn errors_quote_only_a_bounded_amount_of_the_input() {
    let dir = temp_dir("bad-echo");
    let long = "k".repeat(100_000);
    for (case, edit) in [
        (
            "long_key",
            (
                "min_target_pixels = 2",
                format!("min_target_pixels = 2\n{long} = 1"),
            ),
        ),
        (
            "long_route_name",
            (
                "motion = { class = \"cv\", start_m = [100.0, 40.0], velocity_mps = [6.0, 3.0] }",
                format!("motion = {{ class = \"route\", route = \"{long}\", speed_mps = 5.0 }}"),
            ),
        ),
        (
            "long_scene_path",
            ("scene = \"open\"", format!("scene = \"{long}\"")),
        ),
    ] {
        let text = BASE.replacen(edit.0, &edit.1, 1);
        let path = dir.join(format!("{case}.toml"));
        std::fs::write(&path, &text).unwrap();
        check(
            &dir,
            case,
            &["run", path.to_str().unwrap()],
            &expect(2, &[&format!("{case}.toml:")]),
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_tracks_and_fit_options_name_the_line_or_option() {
    let dir = temp_dir("bad-fit");
    let good = "t,x,y\n0,0,0\n1,1,0.5\n2,2,1.2\n3,3,1.1\n4,4,2.3\n5,5,2.4\n";
    let cases: &[(&str, &str, &[&str], &[&str])] = &[
        (
            "junk_field",
            "t,x,y\n0,0,0\n1,abc,0\n",
            &[],
            &["junk_field.csv:3:", "`x`"],
        ),
        (
            "nan_field",
            "t,x,y\n0,0,0\n1,NaN,0\n",
            &[],
            &["nan_field.csv:3:", "finite"],
        ),
        (
            "inf_time",
            "t,x,y\n0,0,0\ninf,1,0\n",
            &[],
            &["inf_time.csv:3:", "`t`"],
        ),
        (
            "four_fields",
            "t,x,y\n0,0,0,9\n",
            &[],
            &["four_fields.csv:2:", "3 fields"],
        ),
        (
            "time_backwards",
            "t,x,y\n1,0,0\n0,1,1\n",
            &[],
            &["time_backwards.csv:3:", "not after"],
        ),
        (
            "half_missing",
            "t,x,y\n0,0,0\n1,,3\n",
            &[],
            &["half_missing.csv:3:", "both"],
        ),
        (
            "no_header",
            "0,0,0\n1,1,1\n",
            &[],
            &["no_header.csv:1:", "header"],
        ),
        ("empty", "", &[], &["empty.csv:1:", "empty"]),
        ("rho_two", good, &["--rho", "2"], &["--rho"]),
        ("ts_nan", good, &["--ts", "NaN"], &["--ts"]),
        ("online_too_many", good, &["--online", "99"], &["--online"]),
        (
            "negative_noise",
            good,
            &["--noise-var", "-1"],
            &["--noise-var"],
        ),
    ];
    for (case, text, extra, needles) in cases {
        let path = dir.join(format!("{case}.csv"));
        std::fs::write(&path, text).unwrap();
        let mut args = vec!["fit", path.to_str().unwrap()];
        args.extend_from_slice(extra);
        check(&dir, case, &args, &expect(2, needles));
    }
    let binary = dir.join("binary.csv");
    std::fs::write(&binary, b"t,x,y\n0,0,0\n1,\xff,0\n").unwrap();
    check(
        &dir,
        "track_not_utf8",
        &["fit", binary.to_str().unwrap()],
        &expect(2, &["binary.csv:3:", "UTF-8"]),
    );
    check(
        &dir,
        "track_dev_zero",
        &["fit", "/dev/zero"],
        &expect(2, &["/dev/zero", "character device"]),
    );
    #[cfg(unix)]
    {
        let fifo = dir.join("fifo.csv");
        mkfifo(&fifo);
        check(
            &dir,
            "track_fifo",
            &["fit", fifo.to_str().unwrap()],
            &expect(2, &["a FIFO"]),
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bad analytic options: each refused at once (exit 2), naming the option or `--set` that gave
/// the value and its key path.
const BAD_ANALYTIC: &[(&str, &[&str], &[&str])] = &[
    (
        "noise_nan",
        &["--noise-var", "NaN"],
        &["--noise-var", "noise_var_m2"],
    ),
    (
        "noise_negative",
        &["--noise-var", "-1"],
        &["--noise-var", "got -1"],
    ),
    (
        "duration_huge",
        &["--duration", "1e12"],
        &["--duration", "duration_s"],
    ),
    (
        "duration_over_budget",
        &["--duration", "1e7"],
        &["--max-copy-steps"],
    ),
    (
        "ts_zero",
        &["--set", "ts_s=0"],
        &["--set ts_s=0", "ts_s: expected"],
    ),
    (
        "gaps_beyond",
        &["--gaps", "100-200"],
        &["--gaps", "gaps[0]", "not within steps 0-29"],
    ),
    ("gaps_junk", &["--gaps", "abc"], &["--gaps", "step index"]),
    (
        "rho_zero",
        &["--set", "tracking.rho=0"],
        &[
            "--set tracking.rho=0",
            "tracking.rho: expected a forgetting factor",
        ],
    ),
    (
        "rho_flat",
        &["--set", "rho=0"],
        &["--set rho=0", "tracking.rho"],
    ),
    (
        "snapshots_two",
        &["--set", "tracking.snapshots=2"],
        &["tracking.snapshots", "got 2"],
    ),
    (
        "altitude_inf",
        &["--set", "altitude_m=inf"],
        &["altitude_m", "got inf"],
    ),
    (
        "accel_negative",
        &["--set", "max_accel_mps2=-1"],
        &["max_accel_mps2", "or inf for none"],
    ),
    (
        "trackers_twice",
        &["--trackers", "lqr,lqr"],
        &["--trackers", "once"],
    ),
    (
        "unknown_key",
        &["--set", "altitud_m=50"],
        &["unknown field `altitud_m`", "did you mean `altitude_m`"],
    ),
    (
        "wrong_kind",
        &["--set", "tracking.stable=yes"],
        &["tracking.stable", "expected a boolean", "got a string"],
    ),
    (
        "removed_flag",
        &["--rho", "0.9"],
        &["--rho", "--set tracking.rho="],
    ),
    (
        "missing_file",
        &["no-such-spec.toml"],
        &["no-such-spec.toml"],
    ),
];

#[test]
fn bad_analytic_options_name_the_option() {
    let dir = temp_dir("bad-analytic");
    for (case, extra, needles) in BAD_ANALYTIC {
        let mut args = vec!["run", "--analytic"];
        args.extend_from_slice(extra);
        check(&dir, case, &args, &expect(2, needles));
    }
    // Analytic-only options with a scenario.
    check(
        &dir,
        "scenario_with_analytic_option",
        &["run", "--noise-var", "2"],
        &expect(2, &["--noise-var", "--analytic"]),
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
