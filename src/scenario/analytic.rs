//! The analytic loop's spec: a target of one motion class measured as truth + Gaussian noise
//! with an optional gap mask, one UAV (or a team of them), the trackers to compare. Defaults are
//! the dissertation's Table 3.1 setting, with the tracker tuning of `[tracking]` (chosen on
//! training seeds; see [`TrackingSpec`]'s defaults). Written like a scenario file: a TOML table
//! (`skytrack run --analytic FILE.toml`, a study's `[analytic]`), edited by key path (`--set`,
//! study axes). The tuning's keys may also be written at the top level (`rho = 0.3`), as the
//! analytic options were before `[tracking]` existed; [`canonical_key`] maps them.
//!
//! [`AnalyticSetup::try_from`] checks every value (naming it by key path) and builds the domain
//! types the loop takes.

use std::sync::{Arc, OnceLock};

use nalgebra::{Vector2, Vector4};
use serde::{Deserialize, Serialize};
use skytrack_control::tracker::LqrDesign;
use skytrack_control::uav::UavModel;
use skytrack_sim::motion::{MotionClass, TargetMotion, TargetState};
use skytrack_sim::visibility::FovModel;

use super::consensus::{Consensus, ConsensusSpec, Team};
use super::kinds::TrackerKind;
use super::spec::{check_period_and_duration, check_trackers};
use super::tracking::{TrackerParams, TrackingSpec, Tuning};
use super::uav::MAX_SPEED_MPS;
use crate::config::check::{Check, count, need, range, within};
use crate::config::{ConfigError, Document, Invalid, KeyPath, Override};
use crate::streams::Streams;

/// Where every analytic target starts (m): away from the world origin, so that a tracker whose
/// result depends on where the origin is (raw-position DMD) is not flattered by it.
pub const TARGET_START_M: [f64; 2] = [500.0, 300.0];
/// Name of an analytic document nobody wrote, in messages.
pub const ANALYTIC_DEFAULTS_NAME: &str = "<analytic defaults (Table 3.1)>";

/// The motion classes the analytic loop offers (Section 3.7), with the default parameters of
/// each. All start at [`TARGET_START_M`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetClass {
    /// Constant velocity (6, 3) m/s (Fig. 3.5).
    Cv,
    /// A controlled linear system (Fig. 3.6): the double integrator driven by a rotating input
    /// of 0.5 m/s², period 40 s, from (4, −1.2) m/s.
    Linear,
    /// A nonlinear system with time-varying input (Fig. 3.7): a unicycle with speed
    /// 6 + 1.5 sin(2πt/40) m/s and turn rate (4/15) sin(2πt/40) rad/s, peak acceleration 2 m/s².
    Nonlinear,
    /// Aggressive (Fig. 3.8): hard acceleration to v̄_t and hard braking along a heading, then
    /// cruise.
    Aggressive,
    /// The uncontrolled linear system: a spiral ×0.99 and 0.08 rad per 2 s about a centre
    /// (150, 20) m from the start — exactly representable by a 2×2 operator only when the centre
    /// is the world origin.
    Spiral,
}

impl std::str::FromStr for TargetClass {
    type Err = String;
    /// `cv`, `linear`, `nonlinear`, `aggressive` or `spiral`.
    fn from_str(s: &str) -> Result<Self, String> {
        crate::config::parse_name(s)
    }
}

impl TargetClass {
    /// Every class, in the order of Section 3.7.
    pub const ALL: [TargetClass; 5] = [
        TargetClass::Cv,
        TargetClass::Linear,
        TargetClass::Nonlinear,
        TargetClass::Aggressive,
        TargetClass::Spiral,
    ];

