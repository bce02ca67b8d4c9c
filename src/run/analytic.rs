//! The analytic closed loop: no physics, no rendering.
//!
//! A target from a motion class is integrated directly; each step it is measured as truth plus
//! Gaussian noise of variance σ² per axis (covariance σ² I), except on the steps of the gap
//! mask and, with FOV gating, while the target is outside the UAV's footprint d_k ≥ c(h). Every
//! tracker flies its own `UavCopy` from the same start and sees the *same* measurement stream,
//! so differences between trackers are the trackers' alone. A team (`team_noise_var_m2`) is one
//! UAV per σ², each with its own noise and gap streams; after every step its `dg2-team` copies
//! exchange through `TeamConsensus`.

use std::borrow::Borrow;

use nalgebra::{Matrix2, Vector2};
use rand::RngExt;
use rand::rngs::StdRng;
use skytrack_control::Measurement;
use skytrack_control::team::TeamConsensus;
use skytrack_sim::motion::TargetState;

use super::budget::Cost;
use super::copy::{CopyOf, UavCopy};
use super::error::RunError;
use super::external::TrackerChoice;
use super::noise::{draw_drops, gaussian};
use super::options::RunOptions;
use super::record::{CopyRecord, GapReason, RunRecord, SensedStep, TeamReport};
use crate::scenario::TrackerKind;
use crate::scenario::analytic::AnalyticSetup;

/// One UAV's measurement stream: truth + noise of its σ², or a gap.
fn measurement_stream(
    setup: &AnalyticSetup,
    truth: &[skytrack_sim::motion::TargetState],
    uav: usize,
    noise_var_m2: f64,
) -> Vec<Result<Measurement, GapReason>> {
    // UAV 0 keeps the run's own stream, so a team of one is the single-UAV run; the others
    // and the gap draws get streams of their own, and every step draws, so a gap never shifts
    // another step's noise.
    let mut rng = setup.streams.uav_noise(uav);
    let mut gaps = setup.streams.uav_gaps(uav);
    let sigma = noise_var_m2.sqrt();
    truth
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let w = Vector2::new(gaussian(&mut rng, sigma), gaussian(&mut rng, sigma));
            let occluded = gaps.random::<f64>() < setup.gap_share;
            if setup.gaps.iter().any(|&(a, b)| (a..=b).contains(&k)) {
                Err(GapReason::GapMask)
            } else if occluded {
                Err(GapReason::NotVisible)
            } else {
                Measurement::with_variance(s.position + w, noise_var_m2).map_err(GapReason::Refused)
            }
        })
        .collect()
}

/// Every UAV flies every tracker; copies in record order, UAV then tracker.
fn fleet(setup: &AnalyticSetup, trackers: &[TrackerChoice]) -> Result<Vec<UavCopy>, RunError> {
    let mut copies = Vec::new();
    for (j, (_, params)) in setup.uavs.iter().enumerate() {
        for choice in trackers {
            let of = CopyOf {
                uav: j,
                target: 0,
                gating: None,
            };
            copies.push(UavCopy::new(
                choice,
                of,
                &setup.design,
                params,
                setup.uav_start,
                setup.steps,
                setup.streams,
            )?);
        }
    }
    Ok(copies)
}

/// Runs the analytic closed loop.
pub fn analytic(setup: &AnalyticSetup, options: &RunOptions) -> Result<RunRecord, RunError> {
    let mut run = AnalyticRun::new(setup, options.clone())?;
    while !run.is_finished() {
        run.step()?;
    }
    Ok(run.finish())
}

/// An analytic run in progress, stepped one control period at a time ([`AnalyticRun::step`]);
/// [`analytic`] is this to the end. `S` is how the setup is held (borrowed, or shared).
pub struct AnalyticRun<S: Borrow<AnalyticSetup>> {
    setup: S,
    options: RunOptions,
    truth: std::sync::Arc<[TargetState]>,
    /// Each UAV's measurement stream, drawn up front.
    streams: Vec<Vec<Result<Measurement, GapReason>>>,
    copies: Vec<UavCopy>,
    per_uav: usize,
    team: Option<TeamConsensus>,
    drops: StdRng,
    /// Step k sensed and not yet acted on: every copy's measurement.
    sensed: Option<Vec<Result<Measurement, GapReason>>>,
    k: usize,
}

