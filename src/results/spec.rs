//! The results file (TOML, e.g. `assets/results/ch3.toml`): the studies it names, and its
//! `[[tuning]]`, `[[tables]]`, `[[claims]]` and `[[headline]]` entries, and the minimum effects
//! its verdicts use.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::error::ResultsError;
use super::select::Rows;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ResultsFile {
    pub(super) title: String,
    /// Paragraphs printed under the title (Markdown).
    #[serde(default)]
    pub(super) intro: String,
    /// Study name → its study file, relative to the results file (the folder is
    /// `<studies dir>/<name>`).
    pub(super) studies: BTreeMap<String, PathBuf>,
    #[serde(default)]
    pub(super) tuning: Vec<TuningSpec>,
    #[serde(default)]
    pub(super) tables: Vec<TableSpec>,
    #[serde(default)]
    pub(super) claims: Vec<ClaimSpec>,
    /// Claims decided in closed form: whether a consensus step converges on a graph.
    #[serde(default)]
    pub(super) consensus_rates: Vec<ConsensusRateSpec>,
    /// Metric → the smallest difference that counts as an effect for `lower`/`higher` claims
    /// without a threshold (in the metric's unit); a claim's `min_effect` overrides it.
    #[serde(default)]
    pub(super) min_effects: BTreeMap<String, f64>,
    /// The same for `relative` claims, as a share (0.02: 2 %).
    #[serde(default)]
    pub(super) relative_min_effect: Option<f64>,
    /// The sentences of the page's summary, one per claim named, chosen by its verdict.
    #[serde(default)]
    pub(super) headline: Vec<HeadlineSpec>,
    /// Plots of the studies shown on the page, copied beside it.
    #[serde(default)]
    pub(super) figures: Vec<FigureSpec>,
    /// Plots of single analytic runs the page makes itself.
    #[serde(default)]
    pub(super) run_figures: Vec<RunFigureSpec>,
}

/// A figure: one of a study's plots (`<study folder>/plots/<plot>`), copied to
/// `figures/<file>` beside the page and shown there with its caption.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FigureSpec {
    pub(super) study: String,
    pub(super) plot: String,
    /// The copy's file name: letters, digits, `_`, `-`, `.`, ending in `.png`.
    pub(super) file: String,
    pub(super) caption: String,
}

/// The plots a run figure may show.
pub(super) const RUN_PLOTS: [&str; 2] = ["trajectories.png", "error.png"];

/// A figure of one analytic run: its spec (as a study's `[analytic]` table), the plot to show
/// (`trajectories.png` or `error.png`), the copy's file name and a caption.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RunFigureSpec {
    pub(super) analytic: toml::Table,
    pub(super) plot: String,
    pub(super) file: String,
    pub(super) caption: String,
}

/// One part of the page's summary sentence: the claim it reports (by `id`) and what to say
/// for each verdict it may get. `{reproduced}`, `{refuted}`, `{cells}` … are replaced by the
/// claim's counts of cells.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct HeadlineSpec {
    pub(super) claim: String,
    pub(super) reproduced: String,
    pub(super) refuted: String,
    pub(super) mixed: String,
    pub(super) no_practical_effect: String,
    pub(super) not_reproduced: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TuningSpec {
    /// Studies ranked together.
    pub(super) studies: Vec<String>,
    pub(super) tracker: String,
    /// Divide by this tracker's metric in the same cell; without one, the metric itself.
    #[serde(default)]
    pub(super) baseline: Option<String>,
    pub(super) metric: String,
    /// Rank only configurations whose mean of this metric is at least this in every cell.
    #[serde(default)]
    pub(super) feasible: Option<Feasible>,
    /// The keys whose combination is a configuration; every other axis makes the cells.
    pub(super) configuration: Vec<String>,
    /// Rank only the points with these values (a ranking given, say, m = 10).
    #[serde(default, rename = "where")]
    pub(super) filter: toml::Table,
    /// What the ranking is called on the page (default: the tracker).
    #[serde(default)]
    pub(super) title: Option<String>,
    /// The shipped defaults of the configuration keys, to check against the winner.
    pub(super) defaults: toml::Table,
    /// How many of the best configurations to list.
    #[serde(default = "default_top")]
    pub(super) top: usize,
}

