//! A two-minute soak of `radartrack demo` (the CI version of issue 8's one-hour soak): the live pipeline
//! at 10 frames/s behind the dashboard keeps its resident memory flat after the first minute, misses no
//! frame, and the dashboard still serves at the end.

use std::{
    io::{Read as _, Write as _},
    net::TcpStream,
    time::{Duration, Instant},
};

use crate::util::radartrack;

/// Soak length; `RADARTRACK_SOAK_S` overrides it (3600 for the full soak of TESTING.md).
fn soak_s() -> u64 {
    std::env::var("RADARTRACK_SOAK_S").ok().and_then(|s| s.parse().ok()).unwrap_or(120)
}

fn rss_kib(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .unwrap()
        .parse()
        .unwrap()
}

fn http_get(addr: &str, path: &str) -> String {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(s, "GET {path} HTTP/1.0\r\nHost: {addr}\r\n\r\n").unwrap();
    let mut body = String::new();
    let _ = s.read_to_string(&mut body);
    body
}

#[test]
fn soak_demo_keeps_memory_flat_misses_no_frame_and_keeps_serving() {
    let total = soak_s();
    let mut child = radartrack()
        .args(["demo", "--scene", "corridor", "--dashboard", "127.0.0.1:0"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    std::thread::spawn(move || {
        let mut all = String::new();
        let mut buf = [0u8; 4096];
        while let Ok(n) = stderr.read(&mut buf) {
            if n == 0 {
                break;
            }
            all.push_str(&String::from_utf8_lossy(&buf[..n]));
            if let Some(line) = all.lines().find(|l| l.starts_with("radartrack: dashboard at ")) {
                let _ = tx.send(line.to_owned());
            }
        }
        let _ = tx.send(all);
    });
    let url_line =
        rx.recv_timeout(Duration::from_secs(30)).expect("the demo prints its dashboard address");
    let addr = url_line
        .trim_start_matches("radartrack: dashboard at http://")
        .trim_end_matches('/')
        .to_owned();
    let started = Instant::now();
    std::thread::sleep(Duration::from_secs(total / 2));
    let rss_half = rss_kib(child.id());
    std::thread::sleep(
        Duration::from_secs(total - total / 2)
            .saturating_sub(started.elapsed().saturating_sub(Duration::from_secs(total / 2))),
    );
    let rss_end = rss_kib(child.id());
    let status = http_get(&addr, "/status");
    assert!(
        status.starts_with("HTTP/1.") && status.contains("200"),
        "the dashboard still serves: {status}"
    );
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(child.id() as i32),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let code = child.wait().unwrap().code();
    let mut log = String::new();
    while let Ok(s) = rx.recv_timeout(Duration::from_secs(10)) {
        log = s;
    }
    assert_eq!(code, Some(130), "an interrupted demo exits 130: {log}");
    let summary = log
        .lines()
        .rev()
        .find(|l| l.contains(" frames ("))
        .unwrap_or_else(|| panic!("no summary in {log}"));
    assert!(
        summary.contains("(0 incomplete, 0 dropped, 0 packet gaps)"),
        "no missed frame: {summary}"
    );
    let frames: u64 =
        summary.trim_start_matches("radartrack: ").split(' ').next().unwrap().parse().unwrap();
    // How many frames the simulator manages depends on the machine's load (a timing figure, not asserted);
    // it must have run the whole time.
    assert!(frames >= 10, "only {frames} frames in {total} s");
    assert!(
        rss_end <= rss_half + 4096,
        "resident memory grew from {rss_half} KiB to {rss_end} KiB in the second half"
    );
}
