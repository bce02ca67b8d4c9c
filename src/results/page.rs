//! The page: the studies loaded and checked against their files as they stand, then the
//! sections of the results file in order.

use super::claim::{Verdict, claim, consensus_rate, overall};
use super::run_figures::run_figures;
use super::table::table;
use super::tuning::tuning;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use super::error::ResultsError;
use super::select::Loaded;
use super::spec::{ClaimSpec, Expect, HeadlineSpec, ResultsFile, read_spec};
use crate::study::runs::{METRICS, RunRow};
use crate::study::{self, StudyError};

/// A generated page: its Markdown, and the figures it shows — each a study's plot to copy to
/// `figures/<name>` beside the page.
#[derive(Debug, Clone, PartialEq)]
pub struct Page {
    /// The page.
    pub markdown: String,
    /// (the plot in its study folder, the copy's file name under `figures/`).
    pub figures: Vec<(std::path::PathBuf, String)>,
}

/// Generates the page from the results file `spec_path`, reading study `name` from
/// `studies_dir/name`. Every study folder must hold the whole plan of its study file as the
/// file and the program's defaults stand now.
pub fn generate(spec_path: &Path, studies_dir: &Path) -> Result<Page, ResultsError> {
    let (file_name, spec) = read_spec(spec_path)?;
    let spec_dir = spec_path.parent().unwrap_or(Path::new("."));
    let entry = |entry: String, message: String| ResultsError::Entry {
        file: file_name.clone(),
        entry,
        message,
    };
    let studies = load_studies(&spec, spec_dir, studies_dir)?;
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

    let (claims_text, verdicts) = if spec.claims.is_empty() {
        (String::new(), HashMap::new())
    } else {
        claims(&spec, &get, &metric_index, &entry)?
    };
    let mut out = format!("# {}\n\n", spec.title);
    if !spec.headline.is_empty() {
        let sentence = headline(&spec.headline, &verdicts)
            .map_err(|(i, e)| entry(format!("headline[{i}]"), e))?;
        let _ = writeln!(out, "**In short:** {sentence}\n");
    }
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
    out.push_str(&claims_text);
    let mut figures = figures(&spec, studies_dir, &mut out)
        .map_err(|(i, e)| entry(format!("figures[{i}]"), e))?;
    figures.extend(
        run_figures(&spec.run_figures, &file_name, studies_dir, &mut out)
            .map_err(|(i, e)| entry(format!("run_figures[{i}]"), e))?,
    );
    Ok(Page {
        markdown: out,
        figures,
    })
}

pub(super) fn seed_text(seeds: &[u64]) -> String {
    match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if seeds.windows(2).all(|w| w[1] == w[0] + 1) => {
            format!("{a}–{b}")
        }
        _ => format!("{} listed", seeds.len()),
    }
}

/// Every study the results file names, read from `studies_dir/name` and checked: its plan is
/// the plan of its study file as that stands now, and it holds every run.
fn load_studies(
    spec: &ResultsFile,
    spec_dir: &Path,
    studies_dir: &Path,
) -> Result<HashMap<String, Loaded>, ResultsError> {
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
                what: echo
                    .difference(&plan.echo)
                    .unwrap_or_else(|| "written differently".into()),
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
        if !study::folder::summarised(&dir) {
            return Err(ResultsError::NotSummarised {
                name: name.clone(),
                dir,
                file,
            });
        }
        studies.insert(name.clone(), Loaded::new(echo, rows));
    }
    Ok(studies)
}

/// A claim's verdict over its cells (`None`: mixed) and its cells' counts by [`Verdict`].
type ClaimVerdict = (Option<Verdict>, [usize; 4]);

/// The minimum effect claim `c` is judged with: its own, else the file's for its metric (or
/// for relative claims); only `lower`/`higher` claims without a threshold take one, and they
/// must have one.
fn min_effect_of(c: &ClaimSpec, spec: &ResultsFile) -> Result<f64, String> {
    let takes = matches!(c.expect, Expect::Lower | Expect::Higher) && c.threshold.is_none();
    let stated = c.min_effect.or(if c.relative {
        spec.relative_min_effect
    } else {
        spec.min_effects.get(&c.metric).copied()
    });
    match (takes, c.min_effect, stated) {
        (false, Some(_), _) => Err(
            "`min_effect` is for `lower`/`higher` claims without a `threshold` (a threshold is \
             its own practical boundary)"
                .into(),
        ),
        (false, _, _) => Ok(0.0),
        (true, _, Some(d)) if d.is_finite() && d >= 0.0 => Ok(d),
        (true, _, Some(d)) => Err(format!(
            "minimum effect: expected a finite number ≥ 0, got {d}"
        )),
        (true, _, None) => Err(format!(
            "a `{}` claim needs a minimum effect: set `min_effect`, or {} at the top of the file",
            if c.expect == Expect::Lower {
                "lower"
            } else {
                "higher"
            },
            if c.relative {
                "`relative_min_effect`".to_string()
            } else {
                format!("`min_effects.{}`", c.metric)
            }
        )),
    }
}