pub(super) fn default_top() -> usize {
    10
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Feasible {
    pub(super) metric: String,
    pub(super) at_least: f64,
}

/// What a table shows per cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum Statistic {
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
pub(super) struct TableSpec {
    pub(super) study: String,
    pub(super) title: String,
    pub(super) metric: String,
    pub(super) rows: String,
    #[serde(default)]
    pub(super) split: Option<String>,
    pub(super) trackers: Vec<String>,
    /// Only the points with these values.
    #[serde(default, rename = "where")]
    pub(super) filter: toml::Table,
    #[serde(default)]
    pub(super) statistic: Statistic,
    /// Only this UAV's rows.
    #[serde(default)]
    pub(super) uav: Option<usize>,
    /// Only this measurement model's rows.
    #[serde(default)]
    pub(super) measurement: Option<String>,
}

impl TableSpec {
    pub(super) fn rows(&self) -> Rows<'_> {
        Rows {
            uav: self.uav,
            measurement: self.measurement.as_deref(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum Expect {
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
pub(super) struct ClaimSpec {
    /// A name for `[[headline]]` entries to refer to the claim by.
    #[serde(default)]
    pub(super) id: Option<String>,
    pub(super) section: String,
    pub(super) claim: String,
    pub(super) dissertation: String,
    pub(super) study: String,
    #[serde(default, rename = "where")]
    pub(super) filter: toml::Table,
    /// One row per value of this axis.
    #[serde(default)]
    pub(super) each: Option<String>,
    pub(super) metric: String,
    pub(super) tracker: String,
    #[serde(default)]
    pub(super) versus: Option<String>,
    /// Settings of the compared point that differ from the claim's own (paired by seed).
    #[serde(default)]
    pub(super) versus_where: toml::Table,
    pub(super) expect: Expect,
    #[serde(default)]
    pub(super) threshold: Option<f64>,
    /// The smallest difference that counts as an effect (`lower`/`higher` without a
    /// threshold); by default the file's `min_effects` for the metric.
    #[serde(default)]
    pub(super) min_effect: Option<f64>,
    /// Compare (tracker − versus) / versus per pair instead of the difference.
    #[serde(default)]
    pub(super) relative: bool,
    /// Only this UAV's rows.
    #[serde(default)]
    pub(super) uav: Option<usize>,
    /// Only this measurement model's rows.
    #[serde(default)]
    pub(super) measurement: Option<String>,
    /// The row was added (or its test changed) after the held-out numbers were visible: the
    /// page marks it, so that it reads as exploratory rather than as a test fixed in advance.
    #[serde(default)]
    pub(super) after_held_out: bool,
}

impl ClaimSpec {
    pub(super) fn rows(&self) -> Rows<'_> {
        Rows {
            uav: self.uav,
            measurement: self.measurement.as_deref(),
        }
    }
}

/// A claim decided from the graph's spectrum rather than by a study: that the iteration
/// I − k_I L of (5.6)/(5.9), with unit weights as (5.5) prints them, converges at each step k_I —
/// it does when max |1 − k_I λ_i| over the non-zero Laplacian eigenvalues is below 1.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ConsensusRateSpec {
    #[serde(default)]
    pub(super) id: Option<String>,
    pub(super) section: String,
    pub(super) claim: String,
    pub(super) dissertation: String,
    /// `path`, `ring`, `complete` or `star`.
    pub(super) graph: String,
    /// Agents on it.
    pub(super) agents: usize,
    /// The steps k_I claimed to converge.
    pub(super) steps: Vec<f64>,
    #[serde(default)]
    pub(super) after_held_out: bool,
}

pub(super) fn read_spec(spec_path: &Path) -> Result<(String, ResultsFile), ResultsError> {
    parse_spec(crate::config::read_document(spec_path)?)
}

/// Parses and checks a results file's text; `name` is used in error messages.
pub fn parse(name: &str, text: &str) -> Result<(), ResultsError> {
    parse_spec(crate::config::Document::parse(name, text)?).map(|_| ())
}

/// A file or folder name that stays where it is put: letters, digits, `_`, `-` and `.`, not
/// starting with `.`.
fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
}

fn parse_spec(doc: crate::config::Document) -> Result<(String, ResultsFile), ResultsError> {
    let spec: ResultsFile = doc.typed()?;
    let refuse = |entry: String, message: String| ResultsError::Entry {
        file: doc.name().to_string(),
        entry,
        message,
    };
    // A study's name is its folder's name under `--studies`, never a path out of it.
    for name in spec.studies.keys() {
        if !plain_name(name) {
            return Err(refuse(
                format!("studies.{name:?}"),
                "a study's name is a folder name: letters, digits, `_`, `-` and `.`, not \
                 starting with `.`"
                    .into(),
            ));
        }
    }
    for (i, f) in spec.figures.iter().enumerate() {
        let message = if !spec.studies.contains_key(&f.study) {
            format!("no study `{}` in [studies]", f.study)
        } else if !plain_name(&f.file) || !f.file.ends_with(".png") {
            format!(
                "`file = {:?}`: expected a file name of letters, digits, `_`, `-` and `.`, \
                 ending in `.png`",
                f.file
            )
        } else if spec.figures[..i].iter().any(|g| g.file == f.file) {
            format!("`file = {:?}` is used by another figure", f.file)
        } else if !plain_name(&f.plot) {
            format!(
                "`plot = {:?}`: expected the name of a file in the study's plots/",
                f.plot
            )
        } else {
            continue;
        };
        return Err(refuse(format!("figures[{i}]"), message));
    }
    for (i, f) in spec.run_figures.iter().enumerate() {
        let taken = spec.figures.iter().any(|g| g.file == f.file)
            || spec.run_figures[..i].iter().any(|g| g.file == f.file);
        let message = if !plain_name(&f.file) || !f.file.ends_with(".png") {
            format!(
                "`file = {:?}`: expected a file name of letters, digits, `_`, `-` and `.`, \
                 ending in `.png`",
                f.file
            )
        } else if taken {
            format!("`file = {:?}` is used by another figure", f.file)
        } else if !RUN_PLOTS.contains(&f.plot.as_str()) {
            format!(
                "`plot = {:?}`: expected one of {}",
                f.plot,
                RUN_PLOTS.join(", ")
            )
        } else {
            continue;
        };
        return Err(refuse(format!("run_figures[{i}]"), message));
    }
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
