//! Unit tests of the policy iteration and the Q-learning tracker.

use super::*;
use crate::measurement::Measurement;
use crate::riccati::solve_dare;
use crate::tracker::{LqrDesign, Tracker};
use crate::uav::UavModel;
use nalgebra::{DMatrix, DVector, Vector2, Vector4};
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, StandardNormal};

const GAMMA: f64 = 0.99;

/// The UAV's double integrator at Ts = 1 s (Table 4.1), Q = diag(1, 1, 0.1, 0.1), R = 0.5 I.
fn plant() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let m = UavModel::new(1.0, f64::INFINITY, f64::INFINITY).unwrap();
    let q = DMatrix::from_diagonal(&DVector::from_column_slice(&[1.0, 1.0, 0.1, 0.1]));
    (m.a(), m.b(), q, DMatrix::identity(2, 2) * 0.5)
}

/// K_1 = −[0.05 I, 0.3 I].
fn initial_gain() -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 4, &[-0.05, 0.0, -0.3, 0.0, 0.0, -0.05, 0.0, -0.3])
}

/// H_K of (4.10) from the model, with P_K of (4.6) by fixed-point iteration.
fn model_h(k: &DMatrix<f64>) -> DMatrix<f64> {
    let (a, b, q, r) = plant();
    let a_k = &a + &b * k;
    let mut p = DMatrix::zeros(4, 4);
    for _ in 0..20_000 {
        p = (a_k.transpose() * &p * &a_k) * GAMMA + &q + k.transpose() * &r * k;
    }
    let mut h = DMatrix::zeros(6, 6);
    h.view_mut((0, 0), (4, 4))
        .copy_from(&(&q + a.transpose() * &p * &a * GAMMA));
    h.view_mut((0, 4), (4, 2))
        .copy_from(&(a.transpose() * &p * &b * GAMMA));
    h.view_mut((4, 0), (2, 4))
        .copy_from(&(b.transpose() * &p * &a * GAMMA));
    h.view_mut((4, 4), (2, 2))
        .copy_from(&(&r + b.transpose() * &p * &b * GAMMA));
    h
}

/// One step of model-based policy iteration (Hewer): −H_uu⁻¹ H_ux of the model's H_K.
fn model_improvement(k: &DMatrix<f64>) -> DMatrix<f64> {
    let h = model_h(k);
    -h.view((4, 4), (2, 2)).into_owned().try_inverse().unwrap() * h.view((4, 0), (2, 4))
}

/// Flies the regulator x_{k+1} = A x + B u under the learner for `steps` steps from
/// `x0`, with exploration from `seed`.
fn fly(learner: &mut PolicyIteration, steps: usize, seed: u64) -> DVector<f64> {
    let (a, b, q, r) = plant();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut x = DVector::from_column_slice(&[20.0, -10.0, 1.0, 2.0]);
    for _ in 0..steps {
        let xi = DVector::from_fn(2, |_, _| StandardNormal.sample(&mut rng));
        let u = learner.action(&x, &xi);
        let cost = (x.transpose() * &q * &x)[0] + (u.transpose() * &r * &u)[0];
        let next = &a * &x + &b * &u;
        learner.observe(&x, &u, cost, &next, false);
        x = next;
    }
    x
}

/// The regulator's learner: N = 42 (twice its 21 parameters), β = 1e10, from K_1.
fn regulator_learner() -> PolicyIteration {
    let config = QLearningConfig {
        discount: GAMMA,
        rls_scale: 1e10,
        samples_per_interval: 42,
        ..QLearningConfig::default()
    };
    PolicyIteration::new(config, initial_gain()).unwrap()
}

#[test]
fn the_basis_and_theta_reproduce_the_quadratic_form() {
    let n = 6;
    let h = DMatrix::from_fn(n, n, |i, j| {
        ((i * 7 + j * 3) % 5) as f64 - 1.5 + 0.1 * i as f64
    });
    let v = DVector::from_fn(n, |i, _| 0.3 * i as f64 - 0.7);
    let direct = (v.transpose() * &h * &v)[0];
    let via_basis = quadratic_basis(&v).dot(&theta_of(&h));
    assert!(
        (direct - via_basis).abs() < 1e-12,
        "{direct} vs {via_basis}"
    );
    // Unpacking gives the symmetric part back.
    let sym = (&h + h.transpose()) / 2.0;
    assert!((unpack_theta(&theta_of(&h), n) - sym).norm() < 1e-12);
    assert_eq!(parameter_count(4, 2), 21);
    assert_eq!(parameter_count(6, 2), 36);
    assert_eq!(quadratic_basis(&v).len(), 21);
}

