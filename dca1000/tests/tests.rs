//! Integration tests: the control client and the capture path against the emulator on loopback.

mod control;
mod end_to_end;
mod util;
