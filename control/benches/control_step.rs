//! `control_step`: one data-guided step — the online rank-1 update, the feed-forward re-solve
//! (Stein equation) and the control law — after the warm-up, on a noisy spiral target; the same
//! with the line-8 feed-forward; one IMM step (three mode filters, mixing, combination); one
//! Q-learning step while learning (reference update, exploration, the interval estimator's
//! update) on each learner state with each estimator.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test or bench failure

use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};
use skytrack_control::Measurement;
use skytrack_control::dmd::{DmdOptions, Observable, SnapshotPair, fit_batch};
use skytrack_control::qlearning::{
    LearnerState, QEstimator, QLearningConfig, QLearningTracker, QLearningTrackerConfig,
};
use skytrack_control::tracker::{
    DataGuidedConfig, DataGuidedTracker, FeedforwardLaw, FeedforwardUpdate, KalmanConfig,
    LqrDesign, Tracker,
};
use skytrack_control::tracker::{ImmConfig, ImmTracker};
use skytrack_control::uav::UavModel;

fn spiral(k: usize) -> Measurement {
    let (s, c) = (0.08 * k as f64).sin_cos();
    let r = 150.0 * 0.99f64.powi(k as i32);
    // Deterministic ±1 m wiggle stands in for sensor noise.
    let w = ((k * 7919) as f64 * 0.618_033_988_75).fract() * 2.0 - 1.0;
    Measurement::with_variance(Vector2::new(r * c + w, r * s - w), 1.0).unwrap()
}

fn design() -> (UavModel, LqrDesign) {
    let model = UavModel::new(2.0, 5.0, 10.0).unwrap();
    let q = Matrix4::from_diagonal(&Vector4::new(1.0, 1.0, 0.1, 0.1));
    (
        model,
        LqrDesign::new(model, q, Matrix2::identity() * 0.5).unwrap(),
    )
}

fn warmed_up(dmd: DmdOptions, law: FeedforwardLaw) -> (DataGuidedTracker, Vector4<f64>, usize) {
    let (model, design) = design();
    let config = DataGuidedConfig {
        snapshots: 10,
        dmd,
        update: FeedforwardUpdate::EveryStep,
        law,
    };
    let mut t = DataGuidedTracker::new("dg-alg2", design, config).unwrap();
    let mut x = Vector4::new(0.0, -30.0, 0.0, 0.0);
    let steps = 20;
    for k in 0..steps {
        let u = t.step(&x, Some(spiral(k)));
        x = model.step(&x, &u).state;
    }
    assert!(t.augmented().is_some(), "past the warm-up");
    (t, x, steps)
}

fn bench(c: &mut Criterion) {
    let stein = FeedforwardLaw::Stein;
    let variants = [
        ("control_step", DmdOptions::default(), stein),
        (
            "control_step_noise_corrected_stable",
            DmdOptions {
                noise_var: Some(1.0),
                stable: true,
                ..DmdOptions::default()
            },
            stein,
        ),
        (
            "control_step_affine",
            DmdOptions {
                observable: Observable::Affine,
                ..DmdOptions::default()
            },
            stein,
        ),
        (
            "control_step_line8",
            DmdOptions::default(),
            FeedforwardLaw::OneStepServo,
        ),
    ];
    for (name, dmd, law) in variants {
        let (tracker, x, k) = warmed_up(dmd, law);
        let y = spiral(k);
        c.bench_function(name, |b| {
            b.iter_batched(
                || tracker.clone(),
                |mut t| black_box(t.step(black_box(&x), black_box(Some(y)))),
                BatchSize::SmallInput,
            )
        });
    }
}

/// One IMM step after 20 steps on the spiral.
fn bench_imm(c: &mut Criterion) {
    let (model, design) = design();
    let config = ImmConfig {
        process_noise_psd: 0.5,
        turn_rate_rad_s: 0.25,
        switch_probability: 0.1,
        initial_speed_std: 8.0,
    };
    let mut imm = ImmTracker::new(design, config).unwrap();
    let mut x = Vector4::new(0.0, -30.0, 0.0, 0.0);
    for k in 0..20 {
        let u = imm.step(&x, Some(spiral(k)));
        x = model.step(&x, &u).state;
    }
    let y = spiral(20);
    c.bench_function("imm_step", |b| {
        b.iter_batched(
            || imm.clone(),
            |mut t| black_box(t.step(black_box(&x), black_box(Some(y)))),
            BatchSize::SmallInput,
        )
    });
}

