//! Fuzz target: `skytrack::fuzzing::results_toml`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skytrack::fuzzing::results_toml(data));
