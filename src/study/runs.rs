//! `runs.csv`: one row per run and tracker copy — the point's axis values, the seed, which copy,
//! and the run's metrics. Rows are appended as runs finish, so the file is also the study's
//! journal: `--resume` and `merge` read it back. Numbers are written in Rust's shortest
//! round-trip form, so reading a row back gives the very values that were written.

use std::fmt::Write as _;

use super::spec::PlanEcho;
use crate::run::record::LearnerOutcome;
use crate::run::summary::TrackerSummary;

/// The metrics of a row, in column order. Empty cells are metrics a copy does not have (η for
/// a run without the baseline, visibility for analytic runs, …).
pub const METRICS: [&str; 44] = [
    "mean_error_m",
    "rms_error_m",
    "max_error_m",
    "final_error_m",
    "late_mean_error_m",
    "late_rms_error_m",
    "cost",
    "eta_vs_lqr",
    "measured_share",
    "gap_count",
    "gap_mean_steps",
    "gap_max_steps",
    "measurement_error_m",
    "accel_saturated_steps",
    "ideal_fov_share",
    "line_of_sight_share",
    "rendered_share",
    "fov_visible_los_blocked_share",
    "los_visible_fov_outside_share",
    "fov_los_agreement_share",
    "rendered_los_agreement_share",
    "rendered_fov_agreement_share",
    "qlearning_improvements",
    "qlearning_final_gain_error",
    "qlearning_converged",
    "qlearning_diverged",
    "qlearning_within_10pct",
    "qlearning_iterations_to_1e-3",
    "qlearning_log10_gain_error_after_1",
    "qlearning_log10_gain_error_after_2",
    "qlearning_log10_gain_error_after_3",
    "qlearning_log10_gain_error_after_4",
    "qlearning_log10_gain_error_after_5",
    "qlearning_log10_gain_error_after_6",
    "colour_precision",
    "colour_recall",
    "colour_wrong_associations",
    "colour_geolocation_error_m",
    "unmeasured_after_acquisition_share",
    "first_outside_footprint_step",
    "target_lost",
    "min_error_among_uavs_m",
    "operator_error",
    "settling_time_s",
];

/// Intervals whose gain error runs.csv holds (the `qlearning_log10_gain_error_after_j`).
pub const GAIN_ERROR_INTERVALS: usize = 6;

/// One row: one tracker copy of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRow {
    /// Point index.
    pub point: usize,
    /// Seed.
    pub seed: u64,
    /// Rows (copies) this run has.
    pub copies: usize,
    /// This copy's index in the run.
    pub copy: usize,
    /// Tracker name.
    pub tracker: String,
    /// UAV index.
    pub uav: usize,
    /// Target index.
    pub target: usize,
    /// Measurement model (`analytic` for the analytic loop).
    pub measurement: String,
    /// The metrics, in [`METRICS`] order.
    pub metrics: Vec<Option<f64>>,
}