    /// The name used on the command line and in file names.
    pub fn name(self) -> &'static str {
        match self {
            TargetClass::Cv => "cv",
            TargetClass::Linear => "linear",
            TargetClass::Nonlinear => "nonlinear",
            TargetClass::Aggressive => "aggressive",
            TargetClass::Spiral => "spiral",
        }
    }

    /// The motion this class stands for, limited to `max_speed_mps`.
    pub fn motion(self, max_speed_mps: f64) -> TargetMotion {
        let start = Vector2::from(TARGET_START_M);
        let class = match self {
            TargetClass::Cv => MotionClass::ConstantVelocity {
                velocity: Vector2::new(6.0, 3.0),
            },
            TargetClass::Linear => MotionClass::ControlledLinear {
                initial_velocity: Vector2::new(4.0, -1.2),
                accel_mps2: 0.5,
                period_s: 40.0,
            },
            TargetClass::Nonlinear => MotionClass::Unicycle {
                heading_ccw_from_east_rad: 0.0,
                speed_mps: 6.0,
                speed_amplitude_mps: 1.5,
                turn_rate_amplitude_rad_s: 4.0 / 15.0,
                period_s: 40.0,
            },
            TargetClass::Aggressive => MotionClass::Aggressive {
                heading_ccw_from_east_rad: 30f64.to_radians(),
                initial_speed_mps: 2.0,
                phases: vec![
                    (6.0, 0.0),
                    (3.0, 2.0),
                    (10.0, 0.0),
                    (3.0, -2.0),
                    (8.0, 0.0),
                    (4.0, 1.0),
                ],
            },
            TargetClass::Spiral => MotionClass::Linear {
                centre: start - Vector2::new(150.0, 20.0),
                decay_per_s: -(0.99f64.ln()) / 2.0,
                turn_rate_rad_s: 0.04,
            },
        };
        TargetMotion {
            class,
            start,
            max_speed_mps,
        }
    }
}

/// Everything an analytic run depends on. Defaults: the dissertation's Table 3.1 setting.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnalyticSpec {
    /// Target motion class.
    pub class: TargetClass,
    /// Control / sampling period Ts (s).
    pub ts_s: f64,
    /// Simulated time (s); the run has round(duration / Ts) steps.
    pub duration_s: f64,
    /// UAV altitude h (m).
    pub altitude_m: f64,
    /// Camera FOV half-angle θ (deg), for c(h) = h tan θ (2.5).
    pub fov_half_angle_deg: f64,
    /// Measurement noise variance σ² per axis (m²).
    pub noise_var_m2: f64,
    /// Steps without measurement, as inclusive ranges [first, last] of step indices.
    pub gaps: Vec<(usize, usize)>,
    /// Measure only while the target is inside the camera footprint, d_k < c(h) (2.5), as the
    /// dissertation's measurement phase assumes; off: truth + noise at every step.
    pub fov_gating: bool,
    /// Seed of the run's random streams.
    pub seed: u64,
    /// Acceleration limit ū per axis (m/s²); `inf` for none.
    pub max_accel_mps2: f64,
    /// UAV speed limit v̄_a (m/s); `inf` for none.
    pub max_speed_mps: f64,
    /// Target speed limit v̄_t (m/s).
    pub target_max_speed_mps: f64,
    /// UAV start state relative to the target's start: [Δp_x, Δp_y, v_x, v_y] (m, m/s). The
    /// default, 15 m south at rest, puts the target inside the camera footprint c(h) at t = 0, as
    /// the dissertation's measurement phase assumes.
    pub uav_start: [f64; 4],
    /// Translation of the whole world, target and UAV alike (m): an experiment on a tracker's
    /// dependence on where the origin is.
    pub world_offset_m: [f64; 2],
    /// Trackers compared, in order.
    pub trackers: Vec<TrackerKind>,
    /// A team: one UAV per entry, each measuring with this σ² per axis (m²); empty: one UAV
    /// with `noise_var_m2`. Every UAV flies every tracker; `dg2-team`'s copies agree.
    pub team_noise_var_m2: Vec<f64>,
    /// Share of steps each team UAV has no measurement, drawn independently per UAV and step
    /// (occlusion stand-in); 0 for none.
    pub team_gap_share: f64,
    /// Each team UAV's altitude h (m), one per entry of `team_noise_var_m2` (Table 5.1 flies
    /// 60, 70 and 90 m); empty: every UAV at `altitude_m`. It sets each UAV's footprint c(h).
    pub team_altitude_m: Vec<f64>,
    /// Tracker tuning, as a scenario's `[tracking]`.
    pub tracking: TrackingSpec,
    /// How `dg2-team`'s copies agree, as a scenario's `[consensus]`.
    pub consensus: ConsensusSpec,
}

