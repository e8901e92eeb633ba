//! Typed CLI commands: one variant per command of the mmWave SDK 3.x xWR18xx demo, plus the
//! studio_cli-only commands a user may send.

use std::str::FromStr;

use crate::{
    ParseError,
    num::{Arg, ArgKind, Num},
};

mod table;
mod variadic;

pub use table::*;
pub use variadic::{
    CalibMonCfg, CompRangeBiasAndRxChanPhase, RfMonitor, RfMonitorKind, SensorStart,
};

/// Parses argument `idx` named `arg` of `command`.
fn arg<T: Arg>(
    line_no: usize,
    command: &'static str,
    arg: &'static str,
    token: &str,
) -> Result<Num<T>, ParseError> {
    Num::parse(token).ok_or_else(|| ParseError::BadNumber {
        line_no,
        command,
        arg,
        token: truncate(token),
        expected: T::KIND,
    })
}

/// Shortens a token for an error message so that a 10,000-character word does not flood it.
pub(crate) fn truncate(token: &str) -> String {
    const MAX_CHARS: usize = 40;
    if token.chars().count() <= MAX_CHARS {
        token.to_owned()
    } else {
        let head: String = token.chars().take(MAX_CHARS).collect();
        format!("{head}…")
    }
}

/// Declares one struct per fixed-arity command, with its argument table, parser and printer.
macro_rules! commands {
    ($(
        $(#[doc = $doc:literal])*
        $variant:ident = $name:literal {
            $( $field:ident : $ty:ty = $fdoc:literal ),* $(,)?
        }
    )*) => {
        $(
            $(#[doc = $doc])*
            #[doc = concat!("\n\nThe `", $name, "` command.")]
            #[derive(Debug, Clone, PartialEq)]
            pub struct $variant {
                $( #[doc = $fdoc] pub $field: Num<$ty>, )*
            }

            impl $variant {
                /// The command's name as the firmware spells it.
                pub const NAME: &'static str = $name;
                /// The arguments' names and kinds, in order.
                pub const ARGS: &'static [(&'static str, ArgKind)] = &[ $( (stringify!($field), <$ty as Arg>::KIND) ),* ];

                #[allow(unused_variables, unused_mut, reason = "commands without arguments use neither")]
                fn from_tokens(line_no: usize, tokens: &[&str]) -> Result<Self, ParseError> {
                    crate::command::check_count(line_no, $name, Self::ARGS, tokens.len())?;
                    let mut tokens = tokens.iter();
                    Ok(Self { $( $field: crate::command::arg(line_no, $name, stringify!($field), tokens.next().copied().unwrap_or_default())?, )* })
                }

                #[allow(unused_variables, reason = "commands without arguments print only their name")]
                fn write_args(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                    $( write!(f, " {}", self.$field)?; )*
                    Ok(())
                }
            }
        )*

        /// One CLI command of the radar, with typed arguments in the units the command uses.
        ///
        /// `Display` prints the command name and the arguments as they were written, separated by
        /// single spaces; [`FromStr`](std::str::FromStr) parses one line (the line number in errors is 1).
        ///
        /// # Examples
        ///
        /// ```
        /// use iwr1843_config::CliCommand;
        /// let cmd: CliCommand = "frameCfg 0 2 182 0 100 1 0".parse()?;
        /// let CliCommand::FrameCfg(frame) = &cmd else { unreachable!() };
        /// assert_eq!(frame.num_loops.value(), 182);
        /// assert_eq!(cmd.to_string(), "frameCfg 0 2 182 0 100 1 0");
        /// # Ok::<(), iwr1843_config::ParseError>(())
        /// ```
        #[derive(Debug, Clone, PartialEq)]
        #[non_exhaustive]
        pub enum CliCommand {
            $( #[doc = concat!("`", $name, "`.")] $variant($variant), )*
            /// `sensorStart [0]`.
            SensorStart(SensorStart),
            /// `compRangeBiasAndRxChanPhase`.
            CompRangeBiasAndRxChanPhase(CompRangeBiasAndRxChanPhase),
            /// `calibMonCfg` (studio_cli).
            CalibMonCfg(CalibMonCfg),
            /// One of studio_cli's RF monitor commands.
            RfMonitor(RfMonitor),
        }

        impl CliCommand {
            /// The command's name as the firmware spells it.
            pub fn name(&self) -> &'static str {
                match self {
                    $( Self::$variant(_) => $name, )*
                    Self::SensorStart(_) => SensorStart::NAME,
                    Self::CompRangeBiasAndRxChanPhase(_) => CompRangeBiasAndRxChanPhase::NAME,
                    Self::CalibMonCfg(_) => CalibMonCfg::NAME,
                    Self::RfMonitor(m) => m.kind.name(),
                }
            }

            /// Every command name this crate knows, fixed-arity ones first.
            pub fn names() -> impl Iterator<Item = &'static str> {
                [$( $name, )* SensorStart::NAME, CompRangeBiasAndRxChanPhase::NAME, CalibMonCfg::NAME]
                    .into_iter()
                    .chain(RfMonitorKind::ALL.iter().map(|k| k.name()))
            }

            /// The argument table of a fixed-arity command, `None` for variadic or unknown ones.
            pub fn args_of(name: &str) -> Option<&'static [(&'static str, ArgKind)]> {
                match name {
                    $( $name => Some($variant::ARGS), )*
                    _ => None,
                }
            }

            /// Parses the tokens of one line (name first) found on line `line_no`.
            ///
            /// # Errors
            ///
            /// An unknown name, a wrong argument count or a token that is not a number of the right kind.
            pub fn from_tokens(line_no: usize, tokens: &[&str]) -> Result<Self, ParseError> {
                let Some((&name, args)) = tokens.split_first() else {
                    return Err(ParseError::UnknownCommand { line_no, name: String::new() });
                };
                Ok(match name {
                    $( $name => Self::$variant($variant::from_tokens(line_no, args)?), )*
                    SensorStart::NAME => Self::SensorStart(SensorStart::from_tokens(line_no, args)?),
                    CompRangeBiasAndRxChanPhase::NAME => {
                        Self::CompRangeBiasAndRxChanPhase(CompRangeBiasAndRxChanPhase::from_tokens(line_no, args)?)
                    }
                    CalibMonCfg::NAME => Self::CalibMonCfg(CalibMonCfg::from_tokens(line_no, args)?),
                    other => match RfMonitorKind::from_name(other) {
                        Some(kind) => Self::RfMonitor(RfMonitor::from_tokens(kind, line_no, args)?),
                        None => return Err(ParseError::UnknownCommand { line_no, name: truncate(other) }),
                    },
                })
            }
        }

        impl fmt::Display for CliCommand {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())?;
                match self {
                    $( Self::$variant(c) => c.write_args(f), )*
                    Self::SensorStart(c) => c.write_args(f),
                    Self::CompRangeBiasAndRxChanPhase(c) => c.write_args(f),
                    Self::CalibMonCfg(c) => c.write_args(f),
                    Self::RfMonitor(c) => c.write_args(f),
                }
            }
        }

        crate::command::from_impls!(SensorStart, CompRangeBiasAndRxChanPhase, CalibMonCfg, RfMonitor);
        $(
            impl From<$variant> for CliCommand {
                fn from(c: $variant) -> Self {
                    Self::$variant(c)
                }
            }
        )*
    };
}
pub(crate) use commands;