#[test]
fn the_first_interval_recovers_the_q_function_of_the_initial_policy() {
    let mut learner = regulator_learner();
    fly(&mut learner, 42, 7);
    let want = theta_of(&model_h(&initial_gain()));
    let got = learner.theta();
    let rel = (got - &want).norm() / want.norm();
    assert!(rel < 1e-7, "relative error {rel}");
    assert_eq!(learner.gains().len(), 2, "one improvement after N samples");
}

#[test]
fn learning_follows_model_based_policy_iteration_to_the_discounted_dare_gain() {
    let mut learner = regulator_learner();
    fly(&mut learner, 42 * 8, 11);
    // Model-based policy iteration (Hewer) from the same K_1: K_{j+1} = −H_uu⁻¹ H_ux of H_{K_j}.
    let mut k = initial_gain();
    for (j, learned) in learner.gains().iter().enumerate().skip(1) {
        k = model_improvement(&k);
        assert!(
            (learned - &k).norm() < 1e-6 * k.norm(),
            "iteration {j}: {learned} vs {k}"
        );
    }
    // The discounted DARE gain: the undiscounted one of (√γ A, √γ B), with u = −K x.
    let (a, b, q, r) = plant();
    let dare = solve_dare(&(&a * GAMMA.sqrt()), &(&b * GAMMA.sqrt()), &q, &r).unwrap();
    let k_star = -&dare.k;
    let QLearningStatus::Converged { iteration } = learner.status() else {
        panic!("{:?}", learner.status());
    };
    assert!(iteration <= 6, "{iteration} improvements");
    let err = (learner.gain() - &k_star).norm() / k_star.norm();
    assert!(err < 1e-6, "‖K − K*‖/‖K*‖ = {err}");
    // Five improvements reach K* (the sixth sees a step below ε and stops exploring).
    let after_five = (&learner.gains()[5] - &k_star).norm() / k_star.norm();
    assert!(after_five < 1e-6, "after five improvements {after_five}");
}

#[test]
fn an_underdetermined_interval_is_refused_and_bad_settings_too() {
    let with = |f: &dyn Fn(&mut QLearningConfig)| {
        let mut c = QLearningConfig::default();
        f(&mut c);
        PolicyIteration::new(c, initial_gain())
    };
    let err = with(&|c| c.samples_per_interval = 15).unwrap_err();
    assert!(err.to_string().contains("21 unknowns"), "{err}");
    assert!(with(&|c| c.samples_per_interval = 21).is_ok());
    // LSTD-Q also estimates the constant: 22 unknowns.
    let err = with(&|c| {
        c.samples_per_interval = 21;
        c.estimator = QEstimator::Lstd;
    })
    .unwrap_err();
    assert!(err.to_string().contains("22 unknowns"), "{err}");
    assert!(
        with(&|c| c.samples_per_interval = 30)
            .unwrap()
            .few_samples()
    );
    assert!(with(&|c| c.discount = 0.0).is_err());
    assert!(with(&|c| c.rls_scale = f64::NAN).is_err());
    assert!(with(&|c| c.max_iterations = 0).is_err());
}

