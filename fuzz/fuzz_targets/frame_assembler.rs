//! Fuzz target: `radartrack_tests::fuzzing::frame_assembler`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| radartrack_tests::fuzzing::frame_assembler(data));
