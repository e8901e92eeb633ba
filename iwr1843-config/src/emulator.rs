//! A pseudo-terminal that answers like the radar's CLI, for tests without hardware.
//!
//! [`CliEmulator`] runs in a thread on the master side of a pty pair; a client opens the slave by
//! its path ([`CliEmulator::path`]) exactly as it would open `/dev/ttyACM0`. It echoes each line,
//! ends lines with `\n\r` as the firmware does, prints the `mmwDemo:/>` prompt, and speaks either
//! dialect: the SDK demo (`not recognized`, `Ignored: …`, the silent hang after
//! `Debug: Init Calibration Status` on an over-budget radar cube) or studio_cli (`Error -50` for the
//! demo's processing commands, `-54`, `-55`, …). It can answer a chosen command with `Error -n`, go
//! silent at a chosen command, send garbage at start, hang up after some lines, and it answers
//! noise when the client's baud rate is not the firmware's.

use std::{
    collections::HashMap,
    io::{self, Read, Write},
    path::{Path, PathBuf},
    sync::{
        Arc, Mutex,
        atomic::{AtomicBool, Ordering},
    },
    thread::JoinHandle,
    time::Duration,
};

use serialport::{SerialPort as _, TTYPort};

use crate::{Firmware, transport::PROMPT};

mod dialect;

use dialect::{FirmwareState, Reply};

/// Sets up a [`CliEmulator`].
#[derive(Debug, Clone)]
pub struct CliEmulatorBuilder {
    firmware: Firmware,
    errors: HashMap<String, i32>,
    silent_from: Option<String>,
    garbage: Vec<u8>,
    hang_up_after: Option<usize>,
    check_baud: bool,
    echo: bool,
}

impl CliEmulatorBuilder {
    /// Answers `Error {code}` to every line starting with the command `name`.
    pub fn error_on(mut self, name: &str, code: i32) -> Self {
        self.errors.insert(name.to_owned(), code);
        self
    }

    /// Never answers again from the first line naming the command `name` on.
    pub fn silent_from(mut self, name: &str) -> Self {
        self.silent_from = Some(name.to_owned());
        self
    }

    /// Sends `bytes` before anything else (start-up noise of a board that was just plugged in).
    pub fn garbage_at_start(mut self, bytes: &[u8]) -> Self {
        self.garbage = bytes.to_vec();
        self
    }

    /// Closes the port when non-empty line `lines + 1` arrives (the first `lines` are answered).
    pub fn hang_up_after(mut self, lines: usize) -> Self {
        self.hang_up_after = Some(lines);
        self
    }

    /// Whether a client at the wrong baud rate hears only noise (default on).
    pub fn check_baud(mut self, on: bool) -> Self {
        self.check_baud = on;
        self
    }

    /// Whether typed characters are echoed (default on, as both firmwares do).
    pub fn echo(mut self, on: bool) -> Self {
        self.echo = on;
        self
    }

    /// Opens the pty pair and starts answering in a thread.
    ///
    /// # Errors
    ///
    /// When no pseudo-terminal can be opened.
    pub fn build(self) -> io::Result<CliEmulator> {
        let (mut master, slave) = TTYPort::pair().map_err(io::Error::from)?;
        master.set_timeout(Duration::from_millis(10)).map_err(io::Error::from)?;
        let path = slave
            .name()
            .map(PathBuf::from)
            .ok_or_else(|| io::Error::other("the pty slave has no name"))?;
        let running = Arc::new(AtomicBool::new(true));
        let received = Arc::new(Mutex::new(Vec::new()));
        let worker = Worker {
            state: FirmwareState::new(self.firmware, self.errors.clone()),
            config: self,
            master,
            slave,
            running: Arc::clone(&running),
            received: Arc::clone(&received),
        };
        let handle =
            std::thread::Builder::new().name("cli-emulator".into()).spawn(move || worker.run())?;
        Ok(CliEmulator { path, running, received, handle: Some(handle) })
    }
}

/// The radar's CLI on a pseudo-terminal. Dropping it stops the thread and closes the pty.
///
/// # Examples
///
/// ```
/// use iwr1843_config::{CliTransport, Firmware, Verdict, emulator::CliEmulator};
/// let emulator = CliEmulator::builder(Firmware::Demo).build()?;
/// let port = serialport::new(emulator.path().to_string_lossy(), 115_200)
///     .timeout(std::time::Duration::from_millis(20))
///     .open_native()?;
/// let mut cli = CliTransport::new(port, Firmware::Demo);
/// cli.sync()?;
/// assert_eq!(cli.send_line("flushCfg")?.verdict, Verdict::Done);
/// assert_eq!(emulator.received(), ["flushCfg"]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct CliEmulator {
    path: PathBuf,
    running: Arc<AtomicBool>,
    received: Arc<Mutex<Vec<String>>>,
    handle: Option<JoinHandle<()>>,
}

