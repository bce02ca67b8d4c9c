//! `[[claims]]`: one row per claim of the text, a paired difference or a metric against a
//! threshold with n and its 95 % interval, and the verdict that follows from the interval.

use super::select::{Loaded, axis_values, matching, same, to_json, values};
use super::spec::{ClaimSpec, Expect};
use super::text::{interval_text, num, text};
use crate::study::runs::METRICS;
use crate::study::stats::Interval;
use std::collections::HashMap;

/// The paired differences tracker − versus, matched by seed, UAV and measurement model.
pub(super) fn paired(
    c: &ClaimSpec,
    l: &Loaded,
    points: &[usize],
    m: usize,
) -> Result<Vec<f64>, String> {
    let versus = c.versus.as_deref().unwrap_or(&c.tracker);
    let axes = &l.echo.axes;
    let mut overridden = vec![None; axes.len()];
    for (k, v) in &c.versus_where {
        let a = l
            .axis(k)
            .ok_or_else(|| format!("versus_where: `{k}` is not an axis"))?;
        overridden[a] = Some(to_json(v));
    }
    // The compared point of each point: the same values but those versus_where overrides.
    let partner = |p: usize| -> Option<usize> {
        (0..l.echo.points.len()).find(|&q| {
            axes.iter()
                .enumerate()
                .all(|(a, axis)| match &overridden[a] {
                    Some(v) => same(&axis.values[l.echo.points[q][a]], v),
                    None => l.echo.points[q][a] == l.echo.points[p][a],
                })
        })
    };
    let mut index = HashMap::new();
    for r in &l.rows {
        index.insert(
            (
                r.point,
                r.seed,
                r.uav,
                r.measurement.as_str(),
                r.tracker.as_str(),
            ),
            r,
        );
    }
    let mut diffs = Vec::new();
    for &p in points {
        let q = partner(p).ok_or_else(|| "versus_where names no point of the study".to_string())?;
        for r in l
            .rows
            .iter()
            .filter(|r| r.point == p && r.tracker == c.tracker)
            .filter(|r| c.rows().take(r))
        {
            let other = index.get(&(q, r.seed, r.uav, r.measurement.as_str(), versus));
            // A seed's difference counts unless both points' seeds are one run repeated.
            if !(l.counts(r) || other.is_some_and(|o| l.counts(o))) {
                continue;
            }
            if let (Some(a), Some(b)) = (r.metrics[m], other.and_then(|o| o.metrics[m])) {
                if c.relative {
                    if b != 0.0 {
                        diffs.push((a - b) / b);
                    }
                } else {
                    diffs.push(a - b);
                }
            }
        }
    }
    Ok(diffs)
}

/// What an interval says about a claim.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Verdict {
    Reproduced = 0,
    Refuted = 1,
    NotReproduced = 2,
}

impl Verdict {
    fn text(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Refuted => "**refuted**",
            Verdict::NotReproduced => "not reproduced in this setting",
        }
    }
}

pub(super) fn claim(c: &ClaimSpec, l: &Loaded, m: usize) -> Result<Vec<(String, Verdict)>, String> {
    let base = matching(l, &c.filter)?;
    if base.is_empty() {
        return Err("`where` matches no point of the study".into());
    }
    let groups: Vec<(String, Vec<usize>)> = match &c.each {
        Some(key) => axis_values(l, key)?
            .iter()
            .map(|v| {
                let pts = base
                    .iter()
                    .copied()
                    .filter(|&p| l.value(p, key).is_some_and(|x| same(&x, v)))
                    .collect();
                (format!(" ({key} = {})", text(v)), pts)
            })
            .collect(),
        None => vec![(String::new(), base)],
    };
    let comparing = c.versus.is_some() || !c.versus_where.is_empty();
    if comparing != matches!(c.expect, Expect::Lower | Expect::Higher) {
        return Err("`lower`/`higher` compare with `versus` or `versus_where`; `nonnegative`/`below`/`above` take neither".into());
    }
    if c.relative && !comparing {
        return Err("`relative` compares with `versus` or `versus_where`".into());
    }
    let mut lines = Vec::new();
    for (suffix, points) in groups {
        let (sample, label) = if comparing {
            let other = match (&c.versus, c.versus_where.is_empty()) {
                (Some(v), true) => v.clone(),
                (v, _) => format!(
                    "{} with {}",
                    v.as_deref().unwrap_or(&c.tracker),
                    c.versus_where
                        .iter()
                        .map(|(k, v)| format!("{k} = {}", text(&to_json(v))))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            };
            let label = if c.relative {
                format!("({} − {other}) / {other}", c.tracker)
            } else {
                format!("{} − {other}", c.tracker)
            };
            (paired(c, l, &points, m)?, label)
        } else {
            (
                values(l, &points, &c.tracker, m, c.rows()),
                c.tracker.clone(),
            )
        };
        let label = match (c.uav, &c.measurement) {
            (Some(u), Some(m)) => format!("{label}, uav {u}, {m}"),
            (Some(u), None) => format!("{label}, uav {u}"),
            (None, Some(m)) => format!("{label}, {m}"),
            (None, None) => label,
        };
        let interval = Interval::of(&sample)
            .ok_or_else(|| format!("no rows of `{}` at the points `where` matches", c.tracker))?;
        let boundary = match (c.expect, c.threshold) {
            (_, Some(t)) if !t.is_finite() => {
                return Err(format!("`threshold`: expected a finite number, got {t}"));
            }
            (Expect::Below | Expect::Above, None) => {
                return Err("`below` and `above` need a `threshold`".into());
            }
            (Expect::Nonnegative, Some(_)) => {
                return Err("`nonnegative` takes no `threshold`".into());
            }
            (_, t) => t.unwrap_or(0.0),
        };
        let [lo, hi] = interval.ci95.unwrap_or([interval.mean, interval.mean]);
        let (claimed_side, other_side) = match c.expect {
            Expect::Lower | Expect::Below => (hi < boundary, lo > boundary),
            Expect::Higher | Expect::Above => (lo > boundary, hi < boundary),
            Expect::Nonnegative => (lo >= boundary, hi < boundary),
        };
        let verdict = if claimed_side {
            Verdict::Reproduced
        } else if other_side {
            Verdict::Refuted
        } else {
            Verdict::NotReproduced
        };
        let target = match c.expect {
            Expect::Lower | Expect::Below => format!(" (claimed < {})", num(boundary)),
            Expect::Higher | Expect::Above => format!(" (claimed > {})", num(boundary)),
            Expect::Nonnegative => " (claimed ≥ 0)".to_string(),
        };
        lines.push((
            format!(
                "| {} | {}{suffix}{} | {} | `{}` {label}: {}{target} | {} | {} |\n",
                c.section,
                c.claim,
                if c.after_held_out { " †" } else { "" },
                c.dissertation,
                METRICS[m],
                interval_text(&interval),
                interval.n,
                verdict.text()
            ),
            verdict,
        ));
    }
    Ok(lines)
}
