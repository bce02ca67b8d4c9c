//! `[[run_figures]]`: figures drawn from one analytic run the page makes itself — a study keeps
//! no run folders, so a trajectory figure (Figs. 3.5–3.8) needs its own run. The run is the
//! analytic spec given in the entry, seeded as it says: the same bytes on every regeneration.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::spec::RunFigureSpec;
use crate::config::Document;
use crate::output::outputs::RunOf;
use crate::output::plot;
use crate::run::{Cost, RunOptions};
use crate::scenario::analytic;

/// Runs each entry's analytic spec and draws its plot into `<studies_dir>/figure-runs/<file>`;
/// writes each figure into `out` and returns what to copy beside the page. `file_name` names
/// the results file in errors.
pub(super) fn run_figures(
    specs: &[RunFigureSpec],
    file_name: &str,
    studies_dir: &Path,
    out: &mut String,
) -> Result<Vec<(PathBuf, String)>, (usize, String)> {
    let dir = studies_dir.join("figure-runs");
    if !specs.is_empty() {
        std::fs::create_dir_all(&dir).map_err(|e| (0, format!("{}: {e}", dir.display())))?;
    }
    let mut copies = Vec::new();
    for (i, f) in specs.iter().enumerate() {
        let path = dir.join(&f.file);
        let text = toml::to_string(&f.analytic).map_err(|e| (i, e.to_string()))?;
        let name = format!("{file_name} run_figures[{i}].analytic");
        draw(&text, &name, &f.plot, &path).map_err(|e| (i, e))?;
        let _ = writeln!(
            out,
            "![{}](figures/{})\n\n*{}* (one analytic run made by the page: `{}`)\n",
            f.caption,
            f.file,
            f.caption,
            text.trim().replace('\n', "; ")
        );
        copies.push((path, f.file.clone()));
    }
    Ok(copies)
}

/// Runs the analytic spec `text` (errors located in `name`) and writes its `plot` to `path`.
fn draw(text: &str, name: &str, plot: &str, path: &Path) -> Result<(), String> {
    let doc = Document::parse(name, text).map_err(|e| e.to_string())?;
    let setup = analytic::from_document(doc, &[]).map_err(|e| e.to_string())?;
    // The default budget of `skytrack run`: a figure's run is one run, not a study.
    let options = RunOptions::default();
    options
        .budget
        .check(&Cost::of_analytic(&setup))
        .map_err(|e| e.to_string())?;
    let record = crate::run::analytic(&setup, &options).map_err(|e| e.to_string())?;
    let title = RunOf::Analytic(&setup).title();
    match plot {
        "trajectories.png" => plot::trajectories(path, &title, &record),
        _ => plot::errors(path, &title, &record),
    }
    .map_err(|e| format!("{}: {e}", path.display()))
}