impl CliEmulator {
    /// A builder for an emulator of `firmware`.
    pub fn builder(firmware: Firmware) -> CliEmulatorBuilder {
        CliEmulatorBuilder {
            firmware,
            errors: HashMap::new(),
            silent_from: None,
            garbage: Vec::new(),
            hang_up_after: None,
            check_baud: true,
            echo: true,
        }
    }

    /// The path a client opens (the pty's slave side).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The non-empty lines received so far, in order.
    pub fn received(&self) -> Vec<String> {
        self.received.lock().map(|r| r.clone()).unwrap_or_default()
    }
}

impl Drop for CliEmulator {
    fn drop(&mut self) {
        self.running.store(false, Ordering::Relaxed);
        if let Some(handle) = self.handle.take()
            && handle.join().is_err()
        {
            tracing::error!("the CLI emulator thread panicked");
        }
    }
}

struct Worker {
    config: CliEmulatorBuilder,
    state: FirmwareState,
    master: TTYPort,
    /// Held open so that the pty stays up while clients come and go.
    slave: TTYPort,
    running: Arc<AtomicBool>,
    received: Arc<Mutex<Vec<String>>>,
}

impl Worker {
    fn run(mut self) {
        if !self.config.garbage.is_empty() {
            let garbage = std::mem::take(&mut self.config.garbage);
            self.write(&garbage);
        }
        let mut line = Vec::new();
        let mut silent = false;
        let mut lines_seen = 0usize;
        let mut last_was_cr = false;
        let mut chunk = [0u8; 256];
        while self.running.load(Ordering::Relaxed) {
            let n = match self.master.read(&mut chunk) {
                Ok(n) => n,
                Err(e) if e.kind() == io::ErrorKind::TimedOut => continue,
                Err(e) => {
                    tracing::debug!(error = %e, "emulator read failed");
                    std::thread::sleep(Duration::from_millis(10));
                    continue;
                }
            };
            for &byte in &chunk[..n] {
                let end = byte == b'\n' || byte == b'\r';
                if byte == b'\n' && last_was_cr {
                    last_was_cr = false;
                    continue;
                }
                last_was_cr = byte == b'\r';
                if !end {
                    line.push(byte);
                    continue;
                }
                let text = String::from_utf8_lossy(&line).into_owned();
                line.clear();
                if !text.trim().is_empty() {
                    lines_seen += 1;
                }
                if self.config.hang_up_after.is_some_and(|limit| lines_seen > limit) {
                    tracing::debug!("emulator hanging up");
                    return;
                }
                if silent {
                    self.record(&text);
                    continue;
                }
                silent = self.handle_line(&text);
            }
        }
    }

    /// Answers one line; returns whether the emulator is now silent for good.
    fn handle_line(&mut self, text: &str) -> bool {
        if self.config.check_baud {
            let baud = self.slave.baud_rate().unwrap_or(0);
            if baud != self.state.firmware.cli_baud() {
                // At the wrong baud rate the radar sees framing errors and the host sees noise.
                self.write(b"\xf8\x80\x00\xfe\x1c\x80");
                return false;
            }
        }
        self.record(text);
        if self.config.echo {
            self.write(format!("{text}\n").as_bytes());
        }
        let name = text.split_ascii_whitespace().next().unwrap_or_default();
        if self.config.silent_from.as_deref() == Some(name) {
            return true;
        }
        let (lines, hang) = match self.state.answer(text) {
            Reply::Lines(lines) => (lines, false),
            Reply::Hang(lines) => (lines, true),
        };
        let mut out = String::new();
        for l in lines {
            out.push_str(&l);
            out.push_str("\n\r");
        }
        if !hang {
            out.push_str(PROMPT);
        }
        self.write(out.as_bytes());
        hang
    }

    fn record(&self, text: &str) {
        if !text.trim().is_empty()
            && let Ok(mut r) = self.received.lock()
        {
            r.push(text.to_owned());
        }
    }

    fn write(&mut self, bytes: &[u8]) {
        if let Err(e) = self.master.write_all(bytes).and_then(|()| self.master.flush()) {
            tracing::debug!(error = %e, "emulator write failed");
        }
    }
}
