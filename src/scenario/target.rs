//! `[[targets]]`: a target vehicle and its motion class — the spec ([`TargetSpec`],
//! [`MotionSpec`]), the ranges of each class's parameters, checked as the spec converts into a
//! [`MotionRequest`], and the request resolved in the scene (a route looked up, the start on the
//! ground) into the simulator's [`TargetMotion`].

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};
use skytrack_sim::fixed_array::{exact, exact_each};
use skytrack_sim::motion::{MotionClass, TargetMotion};
use skytrack_sim::scene::{Building, Scene};
use skytrack_sim::world::VEHICLE_SIZE_M;

use crate::config::check::{Check, each, need, range, within};
use crate::config::{Invalid, clip};

/// Largest |coordinate| of anything placed in a scene (m).
pub use skytrack_sim::scene::MAX_COORDINATE_M;

/// A target vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Top speed v̄_t (m/s).
    #[serde(default = "default_max_speed")]
    pub max_speed_mps: f64,
    /// How it moves.
    pub motion: MotionSpec,
}

/// A motion class and its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "class", rename_all = "kebab-case", deny_unknown_fields)]
pub enum MotionSpec {
    /// Constant velocity.
    Cv {
        /// Start [east, north] (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Velocity (m/s).
        #[serde(deserialize_with = "exact")]
        velocity_mps: [f64; 2],
    },
    /// Spiral ṗ = (−λ I + ω J)(p − c), the uncontrolled linear system (`class = "linear"` is
    /// accepted too: the name it had before the controlled linear class existed).
    #[serde(alias = "linear")]
    Spiral {
        /// Start (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Centre c (m).
        #[serde(deserialize_with = "exact")]
        centre_m: [f64; 2],
        /// λ (1/s).
        decay_per_s: f64,
        /// ω (rad/s).
        turn_rate_rad_s: f64,
    },
    /// The controlled linear system: the double integrator driven by a rotating input of
    /// constant magnitude.
    ControlledLinear {
        /// Start (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Velocity at t = 0 (m/s).
        #[serde(deserialize_with = "exact")]
        velocity_mps: [f64; 2],
        /// Input magnitude (m/s²).
        accel_mps2: f64,
        /// Period of the input's rotation (s).
        period_s: f64,
    },
    /// A unicycle whose speed and turn rate vary sinusoidally in time.
    Unicycle {
        /// Start (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Heading at t = 0, counter-clockwise from east (deg).
        heading_deg: f64,
        /// Mean speed (m/s).
        speed_mps: f64,
        /// Speed amplitude (m/s).
        speed_amplitude_mps: f64,
        /// Turn-rate amplitude (rad/s).
        turn_rate_amplitude_rad_s: f64,
        /// Period of both inputs (s).
        period_s: f64,
    },
    /// Figure-eight.
    FigureEight {
        /// Start (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Half width (m).
        half_width_m: f64,
        /// Half height (m).
        half_height_m: f64,
        /// Period (s).
        period_s: f64,
    },
    /// Hard acceleration and braking along a heading.
    Aggressive {
        /// Start (m).
        #[serde(deserialize_with = "exact")]
        start_m: [f64; 2],
        /// Heading, counter-clockwise from east (deg).
        heading_deg: f64,
        /// Speed at t = 0 (m/s).
        initial_speed_mps: f64,
        /// [duration s, acceleration m/s²] phases.
        #[serde(deserialize_with = "exact_each")]
        phases: Vec<[f64; 2]>,
    },
    /// Follow a route of the scene.
    Route {
        /// Route name in the scene.
        route: String,
        /// Cruise speed (m/s).
        speed_mps: f64,
    },
}

fn default_max_speed() -> f64 {
    8.0
}

/// Coordinates within the world's extent.
pub fn coordinates(key: &str, v: &[f64]) -> Check {
    each(
        key,
        v,
        [-MAX_COORDINATE_M, MAX_COORDINATE_M],
        "coordinates (m)",
    )
}

/// A motion as the scenario states it, its parameters checked: a class with its start, or a
/// route of the scene (resolved by [`MotionRequest::in_scene`]).
#[derive(Debug, Clone, PartialEq)]
pub enum MotionRequest {
    /// A motion class from a start [east, north] (m).
    Class {
        /// The class and its parameters.
        class: MotionClass,
        /// Where it starts.
        start: Vector2<f64>,
    },
    /// Follow the scene's route `name` at `speed_mps`.
    Route {
        /// The route's name.
        name: String,
        /// Cruise speed (m/s).
        speed_mps: f64,
    },
}

