//! The IWR1843 on a real serial port: opening, port discovery, firmware detection, and
//! [`RadarControl`].

use std::time::Duration;

use radar_hal::{FrameLayout, RadarConfig, RadarControl};
use serialport::{SerialPortType, TTYPort};

use crate::{
    Answer, CfgFile, CliCommand, CliTransport, Error, Firmware, Spanned, TransportError, Verdict,
    from_radar_config, validate,
};

/// How long one read of the port may block; the transport checks its deadlines this often.
const READ_POLL: Duration = Duration::from_millis(20);
/// How long a command may take to answer on real hardware.
const DEFAULT_TIMEOUT: Duration = Duration::from_secs(2);
/// How long `sensorStart` may take (boot calibration).
const START_TIMEOUT: Duration = Duration::from_secs(10);

/// A serial port as discovery sees it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortCandidate {
    /// The device path (`/dev/ttyACM0`).
    pub path: String,
    /// Its USB description: the interface name where the system reports it ("XDS110 Class
    /// Application/User UART"), else manufacturer and product.
    pub description: String,
}

impl std::fmt::Display for PortCandidate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.description.is_empty() {
            f.write_str(&self.path)
        } else {
            write!(f, "{} ({})", self.path, self.description)
        }
    }
}

/// Every serial port the system lists, with its USB description.
///
/// # Errors
///
/// When the system's port list cannot be read.
pub fn list_ports() -> Result<Vec<PortCandidate>, serialport::Error> {
    let mut ports: Vec<PortCandidate> = serialport::available_ports()?
        .into_iter()
        .map(|p| {
            let mut description = match &p.port_type {
                SerialPortType::UsbPort(usb) => {
                    [usb.manufacturer.as_deref(), usb.product.as_deref()]
                        .into_iter()
                        .flatten()
                        .collect::<Vec<_>>()
                        .join(" ")
                }
                _ => String::new(),
            };
            // Without libudev, serialport does not report the USB interface name; Linux has it in sysfs.
            let name = p.port_name.rsplit('/').next().unwrap_or_default();
            if let Ok(interface) =
                std::fs::read_to_string(format!("/sys/class/tty/{name}/device/interface"))
            {
                description = format!("{} {description}", interface.trim()).trim().to_owned();
            }
            PortCandidate { path: p.port_name, description }
        })
        .collect();
    ports.sort_by(|a, b| a.path.cmp(&b.path));
    Ok(ports)
}

/// Picks the IWR1843BOOST's CLI port from `ports`: the XDS110 "Application/User UART" interface,
/// else (when interface names are unknown) the first XDS110 port, which is the CLI on every board
/// seen; the AOP EVM's CP2105 "Enhanced" port likewise.
///
/// # Errors
///
/// [`Error::NoPort`] listing every port seen.
pub fn find_cli_port(ports: &[PortCandidate]) -> Result<&PortCandidate, Error> {
    let has = |p: &PortCandidate, s: &str| {
        p.description.to_ascii_lowercase().contains(&s.to_ascii_lowercase())
    };
    ports
        .iter()
        .find(|p| has(p, "Application/User UART"))
        .or_else(|| ports.iter().find(|p| has(p, "XDS110") && !has(p, "Auxiliary")))
        .or_else(|| ports.iter().find(|p| has(p, "CP2105") && has(p, "Enhanced")))
        .ok_or_else(|| Error::NoPort { seen: ports.iter().map(ToString::to_string).collect() })
}

fn open_port(path: &str, baud: u32) -> Result<TTYPort, Error> {
    serialport::new(path, baud)
        .data_bits(serialport::DataBits::Eight)
        .parity(serialport::Parity::None)
        .stop_bits(serialport::StopBits::One)
        .flow_control(serialport::FlowControl::None)
        .timeout(READ_POLL)
        .open_native()
        .map_err(|source| Error::Port { path: path.to_owned(), source })
}

/// Finds which firmware listens on `path`: a prompt at 921,600 baud that answers `Error -50` to
/// `queryDemoStatus` is studio_cli; a prompt at 115,200 baud is the SDK demo
/// (`raw-capture-firmware.md` §1.2 "Telling the two firmwares apart").
///
/// # Errors
///
/// [`Error::Port`] when the port cannot be opened, [`Error::NoFirmware`] when neither baud rate
/// yields a prompt.
pub fn detect_firmware(path: &str) -> Result<Firmware, Error> {
    detect_firmware_with(path, Duration::from_millis(500))
}

