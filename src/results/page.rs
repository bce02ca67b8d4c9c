//! The page: the studies loaded and checked against their files as they stand, then the
//! sections of the results file in order.

use super::claim::claim;
use super::table::table;
use super::tuning::tuning;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use super::error::ResultsError;
use super::select::Loaded;
use super::spec::{ResultsFile, read_spec};
use crate::study::runs::{METRICS, RunRow};
use crate::study::{self, StudyError};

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
        out.push_str(&claims(&spec, &get, &metric_index, &entry)?);
    }
    Ok(out)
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

/// The claims section: the tally per section of the text, then one row per claim.
fn claims<'a>(
    spec: &ResultsFile,
    get: &dyn Fn(&str, String) -> Result<&'a Loaded, ResultsError>,
    metric_index: &dyn Fn(&str, String) -> Result<usize, ResultsError>,
    entry: &dyn Fn(String, String) -> ResultsError,
) -> Result<String, ResultsError> {
    let mut out = String::new();
    out.push_str("## Claims of the chapter\n\n");
    out.push_str(
        "Verdicts follow from the 95 % interval alone: *reproduced* when it lies wholly on \
         the claimed side, *refuted* when it lies wholly on the other, *not reproduced in \
         this setting* when it straddles the boundary. Differences are paired by seed \
         (same measurement noise).\n\n",
    );
    if spec.claims.iter().any(|c| c.after_held_out) {
        out.push_str(
            "Rows marked † were added, or their test was changed, after the held-out numbers \
             were visible: read them as exploratory, not as tests fixed in advance.\n\n",
        );
    }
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
    Ok(out)
}
