//! End-to-end tests: the real `radartrack` binary against the simulated radar, the loopback DCA1000
//! emulator and the pty radar CLI emulator, plus workspace tidiness checks.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "test code: a failed unwrap, expect or panic is a failed test"
)]

mod bad_input;
mod capture;
mod capture_status;
mod configure;
mod dashboard;
mod estimate;
mod faults;
mod fixture_worlds;
mod fuzz_replay;
mod hardware_guide;
mod hostile;
mod incomplete;
mod info;
mod interop;
mod outputs;
mod packaging;
mod plot;
#[cfg(feature = "ros2")]
mod ros2;
mod signals;
mod simulate;
mod soak;
mod story;
mod tidy;
mod tools;
mod usability;
mod util;