#[test]
fn a_bad_estimate_is_a_typed_divergence_with_the_initial_gain_back() {
    // Costs of the wrong sign make the estimated H negative definite: no minimising input.
    let config = QLearningConfig {
        samples_per_interval: 21,
        ..QLearningConfig::default()
    };
    let mut learner = PolicyIteration::new(config, initial_gain()).unwrap();
    let mut x = DVector::from_column_slice(&[1.0, 2.0, -1.0, 0.5]);
    let (a, b, _, _) = plant();
    for i in 0..21 {
        let xi = DVector::from_column_slice(&[(i as f64).sin(), (i as f64 * 1.7).cos()]);
        let u = learner.action(&x, &xi);
        let next = &a * &x + &b * &u;
        let cost = -(x.norm_squared() + u.norm_squared());
        learner.observe(&x, &u, cost, &next, false);
        x = next;
    }
    assert_eq!(
        learner.status(),
        QLearningStatus::Diverged {
            iteration: 1,
            reason: DivergenceReason::IndefiniteInputBlock
        }
    );
    assert_eq!(learner.gain(), &initial_gain());
    // An exploding state is caught before it becomes NaN.
    let mut learner = PolicyIteration::new(config, initial_gain()).unwrap();
    let big = DVector::from_element(4, 1e7);
    learner.observe(&x, &DVector::zeros(2), 1.0, &big, false);
    assert!(matches!(
        learner.status(),
        QLearningStatus::Diverged {
            reason: DivergenceReason::StateUnbounded,
            ..
        }
    ));
    // Once stopped, the learner adds no exploration.
    let xi = DVector::from_element(2, 5.0);
    assert_eq!(learner.action(&x, &xi), learner.gain() * &x);
}

#[test]
fn saturated_samples_are_dropped_and_counted() {
    let mut learner = PolicyIteration::new(QLearningConfig::default(), initial_gain()).unwrap();
    let x = DVector::from_column_slice(&[1.0, 0.0, 0.0, 0.0]);
    learner.observe(&x, &DVector::zeros(2), 1.0, &x, true);
    assert_eq!(
        (learner.dropped_saturated(), learner.samples_used()),
        (1, 0)
    );
}

#[test]
fn reruns_are_identical() {
    let run = || {
        let mut l = PolicyIteration::new(QLearningConfig::default(), initial_gain()).unwrap();
        fly(&mut l, 400, 3);
        (l.gains().to_vec(), l.status())
    };
    assert_eq!(run(), run());
}

/// The constant-velocity target of the reference check (docs/design.md, "Reference numbers") in
/// [e; z] coordinates: its exact (Jordan)
/// position operator 𝒜 (𝒜 d = d, 𝒜 p0 = p0 + d for d = v Ts) and L = [I; (𝒜 − I)/Ts].
fn cv_target() -> (DVector<f64>, DMatrix<f64>, DMatrix<f64>) {
    let ts = 1.0;
    let (p0, v) = (
        DVector::from_column_slice(&[100.0, 40.0]),
        DVector::from_column_slice(&[6.0, 3.0]),
    );
    let basis = DMatrix::from_columns(&[v.clone() * ts, p0.clone()]);
    let image = DMatrix::from_columns(&[v.clone() * ts, &p0 + &v * ts]);
    let op = image * basis.try_inverse().unwrap();
    let mut l = DMatrix::zeros(4, 2);
    l.view_mut((0, 0), (2, 2))
        .copy_from(&DMatrix::identity(2, 2));
    l.view_mut((2, 0), (2, 2))
        .copy_from(&((&op - DMatrix::identity(2, 2)) / ts));
    (p0, op, l)
}

/// Learns on s = [e; z] with N samples per interval while tracking the CV target, from the
/// UAV at rest near it; stops 100 steps after exploration stops (or after 2000 steps).
/// Returns the learner, the UAV state and the target position at the end.
fn fly_cv_on_error_and_target(
    samples: usize,
    seed: u64,
) -> (PolicyIteration, DVector<f64>, DVector<f64>) {
    let (a, b, q, r) = plant();
    let (p0, op, l) = cv_target();
    let mut k1 = DMatrix::zeros(2, 6);
    k1.view_mut((0, 0), (2, 4)).copy_from(&initial_gain());
    let config = QLearningConfig {
        samples_per_interval: samples,
        allow_underdetermined: true,
        ..QLearningConfig::default()
    };
    let mut learner = PolicyIteration::new(config, k1).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut x = DVector::from_column_slice(&[90.0, 30.0, 0.0, 0.0]);
    let mut z = p0;
    let state = |x: &DVector<f64>, z: &DVector<f64>| {
        let e = x - &l * z;
        DVector::from_iterator(6, e.iter().chain(z.iter()).copied())
    };
    let mut after_stop = None;
    for k in 0..2000 {
        let s_k = state(&x, &z);
        let xi = DVector::from_fn(2, |_, _| StandardNormal.sample(&mut rng));
        let u = learner.action(&s_k, &xi);
        let e = s_k.rows(0, 4).into_owned();
        let cost = (e.transpose() * &q * &e)[0] + (u.transpose() * &r * &u)[0];
        x = &a * &x + &b * &u;
        z = &op * &z;
        learner.observe(&s_k, &u, cost, &state(&x, &z), false);
        if after_stop.is_none() && !matches!(learner.status(), QLearningStatus::Learning { .. }) {
            after_stop = Some(k);
        }
        if after_stop.is_some_and(|s| k == s + 100) {
            break;
        }
    }
    (learner, x, z)
}

