//! The dashboard in a real headless Chromium (Debian's `chromium`, driven by `playwright-core`
//! from `tests/browser/`; both installed by `tests/setup-browser.sh`).
//!
//! The driver script loads the page, waits for data, checks that the plots hold points and the
//! shown values update, opens a second browser beside the first, reloads it, asks this test to
//! restart the server on the same address and checks that both pages reconnect by themselves,
//! and leaves a screenshot in `tests/artifacts/dashboard.png`.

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
    fn spawn(browser_dir: &Path, chromium: &Path, url: &str, screenshot: &Path) -> Self {
        let mut child = Command::new("node")
            .arg(browser_dir.join("dashboard-check.js"))
            .arg(url)
            .arg(screenshot)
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

#[test]
fn dashboard_in_headless_chromium_plots_updates_and_reconnects() {
    let browser_dir = workspace_root().join("tests").join("browser");
    let chromium = require_browser(&browser_dir);
    let artifacts = workspace_root().join("tests").join("artifacts");
    std::fs::create_dir_all(&artifacts).unwrap();
    let screenshot = artifacts.join("dashboard.png");
    let _ = std::fs::remove_file(&screenshot);

    let mut server = start_dashboard("127.0.0.1:0".parse().unwrap());
    let addr = server.addr;
    let mut driver = Driver::spawn(&browser_dir, &chromium, &server.url(), &screenshot);
    let deadline = Instant::now() + SESSION_TIMEOUT;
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
        } else if message.get("ok").is_some() {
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