fn xy(a: &[f64; 2]) -> Vector2<f64> {
    Vector2::new(a[0], a[1])
}

fn period(key: &str, v: f64) -> Check {
    range(key, v, [1.0, 1e7], "a period (s)")
}

fn heading(key: &str, v: f64) -> Check {
    range(key, v, [-360.0, 360.0], "an angle (deg)")
}

fn velocity(key: &str, v: &[f64; 2]) -> Check {
    each(key, v, [-100.0, 100.0], "velocities (m/s)")
}

impl TryFrom<&MotionSpec> for MotionRequest {
    type Error = Invalid;

    /// Each class's parameters against their ranges (keys relative to the motion table).
    fn try_from(spec: &MotionSpec) -> Result<Self, Invalid> {
        let (class, start) = match spec {
            MotionSpec::Cv {
                start_m,
                velocity_mps,
            } => {
                velocity("velocity_mps", velocity_mps)?;
                let velocity = xy(velocity_mps);
                (MotionClass::ConstantVelocity { velocity }, start_m)
            }
            MotionSpec::Spiral {
                start_m,
                centre_m,
                decay_per_s,
                turn_rate_rad_s,
            } => (spiral(centre_m, *decay_per_s, *turn_rate_rad_s)?, start_m),
            MotionSpec::ControlledLinear {
                start_m,
                velocity_mps,
                accel_mps2,
                period_s,
            } => {
                velocity("velocity_mps", velocity_mps)?;
                range(
                    "accel_mps2",
                    *accel_mps2,
                    [0.0, 20.0],
                    "an acceleration (m/s²)",
                )?;
                period("period_s", *period_s)?;
                let linear = MotionClass::ControlledLinear {
                    initial_velocity: xy(velocity_mps),
                    accel_mps2: *accel_mps2,
                    period_s: *period_s,
                };
                (linear, start_m)
            }
            MotionSpec::Unicycle { start_m, .. } => (unicycle(spec)?, start_m),
            MotionSpec::FigureEight {
                start_m,
                half_width_m,
                half_height_m,
                period_s,
            } => {
                range("half_width_m", *half_width_m, [0.1, 1e5], "a size (m)")?;
                range("half_height_m", *half_height_m, [0.1, 1e5], "a size (m)")?;
                period("period_s", *period_s)?;
                let eight = MotionClass::FigureEight {
                    half_width_m: *half_width_m,
                    half_height_m: *half_height_m,
                    period_s: *period_s,
                };
                (eight, start_m)
            }
            MotionSpec::Aggressive { start_m, .. } => (aggressive(spec)?, start_m),
            MotionSpec::Route { route, speed_mps } => {
                range("speed_mps", *speed_mps, [0.01, 100.0], "a speed (m/s)")?;
                return Ok(MotionRequest::Route {
                    name: route.clone(),
                    speed_mps: *speed_mps,
                });
            }
        };
        coordinates("start_m", start)?;
        Ok(MotionRequest::Class {
            class,
            start: xy(start),
        })
    }
}

/// ṗ = (−λ I + ω J)(p − c).
fn spiral(
    centre_m: &[f64; 2],
    decay_per_s: f64,
    turn_rate_rad_s: f64,
) -> Result<MotionClass, Invalid> {
    coordinates("centre_m", centre_m)?;
    range("decay_per_s", decay_per_s, [-1.0, 1.0], "a rate (1/s)")?;
    range(
        "turn_rate_rad_s",
        turn_rate_rad_s,
        [-10.0, 10.0],
        "a turn rate (rad/s)",
    )?;
    Ok(MotionClass::Linear {
        centre: xy(centre_m),
        decay_per_s,
        turn_rate_rad_s,
    })
}

/// The unicycle's class (`spec` is a [`MotionSpec::Unicycle`]).
fn unicycle(spec: &MotionSpec) -> Result<MotionClass, Invalid> {
    let &MotionSpec::Unicycle {
        heading_deg,
        speed_mps,
        speed_amplitude_mps,
        turn_rate_amplitude_rad_s,
        period_s,
        ..
    } = spec
    else {
        return Err(Invalid::at("class", "expected `unicycle`"));
    };
    heading("heading_deg", heading_deg)?;
    let speed = "a speed (m/s)";
    range("speed_mps", speed_mps, [0.0, 100.0], speed)?;
    range(
        "speed_amplitude_mps",
        speed_amplitude_mps,
        [0.0, 100.0],
        speed,
    )?;
    range(
        "turn_rate_amplitude_rad_s",
        turn_rate_amplitude_rad_s,
        [-10.0, 10.0],
        "a turn rate (rad/s)",
    )?;
    period("period_s", period_s)?;
    Ok(MotionClass::Unicycle {
        heading_ccw_from_east_rad: heading_deg.to_radians(),
        speed_mps,
        speed_amplitude_mps,
        turn_rate_amplitude_rad_s,
        period_s,
    })
}

