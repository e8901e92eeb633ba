//! Rules across commands and the IWR1843's limits, plus the limits of each firmware.

use crate::{CfgFile, CliCommand, Firmware, model::Model};

pub(crate) mod chip;
mod demo;

pub use demo::{L3_CAPACITY_BYTES, L3Budget, l3_budget};

/// One broken rule: the command and line it concerns and the limit, with the numbers.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Violation {
    /// The line of the command at fault, `None` for a command that is missing.
    #[serde(rename = "line")]
    pub line_no: Option<usize>,
    /// The command at fault (or missing).
    pub command: &'static str,
    /// What is wrong, with the limit.
    pub message: String,
}

impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.line_no {
            Some(line_no) => write!(f, "line {line_no}: {}: {}", self.command, self.message),
            None => write!(f, "{}: {}", self.command, self.message),
        }
    }
}

/// Collects violations.
#[derive(Debug, Default)]
pub(crate) struct Report {
    pub(crate) violations: Vec<Violation>,
}

impl Report {
    pub(crate) fn at(&mut self, line_no: usize, command: &'static str, message: impl Into<String>) {
        self.violations.push(Violation {
            line_no: Some(line_no),
            command,
            message: message.into(),
        });
    }

    pub(crate) fn missing(&mut self, command: &'static str, message: impl Into<String>) {
        self.violations.push(Violation { line_no: None, command, message: message.into() });
    }
}

/// Checks `cfg` against the IWR1843's limits and those of `firmware`; an empty list means it can be
/// sent.
///
/// Chip rules apply to both firmwares: RF band 76–81 GHz over the whole ramp (with TI's rounding of
/// the ramp end time, 10 ns, as tolerance), slope, IF bandwidth, ADC rate, ADC window inside the ramp,
/// chirp RAM and profile references, TX masks against `channelCfg`, loops, frames and frame period,
/// LVDS bytes per chirp against the two-lane budget, `lvdsStreamCfg` streaming ADC data. The demo adds
/// its L3 budget ([`l3_budget`]), its mandatory commands, `chirpThreshold` 1 and sample swap 1;
/// studio_cli adds its refusals (`Error -50` for the demo's processing commands, `-55` for an LVDS
/// header or software session).
///
/// # Examples
///
/// ```
/// use iwr1843_config::{CfgFile, Firmware, validate};
/// let cfg = CfgFile::parse(
///     "dfeDataOutputMode 1\nchannelCfg 15 7 0\nadcCfg 2 1\nadcbufCfg -1 0 1 1 1\n\
///      profileCfg 0 77 7 6 65 0 0 60.012 1 256 4400 0 0 30\nchirpCfg 0 0 0 0 0 0 0 1\n\
///      chirpCfg 1 1 0 0 0 0 0 4\nchirpCfg 2 2 0 0 0 0 0 2\nframeCfg 0 2 182 0 100 1 0\n\
///      lvdsStreamCfg -1 0 1 0\n",
/// )?;
/// assert!(validate(&cfg, Firmware::StudioCli).is_empty());
/// assert!(validate(&cfg, Firmware::Demo).iter().any(|v| v.message.contains("2,236,416 B")));
/// # Ok::<(), iwr1843_config::ParseError>(())
/// ```
pub fn validate(cfg: &CfgFile, firmware: Firmware) -> Vec<Violation> {
    let model = Model::of(cfg);
    let mut report = Report::default();
    for cmd in cfg.commands() {
        if !firmware.accepts(cmd.value.name()) {
            let why = match firmware {
                Firmware::StudioCli => {
                    "studio_cli does not implement it (it answers Error -50); leave it out"
                }
                Firmware::Demo => {
                    "the SDK demo does not know it (\"not recognized as a CLI command\")"
                }
            };
            report.at(cmd.line_no, cmd.value.name(), why);
        }
        if let (Firmware::StudioCli, CliCommand::SensorStart(s)) = (firmware, cmd.value)
            && s.reconfig.as_ref().is_some_and(|r| r.value() != 0)
        {
            report.at(
                cmd.line_no,
                "sensorStart",
                "studio_cli does not support sensorStart 1 (Error -53)",
            );
        }
    }
    chip::check(&model, firmware, &mut report);
    if firmware == Firmware::Demo {
        demo::check(cfg, &model, &mut report);
    }
    report.violations
}

/// Writes a byte count with thousands separators (`2236416` → `2,236,416`).
pub(crate) fn thousands(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (idx, ch) in digits.chars().enumerate() {
        if idx > 0 && (digits.len() - idx).is_multiple_of(3) {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

#[cfg(test)]
mod tests;
