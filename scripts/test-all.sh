#!/usr/bin/env bash
# The whole test suite, exactly as CI runs it: set-up, formatting, lints, every test, docs.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR=never

step() { printf '\n==> %s\n' "$*"; }

step "set up the test environment"
bash scripts/setup-tests.sh

step "cargo fmt --all --check"
cargo fmt --all --check

step "clippy (default features)"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "clippy (all features)"
cargo clippy --workspace --all-targets --all-features --locked -- -D warnings

step "tests (nextest)"
cargo nextest run --workspace --all-features --locked --profile ci

step "doctests"
cargo test --workspace --doc --all-features --locked

step "rustdoc"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --document-private-items --all-features --locked

step "package the library crates (nothing is uploaded)"
# The six library crates packaged together, path dependencies resolved among them, exactly as the
# registry would receive them; this reads the registry's index but uploads nothing. --no-verify: the
# verification build compiles every package and all its dependencies again from scratch in a target
# directory of its own (minutes on a small CI machine); the workspace builds above already compile the
# same sources, and the packaging step still checks manifests, file lists, licences and the lock file.
cargo package --workspace --exclude radartrack-tests --locked --no-verify
# Nothing from a dirty tree: --allow-dirty is not passed, so uncommitted changes fail this step.

if [ -f fuzz/Cargo.toml ]; then
  step "fuzz targets build"
  (cd fuzz && cargo check --locked)
fi
