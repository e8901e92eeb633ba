//! The crate's error, and its mapping to [`radar_hal::ErrorKind`].

use radar_hal::ErrorKind;

use crate::{ConvertError, Firmware, ParseError, ProfileError, TransportError, Violation};

/// Anything that can go wrong between a `.cfg` and a configured radar.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file cannot be read.
    #[error("cannot read {what} ({source}): {}", path.display())]
    Read {
        /// What the file was meant to be (".cfg file", "profile").
        what: &'static str,
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A file far larger than any configuration.
    #[error("{what} is {bytes} bytes, expected at most {max_bytes}: {}", path.display())]
    TooLarge {
        /// What the file was meant to be.
        what: &'static str,
        /// The file.
        path: std::path::PathBuf,
        /// Its size.
        bytes: u64,
        /// The limit.
        max_bytes: u64,
    },
    /// The `.cfg` text is malformed.
    #[error(transparent)]
    Parse(#[from] ParseError),
    /// The configuration breaks limits of the chip or firmware; nothing was sent.
    #[error("the configuration breaks {} limit(s) of the {firmware} firmware, nothing was sent: {}", violations.len(), violations.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    Invalid {
        /// The firmware checked against.
        firmware: Firmware,
        /// Every limit broken.
        violations: Vec<Violation>,
    },
    /// A configuration has no `.cfg` or [`RadarConfig`](radar_hal::RadarConfig) spelling.
    #[error(transparent)]
    Convert(#[from] ConvertError),
    /// A profile's wishes cannot be met.
    #[error(transparent)]
    Profile(#[from] ProfileError),
    /// The CLI link failed or the radar refused a command.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The serial port cannot be opened (missing, busy, no permission).
    #[error("cannot open the radar's CLI port {path}: {source}")]
    Port {
        /// The port.
        path: String,
        /// Why.
        #[source]
        source: serialport::Error,
    },
    /// No port looks like an IWR1843BOOST's CLI.
    #[error("no IWR1843 CLI port found (looked for an XDS110 \"Application/User UART\"); ports seen: {}", if seen.is_empty() { "none".to_owned() } else { seen.join(", ") })]
    NoPort {
        /// Each port seen, with its USB description.
        seen: Vec<String>,
    },
    /// Neither firmware answered.
    #[error("no radar firmware answered at 921600 (studio_cli) or 115200 (SDK demo) baud: {path}")]
    NoFirmware {
        /// The port.
        path: String,
    },
}

impl From<TransportError> for radar_hal::Error {
    fn from(err: TransportError) -> Self {
        let kind = match &err {
            TransportError::Timeout { .. } => ErrorKind::Timeout,
            TransportError::Disconnected { .. } => ErrorKind::Disconnected,
            TransportError::Refused { .. } | TransportError::LineTooLong { .. } => {
                ErrorKind::InvalidConfig
            }
            TransportError::Io { .. } => ErrorKind::Io,
        };
        Self::with_source(kind, "radar CLI", err)
    }
}

impl From<Error> for radar_hal::Error {
    fn from(err: Error) -> Self {
        let err = match err {
            Error::Transport(t) => return t.into(),
            other => other,
        };
        let kind = match &err {
            Error::Transport(_) => ErrorKind::Other,
            Error::Parse(_) | Error::Invalid { .. } | Error::Convert(_) | Error::Profile(_) => {
                ErrorKind::InvalidConfig
            }
            Error::Port { source, .. } => match source.kind() {
                serialport::ErrorKind::NoDevice => ErrorKind::Disconnected,
                serialport::ErrorKind::InvalidInput => ErrorKind::InvalidConfig,
                _ => ErrorKind::Io,
            },
            Error::NoPort { .. } => ErrorKind::Disconnected,
            Error::Read { .. } => ErrorKind::Io,
            Error::TooLarge { .. } => ErrorKind::InvalidConfig,
            Error::NoFirmware { .. } => ErrorKind::Timeout,
        };
        Self::with_source(kind, "iwr1843", err)
    }
}

macro_rules! invalid_config {
    ($($ty:ty => $what:literal),*) => {$(
        impl From<$ty> for radar_hal::Error {
            fn from(err: $ty) -> Self {
                Self::with_source(ErrorKind::InvalidConfig, $what, err)
            }
        }
    )*};
}
invalid_config!(ParseError => "radar .cfg", ConvertError => "radar configuration", ProfileError => "radar profile");

/// The largest configuration file read: TI's files are a few kB.
pub(crate) const MAX_FILE_BYTES: u64 = 1 << 20;

/// Reads a small text file, refusing one larger than [`MAX_FILE_BYTES`].
pub(crate) fn read_small_file(
    what: &'static str,
    path: &std::path::Path,
) -> Result<Vec<u8>, Error> {
    use std::io::Read as _;
    let read_err = |source| Error::Read { what, path: path.to_owned(), source };
    let file = std::fs::File::open(path).map_err(read_err)?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes).map_err(read_err)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        let size = std::fs::metadata(path).map_or(bytes.len() as u64, |m| m.len());
        return Err(Error::TooLarge {
            what,
            path: path.to_owned(),
            bytes: size,
            max_bytes: MAX_FILE_BYTES,
        });
    }
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    #[test]
    fn errors_map_to_hal_kinds() {
        let timeout = Error::Transport(TransportError::Timeout {
            command: "sensorStart".into(),
            timeout: Duration::from_secs(1),
            received: String::new(),
        });
        let hal: radar_hal::Error = timeout.into();
        assert_eq!(hal.kind(), ErrorKind::Timeout);
        assert!(hal.to_string().contains("sensorStart"), "{hal}");
        let gone: radar_hal::Error =
            TransportError::Disconnected { command: "flushCfg".into() }.into();
        assert_eq!(gone.kind(), ErrorKind::Disconnected);
        let invalid: radar_hal::Error =
            Error::Invalid { firmware: Firmware::Demo, violations: vec![] }.into();
        assert_eq!(invalid.kind(), ErrorKind::InvalidConfig);
        let port: radar_hal::Error = Error::Port {
            path: "/dev/nope".into(),
            source: serialport::Error::new(serialport::ErrorKind::NoDevice, "gone"),
        }
        .into();
        assert_eq!(port.kind(), ErrorKind::Disconnected);
    }

    #[test]
    fn reading_a_missing_file_names_it_and_a_huge_one_is_refused() {
        let err =
            read_small_file(".cfg file", std::path::Path::new("/nonexistent/x.cfg")).unwrap_err();
        assert!(
            err.to_string().starts_with("cannot read .cfg file (")
                && err.to_string().ends_with(": /nonexistent/x.cfg"),
            "{err}"
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.cfg");
        std::fs::write(&path, vec![b'%'; (MAX_FILE_BYTES + 10) as usize]).unwrap();
        assert!(matches!(read_small_file(".cfg file", &path), Err(Error::TooLarge { .. })));
    }
}
