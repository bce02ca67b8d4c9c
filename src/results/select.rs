//! A loaded study and the selections the entries make of it: a key's value at a point (an axis
//! value or the base's), the points matching a filter, the rows of one tracker.

use crate::config::KeyPath;
use crate::config::key_path::Segment;
use crate::scenario::analytic;
use crate::study::runs::RunRow;
use crate::study::spec::PlanEcho;

/// One loaded study.
pub(super) struct Loaded {
    pub(super) echo: PlanEcho,
    pub(super) rows: Vec<RunRow>,
    /// Per point: the seed whose rows alone count when its seeds are one run repeated
    /// ([`one_run`]).
    one_run: Vec<Option<u64>>,
}

/// The first seed of a point's rows `at` when every seed gave the same run — the same rows,
/// metric for metric, bit for bit (a setting without noise) — so that its seeds are one run,
/// counted once; `None` otherwise, or for a point run with one seed.
fn one_run(at: &[&RunRow]) -> Option<u64> {
    let first = at.first()?.seed;
    let reference: Vec<&RunRow> = at.iter().copied().filter(|r| r.seed == first).collect();
    let same = |q: &RunRow, r: &RunRow| {
        (q.copy, &q.tracker, q.uav, &q.measurement) == (r.copy, &r.tracker, r.uav, &r.measurement)
            && q.metrics.len() == r.metrics.len()
            && (q.metrics.iter().zip(&r.metrics))
                .all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits))
    };
    let repeated =
        at.len() > reference.len() && at.iter().all(|r| reference.iter().any(|q| same(q, r)));
    repeated.then_some(first)
}

impl Loaded {
    /// A study's plan and rows.
    pub(super) fn new(echo: PlanEcho, rows: Vec<RunRow>) -> Self {
        let mut at: Vec<Vec<&RunRow>> = vec![Vec::new(); echo.points.len()];
        for r in &rows {
            if let Some(point) = at.get_mut(r.point) {
                point.push(r);
            }
        }
        let one_run = at.iter().map(|rs| one_run(rs)).collect();
        Self {
            echo,
            rows,
            one_run,
        }
    }

    /// Whether row `r` counts: every row, except the repeats of a point whose seeds are one run
    /// (there only one seed's rows count, so that n is 1, not the seed count).
    pub(super) fn counts(&self, r: &RunRow) -> bool {
        self.one_run
            .get(r.point)
            .copied()
            .flatten()
            .is_none_or(|seed| seed == r.seed)
    }

    /// The key path `key` stands for in this study's base (an analytic base's `rho` is
    /// `tracking.rho`); `None` when it is not a key path.
    pub(super) fn canonical(&self, key: &str) -> Option<KeyPath> {
        let path: KeyPath = key.parse().ok()?;
        Some(if self.echo.kind == "analytic" {
            analytic::canonical_key(&path)
        } else {
            path
        })
    }

    /// The index of the axis `key` names, however it is spelled.
    pub(super) fn axis(&self, key: &str) -> Option<usize> {
        let want = self.canonical(key)?;
        self.echo
            .axes
            .iter()
            .position(|a| self.canonical(&a.key).as_ref() == Some(&want))
    }

    /// The value of `key` at `point`: the axis value, or the base's when `key` is not swept.
    pub(super) fn value(&self, point: usize, key: &str) -> Option<serde_json::Value> {
        if let Some(a) = self.axis(key) {
            return Some(self.echo.axes[a].values[self.echo.points[point][a]].clone());
        }
        let mut path = self.canonical(key)?;
        if self.echo.kind == "analytic" {
            path = analytic::echo_key(&path);
        }
        let mut v = &self.echo.base;
        for seg in path.segments() {
            v = match seg {
                Segment::Key(k) => v.get(k)?,
                Segment::Index(i) => v.get(*i)?,
            };
        }
        Some(v.clone())
    }

    /// Every key that has a value (axes and the base's top level).
    pub(super) fn knows(&self, key: &str) -> bool {
        !self.echo.points.is_empty() && self.value(0, key).is_some()
    }
}

/// Two JSON values equal, numbers compared as f64.
pub(super) fn same(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => match (a.as_array(), b.as_array()) {
            (Some(x), Some(y)) => x.len() == y.len() && x.iter().zip(y).all(|(a, b)| same(a, b)),
            _ => a == b,
        },
    }
}

pub(super) fn to_json(v: &toml::Value) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

/// The values of the axis `key`.
pub(super) fn axis_values<'a>(l: &'a Loaded, key: &str) -> Result<&'a [serde_json::Value], String> {
    l.axis(key)
        .map(|a| l.echo.axes[a].values.as_slice())
        .ok_or_else(|| format!("`{key}` is not an axis of the study"))
}

