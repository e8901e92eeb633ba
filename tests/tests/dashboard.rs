//! The dashboard in a real headless Chromium (Debian's `chromium`, driven by `playwright-core`
//! from `tests/browser/`; both installed by `tests/setup-browser.sh`).
//!
//! The driver script loads the page, waits for data, checks that the plots hold points and the
//! shown values update, opens a second browser beside the first, reloads it, asks this test to
//! restart the server on the same address and checks that both pages reconnect by themselves,
//! and leaves a screenshot in `tests/artifacts/dashboard.png`.
//!
//! With `RADARTRACK_DASHBOARD_SOAK_S=N` the first browser then watches the live page for N more
//! seconds (it must stay live and miss no frame), and the figures (frames, this process's
//! resident memory before and after, the page's JS heap, the server's counters) are written to
//! `tests/artifacts/dashboard-soak.json`.

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use crate::util::workspace_root;

/// The whole browser session, with generous room for a loaded 2-core machine.
const SESSION_TIMEOUT: Duration = Duration::from_secs(240);

/// `radartrack demo` serving the dashboard; interrupted (SIGINT) and reaped when dropped.
struct DashboardUnderTest {
    addr: SocketAddr,
    child: Child,
}

impl DashboardUnderTest {
    fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }
}

impl Drop for DashboardUnderTest {
    fn drop(&mut self) {
        let pid = nix::unistd::Pid::from_raw(self.child.id() as i32);
        let _ = nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGINT);
        let deadline = Instant::now() + Duration::from_secs(20);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `radartrack demo --dashboard {addr}` (port 0 for a free one) and reads the address it
/// prints. The real live pipeline runs behind the page: simulated radar, DCA1000 emulator, capture
/// engine, estimators.
fn start_dashboard(addr: SocketAddr) -> DashboardUnderTest {
    // The address may still be held for a moment by the server being restarted.
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let mut child = crate::util::radartrack()
            .args(["demo", "--scene", "walk", "--dashboard", &addr.to_string()])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("radartrack demo starts");
        let stderr = child.stderr.take().expect("piped stderr");
        let (tx, rx) = mpsc::channel::<String>();
        thread::spawn(move || {
            for line in BufReader::new(stderr).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut seen = Vec::new();
        let url = loop {
            match rx.recv_timeout(Duration::from_secs(30)) {
                Ok(line) => {
                    if let Some(url) = line.strip_prefix("radartrack: dashboard at ") {
                        break Some(url.trim().to_owned());
                    }
                    seen.push(line);
                }
                Err(_) => break None,
            }
        };
        // Keep draining the demo's stderr so it never blocks on a full pipe; its last lines (the
        // closing report counts dropped frames) go into a failure's message.
        keep_demo_lines(seen.clone());
        thread::spawn(move || {
            while let Ok(line) = rx.recv() {
                keep_demo_lines([line]);
            }
        });
        if let Some(url) = url {
            let addr: SocketAddr = url
                .trim_start_matches("http://")
                .trim_end_matches('/')
                .parse()
                .expect("an address");
            return DashboardUnderTest { addr, child };
        }
        let _ = child.kill();
        let _ = child.wait();
        assert!(Instant::now() < deadline, "radartrack demo never served the dashboard: {seen:?}");
        thread::sleep(Duration::from_millis(200));
    }
}

/// The last lines the demos under test wrote to their stderr, for a failure's message.
static DEMO_LINES: std::sync::Mutex<std::collections::VecDeque<String>> =
    std::sync::Mutex::new(std::collections::VecDeque::new());

fn keep_demo_lines(lines: impl IntoIterator<Item = String>) {
    let mut kept = DEMO_LINES.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    for line in lines {
        if kept.len() == 60 {
            kept.pop_front();
        }
        kept.push_back(line);
    }
}

/// Fails with the set-up instructions when the browser or its driver is missing.
fn require_browser(browser_dir: &Path) -> PathBuf {
    const HOW: &str =
        "run tests/setup-browser.sh (installs Debian's chromium and the pinned playwright-core)";
    let chromium = std::env::var_os("RADARTRACK_CHROMIUM")
        .map_or_else(|| PathBuf::from("/usr/bin/chromium"), PathBuf::from);
    assert!(chromium.is_file(), "Chromium not found at {}: {HOW}", chromium.display());
    let node = Command::new("node").arg("--version").output();
    assert!(node.is_ok_and(|out| out.status.success()), "node not found: {HOW}");
    let driver = browser_dir.join("node_modules/playwright-core/package.json");
    assert!(driver.is_file(), "playwright-core not installed in {}: {HOW}", browser_dir.display());
    chromium
}

/// The driver process and its output, read on threads so that nothing blocks.
struct Driver {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<String>,
    transcript: Vec<String>,
    stderr: Option<JoinHandle<String>>,
}

impl Driver {
    fn spawn(
        browser_dir: &Path,
        chromium: &Path,
        url: &str,
        screenshot: &Path,
        soak_s: u64,
    ) -> Self {
        let mut child = Command::new("node")
            .arg(browser_dir.join("dashboard-check.js"))
            .arg(url)
            .arg(screenshot)
            .arg(soak_s.to_string())
            .current_dir(browser_dir)
            .env("RADARTRACK_CHROMIUM", chromium)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("node starts");
        let stdin = child.stdin.take().expect("piped stdin");
        let stdout = child.stdout.take().expect("piped stdout");
        let mut stderr_pipe = child.stderr.take().expect("piped stderr");
        let (line_tx, lines) = mpsc::channel();
        thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if line_tx.send(line).is_err() {
                    break;
                }
            }
        });
        let stderr = thread::spawn(move || {
            let mut text = String::new();
            let _ = stderr_pipe.read_to_string(&mut text);
            text
        });
        Self { child, stdin, lines, transcript: Vec::new(), stderr: Some(stderr) }
    }

    fn fail(&mut self, why: &str) -> ! {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let stderr = self.stderr.take().map(|h| h.join().unwrap_or_default()).unwrap_or_default();
        let demo: Vec<String> = DEMO_LINES
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .iter()
            .cloned()
            .collect();
        panic!(
            "browser test failed: {why}\n--- driver output ---\n{}\n--- driver stderr ---\n{stderr}\n--- the demos' last stderr lines ---\n{}",
            self.transcript.join("\n"),
            demo.join("\n")
        );
    }
}

