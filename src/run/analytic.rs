//! The analytic closed loop: no physics, no rendering.
//!
//! A target from a motion class is integrated directly; each step it is measured as truth plus
//! Gaussian noise of variance σ² per axis (covariance σ² I), except on the steps of the gap
//! mask. Every tracker flies its own [`UavCopy`] from the same start and sees the *same*
//! measurement stream, so differences between trackers are the trackers' alone.

use nalgebra::Vector2;
use rand::{SeedableRng, rngs::StdRng};
use skytrack_control::Measurement;

use super::copy::{CopyOf, UavCopy};
use super::record::{GapReason, RunRecord};
use super::{Cost, RunError, RunOptions, gaussian};
use crate::scenario::analytic::AnalyticSetup;

/// Runs the analytic closed loop.
pub fn analytic(setup: &AnalyticSetup, options: &RunOptions) -> Result<RunRecord, RunError> {
    options.budget.check(&Cost::of_analytic(setup))?;
    let config = &setup.config;
    let steps = setup.steps;
    let truth = setup.motion.sample(config.ts_s, steps);

    // Noise is drawn for every step, so a gap mask never shifts the noise of other steps.
    let mut rng = StdRng::seed_from_u64(config.seed);
    let sigma = config.noise_var_m2.sqrt();
    let measurements: Vec<Result<Measurement, GapReason>> = truth
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let w = Vector2::new(gaussian(&mut rng, sigma), gaussian(&mut rng, sigma));
            if config.gaps.iter().any(|&(a, b)| (a..=b).contains(&k)) {
                Err(GapReason::GapMask)
            } else {
                Measurement::with_variance(s.position + w, config.noise_var_m2)
                    .map_err(GapReason::Refused)
            }
        })
        .collect();

    let of = CopyOf {
        uav: 0,
        target: 0,
        gating: None,
    };
    let mut copies = config
        .trackers
        .iter()
        .map(|&kind| {
            UavCopy::new(
                kind,
                of,
                &setup.design,
                &setup.params,
                setup.uav_start,
                steps,
            )
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(RunError::Tracker)?;
    for (k, (s, m)) in truth.iter().zip(&measurements).enumerate() {
        options.check_cancel(k, steps)?;
        for c in &mut copies {
            c.advance(*m, s)?;
        }
        options.report(k + 1, steps);
    }
    Ok(RunRecord {
        truth: vec![truth],
        copies: copies.into_iter().map(UavCopy::finish).collect(),
        buildings: Vec::new(),
        adapter: None,
        images_rendered: 0,
        frame_images: 0,
        contact_sheet: None,
        transient_steps: setup.params.snapshots,
    })
}
