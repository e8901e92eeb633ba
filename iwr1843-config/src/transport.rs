//! The radar's UART CLI as a typed request/answer channel over any byte stream.

use std::{
    io::{self, Read, Write},
    time::{Duration, Instant},
};

use crate::{CfgFile, CliCommand, Firmware, Spanned, command::truncate};

mod answer;
#[cfg(test)]
mod tests;

pub use answer::{Answer, Verdict, error_meaning};

/// The prompt both firmwares print when ready for a line.
pub const PROMPT: &str = "mmwDemo:/>";
/// The longest line the firmware reads (bytes, newline excluded).
pub const MAX_SEND_BYTES: usize = 255;

/// A failure of the CLI link.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransportError {
    /// No prompt came back in time.
    #[error("no answer to `{command}` within {timeout:?} (received: {received:?})")]
    Timeout {
        /// The line sent (or `<sync>` while waiting for the first prompt).
        command: String,
        /// The time waited.
        timeout: Duration,
        /// The tail of what came back, if anything.
        received: String,
    },
    /// The port went away.
    #[error("the radar's CLI port closed while waiting for `{command}`")]
    Disconnected {
        /// The line in flight.
        command: String,
    },
    /// The firmware refused a command of a configuration.
    #[error("line {line_no}: the radar refused `{command}`: {answer}")]
    Refused {
        /// The `.cfg` line (0 for a command not from a file).
        line_no: usize,
        /// The command as sent.
        command: String,
        /// The answer.
        answer: Answer,
    },
    /// A line longer than the firmware reads.
    #[error("`{command}` is {len} bytes long; the firmware reads at most 255")]
    LineTooLong {
        /// The start of the line.
        command: String,
        /// Its length in bytes.
        len: usize,
    },
    /// Any other I/O error.
    #[error("i/o error while sending `{command}`")]
    Io {
        /// The line in flight.
        command: String,
        /// The error.
        #[source]
        source: io::Error,
    },
}

fn is_disconnect(err: &io::Error) -> bool {
    matches!(err.kind(), io::ErrorKind::BrokenPipe | io::ErrorKind::UnexpectedEof | io::ErrorKind::ConnectionReset)
        // EIO, ENXIO, ENODEV: the pty's other side (or the USB device) went away.
        || matches!(err.raw_os_error(), Some(5 | 6 | 19))
        || {
            // serialport reports errno values as text ("I/O error", "Input/output error", …), and a
            // tcdrain on a tty whose other side has gone as a bare "flush failed".
            let text = err.to_string().to_ascii_lowercase();
            ["input/output error", "i/o error", "no such device", "flush failed"].iter().any(|t| text.contains(t))
        }
}

/// The CLI over a byte stream: sends one line at a time and waits for the prompt.
///
/// The stream's reads must return now and then (a serial port's read timeout, `TimedOut` or
/// `WouldBlock`), so that the per-command deadline can be checked; `Ok(0)` means the port closed.
///
/// # Examples
///
/// ```
/// use iwr1843_config::{CliTransport, Firmware, Verdict};
/// // An in-memory stand-in for the radar: its answers are already queued.
/// let wire = std::io::Cursor::new(b"sensorStop\nDone\n\rmmwDemo:/>".to_vec());
/// let mut cli = CliTransport::new(ReadWrite(wire, Vec::new()), Firmware::Demo);
/// let answer = cli.send_line("sensorStop")?;
/// assert_eq!(answer.verdict, Verdict::Done);
/// # struct ReadWrite(std::io::Cursor<Vec<u8>>, Vec<u8>);
/// # impl std::io::Read for ReadWrite { fn read(&mut self, b: &mut [u8]) -> std::io::Result<usize> { self.0.read(b) } }
/// # impl std::io::Write for ReadWrite {
/// #     fn write(&mut self, b: &[u8]) -> std::io::Result<usize> { self.1.write(b) }
/// #     fn flush(&mut self) -> std::io::Result<()> { Ok(()) }
/// # }
/// # Ok::<(), iwr1843_config::TransportError>(())
/// ```
#[derive(Debug)]
pub struct CliTransport<T> {
    io: T,
    firmware: Firmware,
    timeout: Duration,
    start_timeout: Duration,
    pending: Vec<u8>,
}

