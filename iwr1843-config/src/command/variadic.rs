//! Commands whose argument count varies.

use std::fmt;

use super::arg;
use crate::{ParseError, num::Num};

fn count_error(line_no: usize, command: &'static str, expected: &str, got: usize) -> ParseError {
    ParseError::WrongArgCount { line_no, command, expected: expected.to_owned(), got }
}

/// `sensorStart [doReconfig]`: starts the sensor; `sensorStart 0` restarts without applying a new
/// configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorStart {
    /// The optional reconfiguration flag (absent = full reconfiguration).
    pub reconfig: Option<Num<u8>>,
}

impl SensorStart {
    /// The command's name.
    pub const NAME: &'static str = "sensorStart";

    pub(super) fn from_tokens(line_no: usize, tokens: &[&str]) -> Result<Self, ParseError> {
        match tokens {
            [] => Ok(Self { reconfig: None }),
            [flag] => Ok(Self { reconfig: Some(arg(line_no, Self::NAME, "reconfig", flag)?) }),
            _ => {
                Err(count_error(line_no, Self::NAME, "0 or 1 arguments ([reconfig])", tokens.len()))
            }
        }
    }

    pub(super) fn write_args(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.reconfig {
            Some(flag) => write!(f, " {flag}"),
            None => Ok(()),
        }
    }
}

/// `compRangeBiasAndRxChanPhase rangeBias (re im) × 12`: range bias (m) and one complex phase
/// correction per virtual antenna (3 TX × 4 RX on the xWR18xx).
#[derive(Debug, Clone, PartialEq)]
pub struct CompRangeBiasAndRxChanPhase {
    /// Range bias, m.
    pub range_bias_m: Num<f64>,
    /// (real, imaginary) correction per virtual antenna, TX-major.
    pub rx_chan_phase: Vec<(Num<f64>, Num<f64>)>,
}

impl CompRangeBiasAndRxChanPhase {
    /// The command's name.
    pub const NAME: &'static str = "compRangeBiasAndRxChanPhase";
    /// Virtual antennas of the xWR18xx (3 TX × 4 RX).
    pub const VIRTUAL_ANTENNAS: usize = 12;

    pub(super) fn from_tokens(line_no: usize, tokens: &[&str]) -> Result<Self, ParseError> {
        let expected_count = 1 + 2 * Self::VIRTUAL_ANTENNAS;
        let Some((bias, pairs)) = tokens.split_first().filter(|_| tokens.len() == expected_count)
        else {
            return Err(count_error(
                line_no,
                Self::NAME,
                "25 arguments (range_bias_m, then 12 re im pairs)",
                tokens.len(),
            ));
        };
        let range_bias_m = arg(line_no, Self::NAME, "range_bias_m", bias)?;
        let rx_chan_phase = pairs
            .chunks_exact(2)
            .map(|p| {
                Ok((arg(line_no, Self::NAME, "re", p[0])?, arg(line_no, Self::NAME, "im", p[1])?))
            })
            .collect::<Result<_, ParseError>>()?;
        Ok(Self { range_bias_m, rx_chan_phase })
    }

    pub(super) fn write_args(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, " {}", self.range_bias_m)?;
        self.rx_chan_phase.iter().try_for_each(|(re, im)| write!(f, " {re} {im}"))
    }
}

/// `calibMonCfg timeUnit periodicity [mask]` (studio_cli): calibration and monitoring time unit and
/// run-time calibration period.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibMonCfg {
    /// Calibration/monitoring time unit, frames.
    pub time_unit: Num<u32>,
    /// Run-time calibration periodicity, time units.
    pub periodicity: Num<u32>,
    /// Optional run-time calibration mask.
    pub mask: Option<Num<u32>>,
}

impl CalibMonCfg {
    /// The command's name.
    pub const NAME: &'static str = "calibMonCfg";