impl RunRow {
    /// The row of copy `copy` of a run at (`point`, `seed`) with `copies` copies.
    pub fn new(point: usize, seed: u64, copies: usize, copy: usize, t: &TrackerSummary) -> Self {
        let vis = t.visibility.as_ref();
        let agreement = |a: &str, b: &str| {
            vis.and_then(|v| v.agreement.iter().find(|g| g.a == a && g.b == b))
                .map(|g| g.both + g.neither)
        };
        let late = t.error_after_transient;
        let ql = t.qlearning.as_ref();
        let metrics = vec![
            Some(t.error.mean_m),
            Some(t.error.rms_m),
            Some(t.error.max_m),
            Some(t.error.final_m),
            late.map(|e| e.mean_m),
            late.map(|e| e.rms_m),
            Some(t.cost),
            t.eta_vs_lqr,
            Some(t.measurements.measured_share),
            Some(t.measurements.count as f64),
            Some(t.measurements.mean_length_steps),
            Some(t.measurements.max_length_steps as f64),
            (t.measurements.measured_steps > 0).then_some(t.measurement_error.mean_m),
            Some(t.accel_saturated_steps as f64),
            vis.map(|v| v.ideal_fov_share),
            vis.map(|v| v.line_of_sight_share),
            vis.and_then(|v| v.rendered_share),
            vis.map(|v| v.fov_visible_los_blocked_share),
            vis.map(|v| v.los_visible_fov_outside_share),
            agreement("ideal_fov", "line_of_sight"),
            agreement("line_of_sight", "rendered"),
            agreement("ideal_fov", "rendered"),
            ql.map(|q| q.improvements as f64),
            ql.and_then(|q| q.gain_error_after(usize::MAX)),
            ql.map(|q| f64::from(u8::from(q.status == LearnerOutcome::Converged))),
            ql.map(|q| f64::from(u8::from(q.status == LearnerOutcome::Diverged))),
            ql.and_then(|q| q.gain_error_after(usize::MAX))
                .map(|e| f64::from(u8::from(e < 0.1))),
            ql.and_then(|q| {
                (1..=q.improvements)
                    .find(|&j| q.gain_error_after(j).is_some_and(|e| e < 1e-3))
                    .map(|j| j as f64)
            }),
        ];
        let mut metrics = metrics;
        metrics.extend(
            (1..=GAIN_ERROR_INTERVALS)
                .map(|j| ql.and_then(|q| q.gain_error_after(j)).map(f64::log10)),
        );
        let colour = t.colour_detector.as_ref();
        metrics.extend([
            colour.and_then(|c| c.precision),
            colour.and_then(|c| c.recall),
            colour.map(|c| (c.wrong_distractor + c.wrong_clutter) as f64),
            colour
                .filter(|c| c.correct > 0)
                .map(|c| c.correct_geolocation_error.mean_m),
            t.target_loss.unmeasured_after_acquisition_share,
            t.target_loss.first_outside_footprint_step.map(|k| k as f64),
            Some(f64::from(u8::from(t.target_loss.lost))),
            t.min_error_among_uavs_m,
            t.data_guided.as_ref().and_then(|d| d.operator_error),
            t.settling_time_s,
        ]);
        debug_assert_eq!(metrics.len(), METRICS.len());
        Self {
            point,
            seed,
            copies,
            copy,
            tracker: t.name.to_string(),
            uav: t.uav,
            target: t.target,
            measurement: t.gating.unwrap_or("analytic").to_string(),
            metrics,
        }
    }

    /// The (point, seed) run it belongs to.
    pub fn run(&self) -> (usize, u64) {
        (self.point, self.seed)
    }
}

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180).
pub(crate) fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Splits one CSV line into fields (RFC 4180 quoting); `None` for an unterminated quote.
pub(crate) fn split(line: &str) -> Option<Vec<String>> {
    let mut fields = Vec::new();
    let mut cur = String::new();
    let mut chars = line.chars().peekable();
    let mut quoted = false;
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                cur.push('"');
            }
            (true, '"') => quoted = false,
            (false, '"') if cur.is_empty() => quoted = true,
            (false, ',') => fields.push(std::mem::take(&mut cur)),
            (_, c) => cur.push(c),
        }
    }
    if quoted {
        return None;
    }
    fields.push(cur);
    Some(fields)
}

/// The columns every `runs.csv` has after its axes, before the metrics.
const RUN_COLUMNS: [&str; 7] = [
    "seed",
    "copies",
    "copy",
    "tracker",
    "uav",
    "target",
    "measurement",
];

/// The column of the axis swept over `key`: the key itself, unless a column of every
/// `runs.csv` has that name (a study sweeping `measurement`), then `axis:` and the
/// key, so that no two columns share a name and a reader by name gets the one it asks for.
fn axis_column(key: &str) -> String {
    let taken = key == "point" || RUN_COLUMNS.contains(&key) || METRICS.contains(&key);
    field(&if taken {
        format!("axis:{key}")
    } else {
        key.to_string()
    })
}

/// The header line of a study's `runs.csv` (without line break).
pub fn header(echo: &PlanEcho) -> String {
    let mut cols = vec!["point".to_string()];
    cols.extend(echo.axes.iter().map(|a| axis_column(&a.key)));
    cols.extend(RUN_COLUMNS.map(String::from));
    cols.extend(METRICS.iter().map(|m| m.to_string()));
    cols.join(",")
}