/// As [`detect_firmware`], waiting `timeout` for each prompt (two tries per baud rate).
///
/// # Errors
///
/// As [`detect_firmware`].
pub fn detect_firmware_with(path: &str, timeout: Duration) -> Result<Firmware, Error> {
    for (baud, assumed) in [(921_600, Firmware::StudioCli), (115_200, Firmware::Demo)] {
        let port = open_port(path, baud)?;
        let mut cli = CliTransport::new(port, assumed).with_timeout(timeout);
        if cli.sync_with_attempts(2).is_err() {
            tracing::debug!(baud, path, "no prompt");
            continue;
        }
        let answer = cli.send_line("queryDemoStatus")?;
        let firmware = match answer.verdict {
            Verdict::Error { code: -50, .. } => Firmware::StudioCli,
            _ => Firmware::Demo,
        };
        tracing::info!(%firmware, baud, path, "firmware detected");
        return Ok(firmware);
    }
    Err(Error::NoFirmware { path: path.to_owned() })
}

/// An IWR1843 controlled over its CLI UART.
///
/// Every configuration is validated for the firmware before anything is sent. `configure` sends
/// `sensorStop` first; a failed configuration and `Drop` of a started radar send `sensorStop` too.
///
/// # Examples
///
/// ```no_run
/// use iwr1843_config::{Firmware, Iwr1843};
/// use radar_hal::RadarControl as _;
/// let mut radar = Iwr1843::open("/dev/ttyACM0", Firmware::Demo)?;
/// let mut config = radar_hal::RadarConfig::radartrack();
/// config.loops_per_frame = 64; // what the demo's L3 can hold with 3 TX
/// radar.configure(&config)?;
/// radar.start()?;
/// radar.stop()?;
/// # Ok::<(), radar_hal::Error>(())
/// ```
#[derive(Debug)]
pub struct Iwr1843 {
    cli: CliTransport<TTYPort>,
    path: String,
    started: bool,
}

impl Iwr1843 {
    /// Opens `path` at `firmware`'s baud rate, 8N1, and waits for the prompt.
    ///
    /// # Errors
    ///
    /// [`Error::Port`] when the port is missing or busy, a transport error when no prompt comes.
    pub fn open(path: &str, firmware: Firmware) -> Result<Self, Error> {
        Self::open_with(path, firmware, firmware.cli_baud(), DEFAULT_TIMEOUT)
    }

    /// Opens `path` at `baud` (8N1) for `firmware`, waiting `timeout` for each prompt (10 s at
    /// least for `sensorStart`).
    ///
    /// # Errors
    ///
    /// As [`open`](Self::open).
    pub fn open_with(
        path: &str,
        firmware: Firmware,
        baud: u32,
        timeout: Duration,
    ) -> Result<Self, Error> {
        let mut cli = CliTransport::new(open_port(path, baud)?, firmware);
        cli.set_timeouts(timeout, timeout.max(START_TIMEOUT));
        cli.sync()?;
        Ok(Self { cli, path: path.to_owned(), started: false })
    }

    /// Detects the firmware on `path` (see [`detect_firmware`]), then opens it.
    ///
    /// # Errors
    ///
    /// As [`detect_firmware`] and [`open`](Self::open).
    pub fn open_detected(path: &str) -> Result<Self, Error> {
        let firmware = detect_firmware(path)?;
        Self::open(path, firmware)
    }

    /// Finds the CLI port by its USB description and opens it.
    ///
    /// # Errors
    ///
    /// [`Error::NoPort`] listing the ports seen, else as [`open`](Self::open).
    pub fn discover(firmware: Firmware) -> Result<Self, Error> {
        let ports =
            list_ports().map_err(|source| Error::Port { path: "<port list>".into(), source })?;
        let port = find_cli_port(&ports)?;
        Self::open(&port.path, firmware)
    }

    /// The firmware spoken to.
    pub fn firmware(&self) -> Firmware {
        self.cli.firmware()
    }

    /// The port's path.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// Closes the port and leaves a started sensor running, as a configuration tool wants; dropping an
    /// `Iwr1843` otherwise sends `sensorStop`.
    pub fn leave_running(mut self) {
        self.started = false;
    }

    /// The CLI transport, for single commands.
    pub fn transport(&mut self) -> &mut CliTransport<TTYPort> {
        &mut self.cli
    }

