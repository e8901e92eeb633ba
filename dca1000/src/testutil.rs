//! Helpers shared by the unit tests.

use std::path::PathBuf;

/// `shared/fixtures/<rel>`, found by walking up from the crate directory (worktrees sit one level
/// deeper than the main checkout). Panics, failing the test, when it is missing.
pub(crate) fn fixture(rel: &str) -> PathBuf {
    let mut dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    loop {
        let candidate = dir.join("shared/fixtures").join(rel);
        if candidate.exists() {
            return candidate;
        }
        assert!(
            dir.pop(),
            "fixture shared/fixtures/{rel} not found above {}",
            env!("CARGO_MANIFEST_DIR")
        );
    }
}