impl Default for AnalyticSpec {
    fn default() -> Self {
        Self {
            class: TargetClass::Cv,
            ts_s: 2.0,
            duration_s: 60.0,
            altitude_m: 50.0,
            fov_half_angle_deg: 30.0,
            noise_var_m2: 1.0,
            gaps: Vec::new(),
            fov_gating: false,
            seed: 1,
            max_accel_mps2: 5.0,
            max_speed_mps: 10.0,
            target_max_speed_mps: 8.0,
            uav_start: [0.0, -15.0, 0.0, 0.0],
            world_offset_m: [0.0, 0.0],
            trackers: TrackerKind::defaults(),
            team_noise_var_m2: Vec::new(),
            team_gap_share: 0.0,
            team_altitude_m: Vec::new(),
            tracking: TrackingSpec::default(),
            consensus: ConsensusSpec::default(),
        }
    }
}

/// The keys of `[tracking]`, which an analytic spec may also write at its top level.
fn tracking_keys() -> &'static [&'static str] {
    crate::config::fields_of::<TrackingSpec>()
}

/// The key path an analytic key stands for: a key of `[tracking]` written at the top level
/// (`rho`, `kf_process_noise`) is that key in `tracking`; any other key is itself.
pub fn canonical_key(key: &KeyPath) -> KeyPath {
    match key.first_key() {
        Some(k) if tracking_keys().contains(&k) => KeyPath::root().key("tracking").join(key),
        _ => key.clone(),
    }
}

/// The analytic spec of `doc` (a file, a study's `[analytic]` table, or nothing: the defaults)
/// with `overrides` applied, checked into the loop's setup; every error located where its value
/// came from.
pub fn from_document(doc: Document, overrides: &[Override]) -> Result<AnalyticSetup, ConfigError> {
    from_document_kept(doc, overrides).map(|(s, _)| s)
}

/// [`from_document`], and the document with the overrides applied (to say where a value the
/// setup was built with came from).
pub fn from_document_kept(
    mut doc: Document,
    overrides: &[Override],
) -> Result<(AnalyticSetup, Document), ConfigError> {
    normalise(&mut doc)?;
    let spec: AnalyticSpec = doc.apply(&canonical(overrides))?;
    let setup = AnalyticSetup::try_from(spec).map_err(|e| doc.invalid(e))?;
    Ok((setup, doc))
}

/// Moves the tuning's keys written at the top level of `doc` into its `tracking` table.
pub fn normalise(doc: &mut Document) -> Result<(), ConfigError> {
    doc.move_into("tracking", tracking_keys())
}

/// The overrides with their keys canonical ([`canonical_key`]).
pub fn canonical(overrides: &[Override]) -> Vec<Override> {
    overrides
        .iter()
        .map(|o| Override {
            key: canonical_key(&o.key),
            ..o.clone()
        })
        .collect()
}

