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
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use radartrack_cli::dashboard::{Dashboard, DashboardInfo};

use crate::util::workspace_root;

/// The whole browser session, with generous room for a loaded 2-core machine.
const SESSION_TIMEOUT: Duration = Duration::from_secs(240);
/// Time between two synthetic frames.
const FRAME_PERIOD: Duration = Duration::from_millis(100);

/// A running dashboard fed with one estimate per frame period; stops when dropped.
struct DashboardUnderTest {
    addr: SocketAddr,
    stop: Option<Sender<()>>,
    feeder: Option<JoinHandle<()>>,
}

impl DashboardUnderTest {
    fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }
}

impl Drop for DashboardUnderTest {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(feeder) = self.feeder.take() {
            feeder.join().expect("the feeder thread ends cleanly");
        }
    }
}

/// Starts the server under test on `addr` (port 0 for a free one) and feeds it.
///
/// This is the one place that knows how the dashboard is started. For now it is the library
/// in-process with synthetic estimates; once `radartrack demo` exists this becomes
/// `radartrack demo --dashboard {addr} --frames N` with the address read from its output.
fn start_dashboard(addr: SocketAddr) -> DashboardUnderTest {
    let info = DashboardInfo {
        title: "radartrack browser test".into(),
        source: "synthetic estimates, 10 frames/s".into(),
        truth_available: true,
    };
    // The address may still be held for a moment by the server being restarted.
    let deadline = Instant::now() + Duration::from_secs(10);
    let dashboard = loop {
        match Dashboard::start(addr, info.clone()) {
            Ok(dashboard) => break dashboard,
            Err(error) => {
                assert!(Instant::now() < deadline, "cannot start the dashboard: {error:#}");
                thread::sleep(Duration::from_millis(50));
            }
        }
    };
    let addr = dashboard.local_addr();
    let (stop, stopped) = mpsc::channel::<()>();
    let feeder = thread::spawn(move || feed(&dashboard, &stopped));
    DashboardUnderTest { addr, stop: Some(stop), feeder: Some(feeder) }
}

/// Publishes a synthetic estimate every frame period until `stopped` is disconnected.
fn feed(dashboard: &Dashboard, stopped: &Receiver<()>) {
    let mut frame: u64 = 0;
    loop {
        dashboard.publish(&synthetic_event(frame).to_string());
        frame += 1;
        match stopped.recv_timeout(FRAME_PERIOD) {
            Err(RecvTimeoutError::Timeout) => {}
            Ok(()) | Err(RecvTimeoutError::Disconnected) => return,
        }
    }
}

/// A plausible estimate: a platform speeding up and slowing down, corridor walls, a walker.
fn synthetic_event(frame: u64) -> serde_json::Value {
    let frame_f = frame as f64;
    let t_s = frame_f * FRAME_PERIOD.as_secs_f64();
    let truth_mps = 1.0 + 0.5 * (t_s / 3.0).sin();
    let phase = (frame % 40 != 39).then(|| truth_mps + 0.03 * (frame_f * 1.7).sin());
    let doppler = truth_mps + 0.08 * (frame_f * 0.9).sin();
    let range_bin_m = 0.0446;
    let range_profile_db: Vec<f64> = (0..128u32)
        .map(|bin| {
            let r_m = f64::from(bin) * range_bin_m;
            let wall = 25.0 * (-((r_m - 2.0 - 0.1 * (t_s % 5.0)) / 0.08).powi(2)).exp();
            let walker = 18.0 * (-((r_m - 3.5) / 0.06).powi(2)).exp();
            -70.0
                + 10.0 * (-r_m).exp()
                + wall
                + walker
                + 1.5 * (f64::from(bin) * 2.3 + frame_f).sin()
        })
        .collect();
    let mut points: Vec<serde_json::Value> = (0..20)
        .map(|i| {
            let y_m = 0.5 + f64::from(i) * 0.25 - 0.1 * (t_s % 5.0);
            let x_m = if i % 2 == 0 { -1.2 } else { 1.2 } + 0.05 * (f64::from(i) + frame_f).sin();
            serde_json::json!({ "x_m": x_m, "y_m": y_m, "v_mps": -truth_mps, "static": true })
        })
        .collect();
    points.push(serde_json::json!({ "x_m": 0.4 * (t_s / 2.0).sin(), "y_m": 3.5, "v_mps": 0.8, "static": false }));
    serde_json::json!({
        "frame": frame,
        "timestamp_s": t_s,
        "phase_speed_mps": phase,
        "doppler_speed_mps": doppler,
        "heading_deg": 2.0 * (t_s / 4.0).sin(),
        "phase_sigma_mps": phase.map(|_| 0.02),
        "doppler_sigma_mps": 0.06,
        "static_points": 20,
        "dynamic_points": 1,
        "complete": frame % 50 != 49,
        "truth_speed_mps": truth_mps,
        "latency_ms": 3.0 + (frame % 7) as f64 * 0.4,
        "range_profile_db": range_profile_db,
        "range_bin_m": range_bin_m,
        "points": points,
        "stats": {
            "frames": frame + 1,
            "incomplete_frames": (frame + 1) / 50,
            "packets_lost": (frame + 1) / 50 * 3,
            "frames_dropped": 0,
        },
    })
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
        panic!(
            "browser test failed: {why}\n--- driver output ---\n{}\n--- driver stderr ---\n{stderr}",
            self.transcript.join("\n")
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
    match outcome {
        Some(outcome) if outcome["ok"] == true && status.success() => {}
        _ => driver.fail(&format!("driver exited with {status}")),
    }
    drop(server);

    let png = std::fs::read(&screenshot).expect("the screenshot was written");
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "{} is not a PNG", screenshot.display());
}
