//! The scene a scenario names: a shipped one (`open`, `city`, embedded in the binary) or a scene
//! file relative to the scenario, parsed and validated, every error located in the scene file
//! (or, when the file cannot be read, at the scenario's `scene` key).

use std::path::{Path, PathBuf};

use skytrack_sim::scene::Scene;

use crate::config::{self, ConfigError, Document, Invalid, KeyPath, clip};

/// The shipped scenes, by the names scenarios give them.
const EMBEDDED_SCENES: [(&str, &str); 2] = [
    ("open", include_str!("../../assets/scenes/open.toml")),
    ("city", include_str!("../../assets/scenes/city.toml")),
];

/// Where a scenario's scene comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SceneSource {
    /// A scene shipped in the binary.
    Embedded {
        /// Its name in error messages, `<embedded scene city>`.
        name: String,
        /// Its text.
        text: &'static str,
    },
    /// A scene file.
    File(PathBuf),
}

/// The source of the scene that a scenario's `scene` value names, resolved against `dir`.
pub fn scene_source(scene_ref: &str, dir: &Path) -> SceneSource {
    match EMBEDDED_SCENES.iter().find(|(n, _)| *n == scene_ref) {
        Some((n, text)) => SceneSource::Embedded {
            name: format!("<embedded scene {n}>"),
            text,
        },
        None => SceneSource::File(dir.join(scene_ref)),
    }
}

/// The scene that `scenario`'s `scene` value names, resolved against `dir`.
pub fn load_scene(scenario: &Document, scene_ref: &str, dir: &Path) -> Result<Scene, ConfigError> {
    let key = KeyPath::root().key("scene");
    if scene_ref.trim().is_empty() {
        return Err(scenario.invalid(Invalid::new(key, "name `open` or `city`, or a scene file")));
    }
    let doc = match scene_source(scene_ref, dir) {
        SceneSource::Embedded { name, text } => Document::parse(&name, text)?,
        SceneSource::File(path) => config::read_document(&path).map_err(|e| match e {
            ConfigError::Read { source, .. } => scenario.invalid(
                Invalid::new(
                    key,
                    format!(
                        "cannot read scene file {} (name `open` or `city`, or a scene file \
                             relative to this scenario)",
                        clip(&path.display().to_string())
                    ),
                )
                .caused_by(source),
            ),
            located => located,
        })?,
    };
    scene_from_document(&doc)
}

/// The scene a scene document describes, validated, its errors located in it.
pub fn scene_from_document(doc: &Document) -> Result<Scene, ConfigError> {
    let scene: Scene = doc.typed()?;
    scene
        .validate()
        .map_err(|e| doc.invalid(Invalid::at(&e.field, e.reason)))?;
    Ok(scene)
}