/// The stability-constrained fit on an expanding spiral (ρ = 1.04), where constraints are needed.
fn bench_stable_fit(c: &mut Criterion) {
    let (s, co) = 0.2f64.sin_cos();
    let a = Matrix2::new(co, -s, s, co) * 1.04;
    let mut p = Vector2::new(30.0, -10.0);
    let pairs: Vec<SnapshotPair> = (0..15)
        .map(|_| {
            let x = p;
            p = a * p;
            SnapshotPair { x, y: p }
        })
        .collect();
    let opts = DmdOptions {
        stable: true,
        ..DmdOptions::default()
    };
    let constraints = fit_batch(&pairs, &opts).unwrap().stability_constraints;
    assert!(constraints > 0);
    c.bench_function("stable_fit_constraint_generation", |b| {
        b.iter(|| black_box(fit_batch(black_box(&pairs), &opts).unwrap()))
    });
}

/// One Q-learning step in the middle of an estimation interval (chapter 4's setting: a CV
/// target, Ts = 1 s, no limits), after 150 steps.
fn bench_qlearning(c: &mut Criterion) {
    let model = UavModel::new(1.0, f64::INFINITY, f64::INFINITY).unwrap();
    let q = Matrix4::from_diagonal(&Vector4::new(1.0, 1.0, 0.1, 0.1));
    let design = LqrDesign::new(model, q, Matrix2::identity() * 0.5).unwrap();
    let target = |k: usize| {
        let p = Vector2::new(500.0, 300.0) + Vector2::new(6.0, 3.0) * k as f64;
        Measurement::with_variance(p, 1.0).unwrap()
    };
    let ez = LearnerState::ErrorAndTarget {
        model: DataGuidedConfig {
            snapshots: 3,
            dmd: DmdOptions {
                rho: 0.3,
                ..DmdOptions::default()
            },
            update: FeedforwardUpdate::EveryStep,
            law: FeedforwardLaw::Stein,
        },
    };
    for (name, state, estimator) in [
        (
            "qlearning_step_rls",
            LearnerState::Relative,
            QEstimator::RecursiveLeastSquares,
        ),
        (
            "qlearning_step_lstd",
            LearnerState::Relative,
            QEstimator::Lstd,
        ),
        (
            "qlearning_ez_step_rls",
            ez,
            QEstimator::RecursiveLeastSquares,
        ),
        ("qlearning_ez_step_lstd", ez, QEstimator::Lstd),
    ] {
        let config = QLearningTrackerConfig {
            learning: QLearningConfig {
                samples_per_interval: 80,
                estimator,
                max_state_norm: 1000.0,
                ..QLearningConfig::default()
            },
            initial_gain: [0.05, 0.3],
            state,
            reference: KalmanConfig {
                process_noise_psd: 1e-8,
                initial_speed_std: 8.0,
            },
            exploration_seed: 1,
            settle_steps: 10,
        };
        let mut t = QLearningTracker::new(design.clone(), config).unwrap();
        let mut x = Vector4::new(500.0, 285.0, 0.0, 0.0);
        let steps = 150;
        for k in 0..steps {
            let u = t.step(&x, Some(target(k)));
            let st = model.step(&x, &u);
            t.applied(&st.applied_accel, false);
            x = st.state;
        }
        let y = target(steps);
        c.bench_function(name, |b| {
            b.iter_batched(
                || t.clone(),
                |mut t| black_box(t.step(black_box(&x), black_box(Some(y)))),
                BatchSize::SmallInput,
            )
        });
    }
}

criterion_group!(benches, bench, bench_imm, bench_stable_fit, bench_qlearning);
criterion_main!(benches);
