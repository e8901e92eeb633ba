//! Fuzz target: `radartrack_tests::fuzzing::dca_packet`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| radartrack_tests::fuzzing::dca_packet(data));
