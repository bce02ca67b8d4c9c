//! Unit tests of the trackers against closed forms and the numbers of docs/design.md.

use super::*;
use crate::dmd::{DmdOptions, LearnedOperator, Observable};
use nalgebra::{DMatrix, DVector, Matrix2, Matrix4, Vector2, Vector4};

const STEPS: usize = 30;

fn design(saturated: bool) -> LqrDesign {
    let model = if saturated {
        UavModel::new(2.0, 5.0, 10.0).unwrap()
    } else {
        UavModel::new(2.0, f64::INFINITY, f64::INFINITY).unwrap()
    };
    let q = Matrix4::from_diagonal(&Vector4::new(1.0, 1.0, 0.1, 0.1));
    LqrDesign::new(model, q, Matrix2::identity() * 0.5).unwrap()
}

/// Closed loop from the UAV at rest at (0, −30); returns d_k = ‖p_a − p_t‖ for each step.
fn closed_loop(
    tracker: &mut dyn Tracker,
    model: &UavModel,
    target: &[Vector2<f64>],
    visible: impl Fn(usize) -> bool,
) -> Vec<f64> {
    let mut x = Vector4::new(0.0, -30.0, 0.0, 0.0);
    let mut errors = Vec::new();
    for (k, t) in target.iter().enumerate() {
        errors.push((Vector2::new(x[0], x[1]) - t).norm());
        let u = tracker.step(&x, visible(k).then(|| exact(*t)));
        x = model.step(&x, &u).state;
    }
    errors
}

/// A noise-free measurement of `p`.
fn exact(p: Vector2<f64>) -> Measurement {
    Measurement::with_variance(p, 0.0).unwrap()
}

fn constant_velocity(n: usize) -> Vec<Vector2<f64>> {
    (0..n)
        .map(|k| Vector2::new(100.0, 40.0) + Vector2::new(6.0, 3.0) * (2.0 * k as f64))
        .collect()
}

fn spiral_operator() -> DMatrix<f64> {
    let (s, c) = 0.08f64.sin_cos();
    DMatrix::from_row_slice(2, 2, &[c, -s, s, c]) * 0.99
}

fn spiral(n: usize) -> Vec<Vector2<f64>> {
    let a = spiral_operator();
    let mut p = DVector::from_column_slice(&[150.0, 20.0]);
    (0..n)
        .map(|_| {
            let out = Vector2::new(p[0], p[1]);
            p = &a * &p;
            out
        })
        .collect()
}

/// A tracker that applies a fixed, known operator from the first step.
struct KnownModel {
    design: LqrDesign,
    aug: AugmentedDesign,
}

impl Tracker for KnownModel {
    fn name(&self) -> &str {
        "known"
    }
    fn step(&mut self, uav: &Vector4<f64>, m: Option<Measurement>) -> Vector2<f64> {
        let y = m.expect("always measured in these tests").position_m();
        let z = self.aug.operator.observable.lift(&y);
        self.aug.control(&self.design, uav, &z)
    }
    fn target_estimate(&self) -> Option<Vector2<f64>> {
        None
    }
}

fn jordan_cv_operator() -> DMatrix<f64> {
    // A d = d, A p0 = p0 + d for d = (12, 6), p0 = (100, 40).
    let basis = DMatrix::from_row_slice(2, 2, &[12.0, 100.0, 6.0, 40.0]);
    let image = DMatrix::from_row_slice(2, 2, &[12.0, 112.0, 6.0, 46.0]);
    image * basis.try_inverse().unwrap()
}

#[test]
fn lqr_baseline_lags_by_the_closed_form_amount() {
    // Steady state on a constant-velocity target: K [δ; v] = 0 ⇒ δ = −K_p⁻¹ K_v v.
    let d = design(false);
    let k = &d.dare.k;
    let kp = k.columns(0, 2).into_owned();
    let kv = k.columns(2, 2).into_owned();
    let v = DVector::from_column_slice(&[6.0, 3.0]);
    let lag = (kp.try_inverse().unwrap() * kv * v).norm();
    let mut lqr = LqrTracker::new(d.clone());
    let errors = closed_loop(&mut lqr, &d.model, &constant_velocity(200), |_| true);
    let settled = *errors.last().unwrap();
    assert!((settled - lag).abs() < 1e-9, "{settled} vs {lag}");
    // The same closed form from scipy's DARE (docs/design.md, "Reference numbers", rounds it to
    // 17.6 m).
    assert!((lag - 17.626_706_587_705_05).abs() < 1e-9, "{lag}");
}