    /// Validates `cfg` for the firmware, then sends it line by line (with a `sensorStop` first if the
    /// file does not start with one), calling `on_answer` for each command. Stops at the first
    /// refusal and leaves the sensor stopped.
    ///
    /// # Errors
    ///
    /// [`Error::Invalid`] (nothing sent), or [`TransportError::Refused`] naming the line and command.
    pub fn send_cfg(
        &mut self,
        cfg: &CfgFile,
        on_answer: impl FnMut(Spanned<&CliCommand>, &Answer),
    ) -> Result<(), Error> {
        let violations = validate(cfg, self.firmware());
        if !violations.is_empty() {
            return Err(Error::Invalid { firmware: self.firmware(), violations });
        }
        self.send_cfg_unchecked(cfg, on_answer)
    }

    /// As [`send_cfg`](Self::send_cfg) without validating first (for partial files).
    ///
    /// # Errors
    ///
    /// As [`send_cfg`](Self::send_cfg), except [`Error::Invalid`].
    pub fn send_cfg_unchecked(
        &mut self,
        cfg: &CfgFile,
        on_answer: impl FnMut(Spanned<&CliCommand>, &Answer),
    ) -> Result<(), Error> {
        if !matches!(cfg.commands().next().map(|c| c.value), Some(CliCommand::SensorStop(_))) {
            self.cli.stop_sensor()?;
        }
        let starts = cfg.commands().any(|c| matches!(c.value, CliCommand::SensorStart(_)));
        match self.cli.send_cfg(cfg, on_answer) {
            Ok(()) => {
                self.started = starts;
                Ok(())
            }
            Err(err) => {
                if matches!(err, TransportError::Refused { .. })
                    && let Err(stop_err) = self.cli.stop_sensor()
                {
                    tracing::warn!(error = %stop_err, "sensorStop after a refused command failed");
                }
                self.started = false;
                Err(err.into())
            }
        }
    }
}

impl RadarControl for Iwr1843 {
    fn configure(&mut self, config: &RadarConfig) -> Result<FrameLayout, radar_hal::Error> {
        config.check()?;
        let mut cfg = from_radar_config(config, self.firmware()).map_err(Error::from)?;
        // `start` sends sensorStart; configuring alone leaves the sensor stopped.
        cfg.lines.retain(|l| !matches!(l.command(), Some(CliCommand::SensorStart(_))));
        self.send_cfg(&cfg, |cmd, answer| tracing::debug!(line = cmd.line_no, command = %cmd.value, %answer, "configured"))?;
        Ok(config.layout())
    }

    fn start(&mut self) -> Result<(), radar_hal::Error> {
        let answer = self.cli.send_line("sensorStart")?;
        if !answer.accepted("sensorStart", self.firmware()) {
            return Err(TransportError::Refused {
                line_no: 0,
                command: "sensorStart".into(),
                answer,
            }
            .into());
        }
        self.started = true;
        Ok(())
    }

    fn stop(&mut self) -> Result<(), radar_hal::Error> {
        self.cli.stop_sensor()?;
        self.started = false;
        Ok(())
    }
}

impl Drop for Iwr1843 {
    fn drop(&mut self) {
        if self.started
            && let Err(err) = self.cli.stop_sensor()
        {
            tracing::warn!(error = %err, path = self.path, "sensorStop on drop failed");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn port(path: &str, description: &str) -> PortCandidate {
        PortCandidate { path: path.into(), description: description.into() }
    }

    #[test]
    fn picks_the_application_user_uart_over_the_auxiliary_port() {
        let ports = [
            port("/dev/ttyACM0", "XDS110 Class Auxiliary Data Port Texas Instruments XDS110"),
            port("/dev/ttyACM1", "XDS110 Class Application/User UART Texas Instruments XDS110"),
        ];
        assert_eq!(find_cli_port(&ports).unwrap().path, "/dev/ttyACM1");
    }

    #[test]
    fn falls_back_to_the_first_xds110_port_without_interface_names() {
        let ports = [
            port("/dev/ttyS0", ""),
            port("/dev/ttyACM0", "Texas Instruments XDS110 (03.00.00.25)"),
            port("/dev/ttyACM1", "Texas Instruments XDS110 (03.00.00.25)"),
        ];
        assert_eq!(find_cli_port(&ports).unwrap().path, "/dev/ttyACM0");
    }

    #[test]
    fn no_match_lists_every_port_seen() {
        let ports = [port("/dev/ttyS0", ""), port("/dev/ttyUSB0", "FTDI FT232R")];
        let err = find_cli_port(&ports).unwrap_err();
        assert_eq!(
            err.to_string(),
            "no IWR1843 CLI port found (looked for an XDS110 \"Application/User UART\"); ports seen: /dev/ttyS0, /dev/ttyUSB0 (FTDI FT232R)"
        );
        let err = find_cli_port(&[]).unwrap_err();
        assert!(err.to_string().ends_with("ports seen: none"));
    }
}
