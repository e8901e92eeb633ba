#![doc = include_str!("../README.md")]

mod assembler;
mod capture;
mod client;
pub mod emulator;
mod error;
pub mod format;
pub mod wire;

pub use crate::{
    assembler::{
        AssembledFrame, AssemblerConfig, AssemblerStats, FrameAssembler, ORIGIN_SETTLE_PACKETS,
        StreamOrigin,
    },
    capture::{CaptureConfig, CaptureStats, DcaCapture},
    client::{Dca1000, Dca1000Config},
    emulator::Dca1000Emulator,
    error::{Error, WireError},
};

#[cfg(test)]
mod testutil;
