//! Target motion classes (Section 3.7; docs/design.md, "Motion classes"): the planar velocity a
//! ground vehicle is
//! commanded to drive, as a function of time and position, limited to the target's top speed v̄_t.
//!
//! - constant velocity;
//! - spiral: the uncontrolled linear system ṗ = G (p − c) with G = −λ I + ω J — a slowly decaying
//!   spiral about c; sampled every Ts it is the discrete linear system p_{k+1} − c = e^{G Ts} (p_k − c);
//! - controlled linear system: the double integrator p̈ = u driven by a bounded, rotating input;
//! - nonlinear with time-varying input: a unicycle whose speed and turn rate vary in time, or a
//!   figure-eight (Lissajous) path;
//! - aggressive: hard acceleration and braking along a heading, then cruise (Fig. 3.8);
//! - route following along a street polyline (pure pursuit: head for the point a look-ahead
//!   distance further along the route than the vehicle's projection on it).
//!
//! [`TargetMotion::sample`] integrates the command directly (RK4) for the analytic closed loop.

use nalgebra::{Matrix2, Vector2};

/// A motion class and its parameters (SI units, ENU).
#[derive(Debug, Clone, PartialEq)]
pub enum MotionClass {
    /// Constant velocity (m/s).
    ConstantVelocity {
        /// Velocity (m/s).
        velocity: Vector2<f64>,
    },
    /// ṗ = (−λ I + ω J)(p − c): a spiral with decay rate λ (1/s) and turn rate ω (rad/s).
    Linear {
        /// Spiral centre c (m).
        centre: Vector2<f64>,
        /// Decay rate λ (1/s); λ > 0 spirals in.
        decay_per_s: f64,
        /// Turn rate ω (rad/s), counter-clockwise positive.
        turn_rate_rad_s: f64,
    },
    /// The controlled linear system p̈ = u(t), u(t) = a [cos ωt, sin ωt] with ω = 2π/T: the input
    /// has constant magnitude a, and v(t) = v₀ + (a/ω) [sin ωt, 1 − cos ωt] circles about
    /// v₀ + (0, a/ω) (Fig. 3.6's "linear controlled" target).
    ControlledLinear {
        /// Velocity at t = 0, v₀ (m/s).
        initial_velocity: Vector2<f64>,
        /// Input magnitude a (m/s²).
        accel_mps2: f64,
        /// Period T of the input's rotation (s).
        period_s: f64,
    },
    /// A unicycle ṗ = s(t) [cos θ, sin θ], θ̇ = ω(t), with the time-varying inputs
    /// s(t) = s₀ + s₁ sin(2πt/T) and ω(t) = ω₀ sin(2πt/T), so
    /// θ(t) = θ₀ + (ω₀ T / 2π)(1 − cos(2πt/T)): a weaving path. Its acceleration
    /// √(ṡ² + (s ω)²) is (s₀ + s₁) ω₀ at t = T/4 (Fig. 3.7's target reaches 2 m/s²).
    Unicycle {
        /// Heading θ₀ at t = 0, counter-clockwise from east (rad).
        heading_ccw_from_east_rad: f64,
        /// Mean speed s₀ (m/s).
        speed_mps: f64,
        /// Speed amplitude s₁ (m/s).
        speed_amplitude_mps: f64,
        /// Turn-rate amplitude ω₀ (rad/s).
        turn_rate_amplitude_rad_s: f64,
        /// Period T of both inputs (s).
        period_s: f64,
    },
    /// p(t) = c + [a sin(ω t), b sin(2 ω t)] shifted so that p(0) is the start: a figure-eight
    /// driven by a time-varying input.
    FigureEight {
        /// Half width a (m).
        half_width_m: f64,
        /// Half height b (m).
        half_height_m: f64,
        /// Period 2π/ω of one full figure (s).
        period_s: f64,
    },
    /// Along a fixed heading, speed follows piecewise-constant accelerations, then cruises.
    Aggressive {
        /// Heading, counter-clockwise from east (rad).
        heading_ccw_from_east_rad: f64,
        /// Speed at t = 0 (m/s).
        initial_speed_mps: f64,
        /// (duration s, acceleration m/s²) phases, in order; after the last, constant speed.
        phases: Vec<(f64, f64)>,
    },
    /// Follow a waypoint polyline at a cruise speed; stop at the end unless closed.
    Route {
        /// Waypoints (m), in driving order.
        waypoints: Vec<Vector2<f64>>,
        /// Cruise speed (m/s).
        speed_mps: f64,
        /// Whether the last waypoint connects back to the first.
        closed: bool,
    },
}

