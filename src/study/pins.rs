//! Inputs pinned by content: the files a study's runs read (its scenario and every scene a
//! point loads), each with the SHA-256 of its bytes, so that a folder whose inputs changed is
//! refused by `--resume`, `merge` and `results`, naming the file — and, for what else differs
//! between two plans, the first key where it does.

use std::path::{Component, Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;
use sha2::{Digest, Sha256};

/// One input file and the hash of its bytes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct PinnedFile {
    /// The file relative to the study file's folder (as `sha256sum` would be given it there),
    /// or `<embedded scene NAME>` for a scene shipped in the binary.
    pub file: String,
    /// SHA-256 of its bytes, lower-case hex.
    pub sha256: String,
}

impl PinnedFile {
    /// Pins `bytes` as `file`.
    pub fn new(file: String, bytes: &[u8]) -> Self {
        let digest = Sha256::digest(bytes);
        let sha256 = digest.iter().map(|b| format!("{b:02x}")).collect();
        Self { file, sha256 }
    }
}

/// `path` with `.` dropped and `name/..` folded, as a study file's relative paths are written
/// (a path that climbs above its start keeps its leading `..`).
pub fn lexical(path: &Path) -> PathBuf {
    let mut out: Vec<Component> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.last(), Some(Component::Normal(_))) => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    out.iter().collect()
}

/// How the inputs `now` differ from `then` (those a folder's plan pinned), in words; `None` when
/// every file is the same, byte for byte.
pub fn input_difference(then: &[PinnedFile], now: &[PinnedFile]) -> Option<String> {
    if then.is_empty() && !now.is_empty() {
        return Some(
            "the folder's plan pins no input files (an earlier skytrack wrote it), so what its \
             runs read cannot be checked"
                .into(),
        );
    }
    for old in then {
        match now.iter().find(|p| p.file == old.file) {
            Some(new) if new.sha256 != old.sha256 => {
                return Some(format!(
                    "`{}` changed since the study was planned (sha256 {} then, {} now)",
                    old.file,
                    short(&old.sha256),
                    short(&new.sha256)
                ));
            }
            Some(_) => {}
            None => return Some(format!("`{}` is no longer an input of the study", old.file)),
        }
    }
    now.iter()
        .find(|p| !then.contains(p))
        .map(|new| format!("`{}` is a new input of the study", new.file))
}

/// How the JSON value `now` differs from `then`, in words: the first key path where they differ
/// and the two values there; `None` when they are equal.
pub fn value_difference(then: &Value, now: &Value) -> Option<String> {
    first_difference(then, now, "").map(|(key, a, b)| {
        format!(
            "`{key}` is {} in the folder's plan, {} in the study's plan now",
            clipped(&a),
            clipped(&b)
        )
    })
}

fn short(hex: &str) -> &str {
    hex.get(..12).unwrap_or(hex)
}

fn clipped(v: &Option<Value>) -> String {
    match v {
        None => "absent".into(),
        Some(v) => crate::config::clip(&v.to_string()),
    }
}

/// The first key path (depth first, in key order) at which `a` and `b` differ, with the two
/// values there (`None`: absent).
fn first_difference(
    a: &Value,
    b: &Value,
    at: &str,
) -> Option<(String, Option<Value>, Option<Value>)> {
    let child = |k: &str| {
        if at.is_empty() {
            k.to_string()
        } else {
            format!("{at}.{k}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                (Some(p), Some(q)) => first_difference(p, q, &child(k)),
                (p, q) if p != q => Some((child(k), p.cloned(), q.cloned())),
                _ => None,
            })
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find_map(|(i, (p, q))| first_difference(p, q, &format!("{at}[{i}]"))),
        _ if a != b => Some((at.to_string(), Some(a.clone()), Some(b.clone()))),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_is_sha256_of_the_bytes() {
        // FIPS 180-2's test vector "abc".
        assert_eq!(
            PinnedFile::new("x".into(), b"abc").sha256,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
    }

    #[test]
    fn lexical_folds_dot_and_name_dot_dot() {
        assert_eq!(
            lexical(Path::new("../scenarios/./../scenes/a.toml")),
            PathBuf::from("../scenes/a.toml")
        );
        assert_eq!(lexical(Path::new("a/../../b")), PathBuf::from("../b"));
    }

    #[test]
    fn the_first_difference_is_named_by_its_key() {
        let a = serde_json::json!({"base": {"uavs": [{"h": 60.0}], "z": 1}, "seeds": [1]});
        let b = serde_json::json!({"base": {"uavs": [{"h": 90.0}], "z": 2}, "seeds": [1]});
        let (key, x, y) = first_difference(&a, &b, "").unwrap();
        assert_eq!(key, "base.uavs[0].h");
        assert_eq!((x.unwrap(), y.unwrap()), (60.0.into(), 90.0.into()));
        let c = serde_json::json!({"base": {"uavs": [{"h": 60.0}], "z": 1}});
        assert_eq!(first_difference(&a, &c, "").unwrap().0, "seeds");
        assert!(first_difference(&a, &a, "").is_none());
    }
}
