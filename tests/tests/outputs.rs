//! Where estimates go, as a new user meets it (issue 17): the `--out` file's extension decides the format
//! in every command, `--format` only speaks for standard output, outputs are checked before any work,
//! existing files are replaced only with `--force`, an interrupted `simulate` leaves a consistent
//! directory, a simulated capture is stamped with the time it was made, and the MCAP file holds the ROS 2
//! message model in its CDR encoding.

use std::{
    fs,
    path::{Path, PathBuf},
    process::Output,
    time::{Duration, Instant, SystemTime},
};

use nix::{sys::signal::Signal, unistd::Pid};

use radartrack_ros2::{cdr, msg::TwistWithCovarianceStamped};

use crate::util::{assert_one_line_error, radartrack, run, stderr};

fn simulated(scene: &str, frames: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cap");
    let res =
        run(&["simulate", "--scene", scene, "--out", out.to_str().unwrap(), "--frames", frames]);
    assert!(res.status.success(), "{}", stderr(&res));
    (dir, out)
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Every line of `text` is a JSON object with a frame number.
fn assert_json_lines(text: &str, rows: usize, what: &str) {
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), rows, "{what}: {text}");
    for line in lines {
        let v: serde_json::Value =
            serde_json::from_str(line).unwrap_or_else(|e| panic!("{what}: not JSON ({e}): {line}"));
        assert!(v["frame"].is_u64(), "{what}: {line}");
    }
}

/// The topics and log times (ns) of the messages of an MCAP file.
fn mcap_messages(path: &Path) -> Vec<(String, u64)> {
    let bytes = fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.topic.clone(), m.log_time)
        })
        .collect()
}

fn demo(args: &[&str]) -> Output {
    let mut all = vec!["demo", "--scene", "oblique", "--frames", "3", "--no-dashboard"];
    all.extend(args);
    run(&all)
}

