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

if [ -f fuzz/Cargo.toml ]; then
  step "fuzz targets build"
  (cd fuzz && cargo check --locked)
fi