/// Pure-pursuit look-ahead along a route (m).
pub const ROUTE_LOOKAHEAD_M: f64 = 4.0;

/// The polyline of a route as segments (closing segment included when closed).
fn route_segments(waypoints: &[Vector2<f64>], closed: bool) -> Vec<(Vector2<f64>, Vector2<f64>)> {
    let mut segs: Vec<_> = waypoints.windows(2).map(|w| (w[0], w[1])).collect();
    if closed && waypoints.len() > 2 {
        segs.push((waypoints[waypoints.len() - 1], waypoints[0]));
    }
    segs
}

/// Route velocity: toward the point [`ROUTE_LOOKAHEAD_M`] ahead of p's projection.
fn route_velocity(
    waypoints: &[Vector2<f64>],
    speed: f64,
    closed: bool,
    p: &Vector2<f64>,
) -> Vector2<f64> {
    let segs = route_segments(waypoints, closed);
    let lengths: Vec<f64> = segs.iter().map(|(a, b)| (b - a).norm()).collect();
    let total: f64 = lengths.iter().sum();
    if segs.is_empty() || total <= 0.0 {
        return Vector2::zeros();
    }
    // Arc length of the closest point.
    let mut best = (f64::INFINITY, 0.0);
    let mut s0 = 0.0;
    for ((a, b), len) in segs.iter().zip(&lengths) {
        let t = if *len > 0.0 {
            ((p - a).dot(&(b - a)) / (len * len)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = (a + (b - a) * t - p).norm();
        if d < best.0 {
            best = (d, s0 + t * len);
        }
        s0 += len;
    }
    let mut s = best.1 + ROUTE_LOOKAHEAD_M;
    if closed {
        s = s.rem_euclid(total);
    } else {
        s = s.min(total);
    }
    let mut goal = segs[segs.len() - 1].1;
    let mut acc = 0.0;
    for ((a, b), len) in segs.iter().zip(&lengths) {
        if s <= acc + len {
            goal = a + (b - a) * if *len > 0.0 { (s - acc) / len } else { 0.0 };
            break;
        }
        acc += len;
    }
    let to_goal = goal - p;
    let dist = to_goal.norm();
    if dist < 1e-9 {
        return Vector2::zeros();
    }
    // Slow down into the end of an open route.
    let scale = if closed {
        1.0
    } else {
        (dist / ROUTE_LOOKAHEAD_M).min(1.0)
    };
    to_goal * (speed * scale / dist)
}

/// A target: where it starts, how it moves, how fast it may go.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetMotion {
    /// The motion class.
    pub class: MotionClass,
    /// Position at t = 0 (m).
    pub start: Vector2<f64>,
    /// Top speed v̄_t (m/s); commands are limited to it.
    pub max_speed_mps: f64,
}

/// The target's true state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetState {
    /// Time (s).
    pub t_s: f64,
    /// Position (m).
    pub position: Vector2<f64>,
    /// Velocity (m/s).
    pub velocity: Vector2<f64>,
}

/// RK4 sub-step of the direct integration (s).
const INTEGRATION_DT_S: f64 = 0.01;

