//! ROS 2 over DDS against a DDS implementation nobody on the project wrote: Eclipse Cyclone DDS (PyPI
//! `cyclonedds`, pinned in `tests/interop/requirements-ros2.txt`, installed into `<workspace>/.venv` by
//! `scripts/setup-tests.sh`), driven by `tests/interop/ros2_listen.py`, which declares the ROS 2 types as
//! IDL and subscribes with the QoS a ROS 2 node uses by default.
//!
//! Everything stays on loopback: radartrack gets `--ros2-interface 127.0.0.1`, Cyclone a `CYCLONEDDS_URI`
//! with the `lo` interface, no multicast and unicast discovery to 127.0.0.1. Each test uses a DDS domain of
//! its own, derived from the process id, so parallel tests (and other checkouts on the machine) never hear
//! each other.

#![allow(
    clippy::float_cmp,
    reason = "values crossed the wire as float64 and are compared bit for bit"
)]

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
    process::{Child, Command, Output, Stdio},
    sync::atomic::{AtomicU16, Ordering},
    time::{Duration, Instant},
};

use radartrack_ros2::{
    cdr,
    msg::{PointCloud2, TwistWithCovarianceStamped},
};
use serde_json::Value;

use crate::util::{radartrack, workspace_root};

const CYCLONE_LOOPBACK: &str = "<CycloneDDS><Domain id=\"any\"><General><Interfaces>\
    <NetworkInterface name=\"lo\"/></Interfaces><AllowMulticast>false</AllowMulticast></General>\
    <Discovery><ParticipantIndex>auto</ParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers>\
    </Discovery></Domain></CycloneDDS>";

/// Longest any child may run.
const CHILD_TIMEOUT: Duration = Duration::from_secs(150);

/// Variance of the unmeasured terms (radartrack-ros2's UNKNOWN_VARIANCE, restated: the test's own value).
const UNKNOWN_VARIANCE: f64 = 1e6;

/// A domain id no other test of this process uses, spread over 1..=232 by the process id.
fn domain_id() -> u16 {
    static NEXT: AtomicU16 = AtomicU16::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let base = u16::try_from(std::process::id() % 46).unwrap();
    1 + (base * 5 + n) % 232
}

fn python() -> PathBuf {
    let python = workspace_root().join(".venv").join("bin").join("python");
    assert!(
        python.exists(),
        "{} is missing: run scripts/setup-tests.sh to create the virtual environment with cyclonedds",
        python.display()
    );
    python
}

/// The Cyclone DDS subscriber, started before the publisher.
fn listen(domain: u16, namespace: &str, args: &[&str]) -> Child {
    Command::new(python())
        .arg(workspace_root().join("tests").join("interop").join("ros2_listen.py"))
        .args(["--domain", &domain.to_string(), "--namespace", namespace])
        .args(args)
        .env("CYCLONEDDS_URI", CYCLONE_LOOPBACK)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// `radartrack ARGS` with `ROS_DOMAIN_ID=domain`, running.
fn radartrack_on(domain: u16, args: &[&str]) -> Child {
    radartrack()
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits for a child at most [`CHILD_TIMEOUT`] (killing it then, and failing), reading its pipes meanwhile so
/// that a large report never blocks it.
fn finish(mut child: Child, what: &str) -> Output {
    let read = |pipe: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            if let Some(mut pipe) = pipe {
                let _ = pipe.read_to_end(&mut bytes);
            }
            bytes
        })
    };
    let stdout = read(child.stdout.take().map(|p| Box::new(p) as Box<dyn std::io::Read + Send>));
    let stderr = read(child.stderr.take().map(|p| Box::new(p) as Box<dyn std::io::Read + Send>));
    let deadline = Instant::now() + CHILD_TIMEOUT;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            let err = stderr.join().unwrap_or_default();
            panic!(
                "{what} did not finish within {} s: {}",
                CHILD_TIMEOUT.as_secs(),
                String::from_utf8_lossy(&err)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    Output { status, stdout: stdout.join().unwrap(), stderr: stderr.join().unwrap() }
}

fn succeeded(out: &Output, what: &str) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{what} failed ({}): {stderr}", out.status);
    stderr
}

/// The listener's JSON report.
fn report(out: &Output) -> Value {
    succeeded(out, "ros2_listen.py");
    let stdout = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(stdout.lines().last().unwrap_or_default())
        .unwrap_or_else(|e| panic!("ros2_listen.py printed no JSON ({e}): {stdout}"))
}

