//! The plain-text results table a run prints.

use std::fmt::Write as _;

use crate::run::summary::TrackerSummary;

/// One row per UAV copy: mean / RMS / max d_k, mean d_k after the transient (k ≥ m), η vs the
/// baseline, measured share.
pub fn table(summaries: &[TrackerSummary]) -> String {
    let mut out = format!(
        "{:<4} {:<14} {:<13} {:>10} {:>10} {:>10} {:>12} {:>9} {:>9}\n",
        "uav",
        "measurement",
        "tracker",
        "mean d [m]",
        "rms d [m]",
        "max d [m]",
        "d, k ≥ m [m]",
        "η vs lqr",
        "measured"
    );
    for t in summaries {
        let _ = writeln!(
            out,
            "{:<4} {:<14} {:<13} {:>10.2} {:>10.2} {:>10.2} {:>12} {:>9} {:>8.0}%",
            t.uav,
            t.gating.unwrap_or("analytic"),
            t.name,
            t.error.mean_m,
            t.error.rms_m,
            t.error.max_m,
            t.error_after_transient
                .map(|e| format!("{:.2}", e.mean_m))
                .unwrap_or_else(|| "-".into()),
            t.eta_vs_lqr
                .map(|e| format!("{e:+.3}"))
                .unwrap_or_else(|| "-".into()),
            t.measurements.measured_share * 100.0,
        );
    }
    out.pop();
    out
}