/// A validated analytic run: what the loop is built from, and the spec it came from.
#[derive(Debug, Clone)]
pub struct AnalyticSetup {
    /// Control period Ts (s).
    pub ts_s: f64,
    /// Number of control steps.
    pub steps: usize,
    /// The run's random streams.
    pub streams: Streams,
    /// The target's motion (world offset applied).
    pub motion: TargetMotion,
    /// The UAVs' absolute start state [p_x, p_y, v_x, v_y].
    pub uav_start: Vector4<f64>,
    /// The UAVs' LQ design.
    pub design: LqrDesign,
    /// Each UAV's σ² and its trackers' parameters (one UAV, or the team's).
    pub uavs: Vec<(f64, TrackerParams)>,
    /// The trackers every UAV flies, in order.
    pub trackers: Vec<TrackerKind>,
    /// Steps without measurement (inclusive ranges).
    pub gaps: Vec<(usize, usize)>,
    /// Measure only inside each UAV's footprint c(h), of radius `footprints_m`.
    pub fov_gating: bool,
    /// Each UAV's c(h) (m), in the order of `uavs`.
    pub footprints_m: Vec<f64>,
    /// Share of steps each UAV misses at random.
    pub gap_share: f64,
    /// Steps of the transient: the m snapshots before the data-guided law may act.
    pub transient_steps: usize,
    /// The exchange settings (departures, drops) of the team.
    pub consensus: Consensus,
    /// The team of `dg2-team` (all the UAVs), when it flies.
    pub team: Option<Team>,
    /// The spec, defaults filled in (echoed in `summary.json`).
    pub spec: AnalyticSpec,
    /// The target's sampled truth, once it is asked for (it does not depend on the seed).
    truth: OnceLock<Arc<[TargetState]>>,
}

impl AnalyticSetup {
    /// The target's true state at every step: `motion` sampled every T_s (computed on first use
    /// and kept; copies made after share it).
    pub fn truth(&self) -> Arc<[TargetState]> {
        Arc::clone(
            self.truth
                .get_or_init(|| self.motion.sample(self.ts_s, self.steps).into()),
        )
    }

    /// The same run with another seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.streams = Streams::new(seed);
        self.spec.seed = seed;
        self
    }

    /// The residual threshold ε = β c(h) of Algorithm 1 (m).
    pub fn residual_threshold_m(&self) -> f64 {
        self.uavs
            .first()
            .map_or(0.0, |(_, p)| p.residual_threshold_m)
    }
}

/// A limit in (0, hi] or infinite (no limit).
fn limit(key: &str, v: f64, hi: f64) -> Check {
    need(
        v == f64::INFINITY || (v.is_finite() && v > 0.0 && v <= hi),
        key,
        format!("expected a limit in (0, {hi}] (or inf for none), got {v}"),
    )
}

impl AnalyticSpec {
    /// σ² of each UAV: the team's, or the one UAV's.
    pub fn uav_noise_vars(&self) -> Vec<f64> {
        if self.team_noise_var_m2.is_empty() {
            vec![self.noise_var_m2]
        } else {
            self.team_noise_var_m2.clone()
        }
    }

    /// h of each UAV: the team's, or every UAV at `altitude_m`.
    pub fn uav_altitudes_m(&self) -> Vec<f64> {
        if self.team_altitude_m.is_empty() {
            vec![self.altitude_m; self.uav_noise_vars().len()]
        } else {
            self.team_altitude_m.clone()
        }
    }

    /// The UAV's and the target's values.
    fn check_flight(&self) -> Check {
        check_period_and_duration(self.ts_s, self.duration_s)?;
        range(
            "altitude_m",
            self.altitude_m,
            [1.0, 10_000.0],
            "an altitude (m)",
        )?;
        range(
            "fov_half_angle_deg",
            self.fov_half_angle_deg,
            [0.1, 89.9],
            "an angle (deg)",
        )?;
        range(
            "noise_var_m2",
            self.noise_var_m2,
            [0.0, 1e4],
            "a variance σ² (m²)",
        )?;
        limit("max_accel_mps2", self.max_accel_mps2, 100.0)?;
        limit("max_speed_mps", self.max_speed_mps, MAX_SPEED_MPS)?;
        range(
            "target_max_speed_mps",
            self.target_max_speed_mps,
            [0.01, 100.0],
            "a speed (m/s)",
        )?;
        let v = Vector2::new(self.uav_start[2], self.uav_start[3]).norm();
        need(
            self.uav_start.iter().all(|c| c.is_finite()) && v <= self.max_speed_mps,
            "uav_start",
            "the start state must be finite and within the speed limit",
        )?;
        need(
            self.world_offset_m
                .iter()
                .all(|c| c.is_finite() && c.abs() <= 1e6),
            "world_offset_m",
            format!(
                "expected a translation within ±1e6 m per axis, got {:?}",
                self.world_offset_m
            ),
        )
    }

