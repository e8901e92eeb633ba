//! Fuzz target: `radartrack_tests::fuzzing::profile_toml`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| radartrack_tests::fuzzing::profile_toml(data));
