//! The `radartrack` binary, built inside this package so its tests can run it as a real process.
fn main() {}
