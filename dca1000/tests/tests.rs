//! Integration tests: the control client and the capture path against the emulator on loopback.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "test code: a failed unwrap, expect or panic is a failed test"
)]

mod control;
mod end_to_end;
mod util;