/// Points whose values match every entry of `filter`.
pub(super) fn matching(l: &Loaded, filter: &toml::Table) -> Result<Vec<usize>, String> {
    for key in filter.keys() {
        if !l.knows(key) {
            return Err(format!(
                "`{key}` is neither an axis nor a field of the study's base"
            ));
        }
    }
    Ok((0..l.echo.points.len())
        .filter(|&p| {
            filter
                .iter()
                .all(|(k, v)| l.value(p, k).is_some_and(|x| same(&x, &to_json(v))))
        })
        .collect())
}

/// Checks that the study has rows of each of `trackers` and of the copies `rows` names (its UAV,
/// its measurement model), saying what there is when it has not.
pub(super) fn check_rows(l: &Loaded, trackers: &[String], rows: Rows) -> Result<(), String> {
    let names = |f: &dyn Fn(&RunRow) -> String| -> Vec<String> {
        let mut v: Vec<String> = l.rows.iter().map(f).collect();
        v.sort();
        v.dedup();
        v
    };
    let known = names(&|r| r.tracker.clone());
    for (i, t) in trackers.iter().enumerate() {
        if !known.contains(t) {
            return Err(format!(
                "trackers[{i}]: `{t}` is not a tracker of the study; its trackers: {}",
                known.join(", ")
            ));
        }
    }
    if let Some(u) = rows.uav
        && !l.rows.iter().any(|r| r.uav == u)
    {
        return Err(format!(
            "uav = {u}: the study has no such UAV; its UAVs: {}",
            names(&|r| r.uav.to_string()).join(", ")
        ));
    }
    if let Some(m) = rows.measurement
        && !l.rows.iter().any(|r| r.measurement == m)
    {
        return Err(format!(
            "measurement = \"{m}\": the study has no such measurement model; its models: {}",
            names(&|r| r.measurement.clone()).join(", ")
        ));
    }
    Ok(())
}

/// The metric of every row of `tracker` at the points.
/// Which copies' rows count: one UAV's, one measurement model's, or all.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Rows<'a> {
    pub(super) uav: Option<usize>,
    pub(super) measurement: Option<&'a str>,
}

impl Rows<'_> {
    pub(super) fn take(&self, r: &RunRow) -> bool {
        self.uav.is_none_or(|u| r.uav == u) && self.measurement.is_none_or(|m| r.measurement == m)
    }
}

pub(super) fn values(
    l: &Loaded,
    points: &[usize],
    tracker: &str,
    m: usize,
    rows: Rows,
) -> Vec<f64> {
    let points: std::collections::HashSet<usize> = points.iter().copied().collect();
    l.rows
        .iter()
        .filter(|r| points.contains(&r.point) && r.tracker == tracker)
        .filter(|r| rows.take(r) && l.counts(r))
        .filter_map(|r| r.metrics[m])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::spec::Axis;

    fn row(point: usize, seed: u64, error: f64) -> RunRow {
        RunRow {
            point,
            seed,
            copies: 1,
            copy: 0,
            tracker: "lqr".into(),
            uav: 0,
            target: 0,
            measurement: "analytic".into(),
            metrics: vec![Some(error), None],
        }
    }

    #[test]
    fn seeds_that_give_the_same_run_count_once() {
        let echo = PlanEcho {
            description: String::new(),
            kind: "analytic".into(),
            base: serde_json::Value::Null,
            seeds: vec![1, 2, 3],
            axes: vec![Axis {
                key: "noise_var_m2".into(),
                values: vec![0.0.into(), 1.0.into()],
                zip: false,
            }],
            points: vec![vec![0], vec![1]],
            external_trackers: Vec::new(),
            inputs: Vec::new(),
        };
        // Point 0 (no noise): three seeds, one run. Point 1: three runs.
        let rows = vec![
            row(0, 1, 2.5),
            row(0, 2, 2.5),
            row(0, 3, 2.5),
            row(1, 1, 2.5),
            row(1, 2, 2.6),
            row(1, 3, 2.4),
        ];
        let l = Loaded::new(echo, rows);
        let counted: Vec<(usize, u64)> = l
            .rows
            .iter()
            .filter(|r| l.counts(r))
            .map(RunRow::run)
            .collect();
        assert_eq!(counted, [(0, 1), (1, 1), (1, 2), (1, 3)]);
        assert_eq!(values(&l, &[0], "lqr", 0, Rows::default()), [2.5]);
        assert_eq!(values(&l, &[1], "lqr", 0, Rows::default()).len(), 3);
    }
}
