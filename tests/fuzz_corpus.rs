//! The fuzz corpora and every input the fuzzer found a fault with (`fuzz/corpus/<target>/`,
//! `fuzz/regressions/<target>/`), replayed through the targets' entry points on stable without
//! the fuzzer: each must be accepted or refused, never panic.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // harness code: a failure is a test failure

mod common;

use std::path::Path;

use common::ROOT;
use skytrack::fuzzing;

/// A target's entry point.
type Entry = fn(&[u8]);

/// Each target and its entry point.
const TARGETS: [(&str, Entry); 8] = [
    ("scenario_toml", fuzzing::scenario_toml),
    ("scene_toml", fuzzing::scene_toml),
    ("geojson", fuzzing::geojson),
    ("study_toml", fuzzing::study_toml),
    ("results_toml", fuzzing::results_toml),
    ("fit_csv", fuzzing::fit_csv),
    ("override_assignment", fuzzing::override_assignment),
    ("runs_csv", fuzzing::runs_csv),
];

/// Replays every file under `fuzz/<set>/<target>/`; returns how many ran.
fn replay(set: &str, target: &str, entry: Entry) -> usize {
    let dir = Path::new(ROOT).join("fuzz").join(set).join(target);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return 0;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let data = match std::fs::read(e.path()) {
            Ok(data) => data,
            // Removed since listed: a fuzzer running on the corpus replaced it.
            Err(err) if err.kind() == std::io::ErrorKind::NotFound => continue,
            Err(err) => panic!("{}: {err}", e.path().display()),
        };
        let caught = std::panic::catch_unwind(|| entry(&data));
        assert!(caught.is_ok(), "{target} panics on {}", e.path().display());
        n += 1;
    }
    n
}

#[test]
fn every_corpus_input_and_every_crasher_is_accepted_or_refused() {
    for (target, entry) in TARGETS {
        assert!(
            replay("corpus", target, entry) > 0,
            "fuzz/corpus/{target} is empty"
        );
        replay("regressions", target, entry);
    }
}

#[test]
fn every_target_has_a_fuzz_binary_and_a_dictionary() {
    let manifest = std::fs::read_to_string(Path::new(ROOT).join("fuzz/Cargo.toml")).unwrap();
    for (target, _) in TARGETS {
        assert!(
            manifest.contains(&format!("name = \"{target}\"")),
            "{target}"
        );
        assert!(
            Path::new(ROOT)
                .join(format!("fuzz/dict/{target}.dict"))
                .is_file()
        );
        assert!(
            Path::new(ROOT)
                .join(format!("fuzz/fuzz_targets/{target}.rs"))
                .is_file()
        );
    }
}
