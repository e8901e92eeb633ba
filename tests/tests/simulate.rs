//! `radartrack simulate`.

use std::fs;

use radar_hal::{
    AdcFrame, FrameSource as _, RadarConfig,
    sim::{Scene, SimRadar},
    wire,
};

use crate::util::{assert_one_line_error, run};

#[test]
fn simulate_crawl_writes_twenty_radartrack_frames() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let res =
        run(&["simulate", "--scene", "crawl", "--out", out.to_str().unwrap(), "--frames", "20"]);
    assert!(res.status.success(), "{}", crate::util::stderr(&res));
    assert_eq!(fs::metadata(out.join("adc_data.bin")).unwrap().len(), 20 * 2_236_416);
    let frames = fs::read_to_string(out.join("frames.csv")).unwrap();
    assert_eq!(frames.lines().next(), Some("index,timestamp_s,complete,zero_filled_bytes"));
    assert_eq!(frames.lines().count(), 21);
    let truth = fs::read_to_string(out.join("truth.csv")).unwrap();
    assert_eq!(truth.lines().next(), Some("frame,timestamp_s,speed_mps,heading_deg"));
    let speeds: Vec<f64> =
        truth.lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse().unwrap()).collect();
    assert_eq!(speeds.len(), 20);
    assert!(
        speeds.iter().all(|&v| (0.005..=0.04).contains(&v)),
        "crawl is sub-Doppler: {speeds:?}"
    );
    assert!(out.join("capture.cfg").exists() && out.join("capture.toml").exists());
}

#[test]
fn simulated_bytes_decode_to_the_simulators_frames() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let res = run(&[
        "simulate",
        "--scene",
        "walk",
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "2",
        "--seed",
        "5",
    ]);
    assert!(res.status.success(), "{}", crate::util::stderr(&res));
    let config = RadarConfig::radartrack();
    let bytes = fs::read(out.join("adc_data.bin")).unwrap();
    let mut sim = SimRadar::new(config.clone(), Scene::builtin("walk").unwrap(), 5).unwrap();
    let mut expected = AdcFrame::new(config.layout());
    let mut got = AdcFrame::new(config.layout());
    for chunk in bytes.chunks_exact(config.frame_bytes()) {
        sim.read_frame(&mut expected).unwrap();
        wire::decode(chunk, config.iq_order, got.samples_mut()).unwrap();
        assert_eq!(got, expected);
    }
}

#[test]
fn simulate_rejects_an_unknown_scene() {
    let dir = tempfile::tempdir().unwrap();
    let res =
        run(&["simulate", "--scene", "moon", "--out", dir.path().join("x").to_str().unwrap()]);
    assert_one_line_error(&res, 2, "unknown scene 'moon'");
    assert!(!dir.path().join("x").exists(), "nothing created for a refused command");
}

#[test]
fn simulate_rejects_an_unwritable_directory() {
    let res =
        run(&["simulate", "--scene", "crawl", "--out", "/proc/radartrack/x", "--frames", "1"]);
    assert_one_line_error(&res, 2, "/proc/radartrack/x");
}

#[test]
fn simulate_rejects_a_non_empty_directory() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("keep.txt"), b"mine").unwrap();
    let res = run(&[
        "simulate",
        "--scene",
        "crawl",
        "--out",
        dir.path().to_str().unwrap(),
        "--frames",
        "1",
    ]);
    assert_one_line_error(&res, 2, "not empty");
    assert_eq!(fs::read(dir.path().join("keep.txt")).unwrap(), b"mine");
}

#[test]
fn simulate_rejects_a_bad_number() {
    let res = run(&["simulate", "--scene", "crawl", "--out", "/tmp/never", "--frames", "twenty"]);
    assert_eq!(res.status.code(), Some(2));
    assert!(crate::util::stderr(&res).contains("invalid value 'twenty'"));
}
