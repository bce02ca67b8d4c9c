//! The ranges every scenario value must lie in, checked in one place before anything runs.
//!
//! A failed check names the key path of the value (`uavs[0].camera.width_px`), which the loader
//! turns into `file:line:column`. The ranges are generous for research use and exclude only what
//! cannot be meant (NaN, negative noise, an image larger than any GPU renders, a world larger than
//! f32 physics resolves); the resource budget of a run is checked separately (`run::Budget`).

use std::collections::HashSet;

use skytrack_render::RenderError;
use skytrack_sim::scene::{MAX_COORDINATE_M, Scene};

use super::format::{DistractorSpec, MotionSpec, RenderSpec, ScenarioFile, TrackingSpec};

/// A value outside its range: the key path and what was expected.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Invalid {
    /// Key path, e.g. `uavs[0].altitude_m`.
    pub key: String,
    /// What is wrong and what was expected.
    pub expected: String,
}

type Check = Result<(), Invalid>;

/// Largest image side a camera may have (px); GPUs render up to 8192 or 16384.
pub const MAX_IMAGE_SIDE_PX: u32 = 8192;
/// Smallest image side (px).
pub const MIN_IMAGE_SIDE_PX: u32 = 16;
/// Most targets, and most UAVs, in one scenario.
pub const MAX_BODIES: usize = 64;
/// Control period range (s).
pub const TS_RANGE_S: [f64; 2] = [0.01, 600.0];
/// Physics step range (s).
pub const PHYSICS_DT_RANGE_S: [f64; 2] = [1e-4, 0.1];
/// Longest simulated time (s); the run budget usually binds first.
pub const MAX_DURATION_S: f64 = 1e7;
/// Largest speed of anything (m/s).
pub const MAX_SPEED_MPS: f64 = 500.0;

pub(crate) fn need(ok: bool, key: impl Into<String>, expected: impl Into<String>) -> Check {
    if ok {
        Ok(())
    } else {
        Err(Invalid {
            key: key.into(),
            expected: expected.into(),
        })
    }
}

pub(crate) fn within(v: f64, [lo, hi]: [f64; 2]) -> bool {
    v.is_finite() && (lo..=hi).contains(&v)
}

/// `v` finite and in [lo, hi].
pub(crate) fn range(key: &str, v: f64, [lo, hi]: [f64; 2], what: &str) -> Check {
    need(
        within(v, [lo, hi]),
        key,
        format!("expected {what} in [{lo}, {hi}], got {v}"),
    )
}

/// `v` finite, above `lo` (exclusive) and at most `hi`.
pub(crate) fn above(key: &str, v: f64, lo: f64, hi: f64, what: &str) -> Check {
    need(
        v.is_finite() && v > lo && v <= hi,
        key,
        format!("expected {what} in ({lo}, {hi}], got {v}"),
    )
}

/// Every entry of `v` in [lo, hi].
fn each(key: &str, v: &[f64], bounds: [f64; 2], what: &str) -> Check {
    let [lo, hi] = bounds;
    need(
        v.iter().all(|x| within(*x, bounds)),
        key,
        format!("expected {what} in [{lo}, {hi}] each, got {v:?}"),
    )
}

pub(crate) fn coordinates(key: &str, v: &[f64]) -> Check {
    each(
        key,
        v,
        [-MAX_COORDINATE_M, MAX_COORDINATE_M],
        "coordinates (m)",
    )
}

fn distinct<T: Eq + std::hash::Hash>(key: &str, items: &[T], what: &str) -> Check {
    let mut seen = HashSet::new();
    need(
        items.iter().all(|i| seen.insert(i)),
        key,
        format!("each {what} may appear once"),
    )
}

/// The `[render]` table: every parameter, on or off, against the renderer's own ranges
/// (`Look::validate`), named by its key here.
fn validate_render(r: &RenderSpec) -> Check {
    r.every_parameter().validate().map_err(|e| match e {
        RenderError::Look { field, reason } => Invalid {
            key: format!("render.{}", RenderSpec::key_of(&field)),
            expected: reason,
        },
        other => Invalid {
            key: "render".into(),
            expected: other.to_string(),
        },
    })
}