    /// The gap mask and the team's noise and gaps.
    fn check_measurements(&self, steps: usize) -> Check {
        count(
            "gaps",
            self.gaps.len(),
            [0, 10_000],
            "a count of gap ranges",
        )?;
        for (i, &(a, b)) in self.gaps.iter().enumerate() {
            need(
                a <= b && b < steps,
                &format!("gaps[{i}]"),
                format!("gap {a}-{b} is not within steps 0-{}", steps - 1),
            )?;
        }
        need(
            self.team_noise_var_m2.len() <= 64
                && self
                    .team_noise_var_m2
                    .iter()
                    .all(|v| within(*v, [0.0, 1e4])),
            "team_noise_var_m2",
            format!(
                "expected at most 64 variances σ² in [0, 10000] m², got {:?}",
                self.team_noise_var_m2
            ),
        )?;
        range(
            "team_gap_share",
            self.team_gap_share,
            [0.0, 0.95],
            "a share of steps",
        )?;
        need(
            self.team_altitude_m.is_empty()
                || (self.team_altitude_m.len() == self.team_noise_var_m2.len()
                    && self
                        .team_altitude_m
                        .iter()
                        .all(|h| within(*h, [1.0, 10_000.0]))),
            "team_altitude_m",
            format!(
                "expected one altitude in [1, 10000] m per entry of team_noise_var_m2 ({}), got \
                 {:?}",
                self.team_noise_var_m2.len(),
                self.team_altitude_m
            ),
        )
    }
}

impl TryFrom<AnalyticSpec> for AnalyticSetup {
    type Error = Invalid;

    fn try_from(spec: AnalyticSpec) -> Result<Self, Invalid> {
        let tracking = KeyPath::root().key("tracking");
        let consensus_key = KeyPath::root().key("consensus");
        spec.check_flight()?;
        let steps = (spec.duration_s / spec.ts_s + 1e-9).round() as usize;
        spec.check_measurements(steps)?;
        check_trackers(&spec.trackers)?;
        let tuning = Tuning::try_from(&spec.tracking).map_err(|e| e.within(&tracking))?;
        tuning
            .check_samples(&spec.trackers)
            .map_err(|e| e.within(&tracking))?;
        let consensus =
            Consensus::of(&spec.consensus, spec.ts_s).map_err(|e| e.within(&consensus_key))?;
        let vars = spec.uav_noise_vars();
        consensus
            .check_leave(vars.len())
            .map_err(|e| e.within(&consensus_key))?;
        let team = if spec.trackers.contains(&TrackerKind::Dg2Team) {
            let members = (0..vars.len()).collect();
            let team = consensus.team(0, members, &vars, tuning.affine());
            Some(team.map_err(|e| e.within(&consensus_key))?)
        } else {
            None
        };
        let design = UavModel::new(spec.ts_s, spec.max_accel_mps2, spec.max_speed_mps)
            .and_then(|model| tuning.design(model))
            .map_err(|e| {
                Invalid::at(
                    "ts_s",
                    "the LQ design (ts_s, max_accel_mps2, max_speed_mps, tracking.q_diag, \
                     tracking.r_diag) has no solution",
                )
                .caused_by(e)
            })?;
        // c(h) of (2.5); the analytic UAV flies at a fixed altitude inside any band.
        let fov = FovModel {
            half_angle_rad: spec.fov_half_angle_deg.to_radians(),
            min_altitude_m: 0.0,
            max_altitude_m: f64::INFINITY,
        };
        let footprints_m: Vec<f64> = spec
            .uav_altitudes_m()
            .iter()
            .map(|&h| fov.footprint_radius_m(h))
            .collect();
        let uavs = vars
            .iter()
            .zip(&footprints_m)
            .map(|(&v, &c)| (v, tuning.for_uav(v, c, spec.target_max_speed_mps)))
            .collect();
        let motion = spec
            .class
            .motion(spec.target_max_speed_mps)
            .translated(Vector2::from(spec.world_offset_m));
        let uav_start = Vector4::from(spec.uav_start)
            + Vector4::new(motion.start[0], motion.start[1], 0.0, 0.0);
        Ok(AnalyticSetup {
            ts_s: spec.ts_s,
            steps,
            streams: Streams::new(spec.seed),
            motion,
            uav_start,
            design,
            uavs,
            trackers: spec.trackers.clone(),
            gaps: spec.gaps.clone(),
            fov_gating: spec.fov_gating,
            footprints_m,
            gap_share: spec.team_gap_share,
            transient_steps: tuning.snapshots(),
            consensus,
            team,
            spec,
            truth: OnceLock::new(),
        })
    }
}