impl<S: Borrow<AnalyticSetup>> AnalyticRun<S> {
    /// Samples the target, draws every UAV's measurements and builds the copies; checks the
    /// budget first.
    pub fn new(setup: S, options: RunOptions) -> Result<Self, RunError> {
        let st = setup.borrow();
        let trackers = options.trackers(&st.trackers)?;
        options
            .budget
            .check(&Cost::of_analytic_flying(st, trackers.len()))?;
        let truth = st.truth();
        let streams = st
            .uavs
            .iter()
            .enumerate()
            .map(|(j, (v, _))| measurement_stream(st, &truth, j, *v))
            .collect();
        let copies = fleet(st, &trackers)?;
        // The team exchanges only among `dg2-team` copies: without any there is none.
        let team = st
            .team
            .as_ref()
            .filter(|_| trackers.iter().any(|t| t.id().is(TrackerKind::Dg2Team)))
            .map(|t| t.protocol())
            .transpose()
            .map_err(RunError::Tracker)?;
        Ok(Self {
            drops: st.streams.message_drops(),
            per_uav: trackers.len(),
            truth,
            streams,
            copies,
            team,
            sensed: None,
            k: 0,
            options,
            setup,
        })
    }

    /// The setup.
    pub fn setup(&self) -> &AnalyticSetup {
        self.setup.borrow()
    }

    /// Steps done.
    pub fn steps_done(&self) -> usize {
        self.k
    }

    /// Whether every step is done.
    pub fn is_finished(&self) -> bool {
        self.k >= self.setup().steps
    }

    /// The copies, in record order (UAV, then tracker).
    pub fn copies(&self) -> &[UavCopy] {
        &self.copies
    }

    /// The target's true state at step `k`.
    pub fn truth(&self, k: usize) -> Option<&TargetState> {
        self.truth.get(k)
    }

    /// One control step k: [`AnalyticRun::sense`], then [`AnalyticRun::act`].
    pub fn step(&mut self) -> Result<(), RunError> {
        self.sense()?;
        self.act()
    }

    /// Every copy's measurement at step k (its UAV's stream, gated by the footprint at the
    /// copy's position); does nothing when step k is sensed already.
    pub fn sense(&mut self) -> Result<(), RunError> {
        if self.sensed.is_some() {
            return Ok(());
        }
        let setup = self.setup.borrow();
        let (k, steps) = (self.k, setup.steps);
        let Some(s) = self.truth.get(k) else {
            return Err(RunError::Finished { steps });
        };
        self.options.check_cancel(k, steps)?;
        let sensed = self
            .copies
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let x = c.state();
                let footprint_m = setup.footprints_m[i / self.per_uav];
                let in_view = (Vector2::new(x[0], x[1]) - s.position).norm() < footprint_m;
                match self.streams[i / self.per_uav][k] {
                    Ok(_) if setup.fov_gating && !in_view => Err(GapReason::NotVisible),
                    other => other,
                }
            })
            .collect();
        self.sensed = Some(sensed);
        Ok(())
    }

    /// What copy `index` sensed at step k, sensed and not yet acted on (`None` otherwise).
    pub fn sensed(&self, index: usize) -> Option<SensedStep> {
        let m = *self.sensed.as_ref()?.get(index)?;
        Some(SensedStep {
            measurement: m,
            visibility: None,
        })
    }

    /// Every copy's tracker and UAV advance on step k's measurements (sensing them first if
    /// that is not done), the team exchanges; then k + 1 is next.
    pub fn act(&mut self) -> Result<(), RunError> {
        self.sense()?;
        let setup = self.setup.borrow();
        let (k, steps) = (self.k, setup.steps);
        let (Some(s), Some(sensed)) = (self.truth.get(k), self.sensed.take()) else {
            return Err(RunError::Finished { steps });
        };
        for (c, m) in self.copies.iter_mut().zip(sensed) {
            c.advance(m, s)?;
        }
        if let Some(team) = &mut self.team {
            // One draw per directed edge, whether or not this step exchanges.
            for &(uav, at) in &setup.consensus.leave {
                if at == k {
                    team.leave(uav);
                }
            }
            let n = setup.uavs.len();
            let dropped = draw_drops(&mut self.drops, n, &setup.consensus);
            let delivered = |from: usize, to: usize| !dropped[from * n + to];
            let mut members: Vec<_> = self
                .copies
                .iter_mut()
                .filter(|c| c.tracker().is(TrackerKind::Dg2Team))
                .filter_map(UavCopy::data_guided_mut)
                .collect();
            team.after_step(k, &mut members, &delivered)
                .map_err(RunError::Tracker)?;
        }
        self.k += 1;
        self.options.report(k + 1, steps);
        Ok(())
    }

    /// The record of the steps done.
    pub fn finish(self) -> RunRecord {
        let setup = self.setup.borrow();
        let n = setup.uavs.len();
        let truth = self.truth[..self.k.min(self.truth.len())].to_vec();
        let exact = setup.motion.sampled_operator(setup.ts_s);
        RunRecord {
            truth: vec![truth],
            copies: self
                .copies
                .into_iter()
                .map(|c| with_operator_error(c.finish(), exact.as_ref()))
                .collect(),
            buildings: Vec::new(),
            courtyards: Vec::new(),
            adapter: None,
            images_rendered: 0,
            frame_images: 0,
            contact_sheet: None,
            transient_steps: setup.transient_steps,
            teams: self
                .team
                .map(|t| TeamReport::of(&t, 0, (0..n).collect(), None))
                .into_iter()
                .collect(),
            external_detector: None,
            footprints_m: setup.footprints_m.clone(),
        }
    }
}

