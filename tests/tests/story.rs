//! The demo's story (no `--scene`: crawl, stop-and-go and walk in turn, each announced) and
//! `estimate --dashboard`, a recording replayed into the dashboard at its frame period.

use std::{
    collections::BTreeMap,
    fs,
    io::{BufRead as _, BufReader, Write as _},
    net::{SocketAddr, TcpStream},
    process::{Child, Stdio},
    sync::mpsc,
    time::{Duration, Instant},
};

use crate::util::{radartrack, run, stderr};

#[test]
fn demo_without_a_scene_tells_the_story_scene_by_scene() {
    let dir = tempfile::tempdir().unwrap();
    let est = dir.path().join("story.csv");
    let res = run(&[
        "demo",
        "--frames",
        "7",
        "--scene-frames",
        "3",
        "--no-dashboard",
        "--out",
        est.to_str().unwrap(),
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    let err = stderr(&res);
    let scenes: Vec<&str> = err.lines().filter(|l| l.contains(": scene ")).collect();
    assert_eq!(scenes.len(), 3, "one announcement per scene: {err}");
    assert!(scenes[0].starts_with("radartrack: frame 0: scene crawl: "), "{err}");
    assert!(scenes[0].contains("below one Doppler bin"), "{err}");
    assert!(scenes[1].starts_with("radartrack: frame 3: scene stopgo: "), "{err}");
    assert!(scenes[2].starts_with("radartrack: frame 6: scene walk: "), "{err}");
    let csv = fs::read_to_string(&est).unwrap();
    assert_eq!(csv.lines().count(), 8, "a header and 7 estimates: {csv}");
    // The crawl frames are below one Doppler bin, the walk frame far above it.
    let bin = radar_hal::RadarConfig::radartrack().velocity_resolution_mps();
    let phase: Vec<f64> =
        csv.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse().unwrap()).collect();
    assert!(phase[..3].iter().all(|&v| v > 0.0 && v < bin), "crawl {phase:?} vs bin {bin}");
    assert!(phase[3] > 0.3 && phase[6] > bin, "stop-and-go and walk move faster: {phase:?}");

    let single = run(&[
        "demo",
        "--scene",
        "crawl",
        "--frames",
        "4",
        "--scene-frames",
        "2",
        "--no-dashboard",
    ]);
    assert!(single.status.success(), "{}", stderr(&single));
    let err = stderr(&single);
    assert_eq!(err.lines().filter(|l| l.contains(": scene crawl")).count(), 1, "{err}");
}

/// Stops `child` with SIGINT and waits (bounded) for it.
fn interrupt(child: &mut Child) -> std::process::ExitStatus {
    let pid = nix::unistd::Pid::from_raw(i32::try_from(child.id()).unwrap());
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGINT).unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("did not stop on SIGINT");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn estimate_replays_a_recording_into_the_dashboard_at_its_frame_period() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim");
    let res =
        run(&["simulate", "--scene", "crawl", "--out", sim.to_str().unwrap(), "--frames", "6"]);
    assert!(res.status.success(), "{}", stderr(&res));
    let est = dir.path().join("est.csv");
    let started = Instant::now();
    let mut child = radartrack()
        .args([
            "estimate",
            sim.to_str().unwrap(),
            "--out",
            est.to_str().unwrap(),
            "--dashboard",
            "localhost:0",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, lines) = mpsc::channel::<String>();
    let stderr_pipe = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr_pipe).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let next_line = |what: &str| -> String {
        lines.recv_timeout(Duration::from_secs(60)).unwrap_or_else(|_| panic!("no {what}"))
    };
    let first = next_line("dashboard line");
    let url = first
        .strip_prefix("radartrack: dashboard at ")
        .and_then(|r| r.split_whitespace().next())
        .unwrap_or_else(|| panic!("{first}"));
    let addr: SocketAddr = url.trim_start_matches("http://").trim_end_matches('/').parse().unwrap();
    assert!(addr.ip().is_loopback(), "{addr}");

    // Read the event stream until the six frames arrived (the backlog replays any missed).
    let mut stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    stream.write_all(b"GET /events HTTP/1.1\r\nHost: test\r\n\r\n").unwrap();
    let mut events: BTreeMap<u64, serde_json::Value> = BTreeMap::new();
    let mut reader = BufReader::new(stream);
    while events.len() < 6 {
        let mut line = String::new();
        assert!(reader.read_line(&mut line).unwrap() > 0, "the stream ended early");
        if let Some(data) = line.trim_end().strip_prefix("data: ")
            && let Ok(v) = serde_json::from_str::<serde_json::Value>(data)
            && let Some(frame) = v["frame"].as_u64()
        {
            events.insert(frame, v);
        }
    }
    // The estimate's own summary line ("6 frames: phase 6, Doppler 6") may come first.
    let finished = (0..3)
        .map(|_| next_line("end-of-replay line"))
        .find(|l| l.contains("replay finished"))
        .unwrap_or_else(|| panic!("no end-of-replay line"));
    let elapsed = started.elapsed();
    assert!(finished.contains("replay finished after 6 frames"), "{finished}");
    // At its own pace: six frames 100 ms apart take at least 0.5 s however fast the machine.
    assert!(elapsed >= Duration::from_millis(500), "replayed in {elapsed:?}");

    let truth = fs::read_to_string(sim.join("truth.csv")).unwrap();
    let bin = radar_hal::RadarConfig::radartrack().velocity_resolution_mps();
    for line in truth.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let frame: u64 = f[0].parse().unwrap();
        let speed: f64 = f[2].parse().unwrap();
        let ev = &events[&frame];
        assert!((ev["truth_speed_mps"].as_f64().unwrap() - speed).abs() < 1e-6, "{ev}");
        assert!(ev["phase_speed_mps"].as_f64().is_some(), "{ev}");
        assert!((ev["doppler_bin_mps"].as_f64().unwrap() - bin).abs() < 1e-12, "{ev}");
    }
    assert!(events[&0]["timestamp_s"].as_f64().unwrap().abs() < 1e-12);

    let status = interrupt(&mut child);
    assert!(status.success(), "Ctrl-C after a finished replay: {status:?}");
    assert_eq!(fs::read_to_string(&est).unwrap().lines().count(), 7, "a complete estimates file");
}
