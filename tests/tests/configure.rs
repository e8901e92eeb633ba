//! `radartrack configure` over a real pseudo-terminal against the radar CLI emulator.

use iwr1843_config::{Firmware, emulator::CliEmulator};

use crate::{
    capture::SMALL_CFG,
    info::RADARTRACK_STUDIO_CFG,
    util::{assert_one_line_error, fixture, run, stderr},
};

fn cfg_file(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("radar.cfg");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

#[test]
fn configure_sends_a_fixture_to_the_demo_and_prints_each_answer() {
    let emu = CliEmulator::builder(Firmware::Demo).build().unwrap();
    let cfg = fixture("cfg/xwr_raw_ros_1843_doppler_v0.cfg");
    let res = run(&[
        "configure",
        "--cfg",
        cfg.to_str().unwrap(),
        "--serial",
        emu.path().to_str().unwrap(),
        "--firmware",
        "demo",
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    let out = String::from_utf8_lossy(&res.stdout);
    assert!(out.contains("frameCfg 0 1 20 0 33 1 0") && out.contains("Done"), "{out}");
    let received = emu.received();
    assert_eq!(received.last().map(String::as_str), Some("sensorStart"), "{received:?}");
}

#[test]
fn configure_detects_studio_cli_and_sends_the_radartrack_profile() {
    let emu = CliEmulator::builder(Firmware::StudioCli).check_baud(true).build().unwrap();
    let (_d, cfg) = cfg_file(RADARTRACK_STUDIO_CFG);
    let res = run(&[
        "configure",
        "--cfg",
        cfg.to_str().unwrap(),
        "--serial",
        emu.path().to_str().unwrap(),
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert!(String::from_utf8_lossy(&res.stdout).contains("studio-cli"));
    assert!(emu.received().iter().any(|l| l.starts_with("frameCfg 0 2 182")));
}

#[test]
fn configure_refuses_an_over_budget_cube_for_the_demo_and_sends_nothing() {
    let emu = CliEmulator::builder(Firmware::Demo).build().unwrap();
    let (_d, cfg) = cfg_file(RADARTRACK_STUDIO_CFG);
    let res = run(&[
        "configure",
        "--cfg",
        cfg.to_str().unwrap(),
        "--serial",
        emu.path().to_str().unwrap(),
        "--firmware",
        "demo",
    ]);
    assert_one_line_error(&res, 2, "nothing was sent");
    assert!(emu.received().iter().all(|l| !l.starts_with("profileCfg")), "{:?}", emu.received());
}

#[test]
fn configure_names_the_command_the_radar_refuses_and_leaves_it_stopped() {
    let emu = CliEmulator::builder(Firmware::StudioCli).error_on("frameCfg", -52).build().unwrap();
    let (_d, cfg) = cfg_file(SMALL_CFG);
    let res = run(&[
        "configure",
        "--cfg",
        cfg.to_str().unwrap(),
        "--serial",
        emu.path().to_str().unwrap(),
        "--firmware",
        "studio-cli",
    ]);
    assert_eq!(res.status.code(), Some(1), "{}", stderr(&res));
    assert!(stderr(&res).contains("frameCfg"), "{}", stderr(&res));
    let received = emu.received();
    assert!(
        !received.iter().any(|l| l == "sensorStart"),
        "nothing after the refusal: {received:?}"
    );
    assert_eq!(
        received.last().map(String::as_str),
        Some("sensorStop"),
        "radar left stopped: {received:?}"
    );
}

#[test]
fn configure_on_a_silent_radar_times_out_naming_the_command() {
    let emu = CliEmulator::builder(Firmware::StudioCli).silent_from("profileCfg").build().unwrap();
    let (_d, cfg) = cfg_file(SMALL_CFG);
    let res = run(&[
        "configure",
        "--cfg",
        cfg.to_str().unwrap(),
        "--serial",
        emu.path().to_str().unwrap(),
        "--firmware",
        "studio-cli",
    ]);
    assert_eq!(res.status.code(), Some(1), "{}", stderr(&res));
    assert!(stderr(&res).contains("profileCfg"), "{}", stderr(&res));
}

#[test]
fn configure_on_a_missing_port_names_it() {
    let (_d, cfg) = cfg_file(SMALL_CFG);
    let res = run(&[
        "configure",
        "--cfg",
        cfg.to_str().unwrap(),
        "--serial",
        "/dev/ttyRADARTRACK9",
        "--firmware",
        "demo",
    ]);
    assert_one_line_error(&res, 1, "/dev/ttyRADARTRACK9");
}
