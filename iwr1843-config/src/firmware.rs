//! The two radar firmwares this crate talks to, and what belongs to each.

use std::{fmt, str::FromStr};

/// Which firmware runs on the radar: it decides the CLI dialect, the baud rate and the limits that
/// apply beyond the chip's own (`raw-capture-firmware.md` §1.2, §4).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Firmware {
    /// The mmWave SDK 3.x xWR18xx out-of-box demo: CLI at 115,200 baud, full command set, its radar
    /// cube in the 1 MiB L3 memory.
    #[default]
    Demo,
    /// TI Radar Toolbox "mmWave Studio CLI" (studio_cli): CLI at 921,600 baud, RF and LVDS commands
    /// only, no L3 radar cube.
    #[serde(alias = "raw")]
    StudioCli,
}

impl Firmware {
    /// Both firmwares.
    pub const ALL: [Self; 2] = [Self::Demo, Self::StudioCli];

    /// The CLI UART's baud rate.
    pub fn cli_baud(self) -> u32 {
        match self {
            Self::Demo => 115_200,
            Self::StudioCli => 921_600,
        }
    }

    /// The name `FromStr` accepts and `Display` prints.
    pub fn name(self) -> &'static str {
        match self {
            Self::Demo => "demo",
            Self::StudioCli => "studio-cli",
        }
    }

    /// Whether this firmware implements `command` (by name). studio_cli answers `Error -50` to the
    /// demo's processing commands; the demo does not know studio_cli's RF monitor commands.
    pub fn accepts(self, command: &str) -> bool {
        const DEMO_ONLY: &[&str] = &[
            "cfarCfg",
            "multiObjBeamForming",
            "calibDcRangeSig",
            "clutterRemoval",
            "compRangeBiasAndRxChanPhase",
            "measureRangeBiasAndRxChanPhase",
            "aoaFovCfg",
            "cfarFovCfg",
            "extendedMaxVelocity",
            "analogMonitor",
            "configDataPort",
            "queryDemoStatus",
            "calibData",
            "bpmCfg",
        ];
        const STUDIO_ONLY: &[&str] =
            &["ldoBypass", "calibConfig", "hsiClkCfg", "calibMonCfg", "monCalibReportCfg"];
        match self {
            Self::Demo => {
                !STUDIO_ONLY.contains(&command)
                    && crate::command::RfMonitorKind::from_name(command).is_none()
            }
            Self::StudioCli => !DEMO_ONLY.contains(&command),
        }
    }
}

impl fmt::Display for Firmware {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A firmware name that is none of `demo`, `studio-cli`, `raw`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown firmware `{0}`: expected demo, studio-cli or raw")]
pub struct UnknownFirmware(pub String);

impl FromStr for Firmware {
    type Err = UnknownFirmware;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "demo" | "sdk-demo" => Ok(Self::Demo),
            "studio-cli" | "studio_cli" | "raw" => Ok(Self::StudioCli),
            _ => Err(UnknownFirmware(s.to_owned())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_is_another_name_for_studio_cli() {
        assert_eq!("raw".parse::<Firmware>().unwrap(), Firmware::StudioCli);
        assert_eq!("studio-cli".parse::<Firmware>().unwrap(), Firmware::StudioCli);
        assert_eq!("demo".parse::<Firmware>().unwrap(), Firmware::Demo);
        assert!(
            "mmwave-studio".parse::<Firmware>().unwrap_err().to_string().contains("expected demo")
        );
    }

    #[test]
    fn studio_cli_refuses_the_demos_processing_commands() {
        assert!(!Firmware::StudioCli.accepts("cfarCfg"));
        assert!(Firmware::StudioCli.accepts("profileCfg"));
        assert!(Firmware::Demo.accepts("cfarCfg"));
        assert!(!Firmware::Demo.accepts("ldoBypass"));
        assert!(!Firmware::Demo.accepts("tempMonCfg"));
    }
}
