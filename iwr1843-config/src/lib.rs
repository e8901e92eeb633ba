#![doc = include_str!("../README.md")]

mod cfg_file;
mod command;
mod convert;
mod firmware;
mod model;
mod num;
mod profile;
#[cfg(test)]
mod testutil;
mod transport;
mod validate;

pub use crate::{
    cfg_file::{CfgFile, Line, LineContent, MAX_LINE_CHARS, ParseError, Spanned},
    command::*,
    convert::{ConvertError, from_radar_config, to_radar_config},
    firmware::{Firmware, UnknownFirmware},
    num::{Arg, ArgKind, Num},
    profile::{Profile, ProfileError},
    transport::{
        Answer, CliTransport, MAX_SEND_BYTES, PROMPT, TransportError, Verdict, error_meaning,
    },
    validate::{L3_CAPACITY_BYTES, L3Budget, Violation, l3_budget, validate},
};
