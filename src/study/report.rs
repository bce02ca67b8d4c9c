//! A study's `report.html`: what was run, a table per point with the 95 % intervals and the
//! paired differences to the baseline, the failed runs and the plots — self-contained, as a
//! run's report is.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::runs::METRICS;
use super::spec::{PlanEcho, value_text};
use super::stats::{CopyStats, Interval, StudyStats};
use crate::output::OutputError;
use crate::output::report::{escape, img, page};
use crate::output::write_atomic;

fn cell(iv: Option<&Interval>, digits: usize) -> String {
    match iv {
        Some(Interval {
            mean,
            ci95: Some([lo, hi]),
            ..
        }) => {
            format!("{mean:.digits$} <span class=none>[{lo:.digits$}, {hi:.digits$}]</span>")
        }
        Some(iv) => format!("{:.digits$}", iv.mean),
        None => "–".into(),
    }
}

/// A paired difference of errors, marked better (below zero) or worse (above) when its interval
/// excludes zero.
fn diff_cell(iv: Option<&Interval>, digits: usize) -> String {
    let Some(d) = iv else { return "–".into() };
    let class = match d.sign() {
        0 => "none",
        s if s < 0 => "better",
        _ => "worse",
    };
    format!("<span class={class}>{}</span>", cell(Some(d), digits))
}

/// The report of a study: what was run, a table per point with the 95 % intervals and the
/// paired differences, and the plots.
pub fn write(
    path: &Path,
    echo: &PlanEcho,
    stats: &StudyStats,
    plots: &[PathBuf],
) -> Result<(), OutputError> {
    let mut body = String::new();
    if !echo.description.is_empty() {
        let _ = writeln!(body, "<p>{}</p>", escape(&echo.description));
    }
    let axes: Vec<String> = echo
        .axes
        .iter()
        .map(|a| {
            let v: Vec<String> = a.values.iter().map(value_text).collect();
            format!(
                "<code>{}</code> ∈ {{{}}}{}",
                escape(&a.key),
                escape(&v.join(", ")),
                if a.zip {
                    " (zipped with the axis before)"
                } else {
                    ""
                }
            )
        })
        .collect();
    let _ = writeln!(
        body,
        "<p>Base: {} · {} point(s) × {} seed(s) = {} runs planned; {} done, {} failed{}.{}</p>",
        escape(&echo.kind),
        echo.points.len(),
        echo.seeds.len(),
        stats.runs_planned,
        stats.runs_done,
        stats.runs_failed,
        stats
            .shard
            .as_ref()
            .map_or(String::new(), |s| format!(" (shard {s})")),
        if axes.is_empty() {
            String::new()
        } else {
            format!(" Axes: {}.", axes.join("; "))
        }
    );
    body.push_str(
        "<p class=note>Each cell: mean over seeds [95 % Student-t interval]. Differences are paired \
         by seed (same point, UAV, measurement model): green where the interval lies on the better \
         side of zero, red on the worse side, grey where it includes zero. η &gt; 0: cheaper than \
         LQR.</p>\n",
    );
    for p in &stats.points {
        point_table(&mut body, p);
    }
    if !stats.failed.is_empty() {
        body.push_str("<h2>Failed runs</h2>\n<table><tr><th>point</th><th>seed</th><th class=l>error</th></tr>\n");
        for f in &stats.failed {
            let _ = writeln!(
                body,
                "<tr><td>{}</td><td>{}</td><td class=l>{}</td></tr>",
                f.point,
                f.seed,
                escape(&f.error)
            );
        }
        body.push_str("</table>\n");
    }
    body.push_str("<h2>Plots</h2>\n");
    for p in plots {
        let name = p
            .file_stem()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let _ = writeln!(body, "<h3>{}</h3>", escape(&name));
        body.push_str(&img(p, &name)?);
    }
    let _ = writeln!(
        body,
        "<p class=note>All metrics per run are in runs.csv ({}); every interval is in study.json.</p>",
        METRICS.join(", ")
    );
    let title = if echo.description.is_empty() {
        "skytrack study".to_string()
    } else {
        format!("skytrack study: {}", echo.description)
    };
    write_atomic(path, page(&title, &body).as_bytes())
}

/// The headline columns of a point's table: metric, heading, decimals.
const COLUMNS: [(&str, &str, usize); 5] = [
    ("mean_error_m", "mean d [m]", 2),
    ("late_mean_error_m", "mean d, k ≥ m [m]", 2),
    ("eta_vs_lqr", "η vs lqr", 3),
    ("measured_share", "measured", 3),
    ("fov_visible_los_blocked_share", "FOV yes, LOS blocked", 3),
];

/// One point's heading and table: a row per copy with the headline metrics and the paired
/// differences.
fn point_table(body: &mut String, p: &super::stats::PointStats) {
    let values: Vec<String> = p
        .values
        .iter()
        .map(|(k, v)| format!("{} = {}", k, value_text(v)))
        .collect();
    let _ = writeln!(
        body,
        "<h3>Point {}{} — {} run(s)</h3>",
        p.point,
        if values.is_empty() {
            String::new()
        } else {
            format!(": {}", escape(&values.join(", ")))
        },
        p.runs
    );
    body.push_str(
        "<table><tr><th>uav</th><th class=l>measurement</th><th class=l>tracker</th><th>n</th>",
    );
    for (_, h, _) in COLUMNS {
        let _ = write!(body, "<th>{h}</th>");
    }
    body.push_str("<th>Δ mean d vs lqr [m]</th><th>Δ mean d, k ≥ m vs lqr [m]</th><th>Δ mean d vs first model [m]</th></tr>\n");
    for c in &p.copies {
        copy_row(body, c);
    }
    body.push_str("</table>\n");
}

fn copy_row(body: &mut String, c: &CopyStats) {
    let n = c.metrics.get("mean_error_m").map_or(0, |iv| iv.n);
    let _ = write!(
        body,
        "<tr><td>{}</td><td class=l>{}</td><td class=l>{}</td><td>{n}</td>",
        c.uav,
        escape(&c.measurement),
        escape(&c.tracker)
    );
    for (m, _, d) in COLUMNS {
        let _ = write!(body, "<td>{}</td>", cell(c.metrics.get(m), d));
    }
    let vb = c.vs_baseline.as_ref();
    let _ = writeln!(
        body,
        "<td>{}</td><td>{}</td><td>{}</td></tr>",
        diff_cell(vb.and_then(|v| v.get("mean_error_m")), 2),
        diff_cell(vb.and_then(|v| v.get("late_mean_error_m")), 2),
        c.vs_first_model.as_ref().map_or("–".into(), |d| format!(
            "{} <span class=none>vs {}</span>",
            diff_cell(d.metrics.get("mean_error_m"), 2),
            escape(&d.against)
        ))
    );
}