/// `From<Command> for CliCommand` for the hand-written variants.
macro_rules! from_impls {
    ($($variant:ident),*) => {$(
        impl From<$variant> for CliCommand {
            fn from(c: $variant) -> Self {
                Self::$variant(c)
            }
        }
    )*};
}
pub(crate) use from_impls;

/// Checks a fixed argument count.
pub(crate) fn check_count(
    line_no: usize,
    command: &'static str,
    args: &[(&'static str, ArgKind)],
    got: usize,
) -> Result<(), ParseError> {
    if got == args.len() {
        return Ok(());
    }
    let names: Vec<&str> = args.iter().map(|(n, _)| *n).collect();
    Err(ParseError::WrongArgCount {
        line_no,
        command,
        expected: if names.is_empty() {
            "no arguments".into()
        } else {
            format!("{} arguments ({})", names.len(), names.join(" "))
        },
        got,
    })
}

impl FromStr for CliCommand {
    type Err = ParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let tokens: Vec<&str> = s.split_ascii_whitespace().collect();
        Self::from_tokens(1, &tokens)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_profile_cfg_fields_in_command_units() {
        let cmd: CliCommand =
            "profileCfg 0 77 429 7 57.14 0 0 70 1 256 5209 0 0 30".parse().unwrap();
        let CliCommand::ProfileCfg(p) = cmd else { panic!("not a profileCfg: {cmd:?}") };
        assert_eq!(p.start_freq_ghz.text(), "77");
        assert!((p.start_freq_ghz.value() - 77.0).abs() < 1e-12);
        assert_eq!(p.ramp_end_time_us.text(), "57.14");
        assert_eq!(p.num_adc_samples.value(), 256);
        assert_eq!(p.dig_out_sample_rate_ksps.value(), 5209);
    }

    #[test]
    fn rejects_unknown_command_naming_it() {
        let err = "fooCfg 1 2".parse::<CliCommand>().unwrap_err();
        assert_eq!(err, ParseError::UnknownCommand { line_no: 1, name: "fooCfg".into() });
    }

    #[test]
    fn rejects_wrong_argument_count_listing_the_expected_arguments() {
        let err = "channelCfg 15 7".parse::<CliCommand>().unwrap_err();
        let ParseError::WrongArgCount { command, expected, got, .. } = &err else {
            panic!("{err:?}")
        };
        assert_eq!((*command, *got), ("channelCfg", 2));
        assert!(expected.contains("rx_mask tx_mask cascading"), "{expected}");
    }

    #[test]
    fn rejects_non_number_naming_the_argument() {
        let err = "frameCfg 0 2 lots 0 100 1 0".parse::<CliCommand>().unwrap_err();
        let ParseError::BadNumber { command, arg, token, .. } = &err else { panic!("{err:?}") };
        assert_eq!((*command, *arg, token.as_str()), ("frameCfg", "num_loops", "lots"));
    }

    #[test]
    fn every_known_name_is_accepted_by_the_parser_dispatch() {
        for name in CliCommand::names() {
            let err = CliCommand::from_tokens(1, &[name, "x"]).err();
            assert!(
                !matches!(err, Some(ParseError::UnknownCommand { .. })),
                "{name} not dispatched"
            );
        }
    }
}
