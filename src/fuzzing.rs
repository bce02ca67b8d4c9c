//! The entry points of the fuzz targets in `fuzz/` and of the test that replays their corpora
//! (`tests/fuzz_corpus.rs`): each takes arbitrary bytes as the content of one input file and must
//! return — accepted or refused with an error — without panicking, hanging or aborting. Files
//! that a fuzzed input names (a scene, a scenario) resolve against the shipped `assets/` folders,
//! so that mutations of the shipped files reach the checks behind their references.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::fit::{FitOptions, Track, fit_track};
use crate::run::{Budget, Cost};
use crate::study::spec::PlanEcho;

/// The folder of the shipped assets (`assets/<sub>`), which fuzzed references resolve against.
fn assets(sub: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(sub)
}

/// The bytes as text, as the file readers require (they refuse anything that is not UTF-8).
fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// A scenario file: parsed, its scene loaded, every table checked, and its cost counted.
pub fn scenario_toml(data: &[u8]) {
    let Some(text) = text(data) else { return };
    if let Ok(s) = crate::scenario::load("fuzz.toml", text, &assets("scenarios")) {
        let _ = Cost::of_scenario(&s, None).map(|cost| Budget::default().check(&cost));
    }
}

/// A scene file: parsed and validated.
pub fn scene_toml(data: &[u8]) {
    let Some(text) = text(data) else { return };
    if let Ok(doc) = crate::config::Document::parse("fuzz.toml", text) {
        let _ = crate::scenario::scene::scene_from_document(
            &doc,
            &crate::scenario::scene::AssetDir::Embedded,
        );
    }
}

/// A GeoJSON file of a scene (read as metres, and as longitude/latitude): its buildings
/// validated, triangulated and built into a world with line-of-sight queries through them.
pub fn geojson(data: &[u8]) {
    use skytrack_sim::scene::{CoordinateKind, GeoJsonSource, Scene};
    let Some(text) = text(data) else { return };
    for coordinates in [CoordinateKind::Metres, CoordinateKind::Lonlat] {
        let mut scene = Scene {
            name: "fuzz".into(),
            ground_size_m: [2000.0, 2000.0],
            buildings: Vec::new(),
            city_grid: None,
            routes: Vec::new(),
            geojson: Some(GeoJsonSource {
                file: "fuzz.geojson".into(),
                coordinates,
                origin_lonlat_deg: None,
                storey_height_m: 3.0,
                default_height_m: 10.0,
            }),
            prisms: Vec::new(),
            streets: Vec::new(),
            meshes: Vec::new(),
            mesh_models: Vec::new(),
        };
        if scene.add_geojson(text).is_err() {
            continue;
        }
        if let Ok(world) = skytrack_sim::world::World::new(&scene, &[], 0.01) {
            for p in world.prisms() {
                let [x0, y0, x1, y1] = p.footprint.bounds();
                let top = nalgebra::Vector3::new(x0, y0, p.height_m + 1.0);
                let _ = world.segment_blocked(&top, &nalgebra::Vector3::new(x1, y1, 0.5));
            }
        }
    }
}

/// A study file: parsed and planned, every point built and checked against the run budget.
pub fn study_toml(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let _ = crate::study::spec::load("fuzz.toml", text, &assets("studies"), &Budget::default());
}

/// A results file: parsed and checked.
pub fn results_toml(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let _ = crate::results::spec::parse("fuzz.toml", text);
}

/// A `skytrack fit` track (CSV): parsed, then fitted in batch and, when it has the pairs, online
/// and with the stability constraint.
pub fn fit_csv(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let Ok(track) = Track::parse(text, "fuzz.csv") else {
        return;
    };
    let batch = FitOptions {
        ts_s: None,
        rho: 1.0,
        online: None,
        noise_var: None,
        stable: false,
        affine: false,
    };
    for options in [
        batch,
        FitOptions {
            online: Some(4),
            rho: 0.9,
            ..batch
        },
        FitOptions {
            stable: true,
            affine: true,
            noise_var: Some(0.5),
            ..batch
        },
    ] {
        let _ = fit_track(&track, "fuzz.csv", &options);
    }
}

/// A `--set KEY=VALUE` override (the CLI's and the Python package's), applied to the default
/// scenario.
pub fn override_assignment(data: &[u8]) {
    let Some(text) = text(data) else { return };
    let Ok(o) = crate::config::Override::parse_assignment(text) else {
        return;
    };
    let path = assets("scenarios").join("default.toml");
    let _ = crate::scenario::load_file_with(&path, &[o]);
}

/// The study whose plan [`runs_csv`] reads journals against: two axes, three seeds, two trackers.
pub const RUNS_CSV_STUDY: &str = r#"
seeds = [1, 2, 3]
[analytic]
trackers = ["lqr", "dg2"]
duration_s = 10.0
[[axes]]
key = "noise_var_m2"
values = [0.5, 2.0]
[[axes]]
key = "class"
values = ["cv", "aggressive"]
"#;

/// A study's `runs.csv` journal, read back as `--resume`, `merge` and `results` read it, against
/// the plan of [`RUNS_CSV_STUDY`].
pub fn runs_csv(data: &[u8]) {
    static PLAN: OnceLock<Option<PlanEcho>> = OnceLock::new();
    let plan = PLAN.get_or_init(|| {
        crate::study::spec::load(
            "runs.toml",
            RUNS_CSV_STUDY,
            Path::new("."),
            &Budget::default(),
        )
        .ok()
        .map(|p| p.echo)
    });
    let (Some(text), Some(echo)) = (text(data), plan) else {
        return;
    };
    let _ = crate::study::runs::parse("runs.csv", text, echo);
}
