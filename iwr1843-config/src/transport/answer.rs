//! What the radar's CLI says back to one line.

use crate::Firmware;

/// The verdict of one answer.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// `Done`: the command was applied.
    Done,
    /// `Ignored: …` (then `Done`): the command had nothing to do, e.g. "Sensor is already stopped".
    Ignored(String),
    /// `Skipped`: the line was a `%` comment.
    Skipped,
    /// `Error n`: the handler refused the command.
    Error {
        /// The number printed.
        code: i32,
        /// TI's meaning of the code for this firmware, when known.
        meaning: Option<&'static str>,
    },
    /// `'…' is not recognized as a CLI command` (SDK demo).
    NotRecognized(String),
    /// A prompt came back with none of the above.
    NoVerdict,
}

/// One answer: its verdict and every line printed besides the echo and the prompt (`Debug: …`,
/// `Error: …` text, the verdict line itself).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Answer {
    /// The verdict.
    pub verdict: Verdict,
    /// The lines printed, without the echoed command.
    pub lines: Vec<String>,
}

impl Answer {
    /// Reads the lines printed for `sent` (between sending it and the next prompt).
    pub(crate) fn from_text(sent: &str, text: &str, firmware: Firmware) -> Self {
        let mut lines: Vec<String> = text
            .split(['\r', '\n'])
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .map(str::to_owned)
            .collect();
        // Drop start-up noise and the echo: everything up to the last copy of what was sent.
        if let Some(echo) = lines.iter().rposition(|l| l == sent.trim()) {
            lines.drain(..=echo);
        }
        let mut verdict = Verdict::NoVerdict;
        for line in &lines {
            let next = if line == "Done" {
                Verdict::Done
            } else if line == "Skipped" {
                Verdict::Skipped
            } else if let Some(reason) = line.strip_prefix("Ignored:") {
                Verdict::Ignored(reason.trim().to_owned())
            } else if let Some(code) =
                line.strip_prefix("Error ").and_then(|c| c.trim().parse::<i32>().ok())
            {
                Verdict::Error { code, meaning: error_meaning(firmware, code) }
            } else if line.ends_with("is not recognized as a CLI command") {
                let name = line.split('\'').nth(1).unwrap_or_default();
                Verdict::NotRecognized(name.to_owned())
            } else {
                continue;
            };
            verdict = match (&verdict, next) {
                // A refusal outranks a later `Done`; `Ignored` then `Done` stays `Ignored`.
                (Verdict::Error { .. } | Verdict::NotRecognized(_), _) => verdict,
                (Verdict::Ignored(_), Verdict::Done) => verdict,
                (_, next) => next,
            };
        }
        Self { verdict, lines }
    }

    /// Whether the firmware took the command: `Done`, `Ignored`, `Skipped`, or studio_cli's
    /// `Error -54` ("already stopped") to a `sensorStop`.
    pub fn accepted(&self, command: &str, firmware: Firmware) -> bool {
        match &self.verdict {
            Verdict::Done | Verdict::Ignored(_) | Verdict::Skipped => true,
            Verdict::Error { code: -54, .. } => {
                firmware == Firmware::StudioCli && command == "sensorStop"
            }
            _ => false,
        }
    }

    /// Free-text detail the firmware printed, such as the demo's `Error: chirpThreshold must be 1…`.
    pub fn detail(&self) -> Option<&str> {
        self.lines.iter().find_map(|l| l.strip_prefix("Error:")).map(str::trim)
    }
}

impl std::fmt::Display for Answer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.verdict {
            Verdict::Done => f.write_str("Done")?,
            Verdict::Ignored(reason) => write!(f, "Ignored: {reason}")?,
            Verdict::Skipped => f.write_str("Skipped")?,
            Verdict::Error { code, meaning: Some(m) } => write!(f, "Error {code} ({m})")?,
            Verdict::Error { code, meaning: None } => write!(f, "Error {code}")?,
            Verdict::NotRecognized(name) => {
                write!(f, "'{name}' is not recognized as a CLI command")?
            }
            Verdict::NoVerdict => f.write_str("no verdict")?,
        }
        if let Some(detail) = self.detail() {
            write!(f, ": {detail}")?;
        }
        Ok(())
    }
}

