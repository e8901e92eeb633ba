//! End-to-end tests of the radartrack workspace (see `tests/`).

pub mod fuzzing;