/// One row of the estimates CSV.
#[derive(Debug)]
struct Row {
    frame: u64,
    timestamp_s: f64,
    phase_mps: Option<f64>,
    doppler_mps: Option<f64>,
    heading_deg: Option<f64>,
    phase_sigma: Option<f64>,
    doppler_sigma: Option<f64>,
    static_points: usize,
    dynamic_points: usize,
    yaw_rate: Option<f64>,
    yaw_sigma: Option<f64>,
}

fn read_csv(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert!(lines.next().unwrap().starts_with("frame,timestamp_s,phase_speed_mps"));
    let opt = |s: &str| if s.is_empty() { None } else { Some(s.parse::<f64>().unwrap()) };
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Row {
                frame: f[0].parse().unwrap(),
                timestamp_s: f[1].parse().unwrap(),
                phase_mps: opt(f[2]),
                doppler_mps: opt(f[3]),
                heading_deg: opt(f[4]),
                phase_sigma: opt(f[5]),
                doppler_sigma: opt(f[6]),
                static_points: f[7].parse().unwrap(),
                dynamic_points: f[8].parse().unwrap(),
                yaw_rate: opt(f[12]),
                yaw_sigma: opt(f[13]),
            }
        })
        .collect()
}

fn stamp_s(m: &Value) -> f64 {
    m["sec"].as_f64().unwrap() + m["nanosec"].as_f64().unwrap() * 1e-9
}

/// The CSV row of the frame captured at `stamp` (the CSV keeps microseconds).
fn row_at(rows: &[Row], stamp: f64) -> &Row {
    rows.iter()
        .find(|r| (r.timestamp_s - stamp).abs() < 1.5e-6)
        .unwrap_or_else(|| panic!("no frame of the run was captured at {stamp:.6}"))
}

/// float64 values the listener sent as bit patterns.
fn f64s(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| f64::from_bits(x.as_u64().unwrap())).collect()
}

/// Checks one received twist against the run's estimate of the same frame: speed and sigma to the CSV's
/// six decimals, heading to its three, covariance symmetric, planar block positive, the rest unknown.
fn check_twist(m: &Value, row: &Row, speed: f64, sigma: f64, along_heading: bool) {
    assert_eq!(m["frame_id"], "radar");
    let v = f64s(&m["linear"]);
    let c = f64s(&m["covariance"]);
    assert_eq!(c.len(), 36);
    let angular = f64s(&m["angular"]);
    assert_eq!(angular[..2], [0.0; 2], "roll and pitch rates are not measured");
    match (row.yaw_rate, row.yaw_sigma) {
        (Some(w), Some(s)) => {
            assert!(
                (angular[2] - w).abs() <= 5.01e-7,
                "frame {}: ωz {} vs the CSV's {w}",
                row.frame,
                angular[2]
            );
            assert!(
                (c[35].sqrt() - s).abs() <= 5.01e-7,
                "frame {}: σ(ωz) {} vs {s}",
                row.frame,
                c[35].sqrt()
            );
        }
        _ => {
            assert_eq!(angular[2], 0.0, "frame {}: no yaw rate in the CSV", row.frame);
            assert_eq!(c[35], UNKNOWN_VARIANCE, "frame {}: an unknown yaw rate", row.frame);
        }
    }
    assert_eq!(v[2], 0.0, "vz is not measured");
    let norm = v[0].hypot(v[1]);
    assert!(
        (norm - speed).abs() <= 5.01e-7,
        "frame {}: |v| {norm} vs the CSV's {speed}",
        row.frame
    );
    if let Some(h) = row.heading_deg
        && speed > 0.05
    {
        // REP-103 (x forward, y left) back to the radar's heading, positive to the right.
        let heading = (-v[1]).atan2(v[0]).to_degrees();
        assert!((heading - h).abs() <= 5.01e-4, "frame {}: heading {heading} vs {h}", row.frame);
    }
    for i in 0..6 {
        for j in 0..6 {
            assert_eq!(c[i * 6 + j].to_bits(), c[j * 6 + i].to_bits(), "symmetric ({i},{j})");
            if (i >= 2 || j >= 2) && (i, j) != (5, 5) {
                let want = if i == j { UNKNOWN_VARIANCE } else { 0.0 };
                assert_eq!(c[i * 6 + j], want, "unmeasured term ({i},{j})");
            }
        }
    }
    assert!(c[0] > 0.0 && c[7] > 0.0 && c[0] * c[7] >= c[1] * c[1], "positive planar block {c:?}");
    let sigma_got = if along_heading {
        // Variance along the velocity: the phase estimate's own sigma.
        let u = [v[0] / norm, v[1] / norm];
        (u[0] * (c[0] * u[0] + c[1] * u[1]) + u[1] * (c[6] * u[0] + c[7] * u[1])).sqrt()
    } else {
        // The Doppler sigma is the larger per-axis deviation (axes swap under the rotation).
        c[0].max(c[7]).sqrt()
    };
    assert!(
        (sigma_got - sigma).abs() <= 5.01e-7,
        "frame {}: sigma {sigma_got} vs {sigma}",
        row.frame
    );
}

