//! The plain-text results table a run prints.

use std::fmt::Write as _;

use crate::run::summary::TrackerSummary;

/// One row per UAV copy: mean / RMS / max d_k, mean d_k after the transient (k ≥ m), η vs the
/// baseline, measured share; then, for colour-detector copies, their detector's score against
/// the id image.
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
    let scored: Vec<_> = summaries
        .iter()
        .filter_map(|t| Some((t, t.colour_detector.as_ref()?)))
        .collect();
    if !scored.is_empty() {
        let _ = writeln!(
            out,
            "\ncolour detector vs the id image:\n{:<4} {:<13} {:>9} {:>7} {:>8} {:>11} {:>8} {:>7}",
            "uav", "tracker", "precision", "recall", "correct", "distractor", "clutter", "missed"
        );
        let share = |v: Option<f64>| v.map_or_else(|| "-".into(), |v| format!("{v:.3}"));
        for (t, c) in scored {
            let _ = writeln!(
                out,
                "{:<4} {:<13} {:>9} {:>7} {:>8} {:>11} {:>8} {:>7}",
                t.uav,
                t.name,
                share(c.precision),
                share(c.recall),
                c.correct,
                c.wrong_distractor,
                c.wrong_clutter,
                c.missed,
            );
        }
    }
    out.pop();
    out
}
