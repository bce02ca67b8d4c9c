//! Fuzz target: `skytrack::fuzzing::geojson`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| skytrack::fuzzing::geojson(data));
