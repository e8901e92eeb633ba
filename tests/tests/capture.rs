//! `radartrack capture` and `convert` against the DCA1000 emulator on loopback and the real pcap fixture.

use std::{
    fs,
    net::{SocketAddr, UdpSocket},
    path::Path,
    time::{Duration, Instant},
};

use dca1000::{
    Dca1000Emulator,
    emulator::{EmulatorConfig, PatternSource},
};
use radar_hal::{IqOrder, RadarConfig};

use crate::util::{assert_one_line_error, fixture, radartrack, run, stderr};

/// A small configuration the emulator streams quickly (studio_cli lines, 16 loops, 64 samples, a frame
/// every 20 ms as the rig's emulator sends them).
pub(crate) const SMALL_CFG: &str = "\
sensorStop
flushCfg
dfeDataOutputMode 1
channelCfg 15 5 0
adcCfg 2 1
adcbufCfg -1 0 1 1 1
profileCfg 0 77 7 6 40 0 0 60 1 64 4000 0 0 30
chirpCfg 0 0 0 0 0 0 0 1
chirpCfg 1 1 0 0 0 0 0 4
frameCfg 0 1 16 0 20 1 0
lowPower 0 0
lvdsStreamCfg -1 0 1 0
sensorStart
";

fn free_port(ip: [u8; 4]) -> u16 {
    UdpSocket::bind(SocketAddr::from((ip, 0))).unwrap().local_addr().unwrap().port()
}

/// A port free on both addresses: the card's control port is served on the card's address and the
/// host binds the same port number on its own (as the DCA1000 protocol has it), so one free on the
/// card's side alone can be taken on the host's by another test's socket.
fn free_port_on_both(card: [u8; 4], host: [u8; 4]) -> u16 {
    for _ in 0..100 {
        let port = free_port(card);
        if UdpSocket::bind(SocketAddr::from((host, port))).is_ok() {
            return port;
        }
    }
    panic!("no UDP port free on both {card:?} and {host:?} in 100 tries");
}

pub(crate) fn small_config() -> RadarConfig {
    iwr1843_config::to_radar_config(&iwr1843_config::CfgFile::parse(SMALL_CFG).unwrap()).unwrap()
}

pub(crate) struct Rig {
    pub(crate) emulator: Dca1000Emulator,
    pub(crate) config_port: u16,
    pub(crate) data_port: u16,
    pub(crate) cfg_path: std::path::PathBuf,
    _dir: tempfile::TempDir,
}

pub(crate) fn rig(frames: u64, tweak: impl FnOnce(&mut EmulatorConfig)) -> Rig {
    let dir = tempfile::tempdir().unwrap();
    let cfg_path = dir.path().join("small.cfg");
    fs::write(&cfg_path, SMALL_CFG).unwrap();
    let config = small_config();
    let config_port = free_port_on_both([127, 0, 0, 2], [127, 0, 0, 1]);
    let data_port = free_port([127, 0, 0, 1]);
    let mut emu = EmulatorConfig::loopback(SocketAddr::from(([127, 0, 0, 1], data_port)));
    emu.config_addr = SocketAddr::from(([127, 0, 0, 2], config_port));
    // Data comes from the card's own address, as on the real card (the capture takes nothing else).
    emu.data_bind_addr = SocketAddr::from(([127, 0, 0, 2], 0));
    emu.frame_period = Some(Duration::from_millis(20));
    emu.frame_limit = Some(frames);
    tweak(&mut emu);
    let source = PatternSource::new(config.layout(), None, 11);
    let emulator = Dca1000Emulator::spawn(emu, Box::new(source)).unwrap();
    Rig { emulator, config_port, data_port, cfg_path, _dir: dir }
}

pub(crate) fn capture_args<'a>(out: &'a str, cfg: &'a str, ports: &'a [String; 2]) -> Vec<&'a str> {
    vec![
        "capture",
        "--out",
        out,
        "--cfg",
        cfg,
        "--dca-ip",
        "127.0.0.2",
        "--host-ip",
        "127.0.0.1",
        "--config-port",
        &ports[0],
        "--data-port",
        &ports[1],
        "--reset-settle-ms",
        "0",
    ]
}

