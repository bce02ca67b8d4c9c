//! Fuzz target: `skytrack::fuzzing::override_assignment`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skytrack::fuzzing::override_assignment(data));
