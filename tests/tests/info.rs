//! `radartrack info`.

use crate::util::{assert_one_line_error, fixture, run};

/// The RadarTrack profile of the fixtures README as a studio_cli configuration.
pub(crate) const RADARTRACK_STUDIO_CFG: &str = "\
sensorStop
flushCfg
dfeDataOutputMode 1
channelCfg 15 7 0
adcCfg 2 1
adcbufCfg -1 0 1 1 1
profileCfg 0 77 7 6 65 0 0 60.012 1 256 4400 0 0 30
chirpCfg 0 0 0 0 0 0 0 1
chirpCfg 1 1 0 0 0 0 0 4
chirpCfg 2 2 0 0 0 0 0 2
frameCfg 0 2 182 0 100 1 0
lowPower 0 0
lvdsStreamCfg -1 0 1 0
sensorStart
";

fn json(args: &[&str]) -> (serde_json::Value, std::process::Output) {
    let out = run(args);
    let value = serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null);
    (value, out)
}

#[test]
fn every_fixture_cfg_is_valid_for_the_demo_firmware() {
    for name in [
        "xwr18xx_visualizer_2tx_256.cfg",
        "xwr_raw_ros_1843_doppler_v0.cfg",
        "xwr_raw_ros_1843_range_v0.cfg",
    ] {
        let path = fixture(&format!("cfg/{name}"));
        let (v, out) = json(&["info", "--cfg", path.to_str().unwrap(), "--json"]);
        assert!(out.status.success(), "{name}: {}", crate::util::stderr(&out));
        assert_eq!(v["violations"].as_array().map(Vec::len), Some(0), "{name}: {v}");
        for key in [
            "range_resolution_m",
            "max_range_m",
            "velocity_resolution_mps",
            "max_velocity_mps",
            "chirp_period_s",
            "loop_period_s",
            "frame_bytes",
            "data_rate_bps",
        ] {
            assert!(v[key].is_number(), "{name}: {key} missing in {v}");
        }
    }
}

#[test]
fn visualizer_fixture_derives_its_figures() {
    // 256 samples at 5209 ksps, 70 MHz/µs: range resolution c/(2·70e12·256/5.209e6) = 0.0436 m;
    // 2 TX × 4 RX × 256 × 16 loops × 4 B = 131,072 B per frame; chirp 429 + 57.14 µs.
    let path = fixture("cfg/xwr18xx_visualizer_2tx_256.cfg");
    let (v, _) = json(&["info", "--cfg", path.to_str().unwrap(), "--json"]);
    assert!((v["range_resolution_m"].as_f64().unwrap() - 0.04357).abs() < 2e-4, "{v}");
    assert_eq!(v["frame_bytes"].as_u64(), Some(131_072));
    assert!((v["chirp_period_s"].as_f64().unwrap() - 486.14e-6).abs() < 1e-9);
}

#[test]
fn radartrack_profile_fits_studio_cli_but_not_the_demo_l3() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("radartrack.cfg");
    std::fs::write(&path, RADARTRACK_STUDIO_CFG).unwrap();
    let (v, out) =
        json(&["info", "--cfg", path.to_str().unwrap(), "--firmware", "studio-cli", "--json"]);
    assert!(out.status.success(), "{}", crate::util::stderr(&out));
    assert_eq!(v["frame_bytes"].as_u64(), Some(2_236_416));
    assert!((v["loop_period_s"].as_f64().unwrap() - 216e-6).abs() < 1e-12);
    let (v, out) = json(&["info", "--cfg", path.to_str().unwrap(), "--firmware", "demo", "--json"]);
    assert_eq!(out.status.code(), Some(2));
    let l3 = v["violations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["message"].as_str().unwrap().contains("L3"))
        .expect("an L3 violation");
    let msg = l3["message"].as_str().unwrap();
    assert!(
        msg.contains("2,236,416") && msg.contains("1,048,576") && msg.contains("80 loops"),
        "{msg}"
    );
    assert_eq!(l3["command"], "frameCfg");
    assert_eq!(l3["line"], 11);
}

#[test]
fn info_on_a_missing_file_names_it() {
    let out = run(&["info", "--cfg", "/nonexistent/radar.cfg"]);
    assert_one_line_error(&out, 2, "/nonexistent/radar.cfg");
}

#[test]
fn info_on_a_bad_line_names_the_line_and_command() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.cfg");
    std::fs::write(&path, "sensorStop\nprofileCfg 0 77 7\n").unwrap();
    let out = run(&["info", "--cfg", path.to_str().unwrap()]);
    assert_one_line_error(&out, 2, "profileCfg");
    assert!(crate::util::stderr(&out).contains('2'), "line number");
}

#[test]
fn info_on_a_binary_file_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("blob.cfg");
    std::fs::write(&path, [0u8, 159, 146, 150, 255, 0, 1]).unwrap();
    let out = run(&["info", "--cfg", path.to_str().unwrap()]);
    assert_one_line_error(&out, 2, "blob.cfg");
}
