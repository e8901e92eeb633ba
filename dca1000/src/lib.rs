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
        AssembledFrame, AssemblerConfig, AssemblerStats, FrameAssembler, MAX_RESYNC_EVENTS,
        ORIGIN_SETTLE_PACKETS, RESYNC_AGREE_BYTES, ResyncEvent, StreamOrigin,
    },
    capture::{CaptureConfig, CaptureStats, DcaCapture, FOREIGN_WARNING_INTERVAL},
    client::{Dca1000, Dca1000Config, IgnoredReplies},
    emulator::Dca1000Emulator,
    error::{Error, WireError},
};

#[cfg(test)]
mod testutil;