#[test]
fn cv_tracking_on_the_error_and_target_state_converges_and_tracks() {
    // For the exact operator F = A L − L 𝒜 = 0, so the optimal gain is the discounted DARE
    // gain on e and zero on z. Noise-free, N = 80, five seeds.
    let (a, b, q, r) = plant();
    let (_, op, l) = cv_target();
    assert!(
        (&a * &l - &l * &op).norm() < 1e-9,
        "F = 0 for the exact operator"
    );
    let dare = solve_dare(&(&a * GAMMA.sqrt()), &(&b * GAMMA.sqrt()), &q, &r).unwrap();
    let mut k_star = DMatrix::zeros(2, 6);
    k_star.view_mut((0, 0), (2, 4)).copy_from(&(-&dare.k));
    // The library's K* agrees: its feed-forward block vanishes for F = 0.
    let f = &a * &l - &l * &op;
    let lib = discounted_augmented_gain(&a, &b, &q, &r, GAMMA, &f, &op).unwrap();
    assert!((&lib - &k_star).norm() < 1e-9 * k_star.norm());
    for seed in 1..=5 {
        let (learner, x, z) = fly_cv_on_error_and_target(80, seed);
        assert_eq!(learner.parameters(), 36);
        // Five improvements reach K*; the sixth sees a step below ε and stops exploring.
        let QLearningStatus::Converged { iteration } = learner.status() else {
            panic!("seed {seed}: {:?}", learner.status());
        };
        assert!(iteration <= 6, "seed {seed}: {iteration} improvements");
        let after_five = (&learner.gains()[5] - &k_star).norm() / k_star.norm();
        assert!(after_five < 1e-6, "seed {seed}: after five {after_five}");
        let err = (learner.gain() - &k_star).norm() / k_star.norm();
        assert!(err < 1e-6, "seed {seed}: ‖K − K*‖/‖K*‖ = {err}");
        // 100 steps after exploration stopped the UAV sits on the target.
        let tracking = (x.rows(0, 2) - &z).norm();
        assert!(tracking < 1e-6, "seed {seed}: tracking error {tracking} m");
    }
}

#[test]
fn underdetermined_intervals_never_converge_and_are_reported_as_diverged() {
    // Run anyway (allow_underdetermined): the regulator with N = 15 < 21 and [e; z] with
    // N = 25 < 36. Every seed ends diverged with the initial gain back and no NaN in sight.
    for seed in 1..=5 {
        let config = QLearningConfig {
            samples_per_interval: 15,
            allow_underdetermined: true,
            ..QLearningConfig::default()
        };
        let mut regulator = PolicyIteration::new(config, initial_gain()).unwrap();
        fly(&mut regulator, 2000, seed);
        let (on_ez, _, _) = fly_cv_on_error_and_target(25, seed);
        for (what, l) in [("regulator", &regulator), ("[e; z]", &on_ez)] {
            assert!(
                matches!(l.status(), QLearningStatus::Diverged { .. }),
                "{what}, seed {seed}: {:?}",
                l.status()
            );
            assert_eq!(&l.gain().view((0, 0), (2, 4)), &initial_gain());
            assert!(l.gains().iter().all(|k| k.iter().all(|v| v.is_finite())));
        }
    }
}

