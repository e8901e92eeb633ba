//! SIGINT (Ctrl-C) and SIGTERM during `capture`, `run` and `estimate`: the radar and the card are stopped,
//! the files are flushed and consistent, and the exit code is 128 + the signal's number (130, 143).

use std::{
    fs,
    path::Path,
    process::Child,
    time::{Duration, Instant},
};

use dca1000::emulator::PatternSource;
use iwr1843_config::{Firmware, emulator::CliEmulator};
use nix::{sys::signal::Signal, unistd::Pid};
use radar_hal::IqOrder;

use crate::{
    capture::{capture_args, rig, run_args, small_config},
    util::{radartrack, run, stderr},
};

/// The card's RECORD_STOP command code.
const RECORD_STOP: u16 = 0x06;

fn send(child: &Child, signal: Signal) {
    nix::sys::signal::kill(Pid::from_raw(i32::try_from(child.id()).unwrap()), signal).unwrap();
}

fn exit_code_of(signal: Signal) -> i32 {
    128 + signal as i32
}

/// Waits (bounded) until `path` holds at least `lines` lines.
fn wait_for_lines(path: &Path, lines: usize, what: &str) {
    let deadline = Instant::now() + Duration::from_secs(30);
    while fs::read_to_string(path).map_or(0, |s| s.lines().count()) < lines {
        assert!(
            Instant::now() < deadline,
            "{what} never wrote {lines} lines to {}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A capture directory the signal interrupted: `frames.csv` lists exactly the frames of `adc_data.bin`, each
/// listed frame is the card's frame byte for byte, and `capture.toml` says the capture was interrupted.
fn assert_consistent_capture_dir(dir: &Path) {
    let config = small_config();
    let rows = fs::read_to_string(dir.join("frames.csv")).unwrap().lines().count() - 1;
    let bytes = fs::read(dir.join("adc_data.bin")).unwrap();
    assert_eq!(bytes.len(), rows * config.frame_bytes(), "frames.csv matches adc_data.bin");
    let pattern = PatternSource::new(config.layout(), None, 11);
    for (i, frame) in bytes.chunks_exact(config.frame_bytes()).enumerate() {
        assert_eq!(
            frame,
            pattern.frame_bytes(i as u64, IqOrder::QFirst).as_slice(),
            "frame {i} on disk is the card's frame"
        );
    }
    let toml = fs::read_to_string(dir.join("capture.toml")).unwrap();
    assert!(toml.contains("interrupted = true"), "{toml}");
}

fn signal_during_capture(signal: Signal) {
    let rig = rig(100_000, |_| {});
    let cli = CliEmulator::builder(Firmware::StudioCli).build().unwrap();
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let serial = cli.path().to_str().unwrap().to_owned();
    let mut args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    args.extend(["--serial", &serial, "--firmware", "studio-cli"]);
    let mut child = radartrack().args(&args).stderr(std::process::Stdio::null()).spawn().unwrap();
    wait_for_lines(&out.join("frames.csv"), 5, "capture");
    send(&child, signal);
    assert_eq!(child.wait().unwrap().code(), Some(exit_code_of(signal)));
    assert_consistent_capture_dir(&out);
    let received = cli.received();
    assert!(received.iter().any(|l| l == "sensorStart"), "{received:?}");
    assert_eq!(received.last().map(String::as_str), Some("sensorStop"), "radar stopped");
    let report = rig.emulator.shutdown();
    assert!(report.commands.contains(&RECORD_STOP), "card stopped: {:?}", report.commands);
}

#[test]
fn sigint_during_capture_stops_radar_and_card_and_leaves_a_consistent_directory() {
    signal_during_capture(Signal::SIGINT);
}

#[test]
fn sigterm_during_capture_stops_radar_and_card_and_leaves_a_consistent_directory() {
    signal_during_capture(Signal::SIGTERM);
}

fn signal_during_run(signal: Signal) {
    let rig = rig(100_000, |_| {});
    let cli = CliEmulator::builder(Firmware::StudioCli).build().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let record = dir.path().join("raw");
    let est = dir.path().join("est.csv");
    let mut args = run_args(&rig, cli.path(), &record, &est);
    args.push("--no-dashboard".into());
    let mut child = radartrack().args(&args).stderr(std::process::Stdio::null()).spawn().unwrap();
    wait_for_lines(&est, 6, "run");
    send(&child, signal);
    assert_eq!(child.wait().unwrap().code(), Some(exit_code_of(signal)));
    let estimates = fs::read_to_string(&est).unwrap();
    assert!(estimates.ends_with('\n'), "the CSV ends on a whole line");
    assert!(estimates.lines().count() > 6, "the estimates written before the signal are kept");
    assert_consistent_capture_dir(&record);
    assert_eq!(cli.received().last().map(String::as_str), Some("sensorStop"), "radar stopped");
    let report = rig.emulator.shutdown();
    assert!(report.commands.contains(&RECORD_STOP), "card stopped: {:?}", report.commands);
}

#[test]
fn sigint_during_run_stops_radar_and_card_and_flushes_the_files() {
    signal_during_run(Signal::SIGINT);
}

#[test]
fn sigterm_during_run_stops_radar_and_card_and_flushes_the_files() {
    signal_during_run(Signal::SIGTERM);
}

fn signal_during_estimate(signal: Signal) {
    let dir = tempfile::tempdir().unwrap();
    let cap = dir.path().join("cap");
    let res =
        run(&["simulate", "--scene", "crawl", "--out", cap.to_str().unwrap(), "--frames", "60"]);
    assert!(res.status.success(), "{}", stderr(&res));
    let out = dir.path().join("est.csv");
    let partial = dir.path().join("est.csv.partial");
    let mut child = radartrack()
        .args(["estimate", cap.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    while !partial.exists() {
        assert!(Instant::now() < deadline, "estimate never started writing");
        std::thread::sleep(Duration::from_millis(2));
    }
    // 60 frames take at least 0.3 s (BENCHMARKS.md); freeze it a little way in, so the signal surely arrives
    // before the last frame: it is delivered on SIGCONT.
    std::thread::sleep(Duration::from_millis(50));
    send(&child, Signal::SIGSTOP);
    assert!(!out.exists(), "estimate finished 60 frames before it could be stopped");
    send(&child, signal);
    send(&child, Signal::SIGCONT);
    assert_eq!(child.wait().unwrap().code(), Some(exit_code_of(signal)));
    assert!(!out.exists(), "an interrupted estimate never takes the final name");
    let text = fs::read_to_string(&partial).unwrap();
    assert!(text.ends_with('\n'), "every written line is whole");
    let rows = text.lines().count() - 1;
    assert!(rows < 60, "stopped before the end: {rows} rows");
}

#[test]
fn sigint_during_estimate_keeps_the_partial_name_and_exits_130() {
    signal_during_estimate(Signal::SIGINT);
}

#[test]
fn sigterm_during_estimate_keeps_the_partial_name_and_exits_143() {
    signal_during_estimate(Signal::SIGTERM);
}