const POINT_FIELDS: [(&str, u64, u64); 6] = [
    ("x", 0, 7),
    ("y", 4, 7),
    ("z", 8, 7),
    ("radial_velocity", 12, 7),
    ("snr", 16, 7),
    ("label", 20, 2),
];

/// Checks a received cloud's layout and returns its labels.
fn check_cloud_layout(m: &Value) -> Vec<u8> {
    let fields: Vec<(String, u64, u64, u64)> = m["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f[0].as_str().unwrap().to_owned(),
                f[1].as_u64().unwrap(),
                f[2].as_u64().unwrap(),
                f[3].as_u64().unwrap(),
            )
        })
        .collect();
    let want: Vec<(String, u64, u64, u64)> =
        POINT_FIELDS.iter().map(|(n, o, t)| ((*n).to_owned(), *o, *t, 1)).collect();
    assert_eq!(fields, want, "documented point layout");
    assert_eq!((m["height"].as_u64(), m["point_step"].as_u64()), (Some(1), Some(24)));
    assert_eq!(m["is_bigendian"], false);
    let width = m["width"].as_u64().unwrap();
    assert_eq!(m["row_step"].as_u64(), Some(24 * width));
    let data = hex(m["data"].as_str().unwrap());
    assert_eq!(data.len() as u64, 24 * width);
    // The height r·sin φ from the elevated TX: the demo's walls and clutter lie within ±0.4 m of
    // the radar's height (a spurious point may lie anywhere, so the median is checked).
    let mut heights: Vec<f32> =
        data.chunks(24).map(|p| f32::from_le_bytes([p[8], p[9], p[10], p[11]]).abs()).collect();
    assert!(heights.iter().all(|z| z.is_finite()), "{heights:?}");
    heights.sort_by(f32::total_cmp);
    if let Some(median) = heights.get(heights.len() / 2) {
        assert!(*median < 0.4, "median |z| {median} m");
    }
    data.chunks(24)
        .map(|p| {
            assert_eq!(&p[21..24], &[0, 0, 0], "padding");
            p[20]
        })
        .collect()
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len()).step_by(2).map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap()).collect()
}

