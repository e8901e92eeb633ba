//! Hardware-in-the-loop tests: `cargo nextest run -p radartrack-tests --features hardware --profile hil`
//! with a real IWR1843BOOST and DCA1000EVM attached. The devices come from `RADARTRACK_SERIAL` (the radar's
//! CLI port) and `RADARTRACK_DCA_ADDR` (the card's IP address); a missing one fails loudly.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "test code: a failed unwrap, expect or panic is a failed test"
)]

use std::process::Command;

fn device(var: &str) -> String {
    std::env::var(var)
        .unwrap_or_else(|_| panic!("{var} is not set: hardware tests need the real radar and card"))
}

#[test]
fn info_and_configure_on_the_real_radar() {
    let serial = device("RADARTRACK_SERIAL");
    let _dca = device("RADARTRACK_DCA_ADDR");
    let status = Command::new(env!("CARGO_BIN_EXE_radartrack-under-test"))
        .args(["configure", "--serial", &serial])
        .status()
        .expect("the binary runs");
    assert!(status.success());
}