impl<T: Read + Write> CliTransport<T> {
    /// A transport speaking to `firmware` over `io`, with a 2 s timeout per command and 10 s for
    /// `sensorStart` (boot calibration).
    pub fn new(io: T, firmware: Firmware) -> Self {
        Self {
            io,
            firmware,
            timeout: Duration::from_secs(2),
            start_timeout: Duration::from_secs(10),
            pending: Vec::new(),
        }
    }

    /// Sets the time to wait for each command's prompt.
    pub fn with_timeout(mut self, timeout: Duration) -> Self {
        self.timeout = timeout;
        self
    }

    /// Sets the time to wait for `sensorStart`'s prompt.
    pub fn with_start_timeout(mut self, timeout: Duration) -> Self {
        self.start_timeout = timeout;
        self
    }

    /// Changes the time to wait for each command's prompt, and for `sensorStart`'s.
    pub fn set_timeouts(&mut self, timeout: Duration, start_timeout: Duration) {
        self.timeout = timeout;
        self.start_timeout = start_timeout;
    }

    /// The firmware this transport speaks to.
    pub fn firmware(&self) -> Firmware {
        self.firmware
    }

    /// The stream underneath.
    pub fn get_mut(&mut self) -> &mut T {
        &mut self.io
    }

    /// Gives back the stream.
    pub fn into_inner(self) -> T {
        self.io
    }

    /// Flushes start-up noise: sends an empty line and waits for a prompt, up to three times.
    ///
    /// # Errors
    ///
    /// [`TransportError::Timeout`] (command `<sync>`) when no prompt comes, or a port error.
    pub fn sync(&mut self) -> Result<(), TransportError> {
        self.sync_with_attempts(3)
    }

    /// As [`sync`](Self::sync), with `attempts` tries (at least one).
    ///
    /// # Errors
    ///
    /// As [`sync`](Self::sync).
    pub fn sync_with_attempts(&mut self, attempts: usize) -> Result<(), TransportError> {
        let mut last = None;
        for attempt in 0..attempts.max(1) {
            tracing::debug!(attempt, "waiting for the CLI prompt");
            match self.exchange("", self.timeout) {
                Ok(_) => {
                    self.drain_quiet(Duration::from_millis(100)).map_err(|source| {
                        TransportError::Io { command: "<sync>".into(), source }
                    })?;
                    return Ok(());
                }
                Err(TransportError::Timeout { received, timeout, .. }) => {
                    last = Some(TransportError::Timeout {
                        command: "<sync>".into(),
                        timeout,
                        received,
                    });
                }
                Err(other) => return Err(other),
            }
        }
        Err(last.unwrap_or(TransportError::Timeout {
            command: "<sync>".into(),
            timeout: self.timeout,
            received: String::new(),
        }))
    }

    /// Sends one command and reads its answer.
    ///
    /// # Errors
    ///
    /// As [`send_line`](Self::send_line).
    pub fn send(&mut self, command: &CliCommand) -> Result<Answer, TransportError> {
        self.send_line(&command.to_string())
    }

    /// Sends one line and reads everything up to the next prompt.
    ///
    /// # Errors
    ///
    /// [`TransportError::Timeout`] naming the line when no prompt comes in time,
    /// [`TransportError::Disconnected`] when the port closes, [`TransportError::LineTooLong`] for a line
    /// over 255 bytes (nothing is sent).
    pub fn send_line(&mut self, line: &str) -> Result<Answer, TransportError> {
        let line = line.trim_end_matches(['\r', '\n']);
        if line.len() > MAX_SEND_BYTES {
            return Err(TransportError::LineTooLong { command: truncate(line), len: line.len() });
        }
        let timeout =
            if line.starts_with("sensorStart") { self.start_timeout } else { self.timeout };
        let text = self.exchange(line, timeout)?;
        let answer = Answer::from_text(line, &text, self.firmware);
        tracing::debug!(line, %answer, "cli answer");
        Ok(answer)
    }

    /// Sends `sensorStop`; an already stopped sensor (`Ignored`, or studio_cli's `Error -54`) is fine.
    ///
    /// # Errors
    ///
    /// [`TransportError::Refused`] for any other refusal, or a port error.
    pub fn stop_sensor(&mut self) -> Result<Answer, TransportError> {
        let answer = self.send_line("sensorStop")?;
        if answer.accepted("sensorStop", self.firmware) {
            Ok(answer)
        } else {
            Err(TransportError::Refused { line_no: 0, command: "sensorStop".into(), answer })
        }
    }

