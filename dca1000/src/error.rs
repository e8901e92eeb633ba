//! The crate's error type and its mapping onto [`radar_hal::Error`].

use std::{net::SocketAddr, path::PathBuf, time::Duration};

use radar_hal::ErrorKind;

use crate::wire::CommandCode;

/// A malformed or truncated packet; the wire layer's error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum WireError {
    /// The buffer is shorter than the packet needs.
    #[error("{what} packet truncated: {len} bytes, need at least {need}")]
    Truncated {
        /// Which packet kind.
        what: &'static str,
        /// Bytes available.
        len: usize,
        /// Bytes needed.
        need: usize,
    },
    /// The first two bytes are not the 0xA55A header.
    #[error("{what} packet has header {found:#06x}, expected 0xa55a")]
    BadHeader {
        /// Which packet kind.
        what: &'static str,
        /// The header found.
        found: u16,
    },
    /// The two bytes after the payload are not the 0xEEAA footer.
    #[error("{what} packet has footer {found:#06x}, expected 0xeeaa")]
    BadFooter {
        /// Which packet kind.
        what: &'static str,
        /// The footer found.
        found: u16,
    },
    /// A payload longer than the protocol allows.
    #[error("{what} payload of {len} bytes exceeds the maximum {max}")]
    PayloadTooLong {
        /// Which packet kind.
        what: &'static str,
        /// Payload length.
        len: usize,
        /// The maximum.
        max: usize,
    },
    /// A command code this crate does not know.
    #[error("unknown command code {0:#06x}")]
    UnknownCommand(u16),
    /// A payload field with a value outside its enumeration.
    #[error("{field} has invalid value {value}")]
    BadField {
        /// Field name.
        field: &'static str,
        /// Value found.
        value: u16,
    },
}

/// Everything that can go wrong in this crate.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A malformed packet.
    #[error(transparent)]
    Wire(#[from] WireError),
    /// A local socket could not be bound.
    #[error("cannot bind UDP {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: SocketAddr,
        /// The OS error.
        source: std::io::Error,
    },
    /// A socket operation with the card failed.
    #[error("DCA1000 at {card}: {what}: {source}")]
    Io {
        /// The card's address.
        card: SocketAddr,
        /// What was being done.
        what: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// The card did not answer a command in time.
    #[error(
        "DCA1000 at {card} did not answer {command} within {timeout:?} ({attempts} attempts); \
         check the cable, the host address and that nothing else holds the config port"
    )]
    Timeout {
        /// The card's address.
        card: SocketAddr,
        /// The command sent.
        command: CommandCode,
        /// The wait per attempt.
        timeout: Duration,
        /// How many times it was sent.
        attempts: u32,
    },
    /// The card answered a command with a failure status.
    #[error("DCA1000 at {card} refused {command}: status {status:#06x}")]
    CommandFailed {
        /// The card's address.
        card: SocketAddr,
        /// The command that failed.
        command: CommandCode,
        /// The status it returned.
        status: u16,
    },
    /// A parameter is outside what the card accepts.
    #[error("invalid {what}: {message}")]
    InvalidConfig {
        /// The parameter.
        what: &'static str,
        /// Why it is invalid, with the numbers.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A file's contents do not fit its format.
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong, with the numbers.
        message: String,
    },
    /// The capture's receive thread stopped with an error.
    #[error("capture receive thread on {addr} failed: {message}")]
    Receiver {
        /// The data socket's address.
        addr: SocketAddr,
        /// What went wrong.
        message: String,
    },
    /// No frame arrived in time.
    #[error("no frame on {addr} within {timeout:?}")]
    FrameTimeout {
        /// The data socket's address.
        addr: SocketAddr,
        /// How long the caller waited.
        timeout: Duration,
    },
    /// A finite source has no more frames.
    #[error("end of stream")]
    EndOfStream,
}

impl Error {
    /// The [`radar_hal::ErrorKind`] this error maps to.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Self::Wire(_) | Self::Format { .. } => ErrorKind::DataLoss,
            Self::Bind { .. } | Self::File { .. } => ErrorKind::Io,
            Self::Io { source, .. } => match source.kind() {
                std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock => ErrorKind::Timeout,
                std::io::ErrorKind::ConnectionRefused | std::io::ErrorKind::ConnectionReset => {
                    ErrorKind::Disconnected
                }
                _ => ErrorKind::Io,
            },
            Self::Timeout { .. } | Self::FrameTimeout { .. } => ErrorKind::Timeout,
            Self::CommandFailed { .. } => ErrorKind::Other,
            Self::InvalidConfig { .. } => ErrorKind::InvalidConfig,
            Self::Receiver { .. } => ErrorKind::Disconnected,
            Self::EndOfStream => ErrorKind::EndOfStream,
        }
    }
}

impl From<Error> for radar_hal::Error {
    fn from(err: Error) -> Self {
        let kind = err.kind();
        match err {
            Error::EndOfStream => radar_hal::Error::end_of_stream(),
            other => radar_hal::Error::new(kind, other.to_string()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_map_to_hal_kinds_and_keep_their_message() {
        let card: SocketAddr = ([192, 168, 33, 180], 4096).into();
        let timeout = Error::Timeout {
            card,
            command: CommandCode::RecordStart,
            timeout: Duration::from_secs(1),
            attempts: 3,
        };
        let hal = radar_hal::Error::from(timeout);
        assert_eq!(hal.kind(), ErrorKind::Timeout);
        assert!(
            hal.to_string().contains("192.168.33.180:4096")
                && hal.to_string().contains("RECORD_START"),
            "{hal}"
        );
        assert_eq!(radar_hal::Error::from(Error::EndOfStream).kind(), ErrorKind::EndOfStream);
        let failed = Error::CommandFailed { card, command: CommandCode::ConfigFpga, status: 1 };
        assert!(failed.to_string().contains("CONFIG_FPGA_GEN"));
        let receiver = Error::Receiver { addr: card, message: "gone".into() };
        assert_eq!(radar_hal::Error::from(receiver).kind(), ErrorKind::Disconnected);
    }
}