#[test]
fn demo_publishes_twists_points_and_diagnostics_that_cyclone_dds_receives() {
    let domain = domain_id();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("est.csv");
    let listener = listen(
        domain,
        "/radartrack",
        &["--twists", "8", "--points", "3", "--diagnostics", "2", "--timeout", "90"],
    );
    let demo = radartrack_on(
        domain,
        &[
            "demo",
            "--ros2",
            "--ros2-interface",
            "127.0.0.1",
            "--no-dashboard",
            "--frames",
            "150",
            "--out",
            csv.to_str().unwrap(),
        ],
    );
    let heard = report(&finish(listener, "ros2_listen.py"));
    succeeded(&finish(demo, "radartrack demo --ros2"), "radartrack demo --ros2");
    assert_eq!(heard["reason"], "complete", "every topic delivered: {heard}");
    let rows = read_csv(&csv);
    assert_eq!(rows.len(), 150);

    for m in heard["phase"].as_array().unwrap() {
        let row = row_at(&rows, stamp_s(m));
        let speed = row.phase_mps.expect("a phase twist only for a frame with a phase estimate");
        check_twist(m, row, speed, row.phase_sigma.unwrap(), true);
    }
    for m in heard["doppler"].as_array().unwrap() {
        let row = row_at(&rows, stamp_s(m));
        let speed =
            row.doppler_mps.expect("a Doppler twist only for a frame with a Doppler estimate");
        check_twist(m, row, speed, row.doppler_sigma.unwrap(), false);
    }
    // Each frame's cloud carries the run's static/dynamic split of that frame.
    for m in heard["points"].as_array().unwrap() {
        let labels = check_cloud_layout(m);
        let row = row_at(&rows, stamp_s(m));
        assert_eq!(m["frame_id"], "radar");
        let count = |l: u8| labels.iter().filter(|&&x| x == l).count();
        assert_eq!(
            (count(1), count(2)),
            (row.static_points, row.dynamic_points),
            "frame {}: static and dynamic labels",
            row.frame
        );
        assert!(labels.iter().all(|&l| l <= 2));
    }
    let diag = &heard["diagnostics"][0]["status"][0];
    assert_eq!(diag["name"], "radartrack: capture");
    assert!(diag["hardware_id"].as_str().unwrap().contains("simulated"));
    for key in ["frames", "incomplete_frames", "packet_gaps", "frames_dropped", "latency_ms"] {
        assert!(diag["values"][key].is_string(), "diagnostics carry {key}: {diag}");
    }
    let frames: Vec<u64> = heard["diagnostics"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["status"][0]["values"]["frames"].as_str().unwrap().parse().unwrap())
        .collect();
    assert!(
        frames.windows(2).all(|w| w[0] < w[1]),
        "frame counts grow between reports: {frames:?}"
    );
    // QoS: ROS 2's default reader matched the reliable twists, the sensor-data reader the points; a
    // reliable reader never matches the best-effort point cloud (what the docs warn about).
    for topic in ["phase", "doppler", "points", "diagnostics"] {
        assert!(heard["matched"][topic].as_u64().unwrap() >= 1, "{topic} matched: {heard}");
    }
    assert_eq!(heard["points_reliable"], 0);
    assert_eq!(heard["points_reliable_matched"], 0);
}

#[test]
fn demo_runs_without_subscribers_and_past_one_that_leaves_or_dies() {
    let domain = domain_id();
    let dir = tempfile::tempdir().unwrap();
    // Nobody listening.
    let alone = dir.path().join("alone.csv");
    let demo = radartrack_on(
        domain,
        &[
            "demo",
            "--ros2",
            "--ros2-interface",
            "127.0.0.1",
            "--no-dashboard",
            "--frames",
            "30",
            "--out",
            alone.to_str().unwrap(),
        ],
    );
    let stderr = succeeded(&finish(demo, "demo without subscribers"), "demo without subscribers");
    assert_eq!(read_csv(&alone).len(), 30);
    assert!(stderr.contains("radartrack: 30 frames"), "{stderr}");

    // One subscriber leaves after its first twists, one is killed, one stays to the end.
    let csv = dir.path().join("est.csv");
    let leaver = listen(domain, "/radartrack", &["--leave-after", "4", "--timeout", "90"]);
    let mut victim = listen(domain, "/radartrack", &["--timeout", "90"]);
    let stayer = listen(domain, "/radartrack", &["--idle", "5", "--timeout", "120"]);
    let demo = radartrack_on(
        domain,
        &[
            "demo",
            "--ros2",
            "--ros2-interface",
            "127.0.0.1",
            "--no-dashboard",
            "--frames",
            "200",
            "--out",
            csv.to_str().unwrap(),
        ],
    );
    let left = report(&finish(leaver, "the subscriber that leaves"));
    assert_eq!(left["reason"], "left");
    let _ = victim.kill();
    let _ = victim.wait();
    let stderr = succeeded(&finish(demo, "demo with subscribers leaving"), "demo");
    let rows = read_csv(&csv);
    assert_eq!(rows.len(), 200, "every frame processed");
    assert!(stderr.contains("radartrack: 200 frames"), "{stderr}");
    let stayed = report(&finish(stayer, "the subscriber that stays"));
    // The stayer kept receiving after the first one left: twists stamped well after its last one.
    let last_left = left["phase"]
        .as_array()
        .unwrap()
        .iter()
        .chain(left["doppler"].as_array().unwrap())
        .map(stamp_s)
        .fold(0.0, f64::max);
    let later = stayed["doppler"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| stamp_s(m) > last_left + 1.0)
        .count();
    assert!(later >= 5, "twists after the first subscriber left: {later}");
}

