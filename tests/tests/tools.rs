//! The cfg tool (`cfg convert`, `cfg generate`, `cfg show`), the leniency of `configure`, `capture`
//! and `run` towards a demo-dialect `.cfg` on studio_cli, `info` on profiles, `ports` against a fake
//! sysfs tree, and `emulate-radar` driven by `configure`.

use std::{
    fs,
    io::{BufRead as _, BufReader},
    os::unix::fs::symlink,
    path::Path,
    process::Stdio,
    time::{Duration, Instant},
};

use iwr1843_config::{CfgFile, Firmware, emulator::CliEmulator};

use crate::{
    capture::{SMALL_CFG, capture_args, rig, run_args, small_config},
    util::{fixture, radartrack, run, stderr},
};

/// The demo's processing commands, which studio_cli answers with `Error -50`.
const DEMO_PROCESSING: &[&str] = &[
    "cfarCfg",
    "multiObjBeamForming",
    "clutterRemoval",
    "calibDcRangeSig",
    "extendedMaxVelocity",
    "compRangeBiasAndRxChanPhase",
    "measureRangeBiasAndRxChanPhase",
    "analogMonitor",
    "aoaFovCfg",
    "cfarFovCfg",
    "calibData",
];

/// SMALL_CFG with the demo visualizer's processing lines before `sensorStart`.
fn small_demo_dialect() -> String {
    let extra = "\
guiMonitor -1 1 0 0 0 0 0
cfarCfg -1 0 2 8 4 3 0 15 1
cfarCfg -1 1 0 8 4 4 1 15 1
multiObjBeamForming -1 1 0.5
clutterRemoval -1 0
calibDcRangeSig -1 0 -5 8 256
aoaFovCfg -1 -90 90 -90 90
sensorStart
";
    SMALL_CFG.replace("sensorStart\n", extra)
}

fn commands_of(text: &str) -> Vec<String> {
    CfgFile::parse(text).unwrap().commands().map(|c| c.value.to_string()).collect()
}

