//! A results page (`docs/results.md`) generated from study folders, never written by hand.
//!
//! A results file (TOML, e.g. `assets/results/ch3.toml`) names the studies, and says
//! what to compute from their `runs.csv`:
//!
//! - `[tuning]`: rank configurations (combinations of some keys) by the mean, over every cell
//!   of the other axes, of a tracker's metric divided by a baseline's in the same cell (or the
//!   metric itself, without a baseline), optionally among the configurations that meet a
//!   requirement in every cell — the rule that chose the defaults, applied to training seeds.
//!   The page says whether the shipped defaults are the winner.
//! - `[[tables]]`: a statistic of a metric per tracker (columns) and axis value (rows), one
//!   table per value of a split axis: the mean and 95 % interval, the count of a 0/1 metric
//!   ("k / n"), or the median.
//! - `[[claims]]`: one row per claim of the text: what the dissertation says, what was measured
//!   (a paired difference between two trackers or two settings — or its ratio to the second,
//!   `relative` — or one metric against zero or a threshold, optionally for one UAV) with n and
//!   its 95 % interval, and the verdict that follows from the interval
//!   alone: *reproduced*, *refuted*, or *not reproduced in this setting* (the interval straddles
//!   the claim's boundary).
//!
//! Every number on the page comes from the rows read back; the page holds no clock or path, so
//! the same study folders always give the same bytes.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::config::key_path::Segment;
use crate::config::{ConfigError, KeyPath};
use crate::scenario::analytic;
use crate::study::runs::{METRICS, RunRow};
use crate::study::spec::PlanEcho;
use crate::study::stats::Interval;
use crate::study::{self, StudyError};

