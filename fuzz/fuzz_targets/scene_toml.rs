//! Fuzz target: `skytrack::fuzzing::scene_toml`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skytrack::fuzzing::scene_toml(data));
