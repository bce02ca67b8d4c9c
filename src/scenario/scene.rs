//! The scene a scenario names: a shipped one (`open`, `city`, embedded in the binary) or a scene
//! file relative to the scenario, parsed and validated, every error located in the scene file
//! (or, when the file cannot be read, at the scenario's `scene` key). A scene's `[geojson]`
//! file and `[[meshes]]` files are read beside the scene file (a shipped scene's from the
//! binary), at most [`MAX_GEOJSON_BYTES`] and [`MAX_MESH_BYTES`], and their refusals are
//! located at `geojson.file` (with the feature and member at fault) and `meshes[i].file` (with
//! the line).

use std::path::{Path, PathBuf};

use skytrack_sim::scene::Scene;

use crate::config::{self, ConfigError, Document, Invalid, KeyPath, clip};

/// The shipped scenes, by the names scenarios give them.
const EMBEDDED_SCENES: [(&str, &str); 3] = [
    ("open", include_str!("../../assets/scenes/open.toml")),
    ("city", include_str!("../../assets/scenes/city.toml")),
    (
        "district",
        include_str!("../../assets/scenes/district.toml"),
    ),
];

/// The GeoJSON files the shipped scenes name, by file name.
const EMBEDDED_GEOJSON: [(&str, &str); 1] = [(
    "district.geojson",
    include_str!("../../assets/scenes/district.geojson"),
)];

/// Largest GeoJSON file read (bytes): a 10 000-building city extract is a few MiB.
pub const MAX_GEOJSON_BYTES: u64 = 64 << 20;

/// Where the files a scene names (its GeoJSON file, its meshes) are looked for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AssetDir {
    /// Among the shipped files (a shipped scene).
    Embedded,
    /// In this folder (a scene file's).
    Folder(PathBuf),
}

/// Largest mesh (OBJ) file read (bytes).
pub const MAX_MESH_BYTES: u64 = 256 << 20;

/// The GeoJSON file a scene's `[geojson]` table names: its display name and its text.
pub fn geojson_text(file: &str, dir: &AssetDir) -> Result<(String, String), Invalid> {
    let key = KeyPath::root().key("geojson").key("file");
    asset_text((key, "GeoJSON"), file, dir, MAX_GEOJSON_BYTES)
}

/// A `what` file a scene names at `key`: its display name and its text, read from `dir` (at
/// most `limit` bytes) or among the shipped files.
pub fn asset_text(
    (key, what): (KeyPath, &str),
    file: &str,
    dir: &AssetDir,
    limit: u64,
) -> Result<(String, String), Invalid> {
    match dir {
        AssetDir::Embedded => EMBEDDED_GEOJSON
            .iter()
            .find(|(n, _)| *n == file)
            .map(|(n, text)| (format!("<embedded {n}>"), (*text).to_string()))
            .ok_or_else(|| {
                let names: Vec<&str> = EMBEDDED_GEOJSON.iter().map(|(n, _)| *n).collect();
                Invalid::new(key, format!("a shipped scene's files are {names:?}"))
            }),
        AssetDir::Folder(folder) => {
            let path = folder.join(file);
            let name = clip(&path.display().to_string());
            config::source::read_text(&path, limit)
                .map(|text| (name.clone(), text))
                .map_err(|e| {
                    let problem =
                        format!("cannot read {what} file {name} (relative to the scene file)");
                    Invalid::new(key, problem).caused_by(e)
                })
        }
    }
}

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
        return Err(scenario.invalid(Invalid::new(
            key,
            "name `open`, `city` or `district`, or a scene file",
        )));
    }
    let (doc, asset_dir) = match scene_source(scene_ref, dir) {
        SceneSource::Embedded { name, text } => {
            (Document::parse(&name, text)?, AssetDir::Embedded)
        }
        SceneSource::File(path) => (
            config::read_document(&path).map_err(|e| match e {
                ConfigError::Read { source, .. } => scenario.invalid(
                    Invalid::new(
                        key,
                        format!(
                            "cannot read scene file {} (name `open`, `city` or `district`, or a scene file \
                             relative to this scenario)",
                            clip(&path.display().to_string())
                        ),
                    )
                    .caused_by(source),
                ),
                located => located,
            })?,
            AssetDir::Folder(path.parent().map(Path::to_path_buf).unwrap_or_default()),
        ),
    };
    scene_from_document(&doc, &asset_dir)
}

/// The scene a scene document describes, the files it names (GeoJSON, meshes) read from
/// `asset_dir`, validated, its errors located in it.
pub fn scene_from_document(doc: &Document, asset_dir: &AssetDir) -> Result<Scene, ConfigError> {
    let mut scene: Scene = doc.typed()?;
    let invalid = |e: skytrack_sim::scene::SceneError| doc.invalid(Invalid::at(&e.field, e.reason));
    scene.validate().map_err(invalid)?;
    if let Some(g) = &scene.geojson {
        let (name, text) = geojson_text(&g.file, asset_dir).map_err(|e| doc.invalid(e))?;
        scene.add_geojson(&text).map_err(|e| {
            doc.invalid(Invalid::new(
                KeyPath::root().key("geojson").key("file"),
                format!("in {name}, {}: {}", e.at, e.reason),
            ))
        })?;
    }
    for i in 0..scene.meshes.len() {
        let key = KeyPath::root().key("meshes").index(i).key("file");
        let file = scene.meshes[i].file.clone();
        let (name, text) = asset_text((key.clone(), "mesh"), &file, asset_dir, MAX_MESH_BYTES)
            .map_err(|e| doc.invalid(e))?;
        scene
            .add_mesh(i, &text)
            .map_err(|e| doc.invalid(Invalid::new(key, format!("in {name}, {e}"))))?;
    }
    scene.route_along_streets().map_err(invalid)?;
    scene.validate().map_err(invalid)?;
    Ok(scene)
}