/// TI's meaning of an `Error n` code (`raw-capture-firmware.md` §1.6, `dca1000-iwr1843-protocols.md`
/// §C.2).
pub fn error_meaning(firmware: Firmware, code: i32) -> Option<&'static str> {
    let studio = match code {
        -50 => Some("unknown command"),
        -51 => Some("wrong number of arguments"),
        -52 => Some("invalid parameter"),
        -53 => Some("sensorStart reconfiguration is not supported"),
        -54 => Some("sensor already started or already stopped"),
        -55 => Some("LVDS software session or HSI header requested"),
        -56 => Some("execution timeout"),
        -57 => Some("datapath configuration error"),
        -58 => Some("command not allowed while the sensor runs"),
        _ => None,
    };
    let common = match code {
        -40111 => Some("not enough L3 memory for the radar cube"),
        -40112 => Some("not enough L3 memory for the detection matrix"),
        -3109 => Some("mmWave chirp configuration error (TX enable invalid)"),
        -18..=-1 => Some("mmWaveLink host error"),
        79 => Some("frame period invalid"),
        80 => Some("frame ON time exceeds the frame period"),
        _ => None,
    };
    match firmware {
        Firmware::StudioCli => studio.or(common),
        Firmware::Demo => common,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn done_after_echo_is_done() {
        let a = Answer::from_text("flushCfg", "flushCfg\nDone\n\r", Firmware::Demo);
        assert_eq!(a.verdict, Verdict::Done);
        assert_eq!(a.lines, ["Done"]);
    }

    #[test]
    fn start_up_garbage_before_the_echo_is_dropped() {
        let a = Answer::from_text(
            "sensorStop",
            "\u{fffd}?\u{fffd}'junk' is not recognized as a CLI command\r\nsensorStop\nDone\n\r",
            Firmware::Demo,
        );
        assert_eq!(a.verdict, Verdict::Done);
    }

    #[test]
    fn ignored_then_done_is_ignored_and_accepted() {
        let a = Answer::from_text(
            "sensorStop",
            "sensorStop\nIgnored: Sensor is already stopped\n\rDone\n\r",
            Firmware::Demo,
        );
        assert_eq!(a.verdict, Verdict::Ignored("Sensor is already stopped".into()));
        assert!(a.accepted("sensorStop", Firmware::Demo));
    }

    #[test]
    fn error_code_carries_ti_meaning_and_text_detail() {
        let a = Answer::from_text(
            "adcbufCfg -1 0 1 1 2",
            "adcbufCfg -1 0 1 1 2\nError: chirpThreshold must be 1\n\rError -1\n\r",
            Firmware::Demo,
        );
        assert_eq!(a.verdict, Verdict::Error { code: -1, meaning: Some("mmWaveLink host error") });
        assert_eq!(a.detail(), Some("chirpThreshold must be 1"));
        assert!(!a.accepted("adcbufCfg", Firmware::Demo));
        let a = Answer::from_text("cfarCfg", "cfarCfg\nError -50\n", Firmware::StudioCli);
        assert_eq!(a.to_string(), "Error -50 (unknown command)");
    }

    #[test]
    fn not_recognized_names_the_command() {
        let a = Answer::from_text(
            "ldoBypass 0 0 0",
            "ldoBypass 0 0 0\n'ldoBypass' is not recognized as a CLI command\n\r",
            Firmware::Demo,
        );
        assert_eq!(a.verdict, Verdict::NotRecognized("ldoBypass".into()));
    }

    #[test]
    fn studio_cli_error_54_on_sensor_stop_is_accepted_but_not_elsewhere() {
        let a = Answer::from_text("sensorStop", "sensorStop\nError -54\n", Firmware::StudioCli);
        assert!(a.accepted("sensorStop", Firmware::StudioCli));
        assert!(!a.accepted("sensorStart", Firmware::StudioCli));
        assert!(!a.accepted("sensorStop", Firmware::Demo));
    }

    #[test]
    fn comment_is_skipped() {
        assert_eq!(
            Answer::from_text("% hi", "% hi\nSkipped\n\r", Firmware::Demo).verdict,
            Verdict::Skipped
        );
    }
}
