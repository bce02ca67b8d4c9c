//! `[[tables]]`: a statistic of a metric per tracker (columns) and axis value (rows).

use super::select::{Loaded, axis_values, check_rows, matching, same, values};
use super::spec::{Statistic, TableSpec};
use super::text::{interval_text, num, text};
use crate::study::runs::METRICS;
use crate::study::stats::Interval;
use std::fmt::Write as _;

pub(super) fn table(t: &TableSpec, l: &Loaded, m: usize) -> Result<String, String> {
    let row_values = axis_values(l, &t.rows)?;
    let splits: Vec<Option<serde_json::Value>> = match &t.split {
        Some(key) => axis_values(l, key)?.iter().cloned().map(Some).collect(),
        None => vec![None],
    };
    let allowed = matching(l, &t.filter)?;
    if allowed.is_empty() {
        return Err("`where` matches no point of the study".into());
    }
    check_rows(l, &t.trackers, t.rows())?;
    let mut out = String::new();
    for split in splits {
        let _ = write!(out, "### {}", t.title);
        if let Some(u) = t.uav {
            let _ = write!(out, " — uav {u}");
        }
        if let Some(m) = &t.measurement {
            let _ = write!(out, " — {m}");
        }
        if let (Some(key), Some(v)) = (&t.split, &split) {
            let _ = write!(out, " — {key} = {}", text(v));
        }
        let shown = match t.statistic {
            Statistic::Mean => "mean [95 % CI] over seeds",
            Statistic::Count => "seeds where it is 1, of those with a value",
            Statistic::Median => "median over seeds",
        };
        let _ = writeln!(
            out,
            "\n\n`{}`, {shown} (n per cell in the last column).\n",
            METRICS[m]
        );
        let _ = writeln!(out, "| {} | {} | n |", t.rows, t.trackers.join(" | "));
        let _ = writeln!(out, "|---|{}---|", "---|".repeat(t.trackers.len()));
        for v in row_values {
            let points: Vec<usize> = allowed
                .iter()
                .copied()
                .filter(|&p| l.value(p, &t.rows).is_some_and(|x| same(&x, v)))
                .filter(|&p| match (&t.split, &split) {
                    (Some(key), Some(s)) => l.value(p, key).is_some_and(|x| same(&x, s)),
                    _ => true,
                })
                .collect();
            let mut n = 0;
            let cells: Vec<String> = t
                .trackers
                .iter()
                .map(|tr| {
                    let mut xs = values(l, &points, tr, m, t.rows());
                    n = n.max(xs.len());
                    if xs.is_empty() {
                        return "–".into();
                    }
                    match t.statistic {
                        Statistic::Mean => Interval::of(&xs)
                            .map(|i| interval_text(&i))
                            .unwrap_or_else(|| "–".into()),
                        Statistic::Count => format!(
                            "{} / {}",
                            xs.iter().filter(|&&x| x == 1.0).count(),
                            xs.len()
                        ),
                        Statistic::Median => {
                            xs.sort_by(f64::total_cmp);
                            let k = xs.len();
                            num(if k % 2 == 1 {
                                xs[k / 2]
                            } else {
                                (xs[k / 2 - 1] + xs[k / 2]) / 2.0
                            })
                        }
                    }
                })
                .collect();
            let _ = writeln!(out, "| {} | {} | {n} |", text(v), cells.join(" | "));
        }
        out.push('\n');
    }
    Ok(out)
}