/// The analytic spec as `summary.json` and a study's `plan.json` echo it: the layout the
/// analytic options have always had, with the tuning's keys at the top level (which a spec may
/// be written in too), so that files written before `[tracking]` existed still compare equal.
#[derive(Debug, Clone, Copy)]
pub struct AnalyticEcho<'a>(pub &'a AnalyticSpec);

/// The tuning's keys in the order the flat layout has always written them: the learning's
/// before the UAV limits, the rest after them. A key added to `[tracking]` later is echoed
/// after these, without being listed here.
const ECHO_LEARNING: [&str; 6] = [
    "snapshots",
    "rho",
    "stable",
    "noise_correction",
    "affine",
    "beta",
];
const ECHO_TUNING: [&str; 14] = [
    "q_diag",
    "r_diag",
    "kf_process_noise",
    "imm_process_noise",
    "imm_turn_rate_rad_s",
    "imm_switch_probability",
    "qlearning_samples",
    "qlearning_allow_underdetermined",
    "qlearning_estimator",
    "qlearning_rls_scale",
    "qlearning_exploration_std",
    "qlearning_discount",
    "qlearning_settle_steps",
    "qlearning_reference_noise",
];

impl Serialize for AnalyticEcho<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::{Error, SerializeMap};
        let a = self.0;
        let tracking = toml::Table::try_from(&a.tracking).map_err(S::Error::custom)?;
        let mut m = s.serialize_map(None)?;
        let tuning = |m: &mut S::SerializeMap, keys: &[&str]| -> Result<(), S::Error> {
            keys.iter()
                .filter_map(|k| tracking.get(*k).map(|v| (k, v)))
                .try_for_each(|(k, v)| m.serialize_entry(k, v))
        };
        m.serialize_entry("class", &a.class)?;
        m.serialize_entry("ts_s", &a.ts_s)?;
        m.serialize_entry("duration_s", &a.duration_s)?;
        m.serialize_entry("altitude_m", &a.altitude_m)?;
        m.serialize_entry("fov_half_angle_deg", &a.fov_half_angle_deg)?;
        m.serialize_entry("noise_var_m2", &a.noise_var_m2)?;
        m.serialize_entry("gaps", &a.gaps)?;
        m.serialize_entry("fov_gating", &a.fov_gating)?;
        m.serialize_entry("seed", &a.seed)?;
        tuning(&mut m, &ECHO_LEARNING)?;
        m.serialize_entry("max_accel_mps2", &a.max_accel_mps2)?;
        m.serialize_entry("max_speed_mps", &a.max_speed_mps)?;
        m.serialize_entry("target_max_speed_mps", &a.target_max_speed_mps)?;
        tuning(&mut m, &ECHO_TUNING)?;
        let listed = |k: &str| ECHO_LEARNING.contains(&k) || ECHO_TUNING.contains(&k);
        for (k, v) in tracking.iter().filter(|(k, _)| !listed(k)) {
            m.serialize_entry(k, v)?;
        }
        m.serialize_entry("uav_start", &a.uav_start)?;
        m.serialize_entry("world_offset_m", &a.world_offset_m)?;
        m.serialize_entry("trackers", &a.trackers)?;
        m.serialize_entry("team_noise_var_m2", &a.team_noise_var_m2)?;
        m.serialize_entry("team_gap_share", &a.team_gap_share)?;
        // Written only when set, so that files of runs without it keep their bytes.
        if !a.team_altitude_m.is_empty() {
            m.serialize_entry("team_altitude_m", &a.team_altitude_m)?;
        }
        m.serialize_entry("consensus", &a.consensus)?;
        m.end()
    }
}

