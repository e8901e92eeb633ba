//! `docs/hardware.md` prints what the binary prints: each `$ radartrack …` console block of its
//! first three commands is compared with a real run against the emulators (the pty's path written as
//! `/dev/ttyACM0`, the emulated card on 127.0.0.2).

use std::{fs, net::SocketAddr, time::Duration};

use dca1000::{
    Dca1000Emulator,
    emulator::{EmulatorConfig, PatternSource},
};
use iwr1843_config::{Firmware, emulator::CliEmulator};

use crate::util::{run, stderr, workspace_root};

/// The output lines of the console block whose command line starts with `$ {command}`.
fn console_block(guide: &str, command: &str) -> Vec<String> {
    let start = guide
        .find(&format!("```console\n$ {command}"))
        .unwrap_or_else(|| panic!("docs/hardware.md has no console block for `{command}`"));
    let block = &guide[start..];
    let body = &block[block.find('\n').unwrap() + 1..];
    let body = &body[..body.find("```").unwrap()];
    body.lines().skip(1).map(str::to_owned).collect()
}

fn guide() -> String {
    fs::read_to_string(workspace_root().join("docs/hardware.md")).unwrap()
}

#[test]
fn the_guides_ports_output_is_what_ports_prints() {
    let dir = tempfile::tempdir().unwrap();
    crate::tools::fake_sysfs(dir.path(), 4);
    let res = run(&["ports", "--sysfs-root", dir.path().to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let printed: Vec<String> =
        String::from_utf8(res.stdout).unwrap().lines().map(str::to_owned).collect();
    assert_eq!(console_block(&guide(), "radartrack ports"), printed);
}

#[test]
fn the_guides_configure_and_capture_output_is_what_they_print() {
    let guide = guide();
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("radartrack.cfg");
    let res = run(&["cfg", "show", "radartrack", "--out", cfg.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let radar = CliEmulator::builder(Firmware::StudioCli).build().unwrap();
    let pty = radar.path().to_str().unwrap().to_owned();
    let as_in_guide = |text: &str| -> Vec<String> {
        text.lines().map(|l| l.replace(&pty, "/dev/ttyACM0")).collect()
    };

    let res = run(&["configure", "--cfg", cfg.to_str().unwrap(), "--serial", &pty]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert_eq!(
        console_block(&guide, "radartrack configure"),
        as_in_guide(&String::from_utf8_lossy(&res.stdout))
    );

    // The card: the emulator on 127.0.0.2 streaming RadarTrack-sized frames, on free ports (TI's
    // 4096 and 4098 may be taken by another test on this machine; the printed text does not name them).
    let free = |ip: [u8; 4]| {
        std::net::UdpSocket::bind(SocketAddr::from((ip, 0))).unwrap().local_addr().unwrap().port()
    };
    let (config_port, data_port) = (free([127, 0, 0, 2]), free([127, 0, 0, 1]));
    let config = radar_hal::RadarConfig::radartrack();
    let mut emu = EmulatorConfig::loopback(SocketAddr::from(([127, 0, 0, 1], data_port)));
    emu.config_addr = SocketAddr::from(([127, 0, 0, 2], config_port));
    // The card sends its data from its own address, as the real one does (capture takes no other).
    emu.data_bind_addr = SocketAddr::from(([127, 0, 0, 2], 0));
    emu.frame_period = Some(Duration::from_millis(100));
    emu.frame_limit = Some(30);
    let card = Dca1000Emulator::spawn(emu, Box::new(PatternSource::new(config.layout(), None, 3)))
        .unwrap();
    let out = dir.path().join("run1");
    let res = run(&[
        "capture",
        "--out",
        out.to_str().unwrap(),
        "--cfg",
        cfg.to_str().unwrap(),
        "--serial",
        &pty,
        "--frames",
        "30",
        "--dca-ip",
        "127.0.0.2",
        "--host-ip",
        "127.0.0.1",
        "--reset-settle-ms",
        "0",
        "--config-port",
        &config_port.to_string(),
        "--data-port",
        &data_port.to_string(),
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    assert_eq!(console_block(&guide, "radartrack capture"), as_in_guide(&stderr(&res)));
    assert_eq!(
        fs::metadata(out.join("adc_data.bin")).unwrap().len(),
        30 * 2_236_416,
        "as the guide says"
    );
    let toml = fs::read_to_string(out.join("capture.toml")).unwrap();
    assert!(toml.contains("status = \"complete\"") && toml.contains("2.8 [Record]"), "{toml}");
    drop(card.shutdown());
}
