//! Fuzz target: `radartrack_tests::fuzzing::cfg_parse`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| radartrack_tests::fuzzing::cfg_parse(data));
