//! Integration tests of `iwr1843-config`: the transport and `Iwr1843` against the CLI emulator over
//! a real pseudo-terminal.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "test code: a failed unwrap, expect or panic is a failed test"
)]

mod pty;
mod util;
