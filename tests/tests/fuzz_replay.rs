//! Replays every committed fuzz corpus file (`fuzz/corpus/<target>/`) through the same entry
//! function the cargo-fuzz target calls, so CI checks every seed and every past crash without a
//! fuzzer.

use std::{fs, path::PathBuf};

use radartrack_tests::fuzzing;

/// Runs `entry` on every file of `fuzz/corpus/<target>/`; fails on a missing or empty directory.
fn replay(target: &str, entry: fn(&[u8])) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus").join(target);
    let mut files: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap_or_else(|err| panic!("corpus directory {} unreadable: {err}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.is_file())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "corpus directory {} holds no file", dir.display());
    for path in &files {
        let data = fs::read(path).unwrap();
        if let Err(panic) = std::panic::catch_unwind(|| entry(&data)) {
            std::panic::resume_unwind(Box::new(format!(
                "{target}: corpus file {} fails: {:?}",
                path.display(),
                panic
                    .downcast_ref::<String>()
                    .map(String::as_str)
                    .or(panic.downcast_ref::<&str>().copied())
            )));
        }
    }
}

#[test]
fn cfg_parse_corpus_replays() {
    replay("cfg_parse", fuzzing::cfg_parse);
}

#[test]
fn profile_toml_corpus_replays() {
    replay("profile_toml", fuzzing::profile_toml);
}

#[test]
fn dca_packet_corpus_replays() {
    replay("dca_packet", fuzzing::dca_packet);
}

#[test]
fn frame_assembler_corpus_replays() {
    replay("frame_assembler", fuzzing::frame_assembler);
}

#[test]
fn capture_readers_corpus_replays() {
    replay("capture_readers", fuzzing::capture_readers);
}