fn verdict_text(v: Option<Verdict>, counts: &[usize; 4]) -> String {
    match v {
        Some(v) => v.text().to_string(),
        None => format!(
            "mixed: {}",
            Verdict::ALL
                .iter()
                .filter(|&&v| counts[v as usize] > 0)
                .map(|&v| format!("{} {}", counts[v as usize], v.text()))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// What the claims section shows of one claim.
struct ClaimRow<'a> {
    id: Option<&'a str>,
    section: &'a str,
    claim: &'a str,
    dissertation: &'a str,
    after_held_out: bool,
    min_effect: f64,
}

/// The claims section as it is built: the summary table's rows, each claim's cells, the tally
/// of claims per section by verdict (reproduced, refuted, not reproduced, no practical effect,
/// mixed; sections in first-seen order), and each claim's verdict by its `id`.
#[derive(Default)]
struct ClaimSections {
    summary: String,
    cells: String,
    tally: Vec<(String, [usize; 5])>,
    by_id: HashMap<String, ClaimVerdict>,
}

impl ClaimSections {
    fn add(&mut self, c: &ClaimRow, lines: &[(String, Verdict)]) -> Result<(), String> {
        let verdicts: Vec<Verdict> = lines.iter().map(|(_, v)| *v).collect();
        let mut counts = [0; 4];
        for v in &verdicts {
            counts[*v as usize] += 1;
        }
        let verdict = overall(&verdicts);
        let mark = if c.after_held_out { " †" } else { "" };
        let effect = if c.min_effect > 0.0 {
            format!(" (δ = {})", super::text::num(c.min_effect))
        } else {
            String::new()
        };
        let _ = writeln!(
            self.summary,
            "| {} | {}{mark} | {} | {} | {} |",
            c.section,
            c.claim,
            c.dissertation,
            verdicts.len(),
            verdict_text(verdict, &counts)
        );
        let _ = writeln!(
            self.cells,
            "**{} — {}{mark}**{effect}\n\n| cell | measured: mean [95 % CI] | n | verdict |\n|---|---|---|---|",
            c.section, c.claim
        );
        for (line, _) in lines {
            self.cells.push_str(line);
        }
        self.cells.push('\n');
        let slot = match self.tally.iter().position(|(s, _)| s == c.section) {
            Some(p) => p,
            None => {
                self.tally.push((c.section.to_string(), [0; 5]));
                self.tally.len() - 1
            }
        };
        self.tally[slot].1[verdict.map_or(4, |v| v as usize)] += 1;
        if let Some(id) = c.id
            && self
                .by_id
                .insert(id.to_string(), (verdict, counts))
                .is_some()
        {
            return Err(format!("`id = {id:?}` is used by another claim"));
        }
        Ok(())
    }
}

/// The claims section: one verdict per claim of the text (with a tally of claims per section),
/// then each claim's cells; and each claim's verdict by its `id`.
fn claims<'a>(
    spec: &ResultsFile,
    get: &dyn Fn(&str, String) -> Result<&'a Loaded, ResultsError>,
    metric_index: &dyn Fn(&str, String) -> Result<usize, ResultsError>,
    entry: &dyn Fn(String, String) -> ResultsError,
) -> Result<(String, HashMap<String, ClaimVerdict>), ResultsError> {
    let mut out = String::new();
    out.push_str("## Claims of the chapter\n\n");
    out.push_str(
        "A cell's verdict follows from its 95 % interval and the claim's minimum effect δ \
         (stated per claim; 0 where the claim names its own threshold): *reproduced* when the \
         interval lies wholly beyond δ on the claimed side, *refuted* when it lies wholly on \
         the other side of the boundary (however small the effect), *no practical effect* when \
         it lies wholly within δ of the boundary, and *not reproduced in this setting* \
         otherwise. A claim's verdict is its cells' verdict when they all agree, and *mixed* \
         (with the counts) when they do not. Differences are paired by seed (same measurement \
         noise).\n\n",
    );
    if spec.claims.iter().any(|c| c.after_held_out) {
        out.push_str(
            "Claims marked † were added, or their test was changed, after the held-out numbers \
             were visible: read them as exploratory, not as tests fixed in advance.\n\n",
        );
    }
    let mut sections = ClaimSections::default();
    for (i, c) in spec.claims.iter().enumerate() {
        let what = || format!("claims[{i}]");
        let l = get(&c.study, what())?;
        let m = metric_index(&c.metric, what())?;
        let min_effect = min_effect_of(c, spec).map_err(|e| entry(what(), e))?;
        let lines = claim(c, l, m, min_effect).map_err(|e| entry(what(), e))?;
        let row = ClaimRow {
            id: c.id.as_deref(),
            section: &c.section,
            claim: &c.claim,
            dissertation: &c.dissertation,
            after_held_out: c.after_held_out,
            min_effect,
        };
        sections.add(&row, &lines).map_err(|e| entry(what(), e))?;
    }
    for (i, c) in spec.consensus_rates.iter().enumerate() {
        let what = || format!("consensus_rates[{i}]");
        let lines = consensus_rate(c).map_err(|e| entry(what(), e))?;
        let row = ClaimRow {
            id: c.id.as_deref(),
            section: &c.section,
            claim: &c.claim,
            dissertation: &c.dissertation,
            after_held_out: c.after_held_out,
            min_effect: 0.0,
        };
        sections.add(&row, &lines).map_err(|e| entry(what(), e))?;
    }
    let ClaimSections {
        summary,
        cells,
        tally,
        by_id,
    } = sections;
    out.push_str(
        "| § | claims | reproduced | refuted | no practical effect | not reproduced in this \
         setting | mixed |\n|---|---|---|---|---|---|---|\n",
    );
    for (section, [a, b, n, e, x]) in &tally {
        let _ = writeln!(
            out,
            "| {section} | {} | {a} | {b} | {e} | {n} | {x} |",
            a + b + n + e + x
        );
    }
    out.push_str("\n| § | claim | dissertation | cells | verdict |\n|---|---|---|---|---|\n");
    out.push_str(&summary);
    out.push_str("\n### The cells of each claim\n\n");
    out.push_str(&cells);
    Ok((out, by_id))
}

/// The summary sentence: one part per `[[headline]]` entry, chosen by its claim's verdict —
/// the parts whose claim was refuted (wholly or in part) first — joined into one sentence.
fn headline(
    parts: &[HeadlineSpec],
    verdicts: &HashMap<String, ClaimVerdict>,
) -> Result<String, (usize, String)> {
    let mut chosen = Vec::new();
    for (i, h) in parts.iter().enumerate() {
        let (verdict, counts) = verdicts
            .get(&h.claim)
            .ok_or_else(|| (i, format!("no claim has `id = {:?}`", h.claim)))?;
        let template = match verdict {
            Some(Verdict::Reproduced) => &h.reproduced,
            Some(Verdict::Refuted) => &h.refuted,
            Some(Verdict::NoPracticalEffect) => &h.no_practical_effect,
            Some(Verdict::NotReproduced) => &h.not_reproduced,
            None => &h.mixed,
        };
        let text = template
            .replace(
                "{reproduced}",
                &counts[Verdict::Reproduced as usize].to_string(),
            )
            .replace("{refuted}", &counts[Verdict::Refuted as usize].to_string())
            .replace(
                "{no_practical_effect}",
                &counts[Verdict::NoPracticalEffect as usize].to_string(),
            )
            .replace(
                "{not_reproduced}",
                &counts[Verdict::NotReproduced as usize].to_string(),
            )
            .replace("{cells}", &counts.iter().sum::<usize>().to_string());
        chosen.push((counts[Verdict::Refuted as usize] == 0, text));
    }
    // Stable: the losses first, otherwise in the file's order.
    chosen.sort_by_key(|(no_loss, _)| *no_loss);
    let mut sentence = chosen
        .into_iter()
        .map(|(_, t)| t)
        .collect::<Vec<_>>()
        .join("; ");
    if let Some(first) = sentence.get(..1) {
        sentence = first.to_uppercase() + &sentence[1..];
    }
    sentence.push('.');
    Ok(sentence)
}

/// The figures section: each figure's plot checked to exist in its study folder and shown from
/// `figures/<file>`; returns what to copy.
fn figures(
    spec: &ResultsFile,
    studies_dir: &Path,
    out: &mut String,
) -> Result<Vec<(std::path::PathBuf, String)>, (usize, String)> {
    let mut copies: Vec<(std::path::PathBuf, String)> = Vec::new();
    if !spec.figures.is_empty() || !spec.run_figures.is_empty() {
        out.push_str("## Figures\n\n");
    }
    // The names were checked when the file was read (`spec::parse_spec`).
    for (i, f) in spec.figures.iter().enumerate() {
        let plots = studies_dir.join(&f.study).join("plots");
        let source = plots.join(&f.plot);
        if !source.is_file() {
            let mut have: Vec<String> = std::fs::read_dir(&plots)
                .map(|d| {
                    d.filter_map(Result::ok)
                        .map(|e| e.file_name().to_string_lossy().into_owned())
                        .collect()
                })
                .unwrap_or_default();
            have.sort();
            return Err((
                i,
                format!(
                    "study `{}` has no plot `{}`; its plots: {}",
                    f.study,
                    f.plot,
                    have.join(", ")
                ),
            ));
        }
        let _ = writeln!(
            out,
            "![{}](figures/{})\n\n*{}* (from `{}`, `plots/{}`)\n",
            f.caption, f.file, f.caption, f.study, f.plot
        );
        copies.push((source, f.file.clone()));
    }
    Ok(copies)
}