impl TargetMotion {
    /// The commanded velocity at time t and position p, limited to v̄_t.
    pub fn velocity(&self, t_s: f64, p: &Vector2<f64>) -> Vector2<f64> {
        let v = match &self.class {
            MotionClass::ConstantVelocity { velocity } => *velocity,
            MotionClass::Linear {
                centre,
                decay_per_s,
                turn_rate_rad_s,
            } => {
                let r = p - centre;
                Vector2::new(
                    -decay_per_s * r[0] - turn_rate_rad_s * r[1],
                    turn_rate_rad_s * r[0] - decay_per_s * r[1],
                )
            }
            MotionClass::ControlledLinear {
                initial_velocity,
                accel_mps2,
                period_s,
            } => {
                let w = std::f64::consts::TAU / period_s;
                let (s, c) = (w * t_s).sin_cos();
                initial_velocity + Vector2::new(s, 1.0 - c) * (accel_mps2 / w)
            }
            MotionClass::Unicycle {
                heading_ccw_from_east_rad,
                speed_mps,
                speed_amplitude_mps,
                turn_rate_amplitude_rad_s,
                period_s,
            } => {
                let w = std::f64::consts::TAU / period_s;
                let (s, c) = (w * t_s).sin_cos();
                let heading = heading_ccw_from_east_rad + turn_rate_amplitude_rad_s / w * (1.0 - c);
                Vector2::new(heading.cos(), heading.sin()) * (speed_mps + speed_amplitude_mps * s)
            }
            MotionClass::FigureEight {
                half_width_m,
                half_height_m,
                period_s,
            } => {
                let w = std::f64::consts::TAU / period_s;
                Vector2::new(
                    half_width_m * w * (w * t_s).cos(),
                    2.0 * half_height_m * w * (2.0 * w * t_s).cos(),
                )
            }
            MotionClass::Aggressive {
                heading_ccw_from_east_rad,
                initial_speed_mps,
                phases,
            } => {
                let mut speed = *initial_speed_mps;
                let mut t0 = 0.0;
                for &(duration, accel) in phases {
                    let dt = (t_s - t0).clamp(0.0, duration);
                    speed += accel * dt;
                    t0 += duration;
                }
                let speed = speed.max(0.0);
                Vector2::new(
                    heading_ccw_from_east_rad.cos(),
                    heading_ccw_from_east_rad.sin(),
                ) * speed
            }
            MotionClass::Route {
                waypoints,
                speed_mps,
                closed,
            } => route_velocity(waypoints, *speed_mps, *closed, p),
        };
        let speed = v.norm();
        if speed > self.max_speed_mps {
            v * (self.max_speed_mps / speed)
        } else {
            v
        }
    }

    /// The same motion in a world shifted by `offset` (m): every position it refers to (start,
    /// spiral centre, route waypoints) moves, velocities don't.
    pub fn translated(&self, offset: Vector2<f64>) -> TargetMotion {
        let mut class = self.class.clone();
        match &mut class {
            MotionClass::Linear { centre, .. } => *centre += offset,
            MotionClass::Route { waypoints, .. } => waypoints.iter_mut().for_each(|w| *w += offset),
            MotionClass::ConstantVelocity { .. }
            | MotionClass::ControlledLinear { .. }
            | MotionClass::Unicycle { .. }
            | MotionClass::FigureEight { .. }
            | MotionClass::Aggressive { .. } => {}
        }
        TargetMotion {
            class,
            start: self.start + offset,
            max_speed_mps: self.max_speed_mps,
        }
    }

    /// The operator 𝒜 with p_{k+1} = 𝒜 p_k of the positions sampled every `ts_s`, where one
    /// exists: the spiral about the origin, 𝒜 = e^{G T_s} = e^{−λ T_s} R(ω T_s). (About any other
    /// centre the map is affine, and no 2 × 2 operator is exact.)
    pub fn sampled_operator(&self, ts_s: f64) -> Option<Matrix2<f64>> {
        match self.class {
            MotionClass::Linear {
                centre,
                decay_per_s,
                turn_rate_rad_s,
            } if centre == Vector2::zeros() => {
                let (s, c) = (turn_rate_rad_s * ts_s).sin_cos();
                Some(Matrix2::new(c, -s, s, c) * (-decay_per_s * ts_s).exp())
            }
            _ => None,
        }
    }