/// `radartrack run` against the rig's card and the CLI emulator at `serial`, recording into `record` and
/// writing estimates to `est`.
pub(crate) fn run_args(rig: &Rig, serial: &Path, record: &Path, est: &Path) -> Vec<String> {
    let (config_port, data_port) = (rig.config_port.to_string(), rig.data_port.to_string());
    [
        "run",
        "--cfg",
        rig.cfg_path.to_str().unwrap(),
        "--serial",
        serial.to_str().unwrap(),
        "--firmware",
        "studio-cli",
        "--dca-ip",
        "127.0.0.2",
        "--host-ip",
        "127.0.0.1",
        "--config-port",
        &config_port,
        "--data-port",
        &data_port,
        "--reset-settle-ms",
        "0",
        "--record",
        record.to_str().unwrap(),
        "--out",
        est.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

#[test]
fn capture_records_every_frame_byte_exact() {
    let rig = rig(12, |_| {});
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    args.extend(["--frames", "10"]);
    let res = run(&args);
    assert!(res.status.success(), "{}", stderr(&res));
    let config = small_config();
    let bytes = fs::read(out.join("adc_data.bin")).unwrap();
    assert_eq!(bytes.len(), 10 * config.frame_bytes());
    let pattern = PatternSource::new(config.layout(), None, 11);
    for (i, chunk) in bytes.chunks_exact(config.frame_bytes()).enumerate() {
        assert_eq!(chunk, pattern.frame_bytes(i as u64, IqOrder::QFirst).as_slice(), "frame {i}");
    }
    assert_eq!(
        fs::read_to_string(out.join("capture.cfg")).unwrap(),
        SMALL_CFG,
        "capture.cfg is exactly what was sent"
    );
    let frames_csv = fs::read_to_string(out.join("frames.csv")).unwrap();
    assert_eq!(frames_csv.lines().count(), 11);
    let toml = fs::read_to_string(out.join("capture.toml")).unwrap();
    assert!(toml.contains("2.8"), "card firmware recorded: {toml}");
    let report = rig.emulator.shutdown();
    assert!(
        report.commands.contains(&0x02) && report.commands.contains(&0x01),
        "RESET_AR_DEV and RESET_FPGA before the capture: {:?}",
        report.commands
    );
}

#[test]
fn capture_flags_exactly_the_frames_that_lost_data() {
    let rig = rig(40, |e| {
        e.faults.loss = 0.01;
        e.faults.seed = 3;
    });
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    args.extend(["--frames", "30"]);
    let res = run(&args);
    assert!(res.status.success(), "{}", stderr(&res));
    let report = rig.emulator.shutdown();
    let config = small_config();
    let frame_bytes = config.frame_bytes() as u64;
    let lost: std::collections::BTreeSet<u64> = report
        .dropped
        .iter()
        .flat_map(|r| r.start / frame_bytes..=(r.end - 1) / frame_bytes)
        .filter(|&f| f < 30)
        .collect();
    let frames_csv = fs::read_to_string(out.join("frames.csv")).unwrap();
    let flagged: std::collections::BTreeSet<u64> = frames_csv
        .lines()
        .skip(1)
        .filter(|l| {
            let c = l.split(',').nth(2).unwrap();
            c == "0" || c == "false"
        })
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert!(!lost.is_empty(), "1 % loss over 30 frames drops something");
    assert_eq!(flagged, lost, "incomplete frames are exactly those the emulator dropped bytes of");
    let bytes = fs::read(out.join("adc_data.bin")).unwrap();
    let pattern = PatternSource::new(config.layout(), None, 11);
    for (i, chunk) in bytes.chunks_exact(config.frame_bytes()).enumerate() {
        if !lost.contains(&(i as u64)) {
            assert_eq!(
                chunk,
                pattern.frame_bytes(i as u64, IqOrder::QFirst).as_slice(),
                "complete frame {i} is byte-exact"
            );
        }
    }
}

#[test]
fn capture_from_an_unreachable_card_fails_fast_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cap");
    let port = free_port([127, 0, 0, 2]).to_string();
    let data = free_port([127, 0, 0, 1]).to_string();
    let started = Instant::now();
    let res = run(&[
        "capture",
        "--out",
        out.to_str().unwrap(),
        "--dca-ip",
        "127.0.0.2",
        "--host-ip",
        "127.0.0.1",
        "--config-port",
        &port,
        "--data-port",
        &data,
        "--frames",
        "1",
    ]);
    assert!(started.elapsed() < Duration::from_secs(20), "gave up within seconds");
    assert_one_line_error(&res, 1, &format!("127.0.0.2:{port}"));
    assert!(!out.exists(), "nothing written for a card that never answered");
}

#[test]
fn converting_the_real_pcap_gives_the_documented_samples() {
    // The fixture holds one 16,384-byte frame: 4,096 complex samples; say so with a 1 TX, 1 RX, 4096-sample layout.
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("one.cfg");
    fs::write(
        &cfg,
        SMALL_CFG
            .replace("channelCfg 15 5 0", "channelCfg 1 1 0")
            .replace("60 1 64 4000", "60 1 512 4000")
            .replace("chirpCfg 1 1 0 0 0 0 0 4\n", "")
            .replace("frameCfg 0 1 16 0 20 1 0", "frameCfg 0 0 8 0 50 1 0"),
    )
    .unwrap();
    let out = dir.path().join("conv");
    let res = run(&[
        "convert",
        fixture("dca1000/test_one_frame.pcap").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--cfg",
        cfg.to_str().unwrap(),
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    let bytes = fs::read(out.join("adc_data.bin")).unwrap();
    assert_eq!(bytes.len(), 16_384);
    let mut samples = vec![radar_hal::Complex::new(0i16, 0i16); 4096];
    radar_hal::wire::decode(&bytes, IqOrder::QFirst, &mut samples).unwrap();
    for (idx, re, im) in [
        (4065, 223, 120),
        (3293, -90, -615),
        (415, -88, 193),
        (1255, 366, -21),
        (671, -55, 205),
        (1736, -127, -238),
        (3474, 268, -48),
        (2394, 745, -301),
        (1262, 582, 30),
    ] {
        assert_eq!(samples[idx], radar_hal::Complex::new(re, im), "sample {idx}");
    }
}

#[test]
fn capture_with_serial_configures_and_starts_the_radar_and_stops_both() {
    let rig = rig(12, |_| {});
    let cli = iwr1843_config::emulator::CliEmulator::builder(iwr1843_config::Firmware::StudioCli)
        .build()
        .unwrap();
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    let serial = cli.path().to_str().unwrap().to_owned();
    args.extend(["--frames", "8", "--serial", &serial, "--firmware", "studio-cli"]);
    let res = run(&args);
    assert!(res.status.success(), "{}", stderr(&res));
    let received = cli.received();
    assert!(received.iter().any(|l| l == "sensorStart"), "{received:?}");
    assert_eq!(
        received.last().map(String::as_str),
        Some("sensorStop"),
        "radar stopped at the end: {received:?}"
    );
    let report = rig.emulator.shutdown();
    let start = report.commands.iter().position(|&c| c == 0x05).expect("RECORD_START");
    let stop = report.commands.iter().position(|&c| c == 0x06).expect("RECORD_STOP");
    assert!(start < stop);
    assert_eq!(
        fs::metadata(out.join("adc_data.bin")).unwrap().len(),
        8 * small_config().frame_bytes() as u64
    );
}

#[test]
fn run_estimates_live_records_raw_frames_and_stops_radar_and_card() {
    let rig = rig(30, |_| {});
    let cli = iwr1843_config::emulator::CliEmulator::builder(iwr1843_config::Firmware::StudioCli)
        .build()
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("raw");
    let est = dir.path().join("est.csv");
    let mut args = run_args(&rig, cli.path(), &record, &est);
    args.extend(["--frames", "10", "--dashboard", "127.0.0.1:0"].map(String::from));
    let res = radartrack().args(&args).output().unwrap();
    assert!(res.status.success(), "{}", stderr(&res));
    assert!(stderr(&res).contains("dashboard at http://127.0.0.1:"), "{}", stderr(&res));
    let csv = fs::read_to_string(&est).unwrap();
    assert_eq!(csv.lines().count(), 11, "a header and 10 estimates: {csv}");
    assert_eq!(
        fs::metadata(record.join("adc_data.bin")).unwrap().len(),
        10 * small_config().frame_bytes() as u64
    );
    assert_eq!(cli.received().last().map(String::as_str), Some("sensorStop"));
    assert!(rig.emulator.shutdown().commands.contains(&0x06), "RECORD_STOP sent");
}
