//! Integration tests of `radartrack-core`: one binary, a module per area.

#![allow(clippy::unwrap_used, reason = "test helpers: a failed unwrap is a failed test")]

mod accuracy;
mod alloc;
