//! Integration tests of `radartrack-core`: one binary, a module per area.

mod accuracy;
mod alloc;
