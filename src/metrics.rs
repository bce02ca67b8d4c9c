//! Run metrics: tracking-error statistics, measurement gaps and the realised-cost ratio η.

use serde::Serialize;

/// Mean, RMS, max and final of a tracking-error series d_k (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Mean of d_k.
    pub mean_m: f64,
    /// Root mean square of d_k.
    pub rms_m: f64,
    /// Largest d_k.
    pub max_m: f64,
    /// d_k at the last step.
    pub final_m: f64,
}

impl ErrorStats {
    /// Statistics of `errors`; all zero for an empty series.
    pub fn of(errors: &[f64]) -> Self {
        if errors.is_empty() {
            return Self {
                mean_m: 0.0,
                rms_m: 0.0,
                max_m: 0.0,
                final_m: 0.0,
            };
        }
        let n = errors.len() as f64;
        Self {
            mean_m: errors.iter().sum::<f64>() / n,
            rms_m: (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            max_m: errors.iter().copied().fold(0.0, f64::max),
            final_m: errors[errors.len() - 1],
        }
    }
}

/// Runs of consecutive steps without a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GapStats {
    /// Steps with a measurement.
    pub measured_steps: usize,
    /// Share of steps with a measurement.
    pub measured_share: f64,
    /// Number of gaps (maximal runs of missing steps).
    pub count: usize,
    /// Mean gap length (steps); 0 without gaps.
    pub mean_length_steps: f64,
    /// Longest gap (steps).
    pub max_length_steps: usize,
}

impl GapStats {
    /// Gap statistics of a per-step "measured" mask.
    pub fn of(measured: &[bool]) -> Self {
        let mut lengths = Vec::new();
        let mut run = 0;
        for &m in measured {
            if m {
                if run > 0 {
                    lengths.push(run);
                }
                run = 0;
            } else {
                run += 1;
            }
        }
        if run > 0 {
            lengths.push(run);
        }
        let measured_steps = measured.iter().filter(|m| **m).count();
        Self {
            measured_steps,
            measured_share: if measured.is_empty() {
                0.0
            } else {
                measured_steps as f64 / measured.len() as f64
            },
            count: lengths.len(),
            mean_length_steps: if lengths.is_empty() {
                0.0
            } else {
                lengths.iter().sum::<usize>() as f64 / lengths.len() as f64
            },
            max_length_steps: lengths.iter().copied().max().unwrap_or(0),
        }
    }
}

/// Relative performance η (3.26) from realised closed-loop costs: (J_LQR − J) / J_LQR.
/// Positive: the tracker did better than the LQR baseline on the same run.
pub fn relative_performance(cost_lqr: f64, cost: f64) -> Option<f64> {
    (cost_lqr > 0.0).then(|| (cost_lqr - cost) / cost_lqr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_stats_by_hand() {
        let s = ErrorStats::of(&[3.0, 4.0, 0.0, 5.0]);
        assert_eq!(s.mean_m, 3.0);
        assert!((s.rms_m - (50.0f64 / 4.0).sqrt()).abs() < 1e-15);
        assert_eq!(s.max_m, 5.0);
        assert_eq!(s.final_m, 5.0);
    }

    #[test]
    fn gaps_are_maximal_runs() {
        let m = [
            true, false, false, true, true, false, true, false, false, false,
        ];
        let g = GapStats::of(&m);
        assert_eq!(g.count, 3);
        assert_eq!(g.max_length_steps, 3);
        assert!((g.mean_length_steps - 2.0).abs() < 1e-15);
        assert_eq!(g.measured_steps, 4);
        assert!((g.measured_share - 0.4).abs() < 1e-15);
        assert_eq!(GapStats::of(&[true; 5]).count, 0);
    }

    #[test]
    fn eta_is_relative_saving() {
        assert_eq!(relative_performance(200.0, 50.0), Some(0.75));
        assert_eq!(relative_performance(0.0, 1.0), None);
    }
}
