//! Integration tests of `iwr1843-config`: the transport and `Iwr1843` against the CLI emulator over
//! a real pseudo-terminal.

mod pty;
mod util;
