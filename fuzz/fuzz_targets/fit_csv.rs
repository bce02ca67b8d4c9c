//! Fuzz target: `skytrack::fuzzing::fit_csv`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skytrack::fuzzing::fit_csv(data));