#[test]
fn estimate_out_jsonl_writes_json_lines_without_format() {
    // The failing case of issue 17: `--out x.jsonl` wrote CSV.
    let (d, cap) = simulated("oblique", "3");
    let out = d.path().join("est.jsonl");
    let res = run(&["estimate", p(&cap), "--out", p(&out)]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert_json_lines(&fs::read_to_string(&out).unwrap(), 3, "estimate --out est.jsonl");
}

#[test]
fn demo_out_follows_the_extension_for_csv_jsonl_and_mcap() {
    // The failing case of issue 17: `demo --out x.mcap` (and .jsonl) wrote CSV with exit 0.
    let d = tempfile::tempdir().unwrap();
    let mcap = d.path().join("live.mcap");
    let res = demo(&["--out", p(&mcap)]);
    assert!(res.status.success(), "{}", stderr(&res));
    let bytes = fs::read(&mcap).unwrap();
    assert!(bytes.starts_with(b"\x89MCAP0\r\n"), "an MCAP file");
    let topics: Vec<String> = mcap_messages(&mcap).into_iter().map(|(t, _)| t).collect();
    assert!(topics.iter().any(|t| t == "/radartrack/phase/twist"), "{topics:?}");
    assert!(topics.iter().any(|t| t == "/radartrack/doppler/twist"), "{topics:?}");

    let jsonl = d.path().join("live.jsonl");
    let res = demo(&["--out", p(&jsonl)]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert_json_lines(&fs::read_to_string(&jsonl).unwrap(), 3, "demo --out live.jsonl");

    let csv = d.path().join("live.csv");
    let res = demo(&["--out", p(&csv)]);
    assert!(res.status.success(), "{}", stderr(&res));
    let text = fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("frame,timestamp_s,phase_speed_mps,"), "{text}");
    assert_eq!(text.lines().count(), 4, "a header and 3 frames: {text}");
}

#[test]
fn a_format_that_contradicts_the_extension_is_a_usage_error() {
    let (d, cap) = simulated("oblique", "2");
    let out = d.path().join("est.jsonl");
    let res = run(&["estimate", p(&cap), "--out", p(&out), "--format", "csv"]);
    assert_one_line_error(&res, 2, "--format csv contradicts --out");
    assert!(!out.exists());
    let res = demo(&["--out", p(&out), "--format", "csv"]);
    assert_one_line_error(&res, 2, "--format csv contradicts --out");
    assert!(!out.exists());
    let res = run(&["estimate", p(&cap), "--out", p(&d.path().join("est.txt"))]);
    assert_one_line_error(&res, 2, "expected .csv, .jsonl or .mcap");
    // --format still chooses standard output's format.
    let res = run(&["estimate", p(&cap), "--format", "jsonl"]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert_json_lines(&String::from_utf8_lossy(&res.stdout), 2, "estimate --format jsonl");
}

#[test]
fn estimate_into_an_existing_directory_fails_before_any_work() {
    // The failing case of issue 17: all the work was done, then the rename failed and d2.partial stayed.
    let (d, cap) = simulated("oblique", "2");
    let d2 = d.path().join("d2");
    fs::create_dir(&d2).unwrap();
    let res = run(&["estimate", p(&cap), "--out", p(&d2)]);
    assert_one_line_error(&res, 2, "is a directory");
    assert!(!d.path().join("d2.partial").exists(), "no partial output");
    assert_eq!(fs::read_dir(&d2).unwrap().count(), 0, "the directory is left alone");
    let missing = d.path().join("no-such-dir").join("est.csv");
    let res = run(&["estimate", p(&cap), "--out", p(&missing)]);
    assert_one_line_error(&res, 2, "does not exist");
}

#[test]
fn existing_outputs_are_replaced_only_with_force_in_every_command() {
    let (d, cap) = simulated("oblique", "2");
    let old = b"someone's file".as_slice();
    // Estimate files: estimate and demo.
    for (command, args) in [
        ("estimate", vec!["estimate", p(&cap)]),
        ("demo", vec!["demo", "--scene", "oblique", "--frames", "2", "--no-dashboard"]),
    ] {
        let out = d.path().join(format!("{command}.csv"));
        fs::write(&out, old).unwrap();
        let mut refused = args.clone();
        refused.extend(["--out", p(&out)]);
        assert_one_line_error(&run(&refused), 2, "use --force");
        assert_eq!(fs::read(&out).unwrap(), old, "{command} left the file alone");
        refused.push("--force");
        let res = run(&refused);
        assert!(res.status.success(), "{command} --force: {}", stderr(&res));
        assert!(fs::read_to_string(&out).unwrap().starts_with("frame,"), "{command} replaced it");
    }
    // Capture directories: simulate and convert replace a capture only with --force, and never
    // anything radartrack did not write.
    let copy = d.path().join("copy");
    let res = run(&["convert", p(&cap), "--out", p(&copy)]);
    assert!(res.status.success(), "{}", stderr(&res));
    let simulate = vec!["simulate", "--scene", "oblique", "--frames", "1", "--out", p(&cap)];
    let convert = vec!["convert", p(&cap), "--out", p(&copy)];
    for (args, dir) in [(simulate, &cap), (convert, &copy)] {
        let what = args[0];
        assert_one_line_error(&run(&args), 2, "--force");
        let mut forced = args.clone();
        forced.push("--force");
        let res = run(&forced);
        assert!(res.status.success(), "{what} --force: {}", stderr(&res));
        assert!(dir.join("capture.toml").exists(), "{what} wrote a capture");
        fs::write(dir.join("notes.txt"), old).unwrap();
        assert_one_line_error(&run(&forced), 2, "notes.txt");
        assert_eq!(fs::read(dir.join("notes.txt")).unwrap(), old, "{what} kept notes.txt");
        fs::remove_file(dir.join("notes.txt")).unwrap();
    }
    // The emulator's --sent file.
    let sent = d.path().join("sent.bin");
    fs::write(&sent, old).unwrap();
    let res = run(&["emulate-dca", "--pattern", "--config-port", "0", "--sent", p(&sent)]);
    assert_one_line_error(&res, 2, "use --force");
    assert_eq!(fs::read(&sent).unwrap(), old);
}

/// The first data row's `timestamp_s` of a CSV file.
fn first_timestamp_s(csv: &str) -> f64 {
    csv.lines().nth(1).unwrap().split(',').nth(1).unwrap().parse().unwrap()
}

fn unix_now_s() -> f64 {
    SystemTime::now().duration_since(SystemTime::UNIX_EPOCH).unwrap().as_secs_f64()
}

#[test]
fn a_simulated_capture_is_stamped_with_the_time_it_was_made() {
    // The failing case of issue 17: the MCAP of a simulated capture started at 1970.
    let before_s = unix_now_s();
    let (d, cap) = simulated("oblique", "3");
    let after_s = unix_now_s();
    let toml: toml::Table = fs::read_to_string(cap.join("capture.toml")).unwrap().parse().unwrap();
    let started_s = toml["info"]["started_unix_s"].as_float().unwrap();
    assert!((before_s..=after_s).contains(&started_s), "{started_s} in [{before_s}, {after_s}]");
    for file in ["frames.csv", "truth.csv"] {
        let t = first_timestamp_s(&fs::read_to_string(cap.join(file)).unwrap());
        assert!((t - started_s).abs() < 1e-3, "{file} starts at the capture's start: {t}");
    }
    let mcap = d.path().join("est.mcap");
    let res = run(&["estimate", p(&cap), "--out", p(&mcap)]);
    assert!(res.status.success(), "{}", stderr(&res));
    let messages = mcap_messages(&mcap);
    assert!(!messages.is_empty());
    for (topic, log_time_ns) in messages {
        let t = log_time_ns as f64 * 1e-9;
        assert!(
            t >= before_s - 1.0 && t <= after_s + 1.0,
            "{topic} stamped {t}, made at {started_s}"
        );
    }
}

/// Waits (bounded) until `path` holds at least `lines` lines.
fn wait_for_lines(path: &Path, lines: usize) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while fs::read_to_string(path).map_or(0, |s| s.lines().count()) < lines {
        assert!(Instant::now() < deadline, "{} never reached {lines} lines", path.display());
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn an_interrupted_simulate_leaves_files_that_agree() {
    // The failing case of issue 17: after SIGINT, capture.toml said status "recording" and frames 0,
    // truth.csv was empty and frames.csv listed 25 frames.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("walk");
    let mut child = radartrack()
        .args(["simulate", "--scene", "walk", "--out", p(&out), "--frames", "1000"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // frames.csv is written as frames go; wait for a few frames, then interrupt.
    wait_for_lines(&out.join("frames.csv"), 3);
    nix::sys::signal::kill(Pid::from_raw(i32::try_from(child.id()).unwrap()), Signal::SIGINT)
        .unwrap();
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let frames = fs::read_to_string(out.join("frames.csv")).unwrap().lines().count() - 1;
    let truth = fs::read_to_string(out.join("truth.csv")).unwrap();
    assert!(
        truth.starts_with("frame,timestamp_s,speed_mps,heading_deg,vx_mps,vy_mps,yaw_rate_dps\n"),
        "{truth}"
    );
    assert_eq!(truth.lines().count() - 1, frames, "truth.csv has a row per frame");
    let toml: toml::Table = fs::read_to_string(out.join("capture.toml")).unwrap().parse().unwrap();
    assert_eq!(toml["frames"].as_integer(), Some(i64::try_from(frames).unwrap()), "{toml}");
    assert_ne!(toml["status"].as_str(), Some("recording"), "{toml}");
    assert_eq!(toml["statistics"]["interrupted"].as_bool(), Some(true), "{toml}");
    assert!((2..1000).contains(&frames), "{frames} frames");
    let bytes = fs::metadata(out.join("adc_data.bin")).unwrap().len();
    let frame_bytes = toml["info"]["frame_bytes"].as_integer().unwrap() as u64;
    assert_eq!(bytes, frames as u64 * frame_bytes, "adc_data.bin holds exactly the listed frames");
    // And estimate reads it whole.
    let res = run(&["estimate", p(&out)]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert_eq!(String::from_utf8_lossy(&res.stdout).lines().count(), frames + 1);
}

#[test]
fn the_mcap_twists_are_the_ros2_message_model_in_cdr_with_the_estimated_speeds() {
    // Issue 17's "Reuse": the MCAP writer encodes the ROS 2 sink's message model with its serde CDR
    // encoding (radartrack_ros2::{msg, cdr}), not CDR by hand. Decoded with that model, each twist
    // carries the frame_id, and its planar speed is the estimate's.
    let (d, cap) = simulated("oblique", "4");
    let (mcap, jsonl) = (d.path().join("est.mcap"), d.path().join("est.jsonl"));
    for out in [&mcap, &jsonl] {
        let res = run(&["estimate", p(&cap), "--out", p(out)]);
        assert!(res.status.success(), "{}", stderr(&res));
    }
    let rows: Vec<serde_json::Value> = fs::read_to_string(&jsonl)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), 4);
    let bytes = fs::read(&mcap).unwrap();
    for (topic, speed) in [
        ("/radartrack/phase/twist", "phase_speed_mps"),
        ("/radartrack/doppler/twist", "doppler_speed_mps"),
    ] {
        let twists: Vec<(u64, TwistWithCovarianceStamped)> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(Result::unwrap)
            .filter(|m| m.channel.topic == topic)
            .map(|m| (m.log_time, cdr::decode(&m.data).unwrap()))
            .collect();
        assert!(!twists.is_empty(), "{topic}");
        let mut matched = 0;
        for (log_time, twist) in &twists {
            assert_eq!(twist.header.frame_id, "radar", "{topic}");
            let stamp = twist.header.stamp;
            let stamp_ns =
                u64::try_from(stamp.sec).unwrap() * 1_000_000_000 + u64::from(stamp.nanosec);
            assert_eq!(stamp_ns, *log_time, "{topic}: the header stamp is the log time");
            let row = rows
                .iter()
                .find(|r| (r["timestamp_s"].as_f64().unwrap() * 1e9 - *log_time as f64).abs() < 1e3)
                .unwrap_or_else(|| panic!("{topic}: no estimate at {log_time} ns"));
            if let Some(v) = row[speed].as_f64() {
                let l = twist.twist.twist.linear;
                assert!((l.x.hypot(l.y) - v).abs() < 1e-9, "{topic}: {l:?} vs {speed} {v}");
                matched += 1;
            }
        }
        assert!(matched >= 3, "{topic}: {matched} twists with a speed");
    }
}