/// Where the echo ([`AnalyticEcho`]) holds the value of `key`: a key of `tracking` at the top
/// level, any other key where it is.
pub fn echo_key(key: &KeyPath) -> KeyPath {
    let tracking = KeyPath::root().key("tracking");
    match key.strip_prefix(&tracking) {
        Some(rest) if !rest.is_root() => rest,
        _ => key.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_echo_holds_every_field_once_and_reads_back_as_the_spec() {
        let spec = AnalyticSpec {
            tracking: TrackingSpec {
                rho: 0.7,
                ..TrackingSpec::default()
            },
            noise_var_m2: 4.0,
            team_noise_var_m2: vec![1.0, 4.0],
            team_altitude_m: vec![60.0, 70.0],
            ..AnalyticSpec::default()
        };
        // Without team altitudes the key is left out, as files written before it had it.
        let plain = serde_json::to_value(AnalyticEcho(&AnalyticSpec::default())).unwrap();
        assert!(plain.get("team_altitude_m").is_none());
        let echo = serde_json::to_value(AnalyticEcho(&spec)).unwrap();
        let nested = serde_json::to_value(&spec).unwrap();
        let (echo, nested) = (echo.as_object().unwrap(), nested.as_object().unwrap());
        let tracking = nested["tracking"].as_object().unwrap();
        assert_eq!(echo.len(), nested.len() - 1 + tracking.len());
        for (k, v) in tracking {
            assert_eq!(&echo[k], v, "{k}");
        }
        // The echo is an analytic spec in the flat spelling: it reads back as the same spec.
        let text = toml::to_string(&AnalyticEcho(&spec)).unwrap();
        let doc = Document::parse("echo.toml", &text).unwrap();
        let setup = from_document(doc, &[]).unwrap();
        assert_eq!(setup.spec, spec);
        assert_eq!(
            echo_key(&"tracking.rho".parse().unwrap()).to_string(),
            "rho"
        );
        assert_eq!(
            canonical_key(&"rho".parse().unwrap()).to_string(),
            "tracking.rho"
        );
        assert_eq!(
            canonical_key(&"class".parse().unwrap()).to_string(),
            "class"
        );
    }

    #[test]
    fn values_are_refused_by_key_path() {
        let refuse = |spec: AnalyticSpec| AnalyticSetup::try_from(spec).unwrap_err().to_string();
        let e = refuse(AnalyticSpec {
            noise_var_m2: -1.0,
            ..AnalyticSpec::default()
        });
        assert!(e.starts_with("noise_var_m2: expected a variance"), "{e}");
        let e = refuse(AnalyticSpec {
            gaps: vec![(100, 200)],
            ..AnalyticSpec::default()
        });
        assert!(
            e.starts_with("gaps[0]: gap 100-200 is not within steps 0-29"),
            "{e}"
        );
        let e = refuse(AnalyticSpec {
            tracking: TrackingSpec {
                rho: 0.0,
                ..TrackingSpec::default()
            },
            ..AnalyticSpec::default()
        });
        assert!(
            e.starts_with("tracking.rho: expected a forgetting factor"),
            "{e}"
        );
        assert!(
            AnalyticSetup::try_from(AnalyticSpec {
                max_accel_mps2: f64::INFINITY,
                max_speed_mps: f64::INFINITY,
                ..AnalyticSpec::default()
            })
            .is_ok()
        );
    }
}
