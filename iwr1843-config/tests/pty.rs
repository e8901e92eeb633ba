//! The transport and `Iwr1843` against `CliEmulator` over a real pty.

use std::time::Duration;

use iwr1843_config::{
    CliCommand, Error, Firmware, Iwr1843, TransportError, Verdict, detect_firmware_with,
    emulator::CliEmulator,
};
use radar_hal::{ErrorKind, RadarConfig, RadarControl as _};

use crate::util::{
    ANSWER_TIMEOUT, FIXTURES, command_lines, fixture, open, quick, radartrack_studio_cfg,
};

#[test]
fn every_fixture_configures_the_demo_emulator_line_by_line() {
    for name in FIXTURES {
        let emulator = CliEmulator::builder(Firmware::Demo).build().unwrap();
        let cfg = fixture(name);
        let mut answers = Vec::new();
        open(&emulator, Firmware::Demo)
            .send_cfg(&cfg, |cmd, a| answers.push((cmd.line_no, a.clone())))
            .unwrap();
        // The cfg, then the clean sensorStop of dropping a started radar.
        let expected: Vec<String> =
            command_lines(&cfg).into_iter().chain(["sensorStop".to_owned()]).collect();
        assert_eq!(emulator.received(), expected, "{name}");
        assert!(
            answers.iter().all(|(_, a)| matches!(a.verdict, Verdict::Done | Verdict::Ignored(_))),
            "{name}: {answers:?}"
        );
        assert_eq!(
            answers[0].1.verdict,
            Verdict::Ignored("Sensor is already stopped".into()),
            "{name}"
        );
    }
}

#[test]
fn studio_cli_takes_the_radartrack_profile_despite_error_54_on_the_leading_stop() {
    let emulator = CliEmulator::builder(Firmware::StudioCli).build().unwrap();
    let cfg = radartrack_studio_cfg();
    let mut first = None;
    open(&emulator, Firmware::StudioCli)
        .send_cfg(&cfg, |_, a| _ = first.get_or_insert(a.clone()))
        .unwrap();
    assert_eq!(first.unwrap().to_string(), "Error -54 (sensor already started or already stopped)");
    assert_eq!(emulator.received()[..command_lines(&cfg).len()], command_lines(&cfg)[..]);
}

#[test]
fn demo_refuses_the_radartrack_profile_before_sending_anything() {
    let emulator = CliEmulator::builder(Firmware::Demo).build().unwrap();
    let cfg =
        iwr1843_config::from_radar_config(&RadarConfig::radartrack(), Firmware::Demo).unwrap();
    let err = open(&emulator, Firmware::Demo).send_cfg(&cfg, |_, _| {}).unwrap_err();
    assert!(
        matches!(&err, Error::Invalid { .. }) && err.to_string().contains("2,236,416 B"),
        "{err}"
    );
    assert!(emulator.received().is_empty(), "{:?}", emulator.received());
}

#[test]
fn demo_emulator_hangs_silently_on_an_over_budget_cube_and_the_timeout_names_sensor_start() {
    let emulator = CliEmulator::builder(Firmware::Demo).build().unwrap();
    let cfg =
        iwr1843_config::from_radar_config(&RadarConfig::radartrack(), Firmware::Demo).unwrap();
    let mut radar = open(&emulator, Firmware::Demo);
    quick(&mut radar);
    let err = radar.send_cfg_unchecked(&cfg, |_, _| {}).unwrap_err();
    assert!(
        matches!(&err, Error::Transport(TransportError::Timeout { command, received, .. })
        if command == "sensorStart" && received.contains("Init Calibration Status")),
        "{err}"
    );
}

