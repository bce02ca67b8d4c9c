//! The plain-text results table a run prints.

use std::fmt::Write as _;

use crate::run::summary::TrackerSummary;

/// One row per UAV copy: mean / RMS / max d_k, η vs the baseline, measured share.
pub fn table(summaries: &[TrackerSummary]) -> String {
    let mut out = format!(
        "{:<4} {:<14} {:<9} {:>10} {:>10} {:>10} {:>9} {:>9}\n",
        "uav",
        "measurement",
        "tracker",
        "mean d [m]",
        "rms d [m]",
        "max d [m]",
        "η vs lqr",
        "measured"
    );
    for t in summaries {
        let _ = writeln!(
            out,
            "{:<4} {:<14} {:<9} {:>10.2} {:>10.2} {:>10.2} {:>9} {:>8.0}%",
            t.uav,
            t.gating.unwrap_or("analytic"),
            t.name,
            t.error.mean_m,
            t.error.rms_m,
            t.error.max_m,
            t.eta_vs_lqr
                .map(|e| format!("{e:+.3}"))
                .unwrap_or_else(|| "-".into()),
            t.measurements.measured_share * 100.0,
        );
    }
    out.pop();
    out
}