    /// Sends every command of `cfg` in order (comments and blank lines stay on the host), calling
    /// `on_answer` with each command and its answer, and stops at the first refusal.
    ///
    /// # Errors
    ///
    /// [`TransportError::Refused`] naming the line and command the radar refused, or a port error
    /// naming the command in flight.
    pub fn send_cfg(
        &mut self,
        cfg: &CfgFile,
        mut on_answer: impl FnMut(Spanned<&CliCommand>, &Answer),
    ) -> Result<(), TransportError> {
        for cmd in cfg.commands() {
            let answer = self.send(cmd.value)?;
            let accepted = answer.accepted(cmd.value.name(), self.firmware);
            let line_no = cmd.line_no;
            let command = cmd.value.to_string();
            on_answer(cmd, &answer);
            if !accepted {
                return Err(TransportError::Refused { line_no, command, answer });
            }
        }
        Ok(())
    }

    /// Writes `line` (unless empty: then a bare newline) and returns the text up to the prompt.
    fn exchange(&mut self, line: &str, timeout: Duration) -> Result<String, TransportError> {
        let name = || if line.is_empty() { "<sync>".to_owned() } else { truncate(line) };
        if !self.pending.is_empty() {
            tracing::debug!(bytes = self.pending.len(), "discarding unsolicited CLI output");
            self.pending.clear();
        }
        let io_err = |source: io::Error| {
            if is_disconnect(&source) {
                TransportError::Disconnected { command: name() }
            } else {
                TransportError::Io { command: name(), source }
            }
        };
        self.io.write_all(format!("{line}\n").as_bytes()).map_err(io_err)?;
        self.io.flush().map_err(io_err)?;
        let deadline = Instant::now() + timeout;
        let mut received = Vec::new();
        let mut chunk = [0u8; 512];
        loop {
            if let Some(pos) = find(&received, PROMPT.as_bytes()) {
                let rest = received.split_off(pos + PROMPT.len());
                received.truncate(pos);
                let text = String::from_utf8_lossy(&received).into_owned();
                if line.is_empty() || !is_stale(line, &text, self.firmware) {
                    self.pending = rest;
                    return Ok(text);
                }
                // A prompt left over from before this line (start-up banner, an earlier empty line):
                // the answer to this line is still to come.
                tracing::debug!(stale = %text.trim(), "skipping a prompt that precedes the echo");
                received = rest;
                continue;
            }
            if Instant::now() >= deadline {
                let tail = String::from_utf8_lossy(&received[received.len().saturating_sub(80)..])
                    .into_owned();
                return Err(TransportError::Timeout { command: name(), timeout, received: tail });
            }
            match self.io.read(&mut chunk) {
                Ok(0) => return Err(TransportError::Disconnected { command: name() }),
                Ok(n) => received.extend_from_slice(&chunk[..n]),
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut
                            | io::ErrorKind::WouldBlock
                            | io::ErrorKind::Interrupted
                    ) =>
                {
                    if e.kind() == io::ErrorKind::WouldBlock {
                        std::thread::sleep(Duration::from_millis(5));
                    }
                }
                Err(e) => return Err(io_err(e)),
            }
        }
    }
}

impl<T: Read + Write> CliTransport<T> {
    /// Reads and discards until nothing has arrived for `quiet`.
    fn drain_quiet(&mut self, quiet: Duration) -> io::Result<()> {
        let mut chunk = [0u8; 512];
        let mut last_data = Instant::now();
        while last_data.elapsed() < quiet {
            match self.io.read(&mut chunk) {
                Ok(0) => break,
                Ok(n) => {
                    tracing::trace!(bytes = n, "drained");
                    last_data = Instant::now();
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut
                            | io::ErrorKind::WouldBlock
                            | io::ErrorKind::Interrupted
                    ) =>
                {
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err(e) => return Err(e),
            }
        }
        self.pending.clear();
        Ok(())
    }
}

/// A prompt with neither the echo of `line` nor any verdict before it answers something else.
fn is_stale(line: &str, text: &str, firmware: Firmware) -> bool {
    !text.contains(line.trim())
        && Answer::from_text(line, text, firmware).verdict == Verdict::NoVerdict
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}
