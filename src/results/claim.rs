//! `[[claims]]`: per claim of the text, one cell per value of its `each` axis — a paired
//! difference or a metric against a threshold with n and its 95 % interval, and the verdict that
//! follows from the interval and the claim's minimum effect — and the claim's one verdict over
//! its cells.

use super::select::{Loaded, axis_values, matching, same, to_json, values};
use super::spec::{ClaimSpec, ConsensusRateSpec, Expect};
use super::text::{interval_text, num, text};
use crate::study::runs::METRICS;
use crate::study::stats::Interval;
use skytrack_control::consensus::Graph;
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
    /// The whole interval lies within the minimum effect of the boundary (and not wholly on
    /// the other side of it).
    NoPracticalEffect = 3,
}

impl Verdict {
    pub(super) const ALL: [Verdict; 4] = [
        Verdict::Reproduced,
        Verdict::Refuted,
        Verdict::NoPracticalEffect,
        Verdict::NotReproduced,
    ];

    pub(super) fn text(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::Refuted => "**refuted**",
            Verdict::NotReproduced => "not reproduced in this setting",
            Verdict::NoPracticalEffect => "no practical effect",
        }
    }

    /// The verdict of an interval [lo, hi] on a claim of `expect` against `boundary`, with
    /// minimum effect `min_effect` (0: none). A claimed direction needs the interval wholly
    /// beyond the minimum effect; an interval wholly on the other side of the boundary refutes
    /// it, however small; one wholly within the minimum effect shows no practical effect.
    pub(super) fn of(expect: Expect, [lo, hi]: [f64; 2], boundary: f64, min_effect: f64) -> Self {
        let within = min_effect > 0.0 && lo >= boundary - min_effect && hi <= boundary + min_effect;
        let (claimed_side, other_side) = match expect {
            Expect::Lower => (hi < boundary - min_effect, lo > boundary),
            Expect::Higher => (lo > boundary + min_effect, hi < boundary),
            Expect::Below => (hi < boundary, lo > boundary),
            Expect::Above => (lo > boundary, hi < boundary),
            Expect::Nonnegative => (lo >= boundary, hi < boundary),
        };
        if claimed_side {
            Verdict::Reproduced
        } else if other_side {
            Verdict::Refuted
        } else if within {
            Verdict::NoPracticalEffect
        } else {
            Verdict::NotReproduced
        }
    }
}

/// A claim's one verdict over its cells: theirs when they all agree, otherwise mixed.
pub(super) fn overall(cells: &[Verdict]) -> Option<Verdict> {
    let first = *cells.first()?;
    cells.iter().all(|&v| v == first).then_some(first)
}