#[test]
fn lstd_recovers_the_q_function_and_its_noise_constant() {
    // Noise-free, β = 1e10: the first interval gives Θ(H_K1) as RLS does, constant 0.
    let config = QLearningConfig {
        discount: GAMMA,
        rls_scale: 1e10,
        samples_per_interval: 42,
        estimator: QEstimator::Lstd,
        ..QLearningConfig::default()
    };
    let mut learner = PolicyIteration::new(config, initial_gain()).unwrap();
    fly(&mut learner, 42, 7);
    let want = theta_of(&model_h(&initial_gain()));
    let rel = (learner.theta() - &want).norm() / want.norm();
    assert!(rel < 1e-7, "relative error {rel}");
    // With process noise w ~ N(0, σ² I) entering after each step, LSTD-Q stays unbiased:
    // over a long interval (N = 80 000, so its sampling error is ~1 %) H_K1 comes back
    // within 5 % on every seed, where the printed RLS is off by ~40 %: biased by the noise
    // in x̂_{k+1}, whatever N.
    let (a, b, q, r) = plant();
    let n = 80_000;
    let run = |estimator, seed| {
        let config = QLearningConfig {
            discount: GAMMA,
            samples_per_interval: n,
            estimator,
            ..QLearningConfig::default()
        };
        let mut l = PolicyIteration::new(config, initial_gain()).unwrap();
        let mut rng = StdRng::seed_from_u64(seed);
        let mut x = DVector::from_column_slice(&[5.0, -5.0, 0.0, 0.0]);
        for _ in 0..n {
            let xi = DVector::from_fn(2, |_, _| StandardNormal.sample(&mut rng));
            let u = l.action(&x, &xi);
            let cost = (x.transpose() * &q * &x)[0] + (u.transpose() * &r * &u)[0];
            let w = DVector::from_fn(4, |_, _| {
                let w: f64 = StandardNormal.sample(&mut rng);
                w * 0.5
            });
            let next = &a * &x + &b * &u + w;
            l.observe(&x, &u, cost, &next, false);
            x = next;
        }
        (l.theta() - &want).norm() / want.norm()
    };
    for seed in 1..=4 {
        let lstd = run(QEstimator::Lstd, seed);
        let rls = run(QEstimator::RecursiveLeastSquares, seed);
        assert!(lstd < 0.05, "seed {seed}: LSTD-Q relative error {lstd}");
        assert!(rls > 5.0 * lstd, "seed {seed}: RLS {rls} vs LSTD-Q {lstd}");
    }
}

#[test]
fn the_discounted_augmented_gain_is_the_fixed_point_of_model_based_policy_iteration() {
    // A rotating target (𝒜 a scaled rotation, F ≠ 0): Hewer's policy iteration on the
    // augmented system [[A, F], [0, 𝒜]], B̂ = [B; 0], Q̂ = blkdiag(Q, 0), discounted,
    // converges to the same K* as the DARE + Stein formula.
    let (a, b, q, r) = plant();
    let (s, c) = 0.08f64.sin_cos();
    let op = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]) * 0.99;
    let mut l = DMatrix::zeros(4, 2);
    l.view_mut((0, 0), (2, 2))
        .copy_from(&DMatrix::identity(2, 2));
    l.view_mut((2, 0), (2, 2))
        .copy_from(&(&op - DMatrix::identity(2, 2)));
    let f = &a * &l - &l * &op;
    let formula = discounted_augmented_gain(&a, &b, &q, &r, GAMMA, &f, &op).unwrap();
    let mut ah = DMatrix::zeros(6, 6);
    ah.view_mut((0, 0), (4, 4)).copy_from(&a);
    ah.view_mut((0, 4), (4, 2)).copy_from(&f);
    ah.view_mut((4, 4), (2, 2)).copy_from(&op);
    let mut bh = DMatrix::zeros(6, 2);
    bh.view_mut((0, 0), (4, 2)).copy_from(&b);
    let mut qh = DMatrix::zeros(6, 6);
    qh.view_mut((0, 0), (4, 4)).copy_from(&q);
    let mut k = DMatrix::zeros(2, 6);
    k.view_mut((0, 0), (2, 4)).copy_from(&initial_gain());
    for _ in 0..40 {
        let acl = &ah + &bh * &k;
        let mut p = DMatrix::zeros(6, 6);
        for _ in 0..5000 {
            p = (acl.transpose() * &p * &acl) * GAMMA + &qh + k.transpose() * &r * &k;
        }
        let h_uu = &r + bh.transpose() * &p * &bh * GAMMA;
        let h_ux = bh.transpose() * &p * &ah * GAMMA;
        k = -h_uu.try_inverse().unwrap() * h_ux;
    }
    assert!((&formula - &k).norm() < 1e-8 * k.norm(), "{formula} vs {k}");
    assert!(
        formula.view((0, 4), (2, 2)).norm() > 1e-3,
        "F ≠ 0 needs a feed-forward"
    );
}

