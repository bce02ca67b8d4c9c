//! Fuzz target: `skytrack::fuzzing::study_toml`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skytrack::fuzzing::study_toml(data));