/// The cells of claim `c` on metric `m`: one table row and verdict per value of its `each`
/// axis. `min_effect` applies to `lower`/`higher` claims without a threshold.
pub(super) fn claim(
    c: &ClaimSpec,
    l: &Loaded,
    m: usize,
    min_effect: f64,
) -> Result<Vec<(String, Verdict)>, String> {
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
                (format!("{key} = {}", text(v)), pts)
            })
            .collect(),
        None => vec![("—".to_string(), base)],
    };
    let comparing = c.versus.is_some() || !c.versus_where.is_empty();
    if comparing != matches!(c.expect, Expect::Lower | Expect::Higher) {
        return Err("`lower`/`higher` compare with `versus` or `versus_where`; `nonnegative`/`below`/`above` take neither".into());
    }
    if c.relative && !comparing {
        return Err("`relative` compares with `versus` or `versus_where`".into());
    }
    let mut lines = Vec::new();
    for (cell, points) in groups {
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
        let ci = interval.ci95.unwrap_or([interval.mean, interval.mean]);
        let verdict = Verdict::of(c.expect, ci, boundary, min_effect);
        let target = match c.expect {
            Expect::Lower | Expect::Below => format!(" (claimed < {})", num(boundary - min_effect)),
            Expect::Higher | Expect::Above => {
                format!(" (claimed > {})", num(boundary + min_effect))
            }
            Expect::Nonnegative => " (claimed ≥ 0)".to_string(),
        };
        lines.push((
            format!(
                "| {cell} | `{}` {label}: {}{target} | {} | {} |\n",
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

/// The cells of closed-form claim `c`: per step, the contraction factor of I − k_I L off the
/// consensus mode on the named graph, and whether it is below 1.
pub(super) fn consensus_rate(c: &ConsensusRateSpec) -> Result<Vec<(String, Verdict)>, String> {
    // As many agents as a team may have (64), and at least two to agree.
    if !(2..=64).contains(&c.agents)
        || c.steps.is_empty()
        || !c.steps.iter().all(|k| k.is_finite() && *k > 0.0)
    {
        return Err(format!(
            "expected 2–64 `agents` and positive finite `steps`, got {} agents and {:?}",
            c.agents, c.steps
        ));
    }
    let graph = match c.graph.as_str() {
        "path" => Graph::path(c.agents),
        "ring" => Graph::ring(c.agents),
        "complete" => Graph::complete(c.agents),
        "star" => Graph::star(c.agents),
        other => {
            return Err(format!(
                "`graph`: expected path, ring, complete or star, got {other:?}"
            ));
        }
    }
    .map_err(|e| format!("`graph` over {} agents: {e}", c.agents))?;
    // The first eigenvalue is the consensus mode's 0.
    let spectrum: Vec<String> = graph.spectrum()[1..].iter().map(|&l| num(l)).collect();
    Ok(c.steps
        .iter()
        .map(|&step| {
            let rate = graph.rate(step);
            let verdict = if rate < 1.0 {
                Verdict::Reproduced
            } else {
                Verdict::Refuted
            };
            let line = format!(
                "| k_I = {} | max \\|1 − k_I λ\\| over L's eigenvalues λ ≠ 0 of {} ({}): {} \
                 (claimed < 1; 2/λ_N = {}) | closed form | {} |\n",
                num(step),
                c.graph,
                spectrum.join(", "),
                num(rate),
                num(2.0 / graph.lambda_max()),
                verdict.text()
            );
            (line, verdict)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_minimum_effect_separates_real_effects_from_negligible_ones() {
        let lower = |ci| Verdict::of(Expect::Lower, ci, 0.0, 0.1);
        assert_eq!(lower([-0.5, -0.2]), Verdict::Reproduced);
        // Wholly below zero but not beyond δ: real, and too small to matter.
        assert_eq!(lower([-0.08, -0.01]), Verdict::NoPracticalEffect);
        assert_eq!(lower([-0.05, 0.05]), Verdict::NoPracticalEffect);
        // Wholly above zero refutes a claimed decrease however small.
        assert_eq!(lower([0.01, 0.05]), Verdict::Refuted);
        // Straddling δ: the data cannot say whether the effect matters.
        assert_eq!(lower([-0.3, -0.05]), Verdict::NotReproduced);
        assert_eq!(lower([-0.3, 0.2]), Verdict::NotReproduced);
        let higher = |ci| Verdict::of(Expect::Higher, ci, 0.0, 0.02);
        assert_eq!(higher([0.03, 0.1]), Verdict::Reproduced);
        assert_eq!(higher([-0.2, -0.1]), Verdict::Refuted);
        assert_eq!(higher([0.0, 0.015]), Verdict::NoPracticalEffect);
        // Without a minimum effect the rule is the interval's side alone, and an exact tie is
        // not reproduced.
        assert_eq!(
            Verdict::of(Expect::Lower, [-1e-9, -1e-9], 0.0, 0.0),
            Verdict::Reproduced
        );
        assert_eq!(
            Verdict::of(Expect::Lower, [0.0, 0.0], 0.0, 0.0),
            Verdict::NotReproduced
        );
        assert_eq!(
            Verdict::of(Expect::Below, [0.2, 0.4], 0.5, 0.0),
            Verdict::Reproduced
        );
    }

    #[test]
    fn a_consensus_step_converges_exactly_when_its_closed_form_rate_is_below_one() {
        // P3's Laplacian has eigenvalues 0, 1, 3: k_I = 0.5 contracts by max(|1 − 0.5|,
        // |1 − 1.5|) = 0.5; k_I = 1 and 1.5 expand by 2 and 3.5 (2/λ_N = 2/3).
        let spec = |graph: &str, steps: Vec<f64>| ConsensusRateSpec {
            id: None,
            section: "5.7".into(),
            claim: "converges".into(),
            dissertation: "—".into(),
            graph: graph.into(),
            agents: 3,
            steps,
            after_held_out: false,
        };
        let cells = consensus_rate(&spec("path", vec![0.5, 1.0, 1.5])).unwrap();
        let verdicts: Vec<Verdict> = cells.iter().map(|(_, v)| *v).collect();
        assert_eq!(
            verdicts,
            [Verdict::Reproduced, Verdict::Refuted, Verdict::Refuted]
        );
        assert!(
            cells[1]
                .0
                .contains("of path (1.000, 3.00): 2.00 (claimed < 1; 2/λ_N = 0.667)"),
            "{}",
            cells[1].0
        );
        assert!(cells[2].0.contains(": 3.50 "), "{}", cells[2].0);
        let err = consensus_rate(&spec("tree", vec![1.0])).unwrap_err();
        assert!(err.contains("`graph`") && err.contains("tree"), "{err}");
        assert!(consensus_rate(&spec("path", vec![-1.0])).is_err());
        let huge = ConsensusRateSpec {
            agents: 1_000_000_000,
            ..spec("path", vec![1.0])
        };
        assert!(consensus_rate(&huge).unwrap_err().contains("2–64"));
    }

    #[test]
    fn a_claim_s_verdict_is_its_cells_when_they_agree() {
        use Verdict::*;
        assert_eq!(overall(&[Reproduced, Reproduced]), Some(Reproduced));
        assert_eq!(overall(&[Reproduced, Refuted]), None);
        assert_eq!(overall(&[NoPracticalEffect]), Some(NoPracticalEffect));
        assert_eq!(overall(&[]), None);
    }
}
