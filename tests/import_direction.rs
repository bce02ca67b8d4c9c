//! The root package's imports point one way (ARCHITECTURE.md): each tree imports only the trees
//! before it in `config`, `scenario`, `run`, `output`, `study`, `results`, `cli`, and inside a
//! tree no two files import each other. Read from the sources as text: a `use` or a path that
//! names a later tree is a violation, and so is a pair of files that each name the other.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test failure

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The trees in import order; `streams` and `fit` sit beside `config`.
const ORDER: [&str; 12] = [
    "config", "streams", "fit", "scenario", "run", "learn", "output", "study", "results",
    "fuzzing", "cli", "main",
];

/// Every `.rs` file under `dir`.
fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file: `src/run/copy.rs` → [run, copy], `src/run/mod.rs` → [run].
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// The code of a file without its comments and its inline test module.
fn code(text: &str) -> String {
    let body = match text.find("#[cfg(test)]\nmod tests {") {
        Some(i) => &text[..i],
        None => text,
    };
    body.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Identifiers following each occurrence of `prefix` in `code`.
fn after<'a>(code: &'a str, prefix: &str) -> Vec<&'a str> {
    code.match_indices(prefix)
        .filter(|(i, _)| {
            *i == 0
                || !code[..*i]
                    .chars()
                    .next_back()
                    .is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':')
        })
        .map(|(i, _)| {
            let rest = &code[i + prefix.len()..];
            let end = rest
                .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == '{'))
                .unwrap_or(rest.len());
            &rest[..end]
        })
        .collect()
}

/// The modules `file` (module path `me`) names: trees by `crate::`/`skytrack::`, siblings by
/// `super::`, children by a `mod.rs`'s `name::`.
fn named(me: &[String], code: &str, children: &[String]) -> BTreeSet<Vec<String>> {
    let mut out = BTreeSet::new();
    for prefix in ["crate::", "skytrack::"] {
        for top in after(code, prefix) {
            out.insert(vec![top.to_string()]);
        }
    }
    let parent = &me[..me.len().saturating_sub(1)];
    let item = |name: &str| {
        let mut m = parent.to_vec();
        if name.starts_with(|c: char| c.is_ascii_lowercase()) && name != "self" {
            m.push(name.to_string());
        }
        m
    };
    for (i, _) in code.match_indices("super::{") {
        let group = &code[i + "super::{".len()..];
        let group = &group[..group.find('}').unwrap_or(group.len())];
        for name in group.split(|c: char| !(c.is_alphanumeric() || c == '_')) {
            if !name.is_empty() {
                out.insert(item(name));
            }
        }
    }
    for name in after(code, "super::") {
        if !name.starts_with('{') {
            out.insert(item(name));
        }
    }
    for child in children {
        if !after(code, &format!("{child}::")).is_empty() {
            let mut m = me.to_vec();
            m.push(child.clone());
            out.insert(m);
        }
    }
    out
}

#[test]
fn trees_import_only_those_before_them_and_no_two_files_each_other() {
    let src = Path::new(common::ROOT).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let modules: BTreeSet<Vec<String>> = files.iter().map(|f| module_of(&src, f)).collect();
    let mut graph: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
    let mut back = Vec::new();
    for f in &files {
        let me = module_of(&src, f);
        if me == ["lib"] {
            continue;
        }
        let text = code(&std::fs::read_to_string(f).unwrap());
        let children: Vec<String> = modules
            .iter()
            .filter(|m| m.len() == me.len() + 1 && m.starts_with(&me))
            .map(|m| m[me.len()].clone())
            .collect();
        let tree = ORDER.iter().position(|t| *t == me[0]).unwrap();
        for m in named(&me, &text, &children) {
            if let Some(t) = ORDER.iter().position(|o| *o == m[0])
                && m.len() == 1
                && t > tree
                && me[0] != m[0]
            {
                back.push(format!("{} names the later tree `{}`", me.join("/"), m[0]));
            }
            if modules.contains(&m) && m != me {
                graph.entry(me.clone()).or_default().insert(m);
            }
        }
    }
    let mutual: Vec<String> = graph
        .iter()
        .flat_map(|(a, bs)| bs.iter().map(move |b| (a, b)))
        .filter(|(a, b)| a < b && graph.get(*b).is_some_and(|bs| bs.contains(*a)))
        .map(|(a, b)| format!("{} and {} import each other", a.join("/"), b.join("/")))
        .collect();
    assert!(back.is_empty(), "{back:#?}");
    assert!(mutual.is_empty(), "{mutual:#?}");
}
