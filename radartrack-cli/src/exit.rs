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

/// The one-line message of `err`: its chain of causes joined by ": ", each cause once. Many error
/// types put their source's text into their own message as well as returning it as `source()`;
/// printing the whole chain then says the same thing twice ("… (os error 98): Address already in use
/// (os error 98)"). A cause whose text the message already holds is left out.
pub(crate) fn message(err: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        let text = text.trim();
        if text.is_empty() || out.contains(text) {
            continue;
        }
        // An outer context that the cause repeats in full ("cannot X" then "cannot X: why") is dropped.
        if !out.is_empty() && text.starts_with(out.as_str()) {
            out.clear();
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(text);
    }
    out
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

#[cfg(test)]
mod tests {
    use anyhow::Context as _;

    use super::*;

    #[derive(Debug)]
    struct Repeats(std::io::Error);

    impl std::fmt::Display for Repeats {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "cannot bind UDP 127.0.0.1:4096: {}", self.0)
        }
    }

    impl std::error::Error for Repeats {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    #[test]
    fn each_cause_is_said_once() {
        let io = std::io::Error::from(std::io::ErrorKind::AddrInUse);
        let io_text = io.to_string();
        let err = anyhow::Error::new(Repeats(io)).context("emulator");
        let text = message(&err);
        assert_eq!(text.matches(&io_text).count(), 1, "{text}");
        assert_eq!(text, format!("emulator: cannot bind UDP 127.0.0.1:4096: {io_text}"));
        let err: anyhow::Error = Err::<(), _>(anyhow::anyhow!("cannot serve on X: in use"))
            .context("cannot serve on X")
            .unwrap_err();
        assert_eq!(message(&err), "cannot serve on X: in use");
    }

    #[test]
    fn distinct_causes_are_all_kept() {
        let err = anyhow::anyhow!("no such file").context("capture.cfg").context("cannot open");
        assert_eq!(message(&err), "cannot open: capture.cfg: no such file");
    }
}