    pub(super) fn from_tokens(line_no: usize, tokens: &[&str]) -> Result<Self, ParseError> {
        let (unit, period, mask) = match tokens {
            [u, p] => (u, p, None),
            [u, p, m] => (u, p, Some(m)),
            _ => {
                return Err(count_error(
                    line_no,
                    Self::NAME,
                    "2 or 3 arguments (time_unit periodicity [mask])",
                    tokens.len(),
                ));
            }
        };
        Ok(Self {
            time_unit: arg(line_no, Self::NAME, "time_unit", unit)?,
            periodicity: arg(line_no, Self::NAME, "periodicity", period)?,
            mask: mask.map(|m| arg(line_no, Self::NAME, "mask", m)).transpose()?,
        })
    }

    pub(super) fn write_args(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, " {} {}", self.time_unit, self.periodicity)?;
        match &self.mask {
            Some(m) => write!(f, " {m}"),
            None => Ok(()),
        }
    }
}

macro_rules! rf_monitors {
    ($($variant:ident = $name:literal,)*) => {
        /// The RF monitor commands of studio_cli, whose thresholds are compiled into the firmware and
        /// whose arguments this crate keeps as plain numbers.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum RfMonitorKind {
            $( #[doc = concat!("`", $name, "`.")] $variant, )*
        }

        impl RfMonitorKind {
            /// Every monitor command.
            pub const ALL: &'static [Self] = &[$(Self::$variant,)*];

            /// The command's name.
            pub fn name(self) -> &'static str {
                match self { $( Self::$variant => $name, )* }
            }

            /// The kind named `name`.
            pub fn from_name(name: &str) -> Option<Self> {
                match name { $( $name => Some(Self::$variant), )* _ => None }
            }
        }
    };
}

rf_monitors! {
    TempMonCfg = "tempMonCfg",
    TxPowerMonCfg = "txPowerMonCfg",
    TxBallbreakMonCfg = "txBallbreakMonCfg",
    RxGainPhaseMonCfg = "rxGainPhaseMonCfg",
    SynthFreqMonCfg = "synthFreqMonCfg",
    PllConVoltMonCfg = "pllConVoltMonCfg",
    DualClkCompMonCfg = "dualClkCompMonCfg",
    RxIfStageMonCfg = "rxIfStageMonCfg",
    ExtAnaSigMonCfg = "extAnaSigMonCfg",
    PmClkSigMonCfg = "pmClkSigMonCfg",
    RxIntAnaSigMonCfg = "rxIntAnaSigMonCfg",
    GpadcSigMonCfg = "gpadcSigMonCfg",
    TxIntAnaSigMonCfg = "txIntAnaSigMonCfg",
    TxBpmMonCfg = "txBpmMonCfg",
    RxMixInpwrMonCfg = "rxMixInpwrMonCfg",
    DigMonCfg = "digMonCfg",
    GetMonStats = "getMonStats",
}

/// One studio_cli RF monitor command with its arguments.
#[derive(Debug, Clone, PartialEq)]
pub struct RfMonitor {
    /// Which monitor.
    pub kind: RfMonitorKind,
    /// Its arguments, as numbers.
    pub args: Vec<Num<f64>>,
}

impl RfMonitor {
    /// At most this many arguments: the CLI splits a line into at most 40 tokens.
    pub const MAX_ARGS: usize = 39;

    pub(super) fn from_tokens(
        kind: RfMonitorKind,
        line_no: usize,
        tokens: &[&str],
    ) -> Result<Self, ParseError> {
        if tokens.len() > Self::MAX_ARGS {
            return Err(count_error(line_no, kind.name(), "at most 39 arguments", tokens.len()));
        }
        let args = tokens
            .iter()
            .map(|t| arg(line_no, kind.name(), "argument", t))
            .collect::<Result<_, _>>()?;
        Ok(Self { kind, args })
    }

    pub(super) fn write_args(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.args.iter().try_for_each(|a| write!(f, " {a}"))
    }
}