#[test]
fn cfg_convert_drops_what_studio_cli_does_not_implement_and_says_so() {
    let input = fixture("cfg/xwr_raw_ros_1843_doppler_v0.cfg");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("studio.cfg");
    let res = run(&[
        "cfg",
        "convert",
        input.to_str().unwrap(),
        "--firmware",
        "studio-cli",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(res.status.success(), "{}", stderr(&res));
    let err = stderr(&res);
    assert!(err.contains("dropped 13 command(s)"), "{err}");
    assert!(err.contains("line 35 cfarCfg") && err.contains("line 50 calibData"), "{err}");
    let converted = fs::read_to_string(&out).unwrap();
    let original = fs::read_to_string(&input).unwrap();
    let kept = commands_of(&converted);
    for name in DEMO_PROCESSING {
        assert!(kept.iter().all(|c| !c.starts_with(name)), "{name} left in: {converted}");
    }
    // Every other command is kept, in order, as it was written.
    let expected: Vec<String> = commands_of(&original)
        .into_iter()
        .filter(|c| !DEMO_PROCESSING.iter().any(|n| c.split(' ').next() == Some(n)))
        .collect();
    assert_eq!(kept, expected);
    assert!(kept.contains(&"frameCfg 0 1 20 0 33 1 0".to_owned()));
    // The result is valid for studio_cli: info finds no violation and no note.
    let info = run(&["info", "--cfg", out.to_str().unwrap(), "--firmware", "studio-cli", "--json"]);
    assert!(info.status.success(), "{}", stderr(&info));
    let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    assert_eq!(v["violations"].as_array().unwrap().len(), 0, "{v}");
    assert_eq!(v["notes"].as_array().unwrap().len(), 0, "{v}");
    // An existing output is not overwritten without --force.
    let again = run(&[
        "cfg",
        "convert",
        input.to_str().unwrap(),
        "--firmware",
        "studio-cli",
        "--out",
        out.to_str().unwrap(),
    ]);
    crate::util::assert_one_line_error(&again, 2, "--force");
}

#[test]
fn cfg_generate_turns_the_radartrack_profile_into_its_studio_cli_cfg() {
    let profile = crate::util::workspace_root().join("iwr1843-config/profiles/radartrack.toml");
    let res = run(&["cfg", "generate", profile.to_str().unwrap()]);
    assert!(res.status.success(), "{}", stderr(&res));
    let text = String::from_utf8(res.stdout).unwrap();
    let cfg = CfgFile::parse(&text).unwrap();
    assert!(iwr1843_config::validate(&cfg, Firmware::StudioCli).is_empty(), "{text}");
    let config = iwr1843_config::to_radar_config(&cfg).unwrap();
    assert_eq!((config.samples_per_chirp, config.loops_per_frame), (256, 182));
    assert_eq!(config.tx_of_slot, [0, 2, 1]);
    // For the demo the profile's frame does not fit L3: a usage error naming the limit.
    let demo = run(&["cfg", "generate", profile.to_str().unwrap(), "--firmware", "demo"]);
    assert_eq!(demo.status.code(), Some(2), "{}", stderr(&demo));
    assert!(stderr(&demo).contains("L3"), "{}", stderr(&demo));
    assert!(demo.stdout.is_empty());
}

#[test]
fn cfg_show_radartrack_prints_the_builtin_profile_for_either_firmware() {
    let studio = run(&["cfg", "show", "radartrack"]);
    assert!(studio.status.success(), "{}", stderr(&studio));
    let text = String::from_utf8(studio.stdout).unwrap();
    let cfg = CfgFile::parse(&text).unwrap();
    assert!(iwr1843_config::validate(&cfg, Firmware::StudioCli).is_empty(), "{text}");
    assert!(text.contains("frameCfg 0 2 182 0 100 1 0"), "{text}");
    assert!(text.contains("profileCfg 0 77 7 6 65 0 0 60.012 1 256 4400 0 0 30"), "{text}");
    assert!(!text.contains("cfarCfg"), "{text}");

    let demo = run(&["cfg", "show", "radartrack", "--firmware", "demo"]);
    assert!(demo.status.success(), "{}", stderr(&demo));
    let text = String::from_utf8(demo.stdout.clone()).unwrap();
    let cfg = CfgFile::parse(&text).unwrap();
    assert!(text.contains("cfarCfg") && text.contains("frameCfg 0 2 182 0 100 1 0"), "{text}");
    assert_eq!(
        iwr1843_config::to_radar_config(&cfg).unwrap(),
        radar_hal::RadarConfig::radartrack()
    );
    assert!(stderr(&demo).contains("L3"), "the warning names the limit: {}", stderr(&demo));

    let unknown = run(&["cfg", "show", "nosuch"]);
    crate::util::assert_one_line_error(&unknown, 2, "expected radartrack");
}

#[test]
fn info_reports_a_demo_cfgs_processing_commands_as_notes_for_studio_cli() {
    let input = fixture("cfg/xwr_raw_ros_1843_doppler_v0.cfg");
    let res =
        run(&["info", "--cfg", input.to_str().unwrap(), "--firmware", "studio-cli", "--json"]);
    assert!(res.status.success(), "{}", stderr(&res));
    let v: serde_json::Value = serde_json::from_slice(&res.stdout).unwrap();
    assert_eq!(v["violations"].as_array().unwrap().len(), 0, "{v}");
    let notes = v["notes"].as_array().unwrap();
    assert_eq!(notes.len(), 13, "{v}");
    assert_eq!(notes[0]["command"], "cfarCfg");
    assert_eq!(notes[0]["line"], 35);
    let text = run(&["info", "--cfg", input.to_str().unwrap(), "--firmware", "studio-cli"]);
    let out = String::from_utf8_lossy(&text.stdout);
    assert!(
        out.contains("violations         none") && out.contains("notes              13"),
        "{out}"
    );
}

#[test]
fn info_works_on_a_profile_toml() {
    let profile = crate::util::workspace_root().join("iwr1843-config/profiles/radartrack.toml");
    let res = run(&["info", "--cfg", profile.to_str().unwrap(), "--json"]);
    assert!(res.status.success(), "{}", stderr(&res));
    let v: serde_json::Value = serde_json::from_slice(&res.stdout).unwrap();
    assert_eq!(v["firmware"], "studio-cli", "the profile's firmware applies: {v}");
    assert_eq!(v["frame_bytes"].as_u64(), Some(2_236_416));
    // The same profile judged for the demo breaks its L3 budget.
    let demo = run(&["info", "--cfg", profile.to_str().unwrap(), "--firmware", "demo", "--json"]);
    assert_eq!(demo.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&demo.stdout).unwrap();
    assert!(v["violations"].to_string().contains("L3"), "{v}");
}

#[test]
fn configure_leaves_out_demo_commands_on_studio_cli_with_one_warning_and_strict_refuses() {
    let emu = CliEmulator::builder(Firmware::StudioCli).build().unwrap();
    let input = fixture("cfg/xwr_raw_ros_1843_doppler_v0.cfg");
    let serial = emu.path().to_str().unwrap();
    let res = run(&["configure", "--cfg", input.to_str().unwrap(), "--serial", serial]);
    assert!(res.status.success(), "{}", stderr(&res));
    let err = stderr(&res);
    let warnings: Vec<&str> = err.lines().filter(|l| l.contains("WARN")).collect();
    assert_eq!(warnings.len(), 1, "one warning: {err}");
    assert!(
        warnings[0].contains("13 command(s)") && warnings[0].contains("line 35 cfarCfg"),
        "{err}"
    );
    let received = emu.received();
    assert!(received.iter().any(|l| l == "frameCfg 0 1 20 0 33 1 0"), "{received:?}");
    assert_eq!(received.last().map(String::as_str), Some("sensorStart"));
    for name in DEMO_PROCESSING {
        assert!(received.iter().all(|l| !l.starts_with(name)), "{name} sent: {received:?}");
    }
    let before = emu.received().len();
    let strict =
        run(&["configure", "--cfg", input.to_str().unwrap(), "--serial", serial, "--strict"]);
    crate::util::assert_one_line_error(&strict, 2, "nothing was sent");
    assert!(
        emu.received()[before..].iter().all(|l| !l.starts_with("profileCfg")),
        "{:?}",
        emu.received()
    );
}

#[test]
fn capture_and_run_leave_out_demo_commands_on_studio_cli() {
    let cli = CliEmulator::builder(Firmware::StudioCli).build().unwrap();
    let serial = cli.path().to_str().unwrap().to_owned();
    // capture
    let rig_c = rig(12, |_| {});
    fs::write(&rig_c.cfg_path, small_demo_dialect()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cap");
    let ports = [rig_c.config_port.to_string(), rig_c.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), rig_c.cfg_path.to_str().unwrap(), &ports);
    args.extend(["--frames", "4", "--serial", &serial, "--firmware", "studio-cli"]);
    let res = run(&args);
    assert!(res.status.success(), "{}", stderr(&res));
    assert!(stderr(&res).contains("leaving out 6 command(s)"), "{}", stderr(&res));
    let received = cli.received();
    assert!(received.iter().any(|l| l == "sensorStart"), "{received:?}");
    assert!(received.iter().all(|l| !l.starts_with("cfarCfg")), "{received:?}");
    let recorded = fs::read_to_string(out.join("capture.cfg")).unwrap();
    assert!(!recorded.contains("cfarCfg") && recorded.contains("frameCfg 0 1 16"), "{recorded}");
    assert_eq!(
        fs::metadata(out.join("adc_data.bin")).unwrap().len(),
        4 * small_config().frame_bytes() as u64
    );
    drop(rig_c.emulator.shutdown());

    // run, with --strict: refused before anything is sent
    let rig_r = rig(30, |_| {});
    fs::write(&rig_r.cfg_path, small_demo_dialect()).unwrap();
    let record = dir.path().join("raw");
    let est = dir.path().join("est.csv");
    let mut args = run_args(&rig_r, cli.path(), &record, &est);
    let before = cli.received().len();
    let mut strict = args.clone();
    strict.extend(["--frames", "3", "--no-dashboard", "--strict"].map(String::from));
    let res = radartrack().args(&strict).output().unwrap();
    assert_eq!(res.status.code(), Some(2), "{}", stderr(&res));
    assert!(cli.received()[before..].iter().all(|l| !l.starts_with("profileCfg")));
    // run, lenient: estimates written, the processing commands never sent
    args.extend(["--frames", "3", "--no-dashboard"].map(String::from));
    let res = radartrack().args(&args).output().unwrap();
    assert!(res.status.success(), "{}", stderr(&res));
    assert_eq!(fs::read_to_string(&est).unwrap().lines().count(), 4);
    assert!(cli.received()[before..].iter().all(|l| !l.starts_with("cfarCfg")));
    assert!(cli.received()[before..].iter().any(|l| l == "sensorStart"));
    drop(rig_r.emulator.shutdown());
}

/// A fake sysfs with an IWR1843BOOST's XDS110 (CLI and data ACM ports), `ftdi_ports` ttys of a
/// DCA1000's FTDI and a platform UART.
pub(crate) fn fake_sysfs(root: &Path, ftdi_ports: usize) {
    let write = |dir: &Path, name: &str, text: &str| {
        fs::create_dir_all(dir).unwrap();
        fs::write(dir.join(name), format!("{text}\n")).unwrap();
    };
    let usb = root.join("devices/pci0000:00/0000:00:14.0/usb1/1-3");
    write(&usb, "idVendor", "0451");
    write(&usb, "idProduct", "bef3");
    write(&usb, "manufacturer", "Texas Instruments");
    write(&usb, "product", "XDS110 (03.00.00.25) Embed with CMSIS-DAP");
    write(&usb, "serial", "R0091049");
    for (n, name) in
        [(0, "XDS110 Class Application/User UART"), (3, "XDS110 Class Auxiliary Data Port")]
    {
        let intf = usb.join(format!("1-3:1.{n}"));
        write(&intf, "bInterfaceNumber", &format!("0{n}"));
        write(&intf, "interface", name);
    }
    let ftdi = root.join("devices/pci0000:00/0000:00:14.0/usb1/1-4");
    write(&ftdi, "idVendor", "0451");
    write(&ftdi, "idProduct", "fd03");
    write(&ftdi, "product", "AR-DevPack-EVM-012");
    let uart = root.join("devices/platform/serial8250");
    fs::create_dir_all(&uart).unwrap();
    let class = root.join("class/tty");
    // The data port first in directory order: the choice must not depend on it.
    let mut ttys = vec![
        ("ttyACM1".to_owned(), usb.join("1-3:1.3")),
        ("ttyACM0".to_owned(), usb.join("1-3:1.0")),
        ("ttyS0".to_owned(), uart),
    ];
    for n in 0..ftdi_ports {
        let intf = ftdi.join(format!("1-4:1.{n}"));
        write(&intf, "bInterfaceNumber", &format!("0{n}"));
        let tty = format!("ttyUSB{n}");
        fs::create_dir_all(intf.join(&tty)).unwrap();
        ttys.push((tty.clone(), intf.join(tty)));
    }
    for (tty, target) in ttys {
        fs::create_dir_all(class.join(&tty)).unwrap();
        symlink(target, class.join(&tty).join("device")).unwrap();
    }
    fs::create_dir_all(class.join("tty0")).unwrap();
}

#[test]
fn ports_lists_usb_serial_ports_and_names_the_radar_cli_port() {
    let dir = tempfile::tempdir().unwrap();
    fake_sysfs(dir.path(), 1);
    let root = dir.path().to_str().unwrap();
    let res = run(&["ports", "--sysfs-root", root]);
    assert!(res.status.success(), "{}", stderr(&res));
    let out = String::from_utf8(res.stdout).unwrap();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 4, "three USB ports and the verdict: {out}");
    assert!(lines[0].starts_with("/dev/ttyACM0  0451:bef3  Texas Instruments XDS110"), "{out}");
    assert!(lines[0].contains("\"XDS110 Class Application/User UART\"  radar CLI port"), "{out}");
    assert!(lines[1].starts_with("/dev/ttyACM1") && lines[1].contains("radar data port"), "{out}");
    assert!(
        lines[2].starts_with("/dev/ttyUSB0  0451:fd03") && lines[2].contains("DCA1000EVM"),
        "{out}"
    );
    assert!(lines[3].starts_with("radar CLI port: /dev/ttyACM0"), "{out}");
    assert!(!out.contains("ttyS0") && !out.contains("tty0 "), "{out}");

    let json = run(&["ports", "--sysfs-root", root, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["radar_cli_port"], "/dev/ttyACM0");
    assert_eq!(v["ports"][0]["serial"], "R0091049");

    let empty = tempfile::tempdir().unwrap();
    let none = run(&["ports", "--sysfs-root", empty.path().to_str().unwrap()]);
    assert!(none.status.success());
    assert!(String::from_utf8_lossy(&none.stdout).contains("radar CLI port: none found"));
}

#[test]
fn emulate_radar_prints_its_pty_and_configure_talks_to_it_until_ctrl_c() {
    let mut child = radartrack()
        .args(["emulate-radar"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut ready = String::new();
    stdout.read_line(&mut ready).unwrap();
    let v: serde_json::Value = serde_json::from_str(&ready).expect("a JSON ready line");
    assert_eq!(v["ready"]["firmware"], "studio-cli");
    assert_eq!(v["ready"]["baud"], 921_600);
    let path = v["ready"]["path"].as_str().unwrap().to_owned();
    // Detected as studio_cli by its baud rate and answers; the demo dialect's extras are left out.
    let input = fixture("cfg/xwr_raw_ros_1843_doppler_v0.cfg");
    for _ in 0..2 {
        let res = run(&["configure", "--cfg", input.to_str().unwrap(), "--serial", &path]);
        assert!(res.status.success(), "{}", stderr(&res));
        let out = String::from_utf8_lossy(&res.stdout);
        assert!(out.contains(&format!("radar CLI on {path}: studio-cli firmware")), "{out}");
        assert!(out.contains("frameCfg 0 1 20 0 33 1 0  ->  Done"), "{out}");
    }
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(i32::try_from(child.id()).unwrap()),
        nix::sys::signal::Signal::SIGINT,
    )
    .unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < deadline, "emulate-radar did not stop on SIGINT");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "{status:?}");
    let mut last = String::new();
    stdout.read_line(&mut last).unwrap();
    let v: serde_json::Value = serde_json::from_str(&last).unwrap();
    let received: Vec<&str> =
        v["received"].as_array().unwrap().iter().filter_map(|l| l.as_str()).collect();
    assert_eq!(received.iter().filter(|l| **l == "sensorStart").count(), 2, "{received:?}");
}
