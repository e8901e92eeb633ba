//! Shared helpers: running the binary, finding fixtures.

use std::{
    path::{Path, PathBuf},
    process::{Command, Output},
};

/// The `radartrack` binary under test.
pub(crate) fn radartrack() -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_radartrack-under-test"));
    cmd.env_remove("RADARTRACK_LOG");
    cmd
}

/// Runs `radartrack` with `args` and returns its output.
pub(crate) fn run(args: &[&str]) -> Output {
    radartrack().args(args).output().expect("the radartrack binary runs")
}

/// Standard error as text.
pub(crate) fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The workspace root.
pub(crate) fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ sits in the workspace")
        .to_path_buf()
}

/// `shared/fixtures/<rel>`, found beside the checkout (or above it); a missing fixture fails the test.
#[allow(dead_code, reason = "used by the test modules that read real fixtures")]
pub(crate) fn fixture(rel: &str) -> PathBuf {
    let mut dir = workspace_root();
    loop {
        let candidate = dir.join("shared").join("fixtures").join(rel);
        if candidate.exists() {
            return candidate;
        }
        assert!(
            dir.pop(),
            "fixture shared/fixtures/{rel} not found beside the checkout: it must be there"
        );
    }
}

/// Asserts a command failed with `code` and a one-line error mentioning `needle`.
pub(crate) fn assert_one_line_error(out: &Output, code: i32, needle: &str) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(code), "exit code; stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "one line of error expected, got: {err}");
    assert!(err.contains(needle), "error should mention '{needle}': {err}");
    assert!(!err.contains("panicked"), "{err}");
}