/// The `[distractors]` table (its routes are resolved against the scene in `convert`).
fn validate_distractors(d: &DistractorSpec) -> Check {
    need(
        d.count <= MAX_DISTRACTORS,
        "distractors.count",
        format!(
            "expected at most {MAX_DISTRACTORS} distractors, got {}",
            d.count
        ),
    )?;
    need(
        !d.colours.is_empty() || d.count == 0,
        "distractors.colours",
        "expected at least one colour",
    )?;
    for (i, c) in d.colours.iter().enumerate() {
        each(
            &format!("distractors.colours[{i}]"),
            c,
            [0.0, 1.0],
            "a linear RGB value",
        )?;
    }
    let [lo, hi] = d.speed_mps;
    need(
        within(lo, [0.1, MAX_SPEED_MPS]) && within(hi, [0.1, MAX_SPEED_MPS]) && lo <= hi,
        "distractors.speed_mps",
        format!("expected [min, max] with 0.1 ≤ min ≤ max ≤ {MAX_SPEED_MPS} m/s, got [{lo}, {hi}]"),
    )
}

/// Most distractor vehicles in one scenario.
pub const MAX_DISTRACTORS: usize = 500;

/// Checks every value of `s` (and the references into `scene`) against its range.
pub(crate) fn validate(s: &ScenarioFile, scene: &Scene) -> Check {
    validate_render(&s.render)?;
    validate_distractors(&s.distractors)?;
    need(
        s.description.chars().count() <= 4096,
        "description",
        "expected at most 4096 characters",
    )?;
    range("ts_s", s.ts_s, TS_RANGE_S, "a control period (s)")?;
    range(
        "physics_dt_s",
        s.physics_dt_s,
        PHYSICS_DT_RANGE_S,
        "a physics step (s)",
    )?;
    let ratio = s.ts_s / s.physics_dt_s;
    need(
        ratio.round() >= 1.0 && (ratio - ratio.round()).abs() < 1e-6,
        "ts_s",
        format!(
            "must be a whole number (≥ 1) of physics steps (physics_dt_s = {} s); got {ratio} steps",
            s.physics_dt_s
        ),
    )?;
    range(
        "duration_s",
        s.duration_s,
        [2.0 * s.ts_s, MAX_DURATION_S],
        "a simulated time of at least two periods (s)",
    )?;
    need(
        (1..=4).contains(&s.measurement.len()),
        "measurement",
        "name one to four measurement models (ideal_fov, line_of_sight, always, rendered)",
    )?;
    distinct("measurement", &s.measurement, "measurement model")?;
    need(
        (1..=super::TrackerKind::ALL.len()).contains(&s.trackers.len()),
        "trackers",
        "name one to eight trackers (lqr, kf, imm, dg1, dg2, dg2-line8, qlearning, qlearning-ez)",
    )?;
    distinct("trackers", &s.trackers, "tracker")?;

    tracking(&s.tracking, &s.trackers, |k| format!("tracking.{k}"))?;

    need(
        (1..=MAX_BODIES).contains(&s.targets.len()),
        "targets",
        format!("a scenario needs 1 to {MAX_BODIES} targets"),
    )?;
    let [gx, gy] = scene.ground_size_m;
    for (i, tg) in s.targets.iter().enumerate() {
        let p = |k: &str| format!("targets[{i}].{k}");
        range(
            &p("max_speed_mps"),
            tg.max_speed_mps,
            [0.01, 100.0],
            "a speed (m/s)",
        )?;
        let m = |k: &str| format!("targets[{i}].motion.{k}");
        let start = match &tg.motion {
            MotionSpec::Cv {
                start_m,
                velocity_mps,
            } => {
                each(
                    &m("velocity_mps"),
                    velocity_mps,
                    [-100.0, 100.0],
                    "velocities (m/s)",
                )?;
                Some(start_m)
            }
            MotionSpec::Spiral {
                start_m,
                centre_m,
                decay_per_s,
                turn_rate_rad_s,
            } => {
                coordinates(&m("centre_m"), centre_m)?;
                range(&m("decay_per_s"), *decay_per_s, [-1.0, 1.0], "a rate (1/s)")?;
                range(
                    &m("turn_rate_rad_s"),
                    *turn_rate_rad_s,
                    [-10.0, 10.0],
                    "a turn rate (rad/s)",
                )?;
                Some(start_m)
            }
            MotionSpec::ControlledLinear {
                start_m,
                velocity_mps,
                accel_mps2,
                period_s,
            } => {
                each(
                    &m("velocity_mps"),
                    velocity_mps,
                    [-100.0, 100.0],
                    "velocities (m/s)",
                )?;
                range(
                    &m("accel_mps2"),
                    *accel_mps2,
                    [0.0, 20.0],
                    "an acceleration (m/s²)",
                )?;
                range(&m("period_s"), *period_s, [1.0, 1e7], "a period (s)")?;
                Some(start_m)
            }
            MotionSpec::Unicycle {
                start_m,
                heading_deg,
                speed_mps,
                speed_amplitude_mps,
                turn_rate_amplitude_rad_s,
                period_s,
            } => {
                range(
                    &m("heading_deg"),
                    *heading_deg,
                    [-360.0, 360.0],
                    "an angle (deg)",
                )?;
                range(&m("speed_mps"), *speed_mps, [0.0, 100.0], "a speed (m/s)")?;
                range(
                    &m("speed_amplitude_mps"),
                    *speed_amplitude_mps,
                    [0.0, 100.0],
                    "a speed (m/s)",
                )?;
                range(
                    &m("turn_rate_amplitude_rad_s"),
                    *turn_rate_amplitude_rad_s,
                    [-10.0, 10.0],
                    "a turn rate (rad/s)",
                )?;
                range(&m("period_s"), *period_s, [1.0, 1e7], "a period (s)")?;
                Some(start_m)
            }
            MotionSpec::FigureEight {
                start_m,
                half_width_m,
                half_height_m,
                period_s,
            } => {
                range(&m("half_width_m"), *half_width_m, [0.1, 1e5], "a size (m)")?;
                range(
                    &m("half_height_m"),
                    *half_height_m,
                    [0.1, 1e5],
                    "a size (m)",
                )?;
                range(&m("period_s"), *period_s, [1.0, 1e7], "a period (s)")?;
                Some(start_m)
            }
            MotionSpec::Aggressive {
                start_m,
                heading_deg,
                initial_speed_mps,
                phases,
            } => {
                range(
                    &m("heading_deg"),
                    *heading_deg,
                    [-360.0, 360.0],
                    "an angle (deg)",
                )?;
                range(
                    &m("initial_speed_mps"),
                    *initial_speed_mps,
                    [0.0, 100.0],
                    "a speed (m/s)",
                )?;
                need(
                    phases.len() <= 1000,
                    m("phases"),
                    "expected at most 1000 phases",
                )?;
                need(
                    phases
                        .iter()
                        .all(|[d, a]| within(*d, [1e-3, 1e7]) && within(*a, [-20.0, 20.0])),
                    m("phases"),
                    "expected [duration s in [0.001, 1e7], acceleration m/s² in [-20, 20]] pairs",
                )?;
                Some(start_m)
            }
            MotionSpec::Route { route, speed_mps } => {
                need(
                    scene.route(route).is_some(),
                    m("route"),
                    format!(
                        "the scene has no route `{}` (it has: {})",
                        super::source::clip(route),
                        scene
                            .routes
                            .iter()
                            .map(|r| super::source::clip(&r.name))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )?;
                range(&m("speed_mps"), *speed_mps, [0.01, 100.0], "a speed (m/s)")?;
                let on_ground = scene.route(route).is_some_and(|r| {
                    r.waypoints_m
                        .iter()
                        .all(|w| w[0].abs() <= gx / 2.0 && w[1].abs() <= gy / 2.0)
                });
                need(
                    on_ground,
                    m("route"),
                    format!(
                        "route `{}` leaves the ground (±{} × ±{} m)",
                        super::source::clip(route),
                        gx / 2.0,
                        gy / 2.0
                    ),
                )?;
                None
            }
        };
        if let Some(start) = start {
            coordinates(&m("start_m"), start)?;
            need(
                start[0].abs() <= gx / 2.0 && start[1].abs() <= gy / 2.0,
                m("start_m"),
                format!(
                    "the target must start on the ground, within ±{} × ±{} m",
                    gx / 2.0,
                    gy / 2.0
                ),
            )?;
        }
    }

    need(
        (1..=MAX_BODIES).contains(&s.uavs.len()),
        "uavs",
        format!("a scenario needs 1 to {MAX_BODIES} UAVs"),
    )?;
    for (j, u) in s.uavs.iter().enumerate() {
        let p = |k: &str| format!("uavs[{j}].{k}");
        range(
            &p("altitude_m"),
            u.altitude_m,
            [1.0, 10_000.0],
            "an altitude (m)",
        )?;
        range(
            &p("max_accel_mps2"),
            u.max_accel_mps2,
            [0.01, 100.0],
            "an acceleration limit (m/s²)",
        )?;
        range(
            &p("max_speed_mps"),
            u.max_speed_mps,
            [0.01, MAX_SPEED_MPS],
            "a speed limit (m/s)",
        )?;
        coordinates(&p("start"), &u.start[..2])?;
        let speed = u.start[2].hypot(u.start[3]);
        need(
            speed.is_finite() && speed <= u.max_speed_mps,
            p("start"),
            format!(
                "expected [x, y, vx, vy] with a speed within max_speed_mps = {} m/s, got {speed} m/s",
                u.max_speed_mps
            ),
        )?;
        need(
            u.target < s.targets.len(),
            p("target"),
            format!(
                "expected a target index below {}, got {}",
                s.targets.len(),
                u.target
            ),
        )?;
        range(
            &p("fov_half_angle_deg"),
            u.fov_half_angle_deg,
            [0.1, 89.9],
            "an angle (deg)",
        )?;
        let [h0, h1] = u.altitude_band_m;
        need(
            within(h0, [0.0, 1e5]) && within(h1, [0.0, 1e5]) && h0 < h1,
            p("altitude_band_m"),
            format!("expected [h0, h_max] with 0 ≤ h0 < h_max ≤ 100000 m, got [{h0}, {h1}]"),
        )?;
        let c = &u.camera;
        for (key, side) in [("width_px", c.width_px), ("height_px", c.height_px)] {
            need(
                (MIN_IMAGE_SIDE_PX..=MAX_IMAGE_SIDE_PX).contains(&side),
                p(&format!("camera.{key}")),
                format!(
                    "expected an image side in [{MIN_IMAGE_SIDE_PX}, {MAX_IMAGE_SIDE_PX}] px, got {side}"
                ),
            )?;
        }
        range(
            &p("camera.vertical_fov_deg"),
            c.vertical_fov_deg,
            [1.0, 170.0],
            "a field of view (deg)",
        )?;
        each(
            &p("camera.distortion"),
            &c.distortion,
            [-2.0, 2.0],
            "Brown–Conrady coefficients [k1, k2, p1, p2]",
        )?;
        range(
            &p("gimbal_max_rate_deg_s"),
            u.gimbal_max_rate_deg_s,
            [0.1, 3600.0],
            "a rate (deg/s)",
        )?;
        if let Some(aim) = &u.initial_aim_m {
            coordinates(&p("initial_aim_m"), aim)?;
        }
        range(
            &p("noise_var_m2"),
            u.noise_var_m2,
            [0.0, 1e4],
            "a variance σ² (m²)",
        )?;
        above(
            &p("los_min_visible_fraction"),
            u.los_min_visible_fraction,
            0.0,
            1.0,
            "a share",
        )?;
        range(
            &p("pixel_noise_std_px"),
            u.pixel_noise_std_px,
            [0.0, 100.0],
            "a standard deviation (px)",
        )?;
        range(
            &p("attitude_noise_std_deg"),
            u.attitude_noise_std_deg,
            [0.0, 10.0],
            "a standard deviation (deg)",
        )?;
        let pixels = c.width_px as usize * c.height_px as usize;
        need(
            (1..=pixels).contains(&u.min_target_pixels),
            p("min_target_pixels"),
            format!(
                "expected a pixel count in [1, {pixels}] (the image size), got {}",
                u.min_target_pixels
            ),
        )?;
        need(
            within(u.target_height_m, [0.0, 100.0]) && u.target_height_m < u.altitude_m,
            p("target_height_m"),
            format!(
                "expected a height in [0, 100] m below the UAV's altitude, got {}",
                u.target_height_m
            ),
        )?;
    }
    Ok(())
}

/// The tracker tuning's ranges, shared by scenario files (`key` gives `tracking.rho`) and the
/// analytic options (`key` gives the option's name).
pub(crate) fn tracking(
    t: &TrackingSpec,
    trackers: &[super::TrackerKind],
    key: impl Fn(&str) -> String,
) -> Check {
    let min_m = 3 + usize::from(t.affine);
    need(
        (min_m..=1000).contains(&t.snapshots),
        key("snapshots"),
        format!(
            "expected m in [{min_m}, 1000] ({min_m} is the least for the {} observable), got {}",
            if t.affine { "affine" } else { "position" },
            t.snapshots
        ),
    )?;
    above(&key("rho"), t.rho, 0.0, 1.0, "a forgetting factor ρ")?;
    range(&key("beta"), t.beta, [0.0, 100.0], "β")?;
    each(&key("q_diag"), &t.q_diag, [0.0, 1e6], "weights")?;
    each(&key("r_diag"), &t.r_diag, [1e-6, 1e6], "weights")?;
    range(
        &key("kf_process_noise"),
        t.kf_process_noise,
        [1e-8, 1e4],
        "a spectral density (m²/s³)",
    )?;
    range(
        &key("imm_process_noise"),
        t.imm_process_noise,
        [1e-6, 1e4],
        "a spectral density (m²/s³)",
    )?;
    range(
        &key("imm_turn_rate_rad_s"),
        t.imm_turn_rate_rad_s,
        [1e-4, 3.0],
        "a turn rate (rad/s)",
    )?;
    range(
        &key("imm_switch_probability"),
        t.imm_switch_probability,
        [1e-6, 0.5],
        "a probability",
    )?;
    need(
        (1..=100_000).contains(&t.qlearning_samples),
        key("qlearning_samples"),
        format!("expected N in [1, 100000], got {}", t.qlearning_samples),
    )?;
    // N below the regression's unknowns leaves it underdetermined: refused unless asked for
    // (to show the failure).
    let lstd = t.qlearning_estimator == super::format::QEstimatorSpec::Lstd;
    for &kind in trackers {
        let Some(n) = super::convert::qlearning_unknowns(kind, t) else {
            continue;
        };
        need(
            t.qlearning_samples >= n || t.qlearning_allow_underdetermined,
            key("qlearning_samples"),
            format!(
                "{} estimates {n} unknowns per interval ({} Q-function parameters{}), so N \
                 must be at least {n}, got {} (set qlearning_allow_underdetermined to run it \
                 anyway and see it fail)",
                kind.name(),
                n - usize::from(lstd),
                if lstd { " and LSTD-Q's constant" } else { "" },
                t.qlearning_samples
            ),
        )?;
    }
    range(
        &key("qlearning_rls_scale"),
        t.qlearning_rls_scale,
        [1.0, 1e14],
        "β",
    )?;
    range(
        &key("qlearning_exploration_std"),
        t.qlearning_exploration_std,
        [1e-6, 100.0],
        "an acceleration (m/s²)",
    )?;
    above(
        &key("qlearning_discount"),
        t.qlearning_discount,
        0.0,
        1.0,
        "a discount factor γ",
    )?;
    range(
        &key("qlearning_reference_noise"),
        t.qlearning_reference_noise,
        [1e-8, 1e4],
        "a spectral density (m²/s³)",
    )?;
    need(
        t.qlearning_settle_steps <= 100_000,
        key("qlearning_settle_steps"),
        "expected at most 100000 steps",
    )?;
    Ok(())
}