/// `copy` with its data-guided operator's distance to the target's `exact` one, where both
/// exist and have the same shape.
fn with_operator_error(mut copy: CopyRecord, exact: Option<&Matrix2<f64>>) -> CopyRecord {
    if let (Some(report), Some(exact)) = (copy.data_guided.as_mut(), exact) {
        report.operator_error = report.operator.as_ref().and_then(|rows| {
            (rows.len() == 2 && rows.iter().all(|r| r.len() == 2)).then(|| {
                let learned = Matrix2::new(rows[0][0], rows[0][1], rows[1][0], rows[1][1]);
                (learned - exact).norm()
            })
        });
    }
    copy
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::record::LearnerOutcome;
    use crate::scenario::analytic::{AnalyticSpec, TargetClass};
    use crate::scenario::{TrackerKind, TrackingSpec};

    /// The setup of a spec the test knows is valid.
    fn setup(spec: &AnalyticSpec) -> AnalyticSetup {
        AnalyticSetup::try_from(spec.clone()).unwrap()
    }

    /// The largest difference, over every step of every copy, between the UAV positions and
    /// errors of two runs, the second shifted back by `offset`.
    fn largest_difference(a: &RunRecord, b: &RunRecord, offset: [f64; 2], copy: usize) -> f64 {
        a.copies[copy]
            .steps
            .iter()
            .zip(&b.copies[copy].steps)
            .map(|(sa, sb)| {
                let dx = (sb.uav[0] - offset[0] - sa.uav[0]).abs();
                let dy = (sb.uav[1] - offset[1] - sa.uav[1]).abs();
                dx.max(dy).max((sb.error_m - sa.error_m).abs())
            })
            .fold(0.0, f64::max)
    }

    fn run_at(config: &AnalyticSpec, offset: [f64; 2]) -> RunRecord {
        let s = setup(&AnalyticSpec {
            world_offset_m: offset,
            ..config.clone()
        });
        analytic(&s, &RunOptions::default()).unwrap()
    }

    #[test]
    fn fov_gating_measures_exactly_the_steps_inside_the_footprint() {
        // The UAV waits at rest 44.7 m ahead on the target's path (c(h) = 50 tan 30° = 28.9 m):
        // nothing is measured until the target comes within the footprint, then the trackers
        // follow it. Every step with d_k ≥ c(h) has no measurement, every step inside has one.
        let config = AnalyticSpec {
            class: TargetClass::Cv,
            noise_var_m2: 0.0,
            fov_gating: true,
            uav_start: [40.0, 20.0, 0.0, 0.0],
            trackers: vec![TrackerKind::Lqr, TrackerKind::Kf],
            ..AnalyticSpec::default()
        };
        let footprint = setup(&config).footprints_m[0];
        let rec = analytic(&setup(&config), &RunOptions::default()).unwrap();
        for copy in &rec.copies {
            let mut inside = 0;
            for s in &copy.steps {
                let seen = s.error_m < footprint;
                inside += usize::from(seen);
                assert_eq!(s.measurement.is_some(), seen, "d = {} m", s.error_m);
                if !seen {
                    assert_eq!(s.gap, Some(GapReason::NotVisible));
                }
            }
            assert!(copy.steps[0].measurement.is_none());
            assert!(inside > 10, "{inside} steps in view");
        }
        // Without gating the same start is measured at every step.
        let config = AnalyticSpec {
            fov_gating: false,
            ..config
        };
        let rec = analytic(&setup(&config), &RunOptions::default()).unwrap();
        assert!(rec.copies[0].steps.iter().all(|s| s.measurement.is_some()));
    }

    #[test]
    fn the_operator_error_is_measured_where_the_target_has_an_exact_operator() {
        // The spiral about the origin without noise: p_{k+1} = 0.99 R(0.08) p_k exactly, and
        // m = 10 snapshots without forgetting learn it (to the fit's rounding). About its shipped
        // centre the map is affine: no operator to compare with.
        let about_origin = AnalyticSpec {
            class: TargetClass::Spiral,
            noise_var_m2: 0.0,
            world_offset_m: [-350.0, -280.0],
            trackers: vec![TrackerKind::Dg2],
            tracking: TrackingSpec {
                snapshots: 10,
                rho: 1.0,
                ..TrackingSpec::default()
            },
            ..AnalyticSpec::default()
        };
        let rec = analytic(&setup(&about_origin), &RunOptions::default()).unwrap();
        let report = rec.copies[0].data_guided.as_ref().unwrap();
        let rows = report.operator.as_ref().unwrap();
        let (sn, c) = 0.08f64.sin_cos();
        let exact = Matrix2::new(c, -sn, sn, c) * 0.99;
        let learned = Matrix2::new(rows[0][0], rows[0][1], rows[1][0], rows[1][1]);
        let error = report.operator_error.unwrap();
        assert!((error - (learned - exact).norm()).abs() < 1e-12);
        assert!(error < 1e-6, "{error}");
        let off = AnalyticSpec {
            world_offset_m: [0.0, 0.0],
            ..about_origin
        };
        let rec = analytic(&setup(&off), &RunOptions::default()).unwrap();
        assert_eq!(
            rec.copies[0].data_guided.as_ref().unwrap().operator_error,
            None
        );
    }

    #[test]
    fn each_team_uav_is_gated_by_its_own_footprint() {
        // Two UAVs at 20 m and 200 m (c(h) = h tan 30° = 11.5 m and 115.5 m), waiting 44.7 m
        // from the target's start: the high one measures from the first step, the low one only
        // once the target is within its own, smaller footprint.
        let config = AnalyticSpec {
            class: TargetClass::Cv,
            fov_gating: true,
            uav_start: [40.0, 20.0, 0.0, 0.0],
            trackers: vec![TrackerKind::Lqr],
            team_noise_var_m2: vec![0.0, 0.0],
            team_altitude_m: vec![20.0, 200.0],
            ..AnalyticSpec::default()
        };
        let s = setup(&config);
        let want = [20.0, 200.0].map(|h: f64| h * 30f64.to_radians().tan());
        for (c, w) in s.footprints_m.iter().zip(want) {
            assert!((c - w).abs() < 1e-12, "{c} vs {w}");
        }
        let rec = analytic(&s, &RunOptions::default()).unwrap();
        assert_eq!(rec.footprints_m, s.footprints_m);
        for (copy, footprint) in rec.copies.iter().zip(want) {
            for st in &copy.steps {
                assert_eq!(
                    st.measurement.is_some(),
                    st.error_m < footprint,
                    "{}",
                    st.error_m
                );
            }
        }
        assert!(rec.copies[1].steps[0].measurement.is_some());
        assert!(rec.copies[0].steps[0].measurement.is_none());
        // One altitude per UAV, or none.
        let bad = AnalyticSpec {
            team_altitude_m: vec![60.0],
            ..config
        };
        let err = AnalyticSetup::try_from(bad).unwrap_err().to_string();
        assert!(
            err.contains("team_altitude_m") && err.contains("(2)"),
            "{err}"
        );
    }

    #[test]
    fn origin_free_trackers_do_not_notice_a_translated_world() {
        // Translating target, UAV and measurements by (1000, 1000) m changes nothing for a
        // tracker that works on differences of positions: the LQR, the KF, the IMM, the
        // data-guided trackers on the affine observable (with the noise correction, and with
        // the stability constraint) and both Q-learners. The noise draws are the seed's, the same in both runs;
        // what remains is floating point, bounded per tracker below.
        let offset = [1000.0, 1000.0];
        for class in TargetClass::ALL {
            for stable in [false, true] {
                let config = AnalyticSpec {
                    class,
                    noise_var_m2: 1.0,
                    tracking: TrackingSpec {
                        affine: true,
                        snapshots: 5,
                        stable,
                        ..TrackingSpec::default()
                    },
                    // A team needs the position observable (it is tested on its own).
                    trackers: TrackerKind::ALL
                        .into_iter()
                        .filter(|&k| k != TrackerKind::Dg2Team)
                        .collect(),
                    ..AnalyticSpec::default()
                };
                let (a, b) = (run_at(&config, [0.0, 0.0]), run_at(&config, offset));
                for (i, kind) in config.trackers.iter().enumerate() {
                    let d = largest_difference(&a, &b, offset, i);
                    // Coordinates 1000 m larger round differently in the last bit (~1e-13 m).
                    // The filters keep that below 1e-9 m; the data-guided trackers' affine fit
                    // of a straight, noisy track is ill-conditioned and amplifies it to a few
                    // 1e-9 m (cv), so they — and qlearning-ez, which flies on that fit's
                    // reference — are held to 1e-8 m.
                    let data_guided = matches!(
                        kind,
                        TrackerKind::Dg1
                            | TrackerKind::Dg2
                            | TrackerKind::Dg2Line8
                            | TrackerKind::QlearningEz
                    );
                    // With the constraint, each refit is an interior-point QP solved to
                    // clarabel's tolerance: measured up to ~1.2e-7 m, held to 1e-6 m. The
                    // Q-learner's error e = x − L z carries the QP's operator in L's velocity
                    // rows, scaled by 1/Ts: measured up to 5.7e-6 m (aggressive), held to 1e-5 m.
                    let tolerance = match (data_guided, stable, kind) {
                        (false, _, _) => 1e-9,
                        (true, false, _) => 1e-8,
                        (true, true, TrackerKind::QlearningEz) => 1e-5,
                        (true, true, _) => 1e-6,
                    };
                    assert!(
                        d < tolerance,
                        "{} {} stable={stable}: moved by {d} m",
                        class.name(),
                        kind.name()
                    );
                }
            }
        }
    }

    #[test]
    fn the_position_observable_depends_on_where_the_origin_is() {
        // The same check fails for the dissertation's 2×2 operator on raw positions: the
        // translation test above can fail, and this is the tracker it would catch.
        let config = AnalyticSpec {
            class: TargetClass::Spiral,
            noise_var_m2: 1.0,
            tracking: TrackingSpec {
                affine: false,
                ..TrackingSpec::default()
            },
            trackers: vec![TrackerKind::Dg2],
            ..AnalyticSpec::default()
        };
        let offset = [1000.0, 1000.0];
        let d = largest_difference(
            &run_at(&config, [0.0, 0.0]),
            &run_at(&config, offset),
            offset,
            0,
        );
        assert!(d > 1e-2, "moved by only {d} m");
    }

    #[test]
    fn noisy_lqr_error_has_the_closed_form_mean_and_covariance() {
        // Unsaturated LQR on a constant-velocity target measured with noise n_k ~ N(0, σ² I).
        // With r_k = x_k − [p_k; v_t], u_k = −K (x_k − [p_k + n_k; 0]) gives
        // r_{k+1} = A_cl r_k − B K [0; v_t] + B K_p n_k, so in steady state
        // E r = (I − A_cl)⁻¹ (−B K [0; v_t]) and Cov r = Σ with Σ = A_cl Σ A_clᵀ + σ² B K_p K_pᵀ Bᵀ.
        // The test compares the sample over seeds and far-apart steps with both: the mean
        // to 4 standard errors, the variance to 4 standard errors of a variance (√(2/n)).
        let sigma2 = 1.0;
        let config = AnalyticSpec {
            class: TargetClass::Cv,
            noise_var_m2: sigma2,
            max_accel_mps2: f64::INFINITY,
            max_speed_mps: f64::INFINITY,
            duration_s: 120.0,
            trackers: vec![TrackerKind::Lqr],
            ..AnalyticSpec::default()
        };
        let base = setup(&config);
        let d = &base.design;
        let (a, b, k) = (d.model.a(), d.model.b(), d.dare.k.clone());
        let a_cl = &a - &b * &k;
        let v_t = nalgebra::DVector::from_column_slice(&[0.0, 0.0, 6.0, 3.0]);
        let mean = (nalgebra::DMatrix::<f64>::identity(4, 4) - &a_cl)
            .try_inverse()
            .unwrap()
            * (-(&b * &k * v_t));
        let bkp = &b * k.columns(0, 2);
        let mut cov = nalgebra::DMatrix::<f64>::zeros(4, 4);
        for _ in 0..200 {
            cov = &a_cl * &cov * a_cl.transpose() + &bkp * bkp.transpose() * sigma2;
        }
        let mut samples: Vec<[f64; 2]> = Vec::new();
        for seed in 1..=150 {
            let s = setup(&AnalyticSpec {
                seed,
                ..config.clone()
            });
            let truth = s.motion.sample(s.ts_s, s.steps);
            let rec = analytic(&s, &RunOptions::default()).unwrap();
            // Steps 20, 30, …, 50: the transient (ρ(A_cl)^20 < 1e-13) is over, and ten
            // steps apart the correlation ρ(A_cl)^10 is negligible.
            for step in [20, 30, 40, 50] {
                let x = rec.copies[0].steps[step].uav;
                let p = truth[step].position;
                samples.push([x[0] - p[0], x[1] - p[1]]);
            }
        }
        let n = samples.len() as f64;
        for axis in 0..2 {
            let xs: Vec<f64> = samples.iter().map(|s| s[axis]).collect();
            let m = xs.iter().sum::<f64>() / n;
            let var = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0);
            let want_var = cov[(axis, axis)];
            let se_mean = (want_var / n).sqrt();
            assert!(
                (m - mean[axis]).abs() < 4.0 * se_mean,
                "axis {axis}: mean {m} vs closed form {} (SE {se_mean})",
                mean[axis]
            );
            let se_var = want_var * (2.0 / n).sqrt();
            assert!(
                (var - want_var).abs() < 4.0 * se_var,
                "axis {axis}: variance {var} vs closed form {want_var} (SE {se_var})"
            );
        }
        // The closed-form mean is the noise-free lag of the reference check (17.6 m; docs/design.md,
        // "Reference numbers").
        assert!((mean.rows(0, 2).norm() - 17.626_706_587_705_05).abs() < 1e-9);
    }

    /// Chapter 4's setting: a CV target, Ts = 1 s, 1500 s, noise-free, no UAV limits.
    fn chapter_4(tracker: TrackerKind) -> AnalyticSpec {
        AnalyticSpec {
            class: TargetClass::Cv,
            ts_s: 1.0,
            duration_s: 1500.0,
            noise_var_m2: 0.0,
            max_accel_mps2: f64::INFINITY,
            max_speed_mps: f64::INFINITY,
            trackers: vec![tracker],
            ..AnalyticSpec::default()
        }
    }

    #[test]
    fn qlearning_learns_the_discounted_gain_given_enough_data_and_reports_it() {
        // Ts = 1 s, 1500 s, noise-free, unsaturated: the learner converges and its last gain is
        // K* to 1e-6. The chapter-3 run (Ts = 2 s, 30 steps) is shorter than one estimation
        // interval (N = 80): it never improves its policy — what model-free learning costs.
        let report = |config: AnalyticSpec| {
            let rec = analytic(&setup(&config), &RunOptions::default()).unwrap();
            rec.copies[0].qlearning.clone().unwrap()
        };
        let long = report(chapter_4(TrackerKind::Qlearning));
        assert_eq!(long.status, LearnerOutcome::Converged, "{long:?}");
        assert!(long.iteration <= 10, "{long:?}");
        assert!(*long.gain_errors.last().unwrap() < 1e-6, "{long:?}");
        assert_eq!((long.parameters, long.samples_per_interval), (21, 80));
        assert_eq!(long.samples_used, 80 * long.iteration);
        let short = report(AnalyticSpec {
            trackers: vec![TrackerKind::Qlearning],
            ..AnalyticSpec::default()
        });
        assert_eq!(
            (short.status, short.iteration),
            (LearnerOutcome::Learning, 1),
            "{short:?}"
        );
        assert_eq!(short.gain_errors.len(), 1);
        // With the UAV's limits, the clipped steps of the approach are dropped, not learned.
        let limited = report(AnalyticSpec {
            class: TargetClass::Cv,
            ts_s: 1.0,
            duration_s: 300.0,
            uav_start: [0.0, -200.0, 0.0, 0.0],
            trackers: vec![TrackerKind::Qlearning],
            ..AnalyticSpec::default()
        });
        assert!(limited.dropped_saturated > 0, "{limited:?}");
    }

    #[test]
    fn qlearning_on_error_and_target_state_converges_and_an_underdetermined_interval_is_refused() {
        // [e; z] (p = 36), Ts = 1 s, noise-free, N = 80: converged to the discounted
        // augmented-LQR gain, and the UAV on the target at the end. N = 25 < 36 is refused unless
        // asked for, and then it diverges at the first improvement with K₁ back in the loop.
        let base = chapter_4(TrackerKind::QlearningEz);
        let rec = analytic(&setup(&base), &RunOptions::default()).unwrap();
        let again = analytic(&setup(&base), &RunOptions::default()).unwrap();
        assert_eq!(rec.copies, again.copies, "reruns are identical");
        let copy = &rec.copies[0];
        let q = copy.qlearning.clone().unwrap();
        assert_eq!(
            (q.parameters, q.status),
            (36, LearnerOutcome::Converged),
            "{q:?}"
        );
        assert!(q.iteration <= 6, "{q:?}");
        assert!(q.gain_error_after(4).unwrap() < 1e-3, "{q:?}");
        let d = copy.steps.last().unwrap().error_m;
        assert!(d < 1e-6, "final error {d} m");

        let short = AnalyticSpec {
            tracking: TrackingSpec {
                qlearning_samples: 25,
                ..TrackingSpec::default()
            },
            ..base.clone()
        };
        let err = AnalyticSetup::try_from(short.clone())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("tracking.qlearning_samples") && err.contains("36 Q-function parameters"),
            "{err}"
        );
        let allowed = AnalyticSpec {
            tracking: TrackingSpec {
                qlearning_allow_underdetermined: true,
                ..short.tracking.clone()
            },
            ..short
        };
        let rec = analytic(&setup(&allowed), &RunOptions::default()).unwrap();
        let q = rec.copies[0].qlearning.clone().unwrap();
        // With the target model learned at the default m = 4, the first policy still tracks
        // (gain error 0.78) and the second leaves the state unbounded.
        assert_eq!(
            (q.status, q.iteration),
            (LearnerOutcome::Diverged, 2),
            "{q:?}"
        );
        assert!(q.underdetermined, "{q:?}");
        assert_eq!(
            q.gain_error_after(usize::MAX),
            q.gain_errors.first().copied()
        );
        assert!(q.gain_errors.iter().all(|e| e.is_finite()), "{q:?}");
    }

    /// The noise-bias correction (3.8) is logged per feed-forward update: on the cv target at the
    /// tuned settings it is skipped on every fit (the first-order correction is not small there),
    /// on the controlled linear target with m = 10 it runs on every one, and it never runs when
    /// it is off.
    #[test]
    fn the_noise_correction_is_logged_where_it_ran() {
        use crate::scenario::TargetClass;
        let updates = |class, noise_var_m2, tracking: TrackingSpec| {
            let spec = AnalyticSpec {
                class,
                noise_var_m2,
                trackers: vec![TrackerKind::Dg2],
                tracking,
                ..AnalyticSpec::default()
            };
            let rec = analytic(&setup(&spec), &RunOptions::default()).unwrap();
            let dg = rec.copies[0].data_guided.clone().unwrap();
            (dg.feedforward_updates, dg.noise_corrected_updates)
        };
        let (all, corrected) = updates(TargetClass::Cv, 4.0, TrackingSpec::default());
        assert!(
            all > 0 && corrected == 0,
            "{all} updates, {corrected} corrected"
        );
        let long = TrackingSpec {
            snapshots: 10,
            rho: 1.0,
            ..TrackingSpec::default()
        };
        let (all, corrected) = updates(TargetClass::Linear, 9.0, long.clone());
        assert!(
            all > 0 && corrected == all,
            "{all} updates, {corrected} corrected"
        );
        let off = TrackingSpec {
            noise_correction: false,
            ..long
        };
        assert_eq!(updates(TargetClass::Linear, 9.0, off).1, 0);
    }
}