/// The lines of one run's rows, each ending in a line break.
pub fn format_rows(echo: &PlanEcho, rows: &[RunRow]) -> String {
    let mut out = String::new();
    for r in rows {
        let _ = write!(out, "{}", r.point);
        for a in 0..echo.axes.len() {
            let _ = write!(out, ",{}", field(&echo.value_text(r.point, a)));
        }
        let _ = write!(
            out,
            ",{},{},{},{},{},{},{}",
            r.seed,
            r.copies,
            r.copy,
            field(&r.tracker),
            r.uav,
            r.target,
            field(&r.measurement)
        );
        for m in &r.metrics {
            match m {
                Some(v) => {
                    let _ = write!(out, ",{v}");
                }
                None => out.push(','),
            }
        }
        out.push('\n');
    }
    out
}

/// A `runs.csv` that does not belong to the study or cannot be read.
#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct RunsCsvError {
    /// The file.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

/// What a `runs.csv` holds: the rows of the runs it has in full, and how many trailing rows
/// of runs cut short (by a crash mid-write) were left out.
#[derive(Debug, Default)]
pub struct ReadRuns {
    /// Rows of complete runs, in file order.
    pub rows: Vec<RunRow>,
    /// Rows left out: the file's last, unterminated line and rows of runs missing some copy.
    pub dropped: usize,
}

