//! `[[tuning]]`: configurations ranked by the mean over cells of a tracker's metric relative to
//! a baseline's — the rule that chose the shipped defaults, applied to training seeds.

use super::error::ResultsError;
use super::select::{Loaded, matching, to_json};
use super::spec::TuningSpec;
use super::text::{num, text};
use std::collections::BTreeMap;
use std::fmt::Write as _;

pub(super) fn tuning<'a>(
    index: usize,
    t: &TuningSpec,
    get: &dyn Fn(&str, String) -> Result<&'a Loaded, ResultsError>,
    metric_index: &dyn Fn(&str, String) -> Result<usize, ResultsError>,
    entry: &dyn Fn(String, String) -> ResultsError,
) -> Result<String, ResultsError> {
    let what = || format!("tuning[{index}]");
    let m = metric_index(&t.metric, what())?;
    let f = t
        .feasible
        .as_ref()
        .map(|f| metric_index(&f.metric, what()))
        .transpose()?;
    let mut acc: Acc = BTreeMap::new();
    for name in &t.studies {
        let l = get(name, what())?;
        for key in &t.configuration {
            if !l.knows(key) {
                return Err(entry(what(), format!("study `{name}` has no `{key}`")));
            }
        }
        let points = matching(l, &t.filter).map_err(|e| entry(what(), e))?;
        accumulate(&mut acc, t, l, (m, f), &points);
    }
    let ranked = acc.len();
    let mut scores = rank(&acc, t);
    if scores.is_empty() {
        return Err(entry(
            what(),
            format!(
                "no configuration of {} has rows{}{}",
                t.tracker,
                t.baseline
                    .as_ref()
                    .map(|b| format!(" with {b}"))
                    .unwrap_or_default(),
                if t.feasible.is_some() {
                    " and meets `feasible`"
                } else {
                    ""
                }
            ),
        ));
    }
    scores.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    let defaults = t
        .configuration
        .iter()
        .map(|k| {
            t.defaults
                .get(k)
                .map(|v| format!("{k} = {}", text(&to_json(v))))
                .ok_or_else(|| entry(what(), format!("`defaults` lacks `{k}`")))
        })
        .collect::<Result<Vec<_>, _>>()?
        .join(", ");
    Ok(ranking(t, &scores, ranked, &defaults))
}

/// configuration → cell → (sum, n) of the tracker's metric, the baseline's and the tracker's
/// feasibility metric.
type Acc = BTreeMap<String, BTreeMap<String, [(f64, usize); 3]>>;

/// Adds the rows of study `l` at `points` to `acc`: metric `m` (and the feasibility metric `f`)
/// of the tracker and of the baseline, by configuration and cell.
fn accumulate(
    acc: &mut Acc,
    t: &TuningSpec,
    l: &Loaded,
    (m, f): (usize, Option<usize>),
    points: &[usize],
) {
    let mut taken = vec![false; l.echo.points.len()];
    for &p in points {
        taken[p] = true;
    }
    let cell_axes: Vec<usize> = (0..l.echo.axes.len())
        .filter(|&a| !t.configuration.iter().any(|k| l.axis(k) == Some(a)))
        .collect();
    // Each point's configuration and cell, named once (not once per row).
    let names: Vec<(String, String)> = (0..l.echo.points.len())
        .map(|p| {
            let config = t
                .configuration
                .iter()
                .map(|k| {
                    format!(
                        "{k} = {}",
                        l.value(p, k).map(|v| text(&v)).unwrap_or_default()
                    )
                })
                .collect::<Vec<_>>()
                .join(", ");
            let cell = cell_axes
                .iter()
                .map(|&a| l.echo.value_text(p, a))
                .collect::<Vec<_>>()
                .join(" / ");
            (config, cell)
        })
        .collect();
    for r in l.rows.iter().filter(|r| taken[r.point]) {
        let is_tracker = r.tracker == t.tracker;
        if !is_tracker && t.baseline.as_ref() != Some(&r.tracker) {
            continue;
        }
        let (config, cell) = &names[r.point];
        let e = acc
            .entry(config.clone())
            .or_default()
            .entry(cell.clone())
            .or_default();
        let mut add = |slot: usize, x: Option<f64>| {
            if let Some(x) = x {
                e[slot].0 += x;
                e[slot].1 += 1;
            }
        };
        add(usize::from(!is_tracker), r.metrics[m]);
        if is_tracker && let Some(f) = f {
            add(2, r.metrics[f]);
        }
    }
}

/// (score, configuration, cells) of every configuration that has rows (and meets `feasible`):
/// the mean over cells of the tracker's mean metric, divided by the baseline's when there is
/// one.
fn rank(acc: &Acc, t: &TuningSpec) -> Vec<(f64, String, usize)> {
    let mean = |(sum, n): (f64, usize)| (n > 0).then(|| sum / n as f64);
    acc.iter()
        .filter(|(_, cells)| match &t.feasible {
            Some(req) => cells
                .values()
                .all(|c| mean(c[2]).is_some_and(|v| v >= req.at_least)),
            None => true,
        })
        .filter_map(|(config, cells)| {
            let ratios: Vec<f64> = cells
                .values()
                .filter_map(|c| match &t.baseline {
                    Some(_) => mean(c[0])
                        .zip(mean(c[1]).filter(|&b| b > 0.0))
                        .map(|(x, b)| x / b),
                    None => mean(c[0]),
                })
                .collect();
            (!ratios.is_empty()).then(|| {
                (
                    ratios.iter().sum::<f64>() / ratios.len() as f64,
                    config.clone(),
                    ratios.len(),
                )
            })
        })
        .collect()
}

/// The ranking's text: the rule, the best configurations, and where the shipped defaults rank.
fn ranking(
    t: &TuningSpec,
    scores: &[(f64, String, usize)],
    ranked: usize,
    defaults: &str,
) -> String {
    let mut out = match &t.title {
        Some(title) => format!("### {title}\n\n"),
        None => format!("### `{}`\n\n", t.tracker),
    };
    let score = match &t.baseline {
        Some(b) => format!(
            "mean `{}` of `{}` ÷ that of `{b}` in the same cell",
            t.metric, t.tracker
        ),
        None => format!("mean `{}` of `{}`", t.metric, t.tracker),
    };
    let among = match &t.feasible {
        Some(req) => format!(
            ", among those whose mean `{}` is at least {} in every cell ({} of {ranked})",
            req.metric,
            num(req.at_least),
            scores.len()
        ),
        None => String::new(),
    };
    let _ = writeln!(
        out,
        "Rule, fixed before the held-out studies ran: the configuration ({}) with the smallest \
         mean over cells of {score}{among}. {} configurations ranked; the best {}:\n",
        t.configuration.join(", "),
        scores.len(),
        t.top.min(scores.len())
    );
    out.push_str("| rank | configuration | score | cells |\n|---|---|---|---|\n");
    for (i, (score, config, cells)) in scores.iter().take(t.top).enumerate() {
        let _ = writeln!(out, "| {} | {config} | {score:.4} | {cells} |", i + 1);
    }
    let rank = scores.iter().position(|s| s.1 == defaults);
    let _ = writeln!(
        out,
        "\nShipped defaults: {defaults} — {}.\n",
        match rank {
            Some(0) => "the winner of this ranking".to_string(),
            Some(r) => format!(
                "rank {} of {}: **they are not the winner; the defaults are out of date**",
                r + 1,
                scores.len()
            ),
            None => "**not among the ranked configurations**".to_string(),
        }
    );
    out
}