#[test]
fn exact_constant_velocity_operator_tracks_perfectly() {
    let d = design(false);
    let op = LearnedOperator::from_matrix(Observable::Position, jordan_cv_operator()).unwrap();
    let aug = AugmentedDesign::new(&d, op).unwrap();
    assert!(aug.f.norm() < 1e-12, "‖F‖ = {}", aug.f.norm());
    // A UAV exactly on the reference gets zero control.
    let z = DVector::from_column_slice(&[130.0, 55.0]);
    let matched = &aug.l * &z;
    let matched = Vector4::new(matched[0], matched[1], matched[2], matched[3]);
    assert!(aug.control(&d, &matched, &z).norm() < 1e-12);
    let mut t = KnownModel {
        design: d.clone(),
        aug,
    };
    let errors = closed_loop(&mut t, &d.model, &constant_velocity(STEPS), |_| true);
    assert!(*errors.last().unwrap() < 1e-9, "{:?}", errors.last());
}

#[test]
fn exact_spiral_operator_beats_the_baseline_as_computed_in_design() {
    let d = design(false);
    let op = LearnedOperator::from_matrix(Observable::Position, spiral_operator()).unwrap();
    let mut known = KnownModel {
        design: d.clone(),
        aug: AugmentedDesign::new(&d, op).unwrap(),
    };
    let mut lqr = LqrTracker::new(d.clone());
    let mean = |e: Vec<f64>| e.iter().sum::<f64>() / e.len() as f64;
    let dg = mean(closed_loop(&mut known, &d.model, &spiral(STEPS), |_| true));
    let base = mean(closed_loop(&mut lqr, &d.model, &spiral(STEPS), |_| true));
    // An independent numpy/scipy replica of the same closed loops (docs/design.md, "Reference
    // numbers", rounds these
    // to 8.0 m and 20.7 m); the two agree to solver precision.
    assert!(
        (dg - 8.022_393_732_910_265).abs() < 1e-8,
        "data-guided mean error {dg}"
    );
    assert!(
        (base - 20.668_286_425_126_333).abs() < 1e-8,
        "LQR mean error {base}"
    );
}

fn dg_config(m: usize, update: FeedforwardUpdate) -> DataGuidedConfig {
    DataGuidedConfig {
        snapshots: m,
        dmd: DmdOptions::default(),
        update,
        law: FeedforwardLaw::Stein,
    }
}

/// The LQR gain of the UAV model (Ts = 2 s, Q = diag(1, 1, 0.1, 0.1), R = 0.5 I), from scipy's
/// `solve_discrete_are`, independently of this crate's solver: K = [k_p I, k_v I].
const SCIPY_K_P: f64 = 0.293_924_785_209_386_64;
const SCIPY_K_V: f64 = 0.772_326_840_369_290_7;

#[test]
fn data_guided_is_the_baseline_during_warm_up() {
    let d = design(true);
    let m = 6;
    let mut dg =
        DataGuidedTracker::new("dg", d.clone(), dg_config(m, FeedforwardUpdate::EveryStep))
            .unwrap();
    let target = spiral(STEPS);
    let mut x = Vector4::new(0.0, -30.0, 0.0, 0.0);
    for (k, t) in target.iter().enumerate() {
        let u_dg = dg.step(&x, Some(exact(*t)));
        if k + 1 < m {
            // u = −K (x − [ȳ; 0]) with scipy's K, written out.
            let want = -(Vector2::new(x[0] - t[0], x[1] - t[1]) * SCIPY_K_P
                + Vector2::new(x[2], x[3]) * SCIPY_K_V);
            assert!((u_dg - want).norm() < 1e-9, "step {k}: {u_dg} vs {want}");
            assert!(dg.augmented().is_none());
        } else {
            assert!(dg.augmented().is_some(), "step {k}: m = {m} snapshots seen");
        }
        x = d.model.step(&x, &u_dg).state;
    }
}

#[test]
fn learned_constant_velocity_model_removes_the_lag() {
    let d = design(true);
    let mut dg =
        DataGuidedTracker::new("dg", d.clone(), dg_config(10, FeedforwardUpdate::EveryStep))
            .unwrap();
    let mut lqr = LqrTracker::new(d.clone());
    let target = constant_velocity(60);
    let e_dg = closed_loop(&mut dg, &d.model, &target, |_| true);
    let e_lqr = closed_loop(&mut lqr, &d.model, &target, |_| true);
    assert!(e_dg.last().unwrap() < &1e-3, "{:?}", e_dg.last());
    assert!(e_lqr.last().unwrap() > &17.0);
    assert_eq!(dg.stats().failures, 0);
}

