//! The one error type of the hardware abstraction.

use std::fmt;

/// What kind of failure an [`Error`] is; generic code (retry, reconnect, skip) matches on this.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The device or stream did not answer in time.
    Timeout,
    /// Data was lost or is incomplete (dropped packets, a truncated frame).
    DataLoss,
    /// The device went away (port closed, cable pulled, peer gone).
    Disconnected,
    /// The configuration is invalid or does not fit the device.
    InvalidConfig,
    /// The operation is not supported by this device or source.
    Unsupported,
    /// A finite source (a file, a simulation with a frame count) has no more frames.
    EndOfStream,
    /// An operating-system I/O error.
    Io,
    /// Anything else.
    Other,
}

impl ErrorKind {
    fn describe(self) -> &'static str {
        match self {
            Self::Timeout => "timed out",
            Self::DataLoss => "data lost",
            Self::Disconnected => "disconnected",
            Self::InvalidConfig => "invalid configuration",
            Self::Unsupported => "unsupported",
            Self::EndOfStream => "end of stream",
            Self::Io => "i/o error",
            Self::Other => "error",
        }
    }
}

impl fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.describe())
    }
}

/// An error from a radar device, capture card or frame source.
///
/// It carries a [`kind`](Error::kind), a one-line message naming what failed, and optionally the
/// underlying error. Backends convert their own error enums into it with `From`.
#[derive(Debug)]
pub struct Error {
    kind: ErrorKind,
    message: String,
    source: Option<Box<dyn std::error::Error + Send + Sync>>,
}

impl Error {
    /// An error of `kind` with a message that says what failed.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Self { kind, message: message.into(), source: None }
    }

    /// An error of `kind` caused by `source`.
    pub fn with_source(
        kind: ErrorKind,
        message: impl Into<String>,
        source: impl Into<Box<dyn std::error::Error + Send + Sync>>,
    ) -> Self {
        Self { kind, message: message.into(), source: Some(source.into()) }
    }

    /// The end-of-stream marker a finite source returns after its last frame.
    pub fn end_of_stream() -> Self {
        Self::new(ErrorKind::EndOfStream, "no more frames")
    }

    /// What kind of failure this is.
    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    /// The message, without the source.
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.message.is_empty() {
            write!(f, "{}", self.kind)?;
        } else {
            f.write_str(&self.message)?;
        }
        if let Some(source) = &self.source {
            write!(f, ": {source}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source.as_deref().map(|e| e as &(dyn std::error::Error + 'static))
    }
}

impl From<std::io::Error> for Error {
    fn from(err: std::io::Error) -> Self {
        use std::io::ErrorKind as Io;
        let kind = match err.kind() {
            Io::TimedOut | Io::WouldBlock => ErrorKind::Timeout,
            Io::UnexpectedEof => ErrorKind::EndOfStream,
            Io::BrokenPipe | Io::ConnectionReset | Io::ConnectionAborted | Io::NotConnected => {
                ErrorKind::Disconnected
            }
            Io::Unsupported => ErrorKind::Unsupported,
            Io::InvalidInput | Io::InvalidData => ErrorKind::InvalidConfig,
            _ => ErrorKind::Io,
        };
        Self { kind, message: String::new(), source: Some(Box::new(err)) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_then_source() {
        let io = std::io::Error::new(std::io::ErrorKind::TimedOut, "no answer");
        let err = Error::with_source(ErrorKind::Timeout, "radar CLI on /dev/ttyACM0", io);
        assert_eq!(err.to_string(), "radar CLI on /dev/ttyACM0: no answer");
        assert_eq!(err.kind(), ErrorKind::Timeout);
    }

    #[test]
    fn io_errors_map_to_kinds() {
        let err: Error = std::io::Error::from(std::io::ErrorKind::UnexpectedEof).into();
        assert_eq!(err.kind(), ErrorKind::EndOfStream);
        let err: Error = std::io::Error::from(std::io::ErrorKind::BrokenPipe).into();
        assert_eq!(err.kind(), ErrorKind::Disconnected);
    }
}