/// Why a results page could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// The results file itself.
    #[error(transparent)]
    File(#[from] ConfigError),
    /// A study folder it names.
    #[error("study `{name}` in {}", dir.display())]
    Study {
        /// The study's name in the results file.
        name: String,
        /// Its folder.
        dir: PathBuf,
        /// Why.
        #[source]
        source: Box<StudyError>,
    },
    /// A study folder made from another version of its study file (or with other defaults).
    #[error(
        "study `{name}`: {}/plan.json is not the plan of {} as it stands now (the study file or \
         a default changed): run the study again into an empty folder",
        dir.display(),
        file.display()
    )]
    Stale {
        /// The study's name.
        name: String,
        /// Its folder.
        dir: PathBuf,
        /// Its study file.
        file: PathBuf,
    },
    /// A study folder that lacks runs.
    #[error(
        "study `{name}`: {} holds {have} of its {want} runs — finish it with `skytrack study {} \
         --out {} --resume`",
        dir.display(),
        file.display(),
        dir.display()
    )]
    Incomplete {
        /// The study's name.
        name: String,
        /// Its folder.
        dir: PathBuf,
        /// Its study file.
        file: PathBuf,
        /// Runs present.
        have: usize,
        /// Runs planned.
        want: usize,
    },
    /// An entry that does not fit the studies (unknown study, axis, tracker or metric; no rows).
    #[error("{file}: {entry}: {message}")]
    Entry {
        /// The results file.
        file: String,
        /// Which entry (`claims[3]`, `tables[0]`, `tuning`).
        entry: String,
        /// What is wrong.
        message: String,
    },
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ResultsFile {
    title: String,
    /// Paragraphs printed under the title (Markdown).
    #[serde(default)]
    intro: String,
    /// Study name → its study file, relative to the results file (the folder is
    /// `<studies dir>/<name>`).
    studies: BTreeMap<String, PathBuf>,
    #[serde(default)]
    tuning: Vec<TuningSpec>,
    #[serde(default)]
    tables: Vec<TableSpec>,
    #[serde(default)]
    claims: Vec<ClaimSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TuningSpec {
    /// Studies ranked together.
    studies: Vec<String>,
    tracker: String,
    /// Divide by this tracker's metric in the same cell; without one, the metric itself.
    #[serde(default)]
    baseline: Option<String>,
    metric: String,
    /// Rank only configurations whose mean of this metric is at least this in every cell.
    #[serde(default)]
    feasible: Option<Feasible>,
    /// The keys whose combination is a configuration; every other axis makes the cells.
    configuration: Vec<String>,
    /// The shipped defaults of the configuration keys, to check against the winner.
    defaults: toml::Table,
    /// How many of the best configurations to list.
    #[serde(default = "default_top")]
    top: usize,
}

fn default_top() -> usize {
    10
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Feasible {
    metric: String,
    at_least: f64,
}

/// What a table shows per cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Statistic {
    /// Mean [95 % CI].
    #[default]
    Mean,
    /// k / n: how many rows have the (0/1) metric at 1.
    Count,
    /// The median.
    Median,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TableSpec {
    study: String,
    title: String,
    metric: String,
    rows: String,
    #[serde(default)]
    split: Option<String>,
    trackers: Vec<String>,
    /// Only the points with these values.
    #[serde(default, rename = "where")]
    filter: toml::Table,
    #[serde(default)]
    statistic: Statistic,
    /// Only this UAV's rows.
    #[serde(default)]
    uav: Option<usize>,
    /// Only this measurement model's rows.
    #[serde(default)]
    measurement: Option<String>,
}

impl TableSpec {
    fn rows(&self) -> Rows<'_> {
        Rows {
            uav: self.uav,
            measurement: self.measurement.as_deref(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Expect {
    /// tracker − versus < threshold (default 0).
    Lower,
    /// tracker − versus > threshold (default 0).
    Higher,
    /// metric ≥ 0.
    Nonnegative,
    /// metric < threshold.
    Below,
    /// metric > threshold.
    Above,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ClaimSpec {
    section: String,
    claim: String,
    dissertation: String,
    study: String,
    #[serde(default, rename = "where")]
    filter: toml::Table,
    /// One row per value of this axis.
    #[serde(default)]
    each: Option<String>,
    metric: String,
    tracker: String,
    #[serde(default)]
    versus: Option<String>,
    /// Settings of the compared point that differ from the claim's own (paired by seed).
    #[serde(default)]
    versus_where: toml::Table,
    expect: Expect,
    #[serde(default)]
    threshold: Option<f64>,
    /// Compare (tracker − versus) / versus per pair instead of the difference.
    #[serde(default)]
    relative: bool,
    /// Only this UAV's rows.
    #[serde(default)]
    uav: Option<usize>,
    /// Only this measurement model's rows.
    #[serde(default)]
    measurement: Option<String>,
}

impl ClaimSpec {
    fn rows(&self) -> Rows<'_> {
        Rows {
            uav: self.uav,
            measurement: self.measurement.as_deref(),
        }
    }
}

/// One loaded study.
struct Loaded {
    echo: PlanEcho,
    rows: Vec<RunRow>,
}

impl Loaded {
    /// The key path `key` stands for in this study's base (an analytic base's `rho` is
    /// `tracking.rho`); `None` when it is not a key path.
    fn canonical(&self, key: &str) -> Option<KeyPath> {
        let path: KeyPath = key.parse().ok()?;
        Some(if self.echo.kind == "analytic" {
            analytic::canonical_key(&path)
        } else {
            path
        })
    }

    /// The index of the axis `key` names, however it is spelled.
    fn axis(&self, key: &str) -> Option<usize> {
        let want = self.canonical(key)?;
        self.echo
            .axes
            .iter()
            .position(|a| self.canonical(&a.key).as_ref() == Some(&want))
    }

    /// The value of `key` at `point`: the axis value, or the base's when `key` is not swept.
    fn value(&self, point: usize, key: &str) -> Option<serde_json::Value> {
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
    fn knows(&self, key: &str) -> bool {
        !self.echo.points.is_empty() && self.value(0, key).is_some()
    }
}

/// Two JSON values equal, numbers compared as f64.
fn same(a: &serde_json::Value, b: &serde_json::Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y,
        _ => match (a.as_array(), b.as_array()) {
            (Some(x), Some(y)) => x.len() == y.len() && x.iter().zip(y).all(|(a, b)| same(a, b)),
            _ => a == b,
        },
    }
}

fn to_json(v: &toml::Value) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

/// Text of a value for a table (strings unquoted).
fn text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn num(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if x.abs() < 1e-3 {
        format!("{x:.1e}")
    } else if x.abs() >= 100.0 {
        format!("{x:.1}")
    } else if x.abs() >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}

fn interval_text(i: &Interval) -> String {
    match i.ci95 {
        Some([lo, hi]) => format!("{} [{}, {}]", num(i.mean), num(lo), num(hi)),
        None => num(i.mean),
    }
}

fn read_spec(spec_path: &Path) -> Result<(String, ResultsFile), ResultsError> {
    let doc = crate::config::read_document(spec_path)?;
    let spec = doc.typed()?;
    Ok((doc.name().to_string(), spec))
}

/// The studies a results file names: (name, study file), the file resolved against the results
/// file's folder.
pub fn study_files(spec_path: &Path) -> Result<Vec<(String, PathBuf)>, ResultsError> {
    let (_, spec) = read_spec(spec_path)?;
    let dir = spec_path.parent().unwrap_or(Path::new("."));
    Ok(spec
        .studies
        .into_iter()
        .map(|(name, file)| (name, dir.join(file)))
        .collect())
}

/// Generates the page from the results file `spec_path`, reading study `name` from
/// `studies_dir/name`. Every study folder must hold the whole plan of its study file as the
/// file and the program's defaults stand now. Returns the Markdown.
pub fn generate(spec_path: &Path, studies_dir: &Path) -> Result<String, ResultsError> {
    let (file_name, spec) = read_spec(spec_path)?;
    let spec_dir = spec_path.parent().unwrap_or(Path::new("."));
    let entry = |entry: String, message: String| ResultsError::Entry {
        file: file_name.clone(),
        entry,
        message,
    };
    let mut studies = HashMap::new();
    for (name, file) in &spec.studies {
        let dir = studies_dir.join(name);
        let file = spec_dir.join(file);
        let study_err = |source: StudyError| ResultsError::Study {
            name: name.clone(),
            dir: dir.clone(),
            source: Box::new(source),
        };
        let plan = study::spec::load_file(&file, &crate::run::Budget::default())
            .map_err(|e| study_err(e.into()))?;
        let (echo, rows) = study::load(&dir).map_err(study_err)?;
        if study::plan_json(&echo).map_err(study_err)?
            != study::plan_json(&plan.echo).map_err(study_err)?
        {
            return Err(ResultsError::Stale {
                name: name.clone(),
                dir,
                file,
            });
        }
        let have = rows
            .iter()
            .map(RunRow::run)
            .collect::<std::collections::HashSet<_>>()
            .len();
        if have != echo.runs() {
            return Err(ResultsError::Incomplete {
                name: name.clone(),
                dir,
                file,
                have,
                want: echo.runs(),
            });
        }
        studies.insert(name.clone(), Loaded { echo, rows });
    }
    let get = |name: &str, what: String| {
        studies
            .get(name)
            .ok_or_else(|| entry(what, format!("no study `{name}` in [studies]")))
    };
    let metric_index = |m: &str, what: String| {
        METRICS.iter().position(|x| *x == m).ok_or_else(|| {
            entry(
                what,
                format!("no metric `{m}` (runs.csv has: {})", METRICS.join(", ")),
            )
        })
    };

    let mut out = format!("# {}\n\n", spec.title);
    if !spec.intro.is_empty() {
        out.push_str(spec.intro.trim_end());
        out.push_str("\n\n");
    }
    out.push_str(
        "## Studies\n\n| study | file | runs | seeds | description |\n|---|---|---|---|---|\n",
    );
    for (name, s) in &spec.studies {
        let l = &studies[name];
        let _ = writeln!(
            out,
            "| `{name}` | `{}` | {} | {} | {} |",
            s.display(),
            l.rows
                .iter()
                .map(RunRow::run)
                .collect::<std::collections::HashSet<_>>()
                .len(),
            seed_text(&l.echo.seeds),
            l.echo.description
        );
    }
    out.push('\n');

    if !spec.tuning.is_empty() {
        out.push_str("## Tuning (training seeds)\n\n");
    }
    for (i, t) in spec.tuning.iter().enumerate() {
        out.push_str(&tuning(i, t, &get, &metric_index, &entry)?);
    }
    for (i, t) in spec.tables.iter().enumerate() {
        let what = || format!("tables[{i}]");
        let l = get(&t.study, what())?;
        let m = metric_index(&t.metric, what())?;
        out.push_str(&table(t, l, m).map_err(|e| entry(what(), e))?);
    }
    if !spec.claims.is_empty() {
        out.push_str("## Claims of the chapter\n\n");
        out.push_str(
            "Verdicts follow from the 95 % interval alone: *reproduced* when it lies wholly on \
             the claimed side, *refuted* when it lies wholly on the other, *not reproduced in \
             this setting* when it straddles the boundary. Differences are paired by seed \
             (same measurement noise).\n\n",
        );
        let mut rows = String::new();
        // Section → counts of (reproduced, refuted, not reproduced), in first-seen order.
        let mut tally: Vec<(String, [usize; 3])> = Vec::new();
        for (i, c) in spec.claims.iter().enumerate() {
            let what = || format!("claims[{i}]");
            let l = get(&c.study, what())?;
            let m = metric_index(&c.metric, what())?;
            for (line, verdict) in claim(c, l, m).map_err(|e| entry(what(), e))? {
                rows.push_str(&line);
                let slot = match tally.iter().position(|(s, _)| *s == c.section) {
                    Some(p) => p,
                    None => {
                        tally.push((c.section.clone(), [0; 3]));
                        tally.len() - 1
                    }
                };
                tally[slot].1[verdict as usize] += 1;
            }
        }
        out.push_str(
            "| § | reproduced | refuted | not reproduced in this setting |\n|---|---|---|---|\n",
        );
        for (section, [a, b, c]) in &tally {
            let _ = writeln!(out, "| {section} | {a} | {b} | {c} |");
        }
        out.push_str("\n| § | claim | dissertation | measured: mean [95 % CI] | n | verdict |\n|---|---|---|---|---|---|\n");
        out.push_str(&rows);
        out.push('\n');
    }
    Ok(out)
}

fn seed_text(seeds: &[u64]) -> String {
    match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if seeds.windows(2).all(|w| w[1] == w[0] + 1) => {
            format!("{a}–{b}")
        }
        _ => format!("{} listed", seeds.len()),
    }
}

/// The values of the axis `key`.
fn axis_values<'a>(l: &'a Loaded, key: &str) -> Result<&'a [serde_json::Value], String> {
    l.axis(key)
        .map(|a| l.echo.axes[a].values.as_slice())
        .ok_or_else(|| format!("`{key}` is not an axis of the study"))
}

/// Points whose values match every entry of `filter`.
fn matching(l: &Loaded, filter: &toml::Table) -> Result<Vec<usize>, String> {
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

/// The metric of every row of `tracker` at the points.
/// Which copies' rows count: one UAV's, one measurement model's, or all.
#[derive(Debug, Clone, Copy, Default)]
struct Rows<'a> {
    uav: Option<usize>,
    measurement: Option<&'a str>,
}

impl Rows<'_> {
    fn take(&self, r: &RunRow) -> bool {
        self.uav.is_none_or(|u| r.uav == u) && self.measurement.is_none_or(|m| r.measurement == m)
    }
}

fn values(l: &Loaded, points: &[usize], tracker: &str, m: usize, rows: Rows) -> Vec<f64> {
    let points: std::collections::HashSet<usize> = points.iter().copied().collect();
    l.rows
        .iter()
        .filter(|r| points.contains(&r.point) && r.tracker == tracker)
        .filter(|r| rows.take(r))
        .filter_map(|r| r.metrics[m])
        .collect()
}

fn tuning<'a>(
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
    // configuration → cell → (sum, n) of the tracker's metric, the baseline's and the
    // tracker's feasibility metric.
    type Acc = BTreeMap<String, BTreeMap<String, [(f64, usize); 3]>>;
    let mut acc: Acc = BTreeMap::new();
    for name in &t.studies {
        let l = get(name, what())?;
        for key in &t.configuration {
            if !l.knows(key) {
                return Err(entry(what(), format!("study `{name}` has no `{key}`")));
            }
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
        for r in &l.rows {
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
    let mean = |(sum, n): (f64, usize)| (n > 0).then(|| sum / n as f64);
    let ranked = acc.len();
    let mut scores: Vec<(f64, String, usize)> = acc
        .iter()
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
        .collect();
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
    let mut out = format!("### `{}`\n\n", t.tracker);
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
    Ok(out)
}

fn table(t: &TableSpec, l: &Loaded, m: usize) -> Result<String, String> {
    let row_values = axis_values(l, &t.rows)?;
    let splits: Vec<Option<serde_json::Value>> = match &t.split {
        Some(key) => axis_values(l, key)?.iter().cloned().map(Some).collect(),
        None => vec![None],
    };
    let allowed = matching(l, &t.filter)?;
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

/// The paired differences tracker − versus, matched by seed, UAV and measurement model.
fn paired(c: &ClaimSpec, l: &Loaded, points: &[usize], m: usize) -> Result<Vec<f64>, String> {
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
enum Verdict {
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

fn claim(c: &ClaimSpec, l: &Loaded, m: usize) -> Result<Vec<(String, Verdict)>, String> {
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
                "| {} | {}{suffix} | {} | `{}` {label}: {}{target} | {} | {} |\n",
                c.section,
                c.claim,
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
