//! Error classification and exit codes: 0 success (and a closed pipe), 1 runtime failure, 2 usage or
//! configuration error.

use std::process::ExitCode;

/// A usage or configuration error: the user asked for something that cannot be done as asked (exit 2).
#[derive(Debug)]
pub(crate) struct UsageError(pub(crate) String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// A usage error with `message`.
pub(crate) fn usage(message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(UsageError(message.into()))
}

/// Exit code for a failed command (a closed output pipe is handled before, by [`is_broken_pipe`]).
pub(crate) fn code_for(err: &anyhow::Error) -> ExitCode {
    for cause in err.chain() {
        if cause.downcast_ref::<UsageError>().is_some() {
            return ExitCode::from(2);
        }
        if let Some(e) = cause.downcast_ref::<radar_hal::Error>()
            && e.kind() == radar_hal::ErrorKind::InvalidConfig
        {
            return ExitCode::from(2);
        }
    }
    ExitCode::from(1)
}

/// Whether the error is a closed output pipe (`radartrack … | head`), which is not a failure.
pub(crate) fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
