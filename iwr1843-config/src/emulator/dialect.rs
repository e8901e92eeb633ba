//! How each firmware answers a line: the state machine behind [`CliEmulator`](super::CliEmulator).

use std::collections::HashMap;

use crate::{CfgFile, CliCommand, Firmware, ParseError, l3_budget};

/// What the emulated firmware does with one line.
#[derive(Debug, PartialEq, Eq)]
pub(super) enum Reply {
    /// Print these lines, then the prompt.
    Lines(Vec<String>),
    /// Print these lines, then never answer again (the demo's hang on an over-budget cube).
    Hang(Vec<String>),
}

/// The firmware's state between lines.
#[derive(Debug)]
pub(super) struct FirmwareState {
    pub(super) firmware: Firmware,
    pub(super) errors: HashMap<String, i32>,
    started: bool,
    dfe_mode: Option<u8>,
    /// The configuration lines received so far, as the demo would store them.
    stored: Vec<String>,
}

impl FirmwareState {
    pub(super) fn new(firmware: Firmware, errors: HashMap<String, i32>) -> Self {
        Self { firmware, errors, started: false, dfe_mode: None, stored: Vec::new() }
    }

    pub(super) fn answer(&mut self, line: &str) -> Reply {
        let line = line.trim();
        if line.is_empty() {
            return Reply::Lines(Vec::new());
        }
        if line.starts_with('%') {
            return Reply::Lines(vec!["Skipped".into()]);
        }
        let name = line.split_ascii_whitespace().next().unwrap_or_default();
        let parsed = line.parse::<CliCommand>();
        match self.firmware {
            Firmware::Demo => self.demo(name, line, parsed),
            Firmware::StudioCli => self.studio(name, line, parsed),
        }
    }

    fn demo(&mut self, name: &str, line: &str, parsed: Result<CliCommand, ParseError>) -> Reply {
        let lines = |v: &[&str]| Reply::Lines(v.iter().map(|s| (*s).to_owned()).collect());
        let cmd = match parsed {
            Err(ParseError::UnknownCommand { .. }) => {
                return Reply::Lines(vec![format!("'{name}' is not recognized as a CLI command")]);
            }
            Err(_) => return lines(&["Error: Invalid usage of the CLI command", "Error -1"]),
            Ok(cmd) if !self.firmware.accepts(cmd.name()) => {
                return Reply::Lines(vec![format!("'{name}' is not recognized as a CLI command")]);
            }
            Ok(cmd) => cmd,
        };
        if let Some(code) = self.errors.get(name) {
            return Reply::Lines(vec![format!("Error {code}")]);
        }
        match &cmd {
            CliCommand::SensorStop(_) if !self.started => {
                lines(&["Ignored: Sensor is already stopped", "Done"])
            }
            CliCommand::SensorStop(_) => {
                self.started = false;
                lines(&["Done"])
            }
            CliCommand::SensorStart(_) if self.started => {
                lines(&["Ignored: Sensor is already started", "Done"])
            }
            CliCommand::SensorStart(_) => self.demo_start(),
            CliCommand::FlushCfg(_) => {
                self.stored.clear();
                lines(&["Done"])
            }
            CliCommand::AdcbufCfg(b) if b.chirp_threshold.value() != 1 => {
                lines(&["Error: chirpThreshold must be 1 in this demo", "Error -1"])
            }
            CliCommand::Version(_) => lines(&[
                "Platform                : xWR18xx",
                "mmWave SDK Version      : 03.05.00.04",
                "Done",
            ]),
            CliCommand::QueryDemoStatus(_) => Reply::Lines(vec![
                format!("Sensor State: {}", u8::from(self.started)),
                "Done".into(),
            ]),
            _ if self.started && !matches!(cmd, CliCommand::Help(_)) => {
                lines(&["Ignored: This command is not allowed after sensor has started", "Done"])
            }
            _ => {
                self.stored.push(line.to_owned());
                lines(&["Done"])
            }
        }
    }

    /// The demo's `sensorStart`: calibration status, then `Done`, or silence forever when the
    /// radar cube does not fit L3 (the DSS asserts; `raw-capture-firmware.md` §4.4).
    fn demo_start(&mut self) -> Reply {
        let status = "Debug: Init Calibration Status = 0x1ffe".to_owned();
        let cfg = CfgFile::parse(&(self.stored.join("\n") + "\n")).ok();
        if cfg.as_ref().and_then(l3_budget).is_some_and(|b| !b.fits()) {
            return Reply::Hang(vec![status]);
        }
        self.started = true;
        Reply::Lines(vec![status, "Done".into()])
    }

