//! A soak of `radartrack demo` (two minutes in CI, one hour for TESTING.md): the live pipeline at
//! 10 frames/s behind the dashboard keeps its resident memory flat after the first minute, misses no frame,
//! and the dashboard still serves at the end. The figures (frames, resident memory, CPU time) are printed on
//! standard error; `--no-capture` shows them.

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

/// User + system CPU time of `pid` in seconds (fields 14 and 15 of `/proc/<pid>/stat`).
fn cpu_s(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    // The command name may hold spaces; the fields after its closing parenthesis start at field 3.
    let after = &stat[stat.rfind(')').unwrap() + 2..];
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks: u64 = fields[11].parse::<u64>().unwrap() + fields[12].parse::<u64>().unwrap();
    // USER_HZ: Linux reports these fields in 1/100 s on every architecture.
    ticks as f64 / 100.0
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
#[expect(
    clippy::print_stderr,
    reason = "the soak's figures are its report, read with --no-capture"
)]
fn soak_demo_keeps_memory_flat_misses_no_frame_and_keeps_serving() {
    let total = soak_s();
    // The first minute (or the first half of a shorter soak) is warm-up: buffers, the dashboard backlog and
    // the allocator's arenas fill. After it, resident memory must not grow.
    let warm_up = 60.min(total / 2);
    let mut child = radartrack()
        .args(["demo", "--scene", "corridor", "--dashboard", "127.0.0.1:0"])
        // demo writes its estimates to a standard output that is not a terminal; the soak needs none.
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let mut stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    std::thread::spawn(move || {
        let mut all = String::new();
        let mut buf = [0u8; 4096];
        let mut sent = false;
        while let Ok(n) = stderr.read(&mut buf) {
            if n == 0 {
                break;
            }
            all.push_str(&String::from_utf8_lossy(&buf[..n]));
            // Only a whole line: a read may end in the middle of the address.
            let line = all
                .split_inclusive('\n')
                .find(|l| l.ends_with('\n') && l.starts_with("radartrack: dashboard at "));
            if let (false, Some(line)) = (sent, line) {
                let _ = tx.send(line.trim_end().to_owned());
                sent = true;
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
    let rss_start = rss_kib(pid);
    let sleep_until = |t_s: u64| {
        let due = Duration::from_secs(t_s);
        std::thread::sleep(due.saturating_sub(started.elapsed()));
    };
    sleep_until(warm_up);
    let rss_warm = rss_kib(pid);
    let cpu_warm = cpu_s(pid);
    // Sample every 10 s after the warm-up, so a leak that a later free hides is still seen.
    let mut rss_max_after = rss_warm;
    let mut t = warm_up;
    while t < total {
        t = (t + 10).min(total);
        sleep_until(t);
        rss_max_after = rss_max_after.max(rss_kib(pid));
        // Ask the dashboard now and then, as a browser would.
        if t % 60 == 0 {
            let status = http_get(&addr, "/status");
            assert!(status.contains(" 200 "), "the dashboard serves at {t} s: {status}");
        }
    }
    let rss_end = rss_kib(pid);
    let cpu_end = cpu_s(pid);
    let status = http_get(&addr, "/status");
    assert!(
        status.starts_with("HTTP/1.") && status.contains("200"),
        "the dashboard still serves: {status}"
    );
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid as i32),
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
    let frames: u64 =
        summary.trim_start_matches("radartrack: ").split(' ').next().unwrap().parse().unwrap();
    let measured_s = (total - warm_up) as f64;
    eprintln!(
        "soak figures: {total} s; {summary}; RSS {rss_start} KiB at start, {rss_warm} KiB after {warm_up} s, \
         at most {rss_max_after} KiB after that, {rss_end} KiB at the end; CPU {cpu_end:.1} s in all, \
         {:.1} % of one core after the warm-up",
        100.0 * (cpu_end - cpu_warm) / measured_s
    );
    assert!(
        summary.contains("(0 incomplete, 0 dropped, 0 packet gaps)"),
        "no missed frame: {summary}"
    );
    // How many frames the simulator manages depends on the machine's load (a timing figure, not asserted);
    // it must have run the whole time.
    assert!(frames >= 10, "only {frames} frames in {total} s");
    assert!(
        rss_max_after <= rss_warm + 4096,
        "resident memory grew from {rss_warm} KiB after the first {warm_up} s to {rss_max_after} KiB"
    );
}