/// Messages of `topic` in an MCAP file, keyed by their stamp in nanoseconds.
fn mcap_messages<T: serde::de::DeserializeOwned>(path: &Path, topic: &str) -> BTreeMap<u64, T> {
    let bytes = std::fs::read(path).unwrap();
    let mut out = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic == topic {
            out.insert(message.log_time, cdr::decode::<T>(&message.data).unwrap());
        }
    }
    out
}

fn stamp_ns(m: &Value) -> u64 {
    m["sec"].as_u64().unwrap() * 1_000_000_000 + m["nanosec"].as_u64().unwrap()
}

#[test]
fn estimate_replays_a_recording_at_its_pace_with_the_messages_of_its_mcap_file() {
    let domain = domain_id();
    let dir = tempfile::tempdir().unwrap();
    let capture = dir.path().join("capture");
    let out = crate::util::run(&[
        "simulate",
        "--scene",
        "walk",
        "--frames",
        "40",
        "--out",
        capture.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let mcap_path = dir.path().join("est.mcap");
    let listener = listen(domain, "/robot1/radar", &["--idle", "4", "--timeout", "90"]);
    let started = Instant::now();
    let estimate = radartrack_on(
        domain,
        &[
            "estimate",
            capture.to_str().unwrap(),
            "--out",
            mcap_path.to_str().unwrap(),
            "--ros2",
            "--ros2-interface",
            "127.0.0.1",
            "--ros2-namespace",
            "/robot1/radar",
            "--ros2-frame-id",
            "radar_front",
        ],
    );
    succeeded(&finish(estimate, "radartrack estimate --ros2"), "estimate --ros2");
    let elapsed = started.elapsed();
    let heard = report(&finish(listener, "ros2_listen.py"));
    // At the recording's own pace: 40 frames 0.1 s apart take at least 3.9 s.
    assert!(elapsed >= Duration::from_millis(3900), "replayed in {elapsed:?}");

    let phase: BTreeMap<u64, TwistWithCovarianceStamped> =
        mcap_messages(&mcap_path, "/radartrack/phase/twist");
    let doppler: BTreeMap<u64, TwistWithCovarianceStamped> =
        mcap_messages(&mcap_path, "/radartrack/doppler/twist");
    let clouds: BTreeMap<u64, PointCloud2> = mcap_messages(&mcap_path, "/radartrack/points");
    assert_eq!(clouds.len(), 40);
    for (name, file) in [("phase", &phase), ("doppler", &doppler)] {
        let got = heard[name].as_array().unwrap();
        assert!(got.len() >= 10, "{name}: {} twists heard", got.len());
        for m in got {
            assert_eq!(m["frame_id"], "radar_front");
            let want = &file[&stamp_ns(m)].twist;
            let l = want.twist.linear;
            assert_eq!(f64s(&m["linear"]), [l.x, l.y, l.z], "{name} twist equals the file's");
            assert_eq!(f64s(&m["covariance"]), want.covariance.to_vec());
        }
    }
    let got = heard["points"].as_array().unwrap();
    assert!(got.len() >= 10, "{} clouds heard", got.len());
    for m in got {
        check_cloud_layout(m);
        let want = &clouds[&stamp_ns(m)];
        assert_eq!(m["width"].as_u64(), Some(u64::from(want.width)));
        assert_eq!(
            hex(m["data"].as_str().unwrap()),
            want.data,
            "points equal the file's, byte for byte"
        );
    }
}

#[test]
fn bad_ros2_options_are_usage_errors() {
    let out = crate::util::run(&[
        "demo",
        "--ros2",
        "--ros2-namespace",
        "radartrack",
        "--frames",
        "1",
        "--no-dashboard",
    ]);
    crate::util::assert_one_line_error(&out, 2, "namespace");
    let out = radartrack()
        .args(["demo", "--ros2", "--frames", "1", "--no-dashboard"])
        .env("ROS_DOMAIN_ID", "300")
        .output()
        .unwrap();
    crate::util::assert_one_line_error(&out, 2, "ROS_DOMAIN_ID");
    let out =
        crate::util::run(&["demo", "--ros2-frame-id", "x", "--frames", "1", "--no-dashboard"]);
    assert_eq!(out.status.code(), Some(2), "--ros2-frame-id needs --ros2");
}
