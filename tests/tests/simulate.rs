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
    // The first four columns are those of earlier versions, so their readers keep working.
    assert_eq!(
        truth.lines().next(),
        Some("frame,timestamp_s,speed_mps,heading_deg,vx_mps,vy_mps,yaw_rate_dps")
    );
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
fn simulate_a_scene_with_its_own_config_writes_that_config_and_the_truth_vector() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c");
    let res = run(&[
        "simulate",
        "--scene",
        "still-clutter",
        "--out",
        out.to_str().unwrap(),
        "--frames",
        "2",
        "--seed",
        "3",
    ]);
    assert!(res.status.success(), "{}", crate::util::stderr(&res));
    let scene = Scene::builtin("still-clutter").unwrap();
    let config = scene.config.clone().unwrap();
    // 255 loops x 2 TX x 4 RX x 128 samples x 4 bytes, I first on the wire.
    assert_eq!(config.frame_bytes(), 1_044_480);
    let bytes = fs::read(out.join("adc_data.bin")).unwrap();
    assert_eq!(bytes.len(), 2 * config.frame_bytes());
    let mut sim = SimRadar::for_scene(scene, 3).unwrap();
    let (mut expected, mut got) = (AdcFrame::new(config.layout()), AdcFrame::new(config.layout()));
    for chunk in bytes.chunks_exact(config.frame_bytes()) {
        sim.read_frame(&mut expected).unwrap();
        wire::decode(chunk, radar_hal::IqOrder::IFirst, got.samples_mut()).unwrap();
        assert_eq!(got, expected);
    }
    let cfg = fs::read_to_string(out.join("capture.cfg")).unwrap();
    assert!(cfg.contains(" 128 4000 "), "128 samples at 4000 ksps in profileCfg: {cfg}");
    let truth = fs::read_to_string(out.join("truth.csv")).unwrap();
    for line in truth.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), 7, "{line}");
        assert!(v[2].abs() < 1e-12 && v[4].abs() < 1e-12 && v[5].abs() < 1e-12, "still: {line}");
    }
}

#[test]
fn simulate_help_lists_every_catalogued_scene_with_its_description() {
    let res = run(&["simulate", "--help"]);
    assert!(res.status.success());
    let help = String::from_utf8(res.stdout).unwrap();
    for (name, description) in Scene::catalogue() {
        let line = help
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("{name} ")))
            .unwrap_or_else(|| panic!("{name} missing from --help:\n{help}"));
        let first_words: String =
            description.split_whitespace().take(4).collect::<Vec<_>>().join(" ");
        assert!(line.contains(&first_words), "{name}: {line}");
    }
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