/// Hard acceleration and braking along a heading (`spec` is a [`MotionSpec::Aggressive`]).
fn aggressive(spec: &MotionSpec) -> Result<MotionClass, Invalid> {
    let MotionSpec::Aggressive {
        heading_deg,
        initial_speed_mps,
        phases,
        ..
    } = spec
    else {
        return Err(Invalid::at("class", "expected `aggressive`"));
    };
    heading("heading_deg", *heading_deg)?;
    range(
        "initial_speed_mps",
        *initial_speed_mps,
        [0.0, 100.0],
        "a speed (m/s)",
    )?;
    need(
        phases.len() <= 1000,
        "phases",
        "expected at most 1000 phases",
    )?;
    need(
        phases
            .iter()
            .all(|[d, a]| within(*d, [1e-3, 1e7]) && within(*a, [-20.0, 20.0])),
        "phases",
        "expected [duration s in [0.001, 1e7], acceleration m/s² in [-20, 20]] pairs",
    )?;
    Ok(MotionClass::Aggressive {
        heading_ccw_from_east_rad: heading_deg.to_radians(),
        initial_speed_mps: *initial_speed_mps,
        phases: phases.iter().map(|[d, a]| (*d, *a)).collect(),
    })
}

impl MotionRequest {
    /// The motion in `scene`, limited to `max_speed_mps`: a route looked up (it must exist and
    /// stay on the ground), a class's start on the ground (keys relative to the motion table).
    pub fn in_scene(self, scene: &Scene, max_speed_mps: f64) -> Result<TargetMotion, Invalid> {
        let [gx, gy] = scene.ground_size_m;
        let on_ground = |p: &[f64; 2]| p[0].abs() <= gx / 2.0 && p[1].abs() <= gy / 2.0;
        let (class, start) = match self {
            MotionRequest::Class { class, start } => {
                need(
                    on_ground(&[start[0], start[1]]),
                    "start_m",
                    format!(
                        "the target must start on the ground, within ±{} × ±{} m",
                        gx / 2.0,
                        gy / 2.0
                    ),
                )?;
                (class, start)
            }
            MotionRequest::Route { name, speed_mps } => {
                let route = scene.route(&name).ok_or_else(|| {
                    Invalid::at(
                        "route",
                        format!(
                            "the scene has no route `{}` (it has: {})",
                            clip(&name),
                            scene
                                .routes
                                .iter()
                                .map(|r| clip(&r.name))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })?;
                need(
                    route.waypoints_m.iter().all(on_ground),
                    "route",
                    format!(
                        "route `{}` leaves the ground (±{} × ±{} m)",
                        clip(&name),
                        gx / 2.0,
                        gy / 2.0
                    ),
                )?;
                let waypoints: Vec<Vector2<f64>> = route.waypoints_m.iter().map(xy).collect();
                let start = waypoints.first().copied().unwrap_or_default();
                let class = MotionClass::Route {
                    waypoints,
                    speed_mps,
                    closed: route.closed,
                };
                (class, start)
            }
        };
        Ok(TargetMotion {
            class,
            start,
            max_speed_mps,
        })
    }
}

/// The vehicle's footprint at its start, as a [`Building`]-shaped box for overlap tests.
pub fn start_footprint(m: &TargetMotion) -> Building {
    let v0 = m.velocity(0.0, &m.start);
    let yaw = if v0.norm() > 1e-9 {
        v0[1].atan2(v0[0])
    } else {
        0.0
    };
    Building {
        centre_m: [m.start[0], m.start[1]],
        size_m: [VEHICLE_SIZE_M[0], VEHICLE_SIZE_M[1]],
        height_m: VEHICLE_SIZE_M[2],
        yaw_ccw_from_east_deg: yaw.to_degrees(),
    }
}

/// A target spec as the run takes it: its motion, checked and resolved in `scene` (keys
/// relative to the target's table).
pub fn target_motion(spec: &TargetSpec, scene: &Scene) -> Result<TargetMotion, Invalid> {
    range(
        "max_speed_mps",
        spec.max_speed_mps,
        [0.01, 100.0],
        "a speed (m/s)",
    )?;
    let motion = crate::config::KeyPath::root().key("motion");
    MotionRequest::try_from(&spec.motion)
        .and_then(|m| m.in_scene(scene, spec.max_speed_mps))
        .map_err(|e| e.within(&motion))
}
