#![doc = include_str!("../README.md")]

mod cfg_file;
mod command;
mod convert;
pub mod emulator;
mod error;
mod figures;
mod firmware;
mod model;
mod num;
mod profile;
mod serial;
#[cfg(test)]
mod testutil;
mod transport;
mod validate;

pub use crate::{
    cfg_file::{CfgFile, Line, LineContent, MAX_LINE_CHARS, ParseError, Spanned},
    command::*,
    convert::{ConvertError, from_radar_config, to_radar_config},
    error::Error,
    figures::Figures,
    firmware::{Firmware, UnknownFirmware},
    num::{Arg, ArgKind, Num},
    profile::{Profile, ProfileError},
    serial::{
        Iwr1843, PortCandidate, detect_firmware, detect_firmware_with, find_cli_port, list_ports,
    },
    transport::{
        Answer, CliTransport, MAX_SEND_BYTES, PROMPT, TransportError, Verdict, error_meaning,
    },
    validate::{L3_CAPACITY_BYTES, L3Budget, Violation, l3_budget, validate},
};

/// Parses `.cfg` text; the same as [`CfgFile::parse`]. Use [`CfgFile::spanned_commands`] for the
/// commands alone with their line numbers.
///
/// # Errors
///
/// The first [`ParseError`], with its line.
///
/// # Examples
///
/// ```
/// let cfg = iwr1843_config::parse("% RadarTrack\nframeCfg 0 2 182 0 100 1 0\n")?;
/// let commands = cfg.spanned_commands();
/// assert_eq!((commands[0].line_no, commands[0].value.name()), (2, "frameCfg"));
/// # Ok::<(), iwr1843_config::ParseError>(())
/// ```
pub fn parse(text: &str) -> Result<CfgFile, ParseError> {
    CfgFile::parse(text)
}