/// Reads the rows of `text` (a `runs.csv` of the study `echo`). A run counts only when every
/// one of its copies is there; a last line without its line break was cut by a crash and is
/// left out. Anything else that does not fit the study is an error naming the line.
pub fn parse(file: &str, text: &str, echo: &PlanEcho) -> Result<ReadRuns, RunsCsvError> {
    let err = |line: usize, message: String| RunsCsvError {
        file: file.to_string(),
        line,
        message,
    };
    let mut lines: Vec<&str> = text.split_inclusive('\n').collect();
    let mut dropped = 0;
    if lines.last().is_some_and(|l| !l.ends_with('\n')) {
        lines.pop();
        dropped += 1;
    }
    let expected = header(echo);
    match lines.first() {
        Some(h) if h.trim_end_matches(['\n', '\r']) == expected => {}
        Some(_) => {
            return Err(err(
                1,
                "the header is not this study's (its axes or metrics differ): this runs.csv was \
                 written by another study or another version"
                    .into(),
            ));
        }
        None => {
            return Ok(ReadRuns {
                rows: Vec::new(),
                dropped,
            });
        }
    }
    let n_axes = echo.axes.len();
    let mut rows = Vec::new();
    for (i, line) in lines.iter().enumerate().skip(1) {
        let n = i + 1;
        let f = split(line.trim_end_matches(['\n', '\r']))
            .ok_or_else(|| err(n, "an unterminated quoted field".into()))?;
        let want = 1 + n_axes + 7 + METRICS.len();
        if f.len() != want {
            return Err(err(n, format!("expected {want} fields, got {}", f.len())));
        }
        let int = |j: usize, what: &str| {
            f[j].parse::<u64>().map_err(|_| {
                err(
                    n,
                    format!(
                        "{what}: expected a whole number, got `{}`",
                        crate::config::source::clip(&f[j])
                    ),
                )
            })
        };
        let point = int(0, "point")? as usize;
        if point >= echo.points.len() {
            return Err(err(
                n,
                format!("point {point}: the study has {} points", echo.points.len()),
            ));
        }
        for a in 0..n_axes {
            if f[1 + a] != echo.value_text(point, a) {
                return Err(err(
                    n,
                    format!("point {point}'s `{}` is not the study's", echo.axes[a].key),
                ));
            }
        }
        let c = 1 + n_axes;
        let seed = int(c, "seed")?;
        if echo.seed_index(seed).is_none() {
            return Err(err(
                n,
                format!("seed {seed} is not one of the study's seeds"),
            ));
        }
        let metrics = f[c + 7..]
            .iter()
            .zip(METRICS)
            .map(|(v, name)| {
                if v.is_empty() {
                    Ok(None)
                } else {
                    v.parse::<f64>().map(Some).map_err(|_| {
                        err(
                            n,
                            format!(
                                "{name}: expected a number or nothing, got `{}`",
                                crate::config::source::clip(v)
                            ),
                        )
                    })
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        rows.push(RunRow {
            point,
            seed,
            copies: int(c + 1, "copies")? as usize,
            copy: int(c + 2, "copy")? as usize,
            tracker: f[c + 3].clone(),
            uav: int(c + 4, "uav")? as usize,
            target: int(c + 5, "target")? as usize,
            measurement: f[c + 6].clone(),
            metrics,
        });
    }
    // Keep only runs with all their copies.
    let mut count: std::collections::HashMap<(usize, u64), usize> = Default::default();
    for r in &rows {
        *count.entry(r.run()).or_default() += 1;
    }
    let before = rows.len();
    rows.retain(|r| count.get(&r.run()) == Some(&r.copies));
    dropped += before - rows.len();
    Ok(ReadRuns { rows, dropped })
}

/// Sorts rows into plan order: by point, by the seed's place in the seed list, by copy.
pub fn sort(echo: &PlanEcho, rows: &mut [RunRow]) {
    rows.sort_by_key(|r| (r.point, echo.seed_index(r.seed), r.copy));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::spec::Axis;

    fn echo() -> PlanEcho {
        PlanEcho {
            description: String::new(),
            kind: "analytic".into(),
            base: serde_json::Value::Null,
            seeds: vec![4, 2],
            axes: vec![Axis {
                key: "motion".into(),
                values: vec![
                    serde_json::json!({"a": 1, "b": "x,\"y\""}),
                    serde_json::json!(3.5),
                ],
                zip: false,
            }],
            points: vec![vec![0], vec![1]],
            external_trackers: Vec::new(),
            inputs: Vec::new(),
        }
    }

    fn row(point: usize, seed: u64, copy: usize) -> RunRow {
        let mut metrics = vec![Some(0.1 + copy as f64 / 3.0); METRICS.len()];
        metrics[7] = None;
        RunRow {
            point,
            seed,
            copies: 2,
            copy,
            tracker: if copy == 0 { "lqr" } else { "dg-alg2" }.into(),
            uav: 0,
            target: 0,
            measurement: "analytic".into(),
            metrics,
        }
    }

    #[test]
    fn an_axis_named_like_a_column_gets_a_column_of_its_own_name() {
        let mut e = echo();
        e.axes[0].key = "measurement".into();
        let header = header(&e);
        let names: Vec<&str> = header.split(',').collect();
        let unique: std::collections::BTreeSet<&str> = names.iter().copied().collect();
        assert_eq!(unique.len(), names.len(), "{header}");
        assert_eq!(names[1], "axis:measurement");
        assert_eq!(names.iter().filter(|n| **n == "measurement").count(), 1);
        // It reads back like any other.
        let rows = vec![row(0, 4, 0), row(0, 4, 1)];
        let text = format!("{header}\n{}", format_rows(&e, &rows));
        assert_eq!(parse("r.csv", &text, &e).unwrap().rows, rows);
    }

    #[test]
    fn rows_read_back_exactly_and_partial_runs_are_dropped() {
        let e = echo();
        let rows = vec![row(0, 4, 0), row(0, 4, 1), row(1, 2, 0), row(1, 2, 1)];
        let text = format!("{}\n{}", header(&e), format_rows(&e, &rows));
        assert_eq!(parse("r.csv", &text, &e).unwrap().rows, rows);
        // A crash mid-write: the last line is cut, so its run is incomplete.
        let cut = &text[..text.len() - 5];
        let read = parse("r.csv", cut, &e).unwrap();
        assert_eq!(read.rows, rows[..2]);
        assert_eq!(read.dropped, 2);
        // Junk is refused with its line.
        let junk = text.replace("3.5,2,2,0,lqr", "3.5,2,2,zero,lqr");
        let er = parse("r.csv", &junk, &e).unwrap_err();
        assert_eq!(er.line, 4, "{er}");
        let other = text.replacen("motion", "rho", 1);
        assert_eq!(parse("r.csv", &other, &e).unwrap_err().line, 1);
        let mut sorted = vec![
            rows[3].clone(),
            rows[0].clone(),
            rows[2].clone(),
            rows[1].clone(),
        ];
        sort(&e, &mut sorted);
        assert_eq!(sorted, rows);
    }

    #[test]
    fn csv_quoting_round_trips() {
        for s in ["plain", "a,b", "say \"hi\"", ""] {
            assert_eq!(split(&field(s)).unwrap(), [s]);
        }
        assert_eq!(split("a,\"b,c\",d").unwrap(), ["a", "b,c", "d"]);
        assert!(split("\"open").is_none());
    }
}
