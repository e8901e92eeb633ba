//! Fuzz target: `radartrack_tests::fuzzing::capture_readers`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| radartrack_tests::fuzzing::capture_readers(data));