#[test]
fn learned_model_carries_the_target_through_a_gap() {
    let d = design(true);
    let mut dg =
        DataGuidedTracker::new("dg", d.clone(), dg_config(8, FeedforwardUpdate::EveryStep))
            .unwrap();
    let target = constant_velocity(40);
    let mut x = Vector4::new(0.0, -30.0, 0.0, 0.0);
    for (k, t) in target.iter().enumerate() {
        let visible = !(15..25).contains(&k);
        let u = dg.step(&x, visible.then(|| exact(*t)));
        if k >= 15 {
            // Exact data ⇒ exact model ⇒ the estimate through the gap is the truth.
            let est = dg.target_estimate().unwrap();
            assert!((est - t).norm() < 1e-6, "step {k}: {est} vs {t}");
        }
        x = d.model.step(&x, &u).state;
    }
}

#[test]
fn algorithm_1_resolves_less_often_than_algorithm_2() {
    let d = design(true);
    let target = spiral(STEPS);
    let mut alg1 = DataGuidedTracker::new(
        "dg-alg1",
        d.clone(),
        dg_config(8, FeedforwardUpdate::OnResidual { threshold_m: 5.0 }),
    )
    .unwrap();
    let mut alg2 = DataGuidedTracker::new(
        "dg-alg2",
        d.clone(),
        dg_config(8, FeedforwardUpdate::EveryStep),
    )
    .unwrap();
    closed_loop(&mut alg1, &d.model, &target, |_| true);
    closed_loop(&mut alg2, &d.model, &target, |_| true);
    // Exact linear data: after the first fit the residual is ~0, so Algorithm 1 never
    // re-solves; Algorithm 2 re-solves at each of the remaining pairs.
    assert_eq!(alg1.stats().feedforward_updates, 1);
    assert_eq!(alg2.stats().feedforward_updates, STEPS - 8 + 1);
}

#[test]
fn algorithm_1_residual_is_the_latest_fit_predicting_the_new_pair() {
    // Exact constant-velocity data (12, 6) m per step: the fit is the Jordan operator and
    // predicts p + d exactly, so ℰ ≈ 0 and Algorithm 1 keeps its first law. When the
    // target turns to (−6, 12) m per step, the latest fit predicts the old step: ℰ is
    // ‖d' − d‖ = ‖(−18, 6)‖, above ε = 5 m, and the law is re-solved on that very step.
    let d = design(true);
    let mut alg1 = DataGuidedTracker::new(
        "dg-alg1",
        d.clone(),
        DataGuidedConfig {
            dmd: DmdOptions {
                rho: 0.3,
                ..DmdOptions::default()
            },
            ..dg_config(4, FeedforwardUpdate::OnResidual { threshold_m: 5.0 })
        },
    )
    .unwrap();
    let mut p = Vector2::new(100.0, 40.0);
    let x = Vector4::new(90.0, 30.0, 0.0, 0.0);
    for k in 0..12 {
        alg1.step(&x, Some(exact(p)));
        if (4..10).contains(&k) {
            assert!(alg1.last_residual_m().unwrap() < 1e-6, "step {k}");
            assert_eq!(alg1.stats().feedforward_updates, 1, "step {k}");
        }
        if k == 10 {
            let want: f64 = Vector2::new(-18.0, 6.0).norm();
            let got = alg1.last_residual_m().unwrap();
            assert!((got - want).abs() < 1e-6, "ℰ = {got}, want {want}");
            assert_eq!(alg1.stats().feedforward_updates, 2);
        }
        p += if k < 9 {
            Vector2::new(12.0, 6.0)
        } else {
            Vector2::new(-6.0, 12.0)
        };
    }
}

#[test]
fn kalman_baseline_converges_on_a_constant_velocity_target() {
    let d = design(true);
    let cfg = KalmanConfig {
        process_noise_psd: 0.01,
        initial_speed_std: 8.0,
    };
    let mut kf = KalmanTracker::new(d.clone(), cfg).unwrap();
    let target = constant_velocity(60);
    let errors = closed_loop(&mut kf, &d.model, &target, |_| true);
    assert!(*errors.last().unwrap() < 0.05, "{:?}", errors.last());
    let v = kf.state_estimate().unwrap();
    assert!((Vector2::new(v[2], v[3]) - Vector2::new(6.0, 3.0)).norm() < 1e-3);
    let bad = KalmanConfig {
        process_noise_psd: 0.0,
        ..cfg
    };
    assert!(KalmanTracker::new(d, bad).is_err());
}