/// This process's resident memory (`VmRSS`), in KiB.
fn rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|line| line.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// The body of `GET /status` (empty if the server does not answer).
fn get_status(addr: SocketAddr) -> String {
    let Ok(mut stream) = std::net::TcpStream::connect(addr) else { return String::new() };
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    let _ = stream.write_all(b"GET /status HTTP/1.1\r\nHost: test\r\nConnection: close\r\n\r\n");
    let mut response = String::new();
    // The server says `Connection: close` but tiny_http keeps the socket until we close it,
    // so read the head and exactly Content-Length bytes.
    let mut reader = BufReader::new(stream);
    let mut length = 0;
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).unwrap_or(0) == 0 || line == "\r\n" {
            break;
        }
        if let Some(value) = line.trim_end().strip_prefix("Content-Length: ") {
            length = value.parse().unwrap_or(0);
        }
    }
    let _ = reader.take(length).read_to_string(&mut response);
    response
}

#[test]
fn dashboard_in_headless_chromium_plots_updates_and_reconnects() {
    let browser_dir = workspace_root().join("tests").join("browser");
    let chromium = require_browser(&browser_dir);
    let artifacts = workspace_root().join("tests").join("artifacts");
    std::fs::create_dir_all(&artifacts).unwrap();
    let screenshot = artifacts.join("dashboard.png");
    let _ = std::fs::remove_file(&screenshot);

    let soak_s: u64 = match std::env::var("RADARTRACK_DASHBOARD_SOAK_S") {
        Ok(text) => text.parse().expect("RADARTRACK_DASHBOARD_SOAK_S is a number of seconds"),
        Err(_) => 0,
    };
    let mut server = start_dashboard("127.0.0.1:0".parse().unwrap());
    let addr = server.addr;
    let mut driver = Driver::spawn(&browser_dir, &chromium, &server.url(), &screenshot, soak_s);
    let deadline = Instant::now() + SESSION_TIMEOUT + Duration::from_secs(soak_s);
    let mut rss_kib_at_soak_start = None;
    let mut outcome: Option<serde_json::Value> = None;
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        let line = match driver.lines.recv_timeout(left) {
            Ok(line) => line,
            Err(RecvTimeoutError::Disconnected) => break,
            Err(RecvTimeoutError::Timeout) => driver.fail("timed out"),
        };
        driver.transcript.push(line.clone());
        let Ok(message) = serde_json::from_str::<serde_json::Value>(&line) else { continue };
        if message["want"] == "restart" {
            drop(server);
            server = start_dashboard(addr);
            writeln!(driver.stdin, "restarted").expect("the driver reads its stdin");
        } else if message["step"] == "soak" {
            rss_kib_at_soak_start = rss_kib();
        } else if message.get("ok").is_some() {
            if let Some(figures) = message.get("soak").filter(|soak| !soak.is_null()) {
                let report = serde_json::json!({
                    "browser": figures,
                    "test_process_rss_kib_start": rss_kib_at_soak_start,
                    "test_process_rss_kib_end": rss_kib(),
                    "server_status": serde_json::from_str::<serde_json::Value>(&get_status(addr)).ok(),
                });
                std::fs::write(artifacts.join("dashboard-soak.json"), report.to_string()).unwrap();
            }
            outcome = Some(message);
        }
    }
    let status = driver.child.wait().expect("the driver ends");
    let outcome = match outcome {
        Some(outcome) if outcome["ok"] == true && status.success() => outcome,
        _ => driver.fail(&format!("driver exited with {status}")),
    };
    // The Doppler bin the page shows is the demo configuration's, in mm/s.
    let bin_mm_s = radar_hal::RadarConfig::radartrack().velocity_resolution_mps() * 1e3;
    assert_eq!(outcome["final"]["binShown"], format!("{bin_mm_s:.1}"), "{outcome}");
    drop(server);

    let png = std::fs::read(&screenshot).expect("the screenshot was written");
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "{} is not a PNG", screenshot.display());
}
