//! Fuzz target: `skytrack::fuzzing::runs_csv`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skytrack::fuzzing::runs_csv(data));
