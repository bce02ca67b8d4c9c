//! What a run is asked to do, from the user's files and options to validated domain types.
//!
//! - [`format`]: the scenario file format (TOML) and its defaults;
//! - [`source`]: reading input files safely and locating key paths as `file:line:column`;
//! - `validate`: the documented range of every value, checked once;
//! - `convert`: the domain types a run takes ([`Scenario`], [`UavSetup`], [`TrackerParams`]);
//! - [`analytic`]: the analytic loop's options, their defaults (Table 3.1) and validation.
//!
//! "Parse, don't validate": a [`Scenario`] exists only if its file parsed, every value is in
//! range, its scene is sane and every UAV's LQ design solved — so a run never meets bad input.

pub mod analytic;
pub(crate) mod convert;
pub mod format;
pub mod source;
mod validate;

use std::path::{Path, PathBuf};

use skytrack_control::ControlError;
use skytrack_sim::scene::Scene;

pub use convert::{Distractor, Scenario, Team, TrackerParams, UavSetup, lqr_design};
pub use format::{
    ConsensusSpec, DetectorKind, DistractorSpec, FusionSpec, GraphSpec, MeasurementModel,
    MethodSpec, MotionSpec, QEstimatorSpec, RenderSpec, ScenarioFile, TargetSpec, TrackerKind,
    TrackingSpec, UavSpec, WeightsSpec,
};
pub use source::ReadError;
pub use validate::{MAX_DISTRACTORS, MAX_IMAGE_SIDE_PX, MIN_IMAGE_SIDE_PX};

use source::{MAX_SCENARIO_BYTES, clip, line_column, locate, read_text};

/// The scenario `skytrack run` uses when given none.
pub const DEFAULT_SCENARIO: &str = include_str!("../../assets/scenarios/default.toml");
/// Name the embedded default scenario goes by in messages.
pub const DEFAULT_SCENARIO_NAME: &str = "<embedded default scenario>";
const EMBEDDED_SCENES: [(&str, &str); 2] = [
    ("open", include_str!("../../assets/scenes/open.toml")),
    ("city", include_str!("../../assets/scenes/city.toml")),
];

/// A scenario or scene that cannot be used, located in its file.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// A value, a syntax error or a type error at a position.
    #[error("{file}:{line}:{column}: {message}")]
    At {
        /// The file as given (or the embedded default's name).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong and what was expected (quotes of the input are clipped).
        message: String,
    },
    /// The file itself cannot be used.
    #[error("{file}")]
    Read {
        /// The file as given.
        file: String,
        /// Why.
        #[source]
        source: ReadError,
    },
    /// The scene file that `scene` names cannot be used.
    #[error(
        "{file}:{line}:{column}: scene: cannot read scene file {scene} (name `open` or `city`, \
         or a scene file relative to this scenario)"
    )]
    SceneRead {
        /// The scenario file.
        file: String,
        /// 1-based line of `scene`.
        line: usize,
        /// 1-based column of `scene`.
        column: usize,
        /// The scene path tried (clipped).
        scene: String,
        /// Why.
        #[source]
        source: ReadError,
    },
    /// A UAV's LQ design failed for the scenario's weights and period.
    #[error(
        "{file}:{line}:{column}: tracking: the LQ design of uavs[{uav}] (ts_s, q_diag, r_diag) \
         has no solution"
    )]
    Design {
        /// The scenario file.
        file: String,
        /// 1-based line of `tracking` (or of `ts_s` when there is no tracking table).
        line: usize,
        /// 1-based column.
        column: usize,
        /// The UAV.
        uav: usize,
        /// Why.
        #[source]
        source: ControlError,
    },
}

impl ScenarioError {
    /// An error at key path `key` of `text`.
    pub(crate) fn at_key(file: &str, text: &str, key: &str, message: String) -> Self {
        let (line, column) = line_column(text, locate(text, key).start);
        ScenarioError::At {
            file: file.to_string(),
            line,
            column,
            message,
        }
    }

    /// The 1-based line of the error, when it has one.
    pub fn line(&self) -> Option<usize> {
        match self {
            ScenarioError::At { line, .. }
            | ScenarioError::SceneRead { line, .. }
            | ScenarioError::Design { line, .. } => Some(*line),
            ScenarioError::Read { .. } => None,
        }
    }
}