#[test]
fn a_refused_command_stops_the_send_names_its_line_and_leaves_the_sensor_stopped() {
    let emulator =
        CliEmulator::builder(Firmware::Demo).error_on("frameCfg", -3109).build().unwrap();
    let cfg = fixture("xwr_raw_ros_1843_range_v0.cfg");
    let err = open(&emulator, Firmware::Demo).send_cfg(&cfg, |_, _| {}).unwrap_err();
    let Error::Transport(TransportError::Refused { line_no, command, answer }) = &err else {
        panic!("{err}")
    };
    assert_eq!((*line_no, command.as_str()), (33, "frameCfg 0 2 20 0 33 1 0"));
    assert!(answer.to_string().contains("-3109"), "{answer}");
    let received = emulator.received();
    assert_eq!(received[received.len() - 2..], ["frameCfg 0 2 20 0 33 1 0", "sensorStop"]);
}

#[test]
fn silence_mid_way_times_out_naming_the_command() {
    let emulator = CliEmulator::builder(Firmware::Demo).silent_from("profileCfg").build().unwrap();
    let mut radar = open(&emulator, Firmware::Demo);
    quick(&mut radar);
    let err = radar.send_cfg(&fixture(FIXTURES[0]), |_, _| {}).unwrap_err();
    assert!(
        matches!(&err, Error::Transport(TransportError::Timeout { command, .. }) if command.starts_with("profileCfg 0 77")),
        "{err}"
    );
    assert_eq!(radar_hal::Error::from(err).kind(), ErrorKind::Timeout);
}

#[test]
fn a_device_that_goes_away_mid_way_is_a_disconnect_naming_the_command() {
    let emulator = CliEmulator::builder(Firmware::Demo).hang_up_after(3).build().unwrap();
    let err =
        open(&emulator, Firmware::Demo).send_cfg(&fixture(FIXTURES[0]), |_, _| {}).unwrap_err();
    assert!(
        matches!(&err, Error::Transport(TransportError::Disconnected { command }) if command == "channelCfg 15 5 0"),
        "{err}"
    );
    assert_eq!(radar_hal::Error::from(err).kind(), ErrorKind::Disconnected);
}

#[test]
fn start_up_garbage_is_flushed_before_the_first_command() {
    let noise = b"\xff\x00\xfe?'\x80?' is not recognized as a CLI command\n\rxWR18xx MMW Demo 03.05.00.04\n\rmmwDemo:/>";
    let emulator = CliEmulator::builder(Firmware::Demo).garbage_at_start(noise).build().unwrap();
    open(&emulator, Firmware::Demo).send_cfg(&fixture(FIXTURES[1]), |_, _| {}).unwrap();
}

#[test]
fn firmware_is_detected_by_baud_rate_and_answer() {
    let demo = CliEmulator::builder(Firmware::Demo).build().unwrap();
    assert_eq!(
        detect_firmware_with(&demo.path().to_string_lossy(), ANSWER_TIMEOUT).unwrap(),
        Firmware::Demo
    );
    let studio = CliEmulator::builder(Firmware::StudioCli).build().unwrap();
    assert_eq!(
        detect_firmware_with(&studio.path().to_string_lossy(), ANSWER_TIMEOUT).unwrap(),
        Firmware::StudioCli
    );
    assert_eq!(studio.received(), ["queryDemoStatus"]);
}

#[test]
fn the_wrong_baud_rate_hears_no_prompt() {
    let emulator = CliEmulator::builder(Firmware::StudioCli).build().unwrap();
    let path = emulator.path().to_string_lossy().into_owned();
    let err =
        Iwr1843::open_with(&path, Firmware::Demo, 115_200, Duration::from_millis(200)).unwrap_err();
    assert!(
        matches!(&err, Error::Transport(TransportError::Timeout { command, .. }) if command == "<sync>"),
        "{err}"
    );
}

#[test]
fn a_missing_or_busy_port_is_a_port_error_naming_it() {
    let err = Iwr1843::open("/dev/does-not-exist-iwr1843", Firmware::Demo).unwrap_err();
    assert!(
        matches!(err, Error::Port { .. })
            && err
                .to_string()
                .starts_with("cannot open the radar's CLI port /dev/does-not-exist-iwr1843: "),
        "{err}"
    );
    let emulator = CliEmulator::builder(Firmware::Demo).build().unwrap();
    let _first = open(&emulator, Firmware::Demo);
    let err = Iwr1843::open(&emulator.path().to_string_lossy(), Firmware::Demo).unwrap_err();
    assert!(matches!(err, Error::Port { .. }), "{err}");
}