    /// The true state every `ts_s` seconds for `steps` samples, from t = 0, by RK4.
    pub fn sample(&self, ts_s: f64, steps: usize) -> Vec<TargetState> {
        let substeps = (ts_s / INTEGRATION_DT_S).ceil().max(1.0) as usize;
        let h = ts_s / substeps as f64;
        let mut p = self.start;
        let mut out = Vec::with_capacity(steps);
        for k in 0..steps {
            let t = k as f64 * ts_s;
            out.push(TargetState {
                t_s: t,
                position: p,
                velocity: self.velocity(t, &p),
            });
            for i in 0..substeps {
                let ti = t + i as f64 * h;
                let k1 = self.velocity(ti, &p);
                let k2 = self.velocity(ti + h / 2.0, &(p + k1 * (h / 2.0)));
                let k3 = self.velocity(ti + h / 2.0, &(p + k2 * (h / 2.0)));
                let k4 = self.velocity(ti + h, &(p + k3 * h));
                p += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_velocity_is_a_straight_line() {
        let m = TargetMotion {
            class: MotionClass::ConstantVelocity {
                velocity: Vector2::new(6.0, 3.0),
            },
            start: Vector2::new(100.0, 40.0),
            max_speed_mps: 8.0,
        };
        let s = m.sample(2.0, 31);
        assert!((s[30].position - Vector2::new(460.0, 220.0)).norm() < 1e-9);
    }

    #[test]
    fn linear_class_samples_the_discrete_spiral() {
        // λ = −ln(0.99)/Ts, ω = 0.08/Ts: every Ts the map is 0.99 R(0.08) about the centre.
        let ts = 2.0;
        let m = TargetMotion {
            class: MotionClass::Linear {
                centre: Vector2::zeros(),
                decay_per_s: -(0.99f64.ln()) / ts,
                turn_rate_rad_s: 0.08 / ts,
            },
            start: Vector2::new(150.0, 20.0),
            max_speed_mps: 8.0,
        };
        let s = m.sample(ts, 31);
        let (sn, c) = 0.08f64.sin_cos();
        let a = nalgebra::Matrix2::new(c, -sn, sn, c) * 0.99;
        assert!((m.sampled_operator(ts).unwrap() - a).norm() < 1e-12);
        let off_centre = TargetMotion {
            class: MotionClass::Linear {
                centre: Vector2::new(1.0, 0.0),
                decay_per_s: 0.01,
                turn_rate_rad_s: 0.04,
            },
            ..m.clone()
        };
        assert!(off_centre.sampled_operator(ts).is_none());
        let mut p = Vector2::new(150.0, 20.0);
        for st in &s {
            assert!((st.position - p).norm() < 1e-7, "{} vs {p}", st.position);
            p = a * p;
        }
    }

    #[test]
    fn route_following_turns_the_corner_and_stops_at_the_end() {
        let m = TargetMotion {
            class: MotionClass::Route {
                waypoints: vec![
                    Vector2::new(0.0, 0.0),
                    Vector2::new(50.0, 0.0),
                    Vector2::new(50.0, 50.0),
                ],
                speed_mps: 5.0,
                closed: false,
            },
            start: Vector2::zeros(),
            max_speed_mps: 8.0,
        };
        let s = m.sample(1.0, 40);
        // At 5 m/s the car is on the first leg at t = 5 s and on the second at t = 15 s.
        assert!(
            (s[5].position - Vector2::new(25.0, 0.0)).norm() < 0.1,
            "{}",
            s[5].position
        );
        assert!((s[15].position[0] - 50.0).abs() < 1.0 && s[15].position[1] > 15.0);
        // Past 100 m of route it has stopped at the end.
        assert!((s[39].position - Vector2::new(50.0, 50.0)).norm() < 0.5);
        assert!(s[39].velocity.norm() < 0.5);
    }

    /// Acceleration magnitudes of a motion by central differences of its velocity (m/s²).
    fn accelerations(m: &TargetMotion, duration_s: f64) -> Vec<f64> {
        let dt = 1e-3;
        (1..(duration_s / dt) as usize)
            .map(|i| {
                let t = i as f64 * dt;
                let p = Vector2::zeros(); // neither class depends on the position
                ((m.velocity(t + dt, &p) - m.velocity(t - dt, &p)) / (2.0 * dt)).norm()
            })
            .collect()
    }

    #[test]
    fn controlled_linear_input_has_constant_magnitude_and_integrates_in_closed_form() {
        let (v0, a, period) = (Vector2::new(4.0, -1.0), 0.5, 40.0);
        let m = TargetMotion {
            class: MotionClass::ControlledLinear {
                initial_velocity: v0,
                accel_mps2: a,
                period_s: period,
            },
            start: Vector2::new(500.0, 300.0),
            max_speed_mps: 8.0,
        };
        for acc in accelerations(&m, 60.0) {
            assert!((acc - a).abs() < 1e-6, "{acc}");
        }
        // p(t) = p0 + v0 t + (a/ω)[(1 − cos ωt)/ω, t − sin(ωt)/ω], integrated by hand.
        let w = std::f64::consts::TAU / period;
        for st in m.sample(2.0, 31) {
            let t = st.t_s;
            let want = m.start
                + v0 * t
                + Vector2::new((1.0 - (w * t).cos()) / w, t - (w * t).sin() / w) * (a / w);
            assert!((st.position - want).norm() < 1e-7, "t = {t}");
        }
    }

    #[test]
    fn unicycle_acceleration_peaks_at_the_stated_value() {
        let (s0, s1, w0) = (6.0, 1.5, 4.0 / 15.0);
        let m = TargetMotion {
            class: MotionClass::Unicycle {
                heading_ccw_from_east_rad: 0.3,
                speed_mps: s0,
                speed_amplitude_mps: s1,
                turn_rate_amplitude_rad_s: w0,
                period_s: 40.0,
            },
            start: Vector2::zeros(),
            max_speed_mps: 8.0,
        };
        let peak = accelerations(&m, 120.0).into_iter().fold(0.0, f64::max);
        assert!((peak - (s0 + s1) * w0).abs() < 1e-4, "{peak}");
        assert!((peak - 2.0).abs() < 1e-4);
        // Speed s(t) and heading θ(t) in closed form at t = 10 s (a quarter period).
        let v = m.velocity(10.0, &Vector2::zeros());
        assert!((v.norm() - (s0 + s1)).abs() < 1e-12);
        let heading = 0.3 + w0 * 40.0 / std::f64::consts::TAU;
        assert!((v[1].atan2(v[0]) - heading).abs() < 1e-12);
    }

    #[test]
    fn translation_moves_every_position_and_no_velocity() {
        let offset = Vector2::new(1000.0, 1000.0);
        let spiral = TargetMotion {
            class: MotionClass::Linear {
                centre: Vector2::new(350.0, 280.0),
                decay_per_s: 0.005,
                turn_rate_rad_s: 0.04,
            },
            start: Vector2::new(500.0, 300.0),
            max_speed_mps: 8.0,
        };
        let (a, b) = (
            spiral.sample(2.0, 30),
            spiral.translated(offset).sample(2.0, 30),
        );
        for (a, b) in a.iter().zip(&b) {
            assert!((b.position - a.position - offset).norm() < 1e-9);
            assert!((b.velocity - a.velocity).norm() < 1e-9);
        }
    }

    #[test]
    fn aggressive_profile_reaches_the_scheduled_speeds_and_never_exceeds_the_limit() {
        let m = TargetMotion {
            class: MotionClass::Aggressive {
                heading_ccw_from_east_rad: 0.0,
                initial_speed_mps: 2.0,
                phases: vec![(3.0, 2.0), (4.0, 0.0), (2.0, -3.0)],
            },
            start: Vector2::zeros(),
            max_speed_mps: 8.0,
        };
        assert!((m.velocity(3.0, &Vector2::zeros())[0] - 8.0).abs() < 1e-12);
        assert!((m.velocity(100.0, &Vector2::zeros())[0] - 2.0).abs() < 1e-12);
        // Distance to t = 10: (2·3 + 2·9/2) + 8·4 + (8·2 − 3·4/2) + 2·1 = 15 + 32 + 10 + 2.
        let s = m.sample(10.0, 2);
        assert!((s[1].position[0] - 59.0).abs() < 1e-3);
        let fast = TargetMotion {
            class: MotionClass::FigureEight {
                half_width_m: 500.0,
                half_height_m: 500.0,
                period_s: 60.0,
            },
            start: Vector2::zeros(),
            max_speed_mps: 8.0,
        };
        for st in fast.sample(1.0, 120) {
            assert!(st.velocity.norm() <= 8.0 + 1e-12);
        }
    }
}