#[test]
fn the_exploration_stream_is_standard_normal() {
    // 40 000 draws: mean within 4 standard errors of 0 (4/√n = 0.02), variance within 4
    // standard errors of a variance (4·√(2/n) = 0.028) of 1; the same seed repeats.
    let mut e = Exploration::new(42);
    let xs: Vec<f64> = (0..40_000).map(|_| e.standard_normal()).collect();
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    assert!(mean.abs() < 0.02, "{mean}");
    assert!((var - 1.0).abs() < 0.028, "{var}");
    let mut again = Exploration::new(42);
    assert_eq!(again.standard_normal(), xs[0]);
}

#[test]
fn the_tracker_learns_the_discounted_lqr_gain_on_a_constant_velocity_target() {
    // Noise-free measurements of a CV target, an unsaturated UAV, Ts = 1 s: the Kalman
    // reference converges, the relative state then obeys the UAV's own dynamics, and the
    // learner reaches K* (computed here from the model, never by the learner).
    use crate::tracker::KalmanConfig;
    let (_, _, q, r) = plant();
    let model = UavModel::new(1.0, f64::INFINITY, f64::INFINITY).unwrap();
    let q4 =
        nalgebra::Matrix4::from_diagonal(&Vector4::new(q[(0, 0)], q[(1, 1)], q[(2, 2)], q[(3, 3)]));
    let design = LqrDesign::new(model, q4, nalgebra::Matrix2::identity() * r[(0, 0)]).unwrap();
    let config = QLearningTrackerConfig {
        learning: QLearningConfig::default(),
        initial_gain: [0.05, 0.3],
        reference: KalmanConfig {
            process_noise_psd: 2.0,
            initial_speed_std: 8.0,
        },
        state: LearnerState::Relative,
        exploration_seed: 9,
        settle_steps: 20,
    };
    let mut t = QLearningTracker::new(design.clone(), config).unwrap();
    let mut x = Vector4::new(490.0, 290.0, 0.0, 0.0);
    let mut error = f64::INFINITY;
    for k in 0..1500 {
        let p = Vector2::new(500.0, 300.0) + Vector2::new(6.0, 3.0) * k as f64;
        error = (Vector2::new(x[0], x[1]) - p).norm();
        let m = Measurement::with_variance(p, 0.0).unwrap();
        let u = t.step(&x, Some(m));
        let st = model.step(&x, &u);
        t.applied(&st.applied_accel, st.accel_saturated || st.speed_saturated);
        x = st.state;
    }
    let QLearningStatus::Converged { iteration } = t.learner().status() else {
        panic!("{:?}", t.learner().status());
    };
    assert!(iteration <= 10, "{iteration} improvements");
    // K* independently of the tracker: model-based policy iteration (Hewer) to its fixed
    // point, which the tracker's DARE-based report must agree with too.
    let mut k_star = initial_gain();
    for _ in 0..30 {
        k_star = model_improvement(&k_star);
    }
    let reported = t.optimal_gain().unwrap().unwrap();
    assert!((reported - &k_star).norm() < 1e-9 * k_star.norm());
    let err = (t.learner().gain() - &k_star).norm() / k_star.norm();
    assert!(err < 1e-3, "‖K − K*‖/‖K*‖ = {err}");
    assert!(error < 1e-3, "tracking error {error} m");
}