/// Parses TOML text into `T`; a syntax or type error is located in `file`.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    file: &str,
    text: &str,
) -> Result<T, ScenarioError> {
    toml::from_str(text).map_err(|e| {
        let (line, column) = line_column(text, e.span().map_or(0, |s| s.start));
        ScenarioError::At {
            file: file.to_string(),
            line,
            column,
            message: clip_message(e.message().trim()),
        }
    })
}

/// A parser message, kept to a bounded length (it may quote the input).
fn clip_message(message: &str) -> String {
    const MAX: usize = 400;
    let mut out: String = message.chars().take(MAX).collect();
    if message.chars().nth(MAX).is_some() {
        out.push('…');
    }
    out
}

/// Reads a file as text with the scenario limits; a non-UTF-8 file is located at its first bad
/// byte.
pub(crate) fn read_input(path: &Path) -> Result<String, ScenarioError> {
    let file = path.display().to_string();
    read_text(path, MAX_SCENARIO_BYTES).map_err(|source| match source {
        ReadError::NotUtf8 { line, column } => ScenarioError::At {
            file: clip(&file),
            line,
            column,
            message: "not UTF-8 text (the first invalid byte is here)".into(),
        },
        source => ScenarioError::Read {
            file: clip(&file),
            source,
        },
    })
}

/// Loads and validates the scene that `scenario.scene` names: a shipped one, or a file relative
/// to `dir`.
fn load_scene(
    source_name: &str,
    text: &str,
    scene_ref: &str,
    dir: &Path,
) -> Result<Scene, ScenarioError> {
    let (scene_name, scene_text) = match EMBEDDED_SCENES.iter().find(|(n, _)| *n == scene_ref) {
        Some((n, t)) => (format!("<embedded scene {n}>"), t.to_string()),
        None => {
            let path: PathBuf = dir.join(scene_ref);
            let t = read_input(&path).map_err(|e| match e {
                ScenarioError::Read { source, .. } => {
                    let (line, column) = line_column(text, locate(text, "scene").start);
                    ScenarioError::SceneRead {
                        file: source_name.to_string(),
                        line,
                        column,
                        scene: clip(&path.display().to_string()),
                        source,
                    }
                }
                other => other,
            })?;
            (clip(&path.display().to_string()), t)
        }
    };
    let scene: Scene = parse_toml(&scene_name, &scene_text)?;
    scene.validate().map_err(|e| {
        ScenarioError::at_key(
            &scene_name,
            &scene_text,
            &e.field,
            format!("{}: {}", e.field, e.reason),
        )
    })?;
    Ok(scene)
}

/// Loads a scenario from its text; `dir` resolves relative scene paths.
pub fn load(source_name: &str, text: &str, dir: &Path) -> Result<Scenario, ScenarioError> {
    let file: ScenarioFile = parse_toml(source_name, text)?;
    let invalid = |e: validate::Invalid| {
        ScenarioError::at_key(
            source_name,
            text,
            &e.key,
            format!("{}: {}", e.key, e.expected),
        )
    };
    if file.scene.trim().is_empty() {
        return Err(ScenarioError::at_key(
            source_name,
            text,
            "scene",
            "scene: name `open` or `city`, or a scene file".into(),
        ));
    }
    let scene = load_scene(source_name, text, &file.scene, dir)?;
    validate::validate(&file, &scene).map_err(invalid)?;
    convert::convert(source_name, file, scene).map_err(|e| match e {
        convert::ConvertError::Invalid(e) => invalid(e),
        convert::ConvertError::Design { uav, source } => {
            let key = if text.contains("[tracking]") || text.contains("tracking =") {
                "tracking"
            } else {
                "ts_s"
            };
            let (line, column) = line_column(text, locate(text, key).start);
            ScenarioError::Design {
                file: source_name.to_string(),
                line,
                column,
                uav,
                source,
            }
        }
    })
}

/// Reads and loads a scenario file (a regular UTF-8 file of at most 1 MiB).
pub fn load_file(path: &Path) -> Result<Scenario, ScenarioError> {
    let text = read_input(path)?;
    let name = clip(&path.display().to_string());
    load(&name, &text, path.parent().unwrap_or(Path::new(".")))
}