#[test]
fn kalman_weighs_a_measurement_by_its_covariance() {
    // After one prediction from a known state, an update with covariance c moves the
    // position estimate by P⁻(P⁻ + c)⁻¹ times the innovation: less for a larger c.
    let d = design(false);
    let cfg = KalmanConfig {
        process_noise_psd: 0.5,
        initial_speed_std: 8.0,
    };
    let x = Vector4::zeros();
    let moved = |var: f64| {
        let mut kf = KalmanTracker::new(d.clone(), cfg).unwrap();
        kf.step(
            &x,
            Some(Measurement::with_variance(Vector2::zeros(), 1.0).unwrap()),
        );
        kf.step(
            &x,
            Some(Measurement::with_variance(Vector2::new(10.0, 0.0), var).unwrap()),
        );
        kf.target_estimate().unwrap()[0]
    };
    let (tight, loose) = (moved(0.01), moved(100.0));
    assert!(tight > loose, "{tight} {loose}");
    // Closed form for the x axis: P⁻_pp = (1 + 10⁻⁴) + Ts²·64 + q Ts³/3 (the first update's
    // R, the initial speed variance carried one period, the process noise);
    // gain = P⁻_pp / (P⁻_pp + c + 10⁻⁴).
    let (t, q): (f64, f64) = (2.0, 0.5);
    let p_pp = 1.0 + 1e-4 + t * t * 64.0 + q * t.powi(3) / 3.0;
    for (c, got) in [(0.01 + 1e-4, tight), (100.0 + 1e-4, loose)] {
        assert!((got - 10.0 * p_pp / (p_pp + c)).abs() < 1e-9, "{got}");
    }
}

#[test]
fn one_step_servo_is_the_error_feedback_for_a_parked_target() {
    // For an equilibrium reference r = [p; 0] (A r = r) the DARE gives P r = Q r + A_clᵀ P r,
    // so M r = S Bᵀ (I − A_clᵀ)⁻¹ Q r = S Bᵀ P A r = K r: the servo law is u = −K (x − r).
    let d = design(false);
    let r = DVector::from_column_slice(&[120.0, -40.0, 0.0, 0.0]);
    assert!((&d.servo * &r - &d.dare.k * &r).norm() < 1e-9);
    // And through the augmented design with the parked target's operator 𝒜 = I.
    let op = LearnedOperator::from_matrix(Observable::Position, DMatrix::identity(2, 2)).unwrap();
    let aug = AugmentedDesign::new(&d, op).unwrap();
    let z = DVector::from_column_slice(&[120.0, -40.0]);
    let x = Vector4::new(100.0, -10.0, 2.0, -1.0);
    let lqr = d.feedback(&(x - Vector4::new(120.0, -40.0, 0.0, 0.0)));
    assert!((aug.servo_control(&d, &x, &z) - lqr).norm() < 1e-9);
    assert!((aug.control(&d, &x, &z) - lqr).norm() < 1e-9);
}

#[test]
fn one_step_servo_lags_a_moving_target_by_the_closed_form_amount() {
    // On a constant-velocity target (velocity v per period Ts) with its exact operator the
    // Stein law tracks perfectly. The constant-reference law of line 8 does not: with
    // r = x − [p_k; v] and M [p; 0] = K [p; 0], r_{k+1} = A_cl r_k + B (M [vTs; v] − K [0; v]),
    // so it settles at r̄ = (I − A_cl)⁻¹ B (M [vTs; v] − K [0; v]).
    let d = design(false);
    let op = LearnedOperator::from_matrix(Observable::Position, jordan_cv_operator()).unwrap();
    let aug = AugmentedDesign::new(&d, op).unwrap();
    let target = constant_velocity(60);
    let mut x = Vector4::new(0.0, -30.0, 0.0, 0.0);
    let mut last = Vector2::zeros();
    for t in &target {
        last = Vector2::new(x[0], x[1]) - t;
        let z = DVector::from_column_slice(t.as_slice());
        x = d.model.step(&x, &aug.servo_control(&d, &x, &z)).state;
    }
    let (a, b) = (d.model.a(), d.model.b());
    let a_cl = &a - &b * &d.dare.k;
    let v = DVector::from_column_slice(&[6.0, 3.0]);
    let vt = DVector::from_column_slice(&[12.0, 6.0, 6.0, 3.0]);
    let zero_v = DVector::from_column_slice(&[0.0, 0.0, v[0], v[1]]);
    let r_bar = (DMatrix::<f64>::identity(4, 4) - a_cl)
        .try_inverse()
        .unwrap()
        * (&b * (&d.servo * vt - &d.dare.k * zero_v));
    let want = Vector2::new(r_bar[0], r_bar[1]);
    assert!((last - want).norm() < 1e-9, "{last} vs {want}");
    // Between perfect tracking and the LQR's 17.6 m lag.
    assert!(want.norm() > 1.0 && want.norm() < 17.0, "{}", want.norm());
}

#[test]
fn too_few_snapshots_are_rejected() {
    assert!(
        DataGuidedTracker::new(
            "dg",
            design(false),
            dg_config(2, FeedforwardUpdate::EveryStep)
        )
        .is_err()
    );
}