    fn studio(&mut self, name: &str, line: &str, parsed: Result<CliCommand, ParseError>) -> Reply {
        let error = |code: i32| Reply::Lines(vec![format!("Error {code}")]);
        let cmd = match parsed {
            Err(ParseError::UnknownCommand { .. }) => return error(-50),
            Err(ParseError::WrongArgCount { .. }) => return error(-51),
            Err(_) => return error(-52),
            Ok(cmd) if !self.firmware.accepts(cmd.name()) => return error(-50),
            Ok(cmd) => cmd,
        };
        if let Some(&code) = self.errors.get(name) {
            return error(code);
        }
        let done = Reply::Lines(vec!["Done".into()]);
        match &cmd {
            CliCommand::SensorStop(_) if !self.started => error(-54),
            CliCommand::SensorStop(_) => {
                self.started = false;
                done
            }
            CliCommand::SensorStart(s) if s.reconfig.as_ref().is_some_and(|r| r.value() != 0) => {
                error(-53)
            }
            CliCommand::SensorStart(_) if self.started => error(-54),
            CliCommand::SensorStart(_) => {
                self.started = true;
                done
            }
            CliCommand::DfeDataOutputMode(d) => {
                self.dfe_mode = Some(d.mode.value());
                done
            }
            CliCommand::ProfileCfg(_) | CliCommand::ChirpCfg(_)
                if !matches!(self.dfe_mode, Some(1 | 3)) =>
            {
                error(-52)
            }
            CliCommand::FrameCfg(_) if self.dfe_mode != Some(1) => error(-52),
            CliCommand::AdcbufCfg(b)
                if b.chirp_threshold.value() != 1 || b.adc_output_fmt.value() != 0 =>
            {
                error(-52)
            }
            CliCommand::LvdsStreamCfg(l)
                if l.enable_header.value() != 0 || l.enable_sw.value() != 0 =>
            {
                error(-55)
            }
            CliCommand::LdoBypass(_) if self.started => error(-58),
            _ => {
                tracing::trace!(line, "studio_cli applied");
                done
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::RADARTRACK_CFG;

    fn say(fw: &mut FirmwareState, line: &str) -> Reply {
        fw.answer(line)
    }

    fn lines(v: &[&str]) -> Reply {
        Reply::Lines(v.iter().map(|s| (*s).to_owned()).collect())
    }

    #[test]
    fn demo_ignores_a_stop_of_a_stopped_sensor_and_does_not_know_studio_commands() {
        let mut fw = FirmwareState::new(Firmware::Demo, HashMap::new());
        assert_eq!(
            say(&mut fw, "sensorStop"),
            lines(&["Ignored: Sensor is already stopped", "Done"])
        );
        assert_eq!(
            say(&mut fw, "ldoBypass 0 0 0"),
            lines(&["'ldoBypass' is not recognized as a CLI command"])
        );
        assert_eq!(say(&mut fw, "% comment"), lines(&["Skipped"]));
    }

    #[test]
    fn demo_hangs_after_calibration_status_on_an_over_budget_cube() {
        let mut fw = FirmwareState::new(Firmware::Demo, HashMap::new());
        for line in RADARTRACK_CFG.lines().filter(|l| *l != "sensorStart") {
            assert!(matches!(say(&mut fw, line), Reply::Lines(_)), "{line}");
        }
        assert_eq!(
            say(&mut fw, "sensorStart"),
            Reply::Hang(vec!["Debug: Init Calibration Status = 0x1ffe".into()])
        );
    }

    #[test]
    fn studio_cli_dialect_codes() {
        let mut fw = FirmwareState::new(Firmware::StudioCli, HashMap::new());
        assert_eq!(say(&mut fw, "sensorStop"), lines(&["Error -54"]));
        assert_eq!(say(&mut fw, "cfarCfg -1 0 2 8 4 3 0 15 1"), lines(&["Error -50"]));
        assert_eq!(
            say(&mut fw, "profileCfg 0 77 7 6 65 0 0 60.012 1 256 4400 0 0 30"),
            lines(&["Error -52"])
        );
        assert_eq!(say(&mut fw, "lvdsStreamCfg -1 1 1 0"), lines(&["Error -55"]));
        assert_eq!(say(&mut fw, "channelCfg 15 7"), lines(&["Error -51"]));
        assert_eq!(say(&mut fw, "sensorStart"), lines(&["Done"]));
        assert_eq!(say(&mut fw, "sensorStart"), lines(&["Error -54"]));
    }

    #[test]
    fn chosen_command_answers_the_chosen_error() {
        let mut fw =
            FirmwareState::new(Firmware::Demo, HashMap::from([("frameCfg".to_owned(), -3109)]));
        assert_eq!(say(&mut fw, "frameCfg 0 2 182 0 100 1 0"), lines(&["Error -3109"]));
    }
}
