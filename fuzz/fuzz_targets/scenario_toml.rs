//! Fuzz target: `skytrack::fuzzing::scenario_toml`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skytrack::fuzzing::scenario_toml(data));
