//! Target motion classes (Section 3.7, DESIGN.md §3): the planar velocity a ground vehicle is
//! commanded to drive, as a function of time and position, limited to the target's top speed v̄_t.
//!
//! - constant velocity;
//! - linear system ṗ = G (p − c) with G = −λ I + ω J — a slowly decaying spiral about c; sampled
//!   every Ts it is the discrete linear system p_{k+1} − c = e^{G Ts} (p_k − c);
//! - nonlinear with time-varying input: a figure-eight (Lissajous) path;
//! - aggressive: hard acceleration and braking along a heading, then cruise (Fig. 3.8);
//! - route following along a street polyline (pure pursuit: head for the point a look-ahead
//!   distance further along the route than the vehicle's projection on it).
//!
//! [`TargetMotion::sample`] integrates the command directly (RK4) for the analytic closed loop.

use nalgebra::Vector2;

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
        heading_rad: f64,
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
                heading_rad,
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
                Vector2::new(heading_rad.cos(), heading_rad.sin()) * speed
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

    #[test]
    fn aggressive_profile_reaches_the_scheduled_speeds_and_never_exceeds_the_limit() {
        let m = TargetMotion {
            class: MotionClass::Aggressive {
                heading_rad: 0.0,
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