/// The embedded default scenario.
pub fn load_default() -> Result<Scenario, ScenarioError> {
    load(DEFAULT_SCENARIO_NAME, DEFAULT_SCENARIO, Path::new("."))
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
scene = "open"
[[targets]]
motion = { class = "cv", start_m = [0.0, 0.0], velocity_mps = [5.0, 0.0] }
[[uavs]]
altitude_m = 50.0
start = [0.0, -30.0, 0.0, 0.0]
"#;

    fn err(text: &str) -> ScenarioError {
        load("s.toml", text, Path::new(".")).unwrap_err()
    }

    fn position(e: &ScenarioError) -> (usize, usize) {
        match e {
            ScenarioError::At { line, column, .. }
            | ScenarioError::SceneRead { line, column, .. }
            | ScenarioError::Design { line, column, .. } => (*line, *column),
            ScenarioError::Read { .. } => (0, 0),
        }
    }

    #[test]
    fn minimal_scenario_loads_with_defaults() {
        let s = load("s.toml", MINIMAL, Path::new(".")).unwrap();
        assert_eq!(s.file.ts_s, 2.0);
        assert_eq!(s.file.measurement, vec![MeasurementModel::LineOfSight]);
        assert_eq!(s.file.uavs[0].camera, format::CameraSpec::default());
        assert_eq!(s.scene.name, "open");
        assert_eq!((s.steps(), s.physics_steps_per_period()), (30, 120));
        // c(h) = 50 tan 30° and β = 0.2: ε = 0.2 · 28.8675… m.
        let eps = s.uavs[0].trackers.residual_threshold_m;
        assert!((eps - 0.2 * 50.0 / 3f64.sqrt()).abs() < 1e-12, "{eps}");
    }

    #[test]
    fn unknown_field_is_located() {
        let e = err(&MINIMAL.replace("altitude_m = 50.0", "altitude_m = 50.0\nwingspan_m = 2.0"));
        assert_eq!(position(&e), (7, 1), "{e}");
        assert!(e.to_string().contains("wingspan_m"), "{e}");
    }

    #[test]
    fn wrong_type_is_located() {
        let e = err(&MINIMAL.replace("altitude_m = 50.0", "altitude_m = \"high\""));
        assert_eq!(position(&e), (6, 14), "{e}");
    }

    #[test]
    fn out_of_range_value_is_located() {
        let e = err(&MINIMAL.replace("altitude_m = 50.0", "altitude_m = -5.0"));
        assert_eq!(position(&e), (6, 14), "{e}");
        assert!(
            e.to_string().starts_with("s.toml:6:14: uavs[0].altitude_m"),
            "{e}"
        );
        let e = err(&MINIMAL
            .replace("start_m = [0.0, 0.0], ", "")
            .replace(
                "class = \"cv\"",
                "class = \"route\", route = \"nowhere\", speed_mps = 5.0",
            )
            .replace(", velocity_mps = [5.0, 0.0]", ""));
        assert!(e.to_string().contains("no route `nowhere`"), "{e}");
        assert_eq!(e.line(), Some(4), "{e}");
    }

    #[test]
    fn a_car_inside_a_building_is_refused() {
        // The city's blocks are 40 m squares centred at 0 and ±55 m: (0, 0) is inside the
        // central block, (27.5, 0) is on a street (half the 15 m street minus the car's 0.9 m
        // half width leaves 6.6 m to each kerb).
        let text = MINIMAL.replace("scene = \"open\"", "scene = \"city\"");
        let e = err(&text);
        assert!(e.to_string().contains("inside building 4"), "{e}");
        assert_eq!(e.line(), Some(4));
        let street = text
            .replace("start_m = [0.0, 0.0]", "start_m = [27.5, 0.0]")
            .replace("velocity_mps = [5.0, 0.0]", "velocity_mps = [0.0, 5.0]");
        load("s.toml", &street, Path::new(".")).unwrap();
    }

    #[test]
    fn shipped_scenarios_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                load_file(&path).unwrap_or_else(|e| panic!("{e}"));
                n += 1;
            }
        }
        assert!(n >= 4);
        load_default().unwrap();
    }
}