#[test]
fn radar_control_configures_then_starts_and_stops_and_drop_stops_a_started_radar() {
    let emulator = CliEmulator::builder(Firmware::StudioCli).build().unwrap();
    let config = RadarConfig::radartrack();
    {
        let mut radar = open(&emulator, Firmware::StudioCli);
        assert_eq!(radar.configure(&config).unwrap(), config.layout());
        radar.start().unwrap();
        radar.stop().unwrap();
        radar.start().unwrap();
    }
    let received = emulator.received();
    assert_eq!(received.first().map(String::as_str), Some("sensorStop"));
    assert_eq!(
        received[received.len() - 4..],
        ["sensorStart", "sensorStop", "sensorStart", "sensorStop"]
    );
    assert_eq!(received.iter().filter(|l| l.starts_with("chirpCfg")).count(), 3);
}

#[test]
fn radar_control_refuses_what_the_demo_cannot_hold_as_invalid_config() {
    let emulator = CliEmulator::builder(Firmware::Demo).build().unwrap();
    let err = open(&emulator, Firmware::Demo).configure(&RadarConfig::radartrack()).unwrap_err();
    assert_eq!(err.kind(), ErrorKind::InvalidConfig);
    assert!(emulator.received().is_empty());
}

#[test]
fn single_commands_go_through_the_transport() {
    let emulator = CliEmulator::builder(Firmware::Demo).build().unwrap();
    let mut radar = open(&emulator, Firmware::Demo);
    let answer = radar.transport().send(&"version".parse::<CliCommand>().unwrap()).unwrap();
    assert_eq!(answer.verdict, Verdict::Done);
    assert!(answer.lines.iter().any(|l| l.contains("xWR18xx")), "{answer:?}");
}

#[test]
fn a_firmware_that_does_not_echo_is_understood_too() {
    let emulator = CliEmulator::builder(Firmware::Demo).echo(false).build().unwrap();
    let cfg = fixture(FIXTURES[2]);
    open(&emulator, Firmware::Demo).send_cfg(&cfg, |_, _| {}).unwrap();
    assert_eq!(emulator.received()[..command_lines(&cfg).len()], command_lines(&cfg)[..]);
}

#[test]
fn the_demo_ignores_configuration_while_running_and_the_answer_says_so() {
    let emulator = CliEmulator::builder(Firmware::Demo).build().unwrap();
    let mut radar = open(&emulator, Firmware::Demo);
    radar.send_cfg(&fixture(FIXTURES[0]), |_, _| {}).unwrap();
    let answer = radar.transport().send_line("frameCfg 0 1 16 0 100 1 0").unwrap();
    assert_eq!(
        answer.verdict,
        Verdict::Ignored("This command is not allowed after sensor has started".into())
    );
}

#[test]
fn radar_control_runs_the_demo_with_a_radartrack_frame_cut_to_what_l3_holds() {
    let emulator = CliEmulator::builder(Firmware::Demo).build().unwrap();
    let mut config = RadarConfig::radartrack();
    config.loops_per_frame = 80;
    let mut radar = open(&emulator, Firmware::Demo);
    radar.configure(&config).unwrap();
    radar.start().unwrap();
    radar.stop().unwrap();
    let received = emulator.received();
    assert!(received.iter().any(|l| l == "frameCfg 0 2 80 0 100 1 0"), "{received:?}");
    assert!(
        received.iter().any(|l| l.starts_with("cfarCfg")),
        "the demo gets its processing commands"
    );
    config.loops_per_frame = 81;
    assert_eq!(radar.configure(&config).unwrap_err().kind(), ErrorKind::InvalidConfig);
}
