//! Interoperability with a client nobody on the project wrote: the Python package `xwr` (0.5.1, a
//! Linux raw-capture tool for TI radars), installed into `<workspace>/.venv` by
//! `scripts/setup-tests.sh` from `tests/interop/requirements.txt`.
//!
//! - xwr's `DCA1000EVM` class brings up `radartrack emulate-dca` (the card on 127.0.0.2, the host on
//!   127.0.0.1, free ports), receives frames with its own receiver and gets exactly the bytes the
//!   emulator sent; under injected loss it flags incomplete exactly the frames the emulator dropped
//!   bytes of, with the same byte counts.
//! - xwr's `AWR1843` radar class sends its configuration to the radar CLI emulator (demo firmware) on
//!   a pty and accepts every answer.
//!
//! xwr's limit, documented rather than accommodated: the card sends an unsolicited SYSTEM_ERROR
//! status (REC_COMPLETED) to the host's config port when a recording ends, and xwr takes whatever
//! datagram comes next on that socket as the reply to its next command. The emulator follows the
//! real card, so xwr's `stop()` after a finished recording raises `DCAError` on the status packet
//! while RECORD_STOP's own reply waits behind it; the test asserts exactly that.

use std::{
    io::{BufRead as _, BufReader},
    net::{Ipv4Addr, SocketAddr, UdpSocket},
    path::{Path, PathBuf},
    process::{Child, Command, ExitStatus, Stdio},
    sync::mpsc,
    time::{Duration, Instant},
};

use dca1000::emulator::PatternSource;
use iwr1843_config::{Firmware, emulator::CliEmulator};
use radar_hal::{
    AdcFrame, FrameSource as _, IqOrder, RadarConfig,
    sim::{Scene, SimRadar},
};
use serde_json::Value;

use crate::util::{radartrack, workspace_root};

const HOST_IP: Ipv4Addr = Ipv4Addr::new(127, 0, 0, 1);
const CARD_IP: Ipv4Addr = Ipv4Addr::new(127, 0, 0, 2);
/// Longest a Python driver may run.
const SCRIPT_TIMEOUT: Duration = Duration::from_secs(180);
/// Longest the emulator may take to say it is ready, or to exit after the recording.
const EMULATOR_TIMEOUT: Duration = Duration::from_secs(60);

/// The virtual environment's interpreter; a missing one fails the test.
fn python() -> PathBuf {
    let python = workspace_root().join(".venv").join("bin").join("python");
    assert!(
        python.exists(),
        "{} is missing: run scripts/setup-tests.sh to create the virtual environment with xwr",
        python.display()
    );
    python
}

fn script(name: &str) -> PathBuf {
    workspace_root().join("tests").join("interop").join(name)
}

/// A UDP port free on both the host and the card address (xwr binds the config port on the host and
/// sends to the same port on the card).
fn free_port_pair() -> (u16, u16) {
    for _ in 0..50 {
        let host_config = UdpSocket::bind((HOST_IP, 0)).unwrap();
        let config_port = host_config.local_addr().unwrap().port();
        let Ok(card_config) = UdpSocket::bind((CARD_IP, config_port)) else { continue };
        let host_data = UdpSocket::bind((HOST_IP, 0)).unwrap();
        let data_port = host_data.local_addr().unwrap().port();
        drop((host_config, card_config, host_data));
        return (config_port, data_port);
    }
    panic!("no UDP port free on both {HOST_IP} and {CARD_IP} after 50 tries");
}

/// Reads a child's pipe into a string on a thread.
fn collect(mut pipe: impl std::io::Read + Send + 'static) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut text = String::new();
        let _ = pipe.read_to_string(&mut text);
        let _ = tx.send(text);
    });
    rx
}

/// Waits for `child` at most `timeout`; kills it and fails the test when it takes longer.
fn wait_bounded(child: &mut Child, timeout: Duration, what: &str) -> ExitStatus {
    let deadline = Instant::now() + timeout;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} did not finish within {} s", timeout.as_secs());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Runs a Python driver; returns its stdout JSON line, failing with its stderr when it fails.
fn run_script(name: &str, args: &[String]) -> Value {
    let mut child = Command::new(python())
        .arg(script(name))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = collect(child.stdout.take().unwrap());
    let stderr = collect(child.stderr.take().unwrap());
    let status = wait_bounded(&mut child, SCRIPT_TIMEOUT, name);
    let stdout = stdout.recv_timeout(Duration::from_secs(10)).unwrap_or_default();
    let stderr = stderr.recv_timeout(Duration::from_secs(10)).unwrap_or_default();
    assert!(status.success(), "{name} failed ({status}):\n{stderr}\nstdout: {stdout}");
    let line = stdout.lines().last().unwrap_or_default();
    serde_json::from_str(line)
        .unwrap_or_else(|e| panic!("{name} printed no JSON line ({e}): {stdout}\n{stderr}"))
}

/// `radartrack emulate-dca` as a child process; killed if the test fails before it exits.
struct EmulateDca {
    child: Child,
    lines: mpsc::Receiver<String>,
    stderr: mpsc::Receiver<String>,
    ready: Value,
}

impl EmulateDca {
    fn spawn(args: &[String]) -> Self {
        let mut child = radartrack()
            .arg("emulate-dca")
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let stderr = collect(child.stderr.take().unwrap());
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let Ok(first) = lines.recv_timeout(EMULATOR_TIMEOUT) else {
            let _ = child.kill();
            let _ = child.wait();
            let err = stderr.recv_timeout(Duration::from_secs(5)).unwrap_or_default();
            panic!("emulate-dca printed no ready line within 60 s: {err}");
        };
        let ready: Value = serde_json::from_str(&first).unwrap();
        Self { child, lines, stderr, ready: ready["ready"].clone() }
    }

    /// Waits for it to exit on its own (after RECORD_STOP) and returns its report.
    fn finish(mut self) -> Value {
        let status = wait_bounded(&mut self.child, EMULATOR_TIMEOUT, "emulate-dca");
        let err = self.stderr.recv_timeout(Duration::from_secs(10)).unwrap_or_default();
        assert!(status.success(), "emulate-dca failed ({status}): {err}");
        let last = self.lines.iter().last().expect("emulate-dca printed its report");
        let report: Value = serde_json::from_str(&last).unwrap();
        report["report"].clone()
    }
}

impl Drop for EmulateDca {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

struct Capture {
    xwr: Value,
    report: Value,
    frame_bytes: usize,
    sent: Vec<u8>,
    received: Vec<u8>,
}

/// One recording: `emulate-dca` with the pattern source and `faults`, received by xwr.
fn capture_with_xwr(frames: u64, seed: u64, faults: &[&str]) -> Capture {
    capture_from(&["--pattern"], frames, seed, faults)
}

/// One recording: `emulate-dca` with the frame source `source` and `faults`, received by xwr.
fn capture_from(source: &[&str], frames: u64, seed: u64, faults: &[&str]) -> Capture {
    let dir = tempfile::tempdir().unwrap();
    let sent_path = dir.path().join("sent.bin");
    let received_path = dir.path().join("received.bin");
    let (config_port, data_port) = free_port_pair();
    let mut args: Vec<String> = [
        "--card-ip".into(),
        CARD_IP.to_string(),
        "--config-port".into(),
        config_port.to_string(),
        "--data-dest".into(),
        SocketAddr::from((HOST_IP, data_port)).to_string(),
        "--frames".into(),
        frames.to_string(),
        "--seed".into(),
        seed.to_string(),
        "--sent".into(),
        path_str(&sent_path),
    ]
    .into();
    args.extend(source.iter().chain(faults).map(|s| (*s).to_owned()));
    let emulator = EmulateDca::spawn(&args);
    assert_eq!(
        emulator.ready["config_addr"].as_str(),
        Some(SocketAddr::from((CARD_IP, config_port)).to_string().as_str())
    );
    let frame_bytes = usize::try_from(emulator.ready["frame_bytes"].as_u64().unwrap()).unwrap();
    let mut script_args = vec![
        "--host-ip".into(),
        HOST_IP.to_string(),
        "--card-ip".into(),
        CARD_IP.to_string(),
        "--config-port".into(),
        config_port.to_string(),
        "--data-port".into(),
        data_port.to_string(),
        "--frame-bytes".into(),
        frame_bytes.to_string(),
        "--frames".into(),
        frames.to_string(),
        "--delay-us".into(),
        "25".into(),
        "--sent".into(),
        path_str(&sent_path),
        "--received".into(),
        path_str(&received_path),
    ];
    if !faults.is_empty() {
        script_args.push("--allow-loss".into());
    }
    let xwr = run_script("xwr_capture.py", &script_args);
    let report = emulator.finish();
    let sent = std::fs::read(&sent_path).unwrap();
    let received = std::fs::read(&received_path).unwrap();
    Capture { xwr, report, frame_bytes, sent, received }
}

fn path_str(path: &Path) -> String {
    path.to_str().unwrap().to_owned()
}

fn u64_of(v: &Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not an unsigned number: {v}"))
}

/// The card's end-of-recording status is what xwr's `stop()` reads; RECORD_STOP's reply follows it.
fn assert_xwr_reads_the_status_packet_as_the_stop_reply(capture: &Capture) {
    let stop = &capture.xwr["stop_reply"];
    let raised = stop["xwr_raised"].as_str().unwrap_or_else(|| {
        panic!("xwr's stop() no longer trips over the REC_COMPLETED status packet: {stop}")
    });
    assert!(raised.contains("status=256"), "xwr raised on the status packet 0x0100: {raised}");
    assert_eq!(stop["next_datagram"]["code"], 0x06, "RECORD_STOP's reply waits behind it: {stop}");
    assert_eq!(stop["next_datagram"]["status"], 0, "{stop}");
    assert_eq!(stop["next_datagram"]["well_formed"], true, "{stop}");
    assert_eq!(capture.report["completions_sent"], 1);
}

#[test]
fn interop_xwr_dca1000_class_receives_exactly_the_bytes_emulate_dca_sent() {
    let frames = 6;
    let seed = 11;
    let capture = capture_with_xwr(frames, seed, &[]);
    let (xwr, report) = (&capture.xwr, &capture.report);

    // The sent file is the pattern itself, so the comparison below is against independent bytes.
    let layout = RadarConfig::radartrack().layout();
    let pattern = PatternSource::new(layout, None, seed);
    let expected: Vec<u8> =
        (0..frames).flat_map(|i| pattern.frame_bytes(i, IqOrder::QFirst)).collect();
    assert_eq!(capture.frame_bytes, layout.frame_bytes());
    assert!(capture.sent == expected, "the emulator's --sent file is not the pattern");

    assert_eq!(u64_of(&report["frames_sent"]), frames);
    assert_eq!(report["dropped"], serde_json::json!([]));
    assert_eq!(xwr["version"], serde_json::json!([2, 8, false]), "xwr decodes FPGA version 2.8");
    let got = xwr["frames"].as_array().unwrap();
    assert_eq!(got.len() as u64, frames, "xwr frames: {xwr}");
    assert!(got.iter().all(|f| f["complete"] == true && f["equal_to_sent"] == true), "{xwr}");
    assert!(capture.received == expected, "xwr's frames differ from the sent bytes");

    // xwr configured what it says: 25 µs is 3125 ticks of 8 ns, and its commands arrived in its order.
    assert_eq!(report["packet_delay_ticks"], 3125);
    let commands: Vec<&str> =
        report["commands"].as_array().unwrap().iter().filter_map(Value::as_str).collect();
    let start = commands.iter().position(|&c| c == "RECORD_START").unwrap();
    assert_eq!(
        &commands[..start],
        [
            "SYSTEM_CONNECT",
            "READ_FPGA_VERSION",
            "CONFIG_PACKET_DATA",
            "CONFIG_FPGA_GEN",
            "SYSTEM_CONNECT",
            "READ_FPGA_VERSION"
        ]
    );
    assert_eq!(commands.last(), Some(&"RECORD_STOP"));
    assert_xwr_reads_the_status_packet_as_the_stop_reply(&capture);
}

#[test]
fn interop_xwr_receives_a_simulated_scene_byte_exact() {
    let (frames, seed) = (3, 4);
    let capture = capture_from(&["--scene", "walk"], frames, seed, &[]);
    let config = RadarConfig::radartrack();
    let mut sim = SimRadar::new(config.clone(), Scene::builtin("walk").unwrap(), seed).unwrap();
    let mut frame = AdcFrame::new(config.layout());
    let mut expected = vec![0u8; config.frame_bytes() * frames as usize];
    for chunk in expected.chunks_exact_mut(config.frame_bytes()) {
        sim.read_frame(&mut frame).unwrap();
        radar_hal::wire::encode(frame.samples(), config.iq_order, chunk).unwrap();
    }
    assert!(capture.sent == expected, "the emulator's --sent file is not the simulated walk");
    assert_eq!(capture.xwr["frames"].as_array().unwrap().len() as u64, frames);
    assert!(capture.received == expected, "xwr's frames differ from the simulated frames' bytes");
    assert_xwr_reads_the_status_packet_as_the_stop_reply(&capture);
}

#[test]
fn interop_xwr_flags_incomplete_exactly_the_frames_emulate_dca_dropped_bytes_of() {
    let frames = 8;
    let capture = capture_with_xwr(frames, 3, &["--loss", "0.0005"]);
    let (xwr, report) = (&capture.xwr, &capture.report);
    let frame_bytes = capture.frame_bytes as u64;
    let dropped: Vec<(u64, u64)> = report["dropped"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (u64_of(&r[0]), u64_of(&r[1])))
        .collect();
    assert!(!dropped.is_empty(), "the seed drops something: {report}");
    assert_eq!(u64_of(&report["frames_sent"]), frames);
    let stream_bytes = u64_of(&report["stream_bytes"]);
    assert_eq!(stream_bytes, frames * frame_bytes);

    // xwr completes a frame when a later byte arrives, so a loss at the very end leaves the last
    // frame undelivered; every earlier frame is delivered.
    let delivered_end = match dropped.last() {
        Some(&(start, end)) if end == stream_bytes => start,
        _ => stream_bytes,
    };
    let delivered = delivered_end / frame_bytes;
    let got = xwr["frames"].as_array().unwrap();
    assert_eq!(got.len() as u64, delivered, "frames delivered by xwr: {xwr}");

    let (mut complete, mut incomplete) = (0, 0);
    let mut expected = capture.sent[..(delivered * frame_bytes) as usize].to_vec();
    for (i, frame) in got.iter().enumerate() {
        let (lo, hi) = (i as u64 * frame_bytes, (i as u64 + 1) * frame_bytes);
        let lost: u64 = dropped.iter().map(|&(s, e)| e.min(hi).saturating_sub(s.max(lo))).sum();
        assert_eq!(
            frame["complete"],
            lost == 0,
            "frame {i}: emulator dropped {lost} bytes; xwr: {frame}"
        );
        assert_eq!(
            u64_of(&frame["dropped_bytes"]),
            lost,
            "frame {i}: xwr's zero-filled byte count"
        );
        if lost == 0 {
            complete += 1;
            assert_eq!(frame["equal_to_sent"], true, "frame {i}");
        } else {
            incomplete += 1;
        }
    }
    for &(s, e) in &dropped {
        let (s, e) =
            (s.min(delivered * frame_bytes) as usize, e.min(delivered * frame_bytes) as usize);
        expected[s..e].fill(0);
    }
    assert!(
        complete > 0 && incomplete > 0,
        "the seed gives both kinds: {complete} complete, {incomplete} incomplete"
    );
    assert!(
        capture.received == expected,
        "xwr's frames are the sent bytes with exactly the dropped ranges zero-filled"
    );
    assert_xwr_reads_the_status_packet_as_the_stop_reply(&capture);
}

#[test]
fn interop_xwr_radar_class_configures_the_demo_cli_emulator_and_accepts_every_answer() {
    let emulator = CliEmulator::builder(Firmware::Demo).build().unwrap();
    let port = path_str(emulator.path());
    let out = run_script("xwr_radar.py", &["--port".into(), port]);
    let sent: Vec<&str> =
        out["sent"].as_array().unwrap().iter().filter_map(Value::as_str).collect();
    for command in
        ["sensorStop", "flushCfg", "profileCfg", "frameCfg", "lvdsStreamCfg", "sensorStart"]
    {
        assert!(
            sent.iter().any(|l| l.split_whitespace().next() == Some(command)),
            "xwr sent {command}: {sent:?}"
        );
    }
    let answers: Vec<&str> =
        out["answers"].as_array().unwrap().iter().filter_map(Value::as_str).collect();
    assert_eq!(answers.len(), sent.len(), "one answer per line: {out}");
    // The demo answers `Ignored: Sensor is already stopped` before `Done` to the first sensorStop and
    // prints the calibration status before `Done` to sensorStart; xwr tolerates both forms.
    assert!(answers.iter().all(|a| a.ends_with("Done")), "every line ends in Done: {answers:?}");
    assert!(answers[0].starts_with("Ignored: "), "{answers:?}");
    let received = emulator.received();
    let received: Vec<&str> = received.iter().map(|l| l.trim()).collect();
    let sent_trimmed: Vec<&str> = sent.iter().map(|l| l.trim()).collect();
    assert_eq!(received, sent_trimmed, "the emulator answered every line xwr sent, in order");
}

#[test]
fn interop_emulate_dca_runs_until_sigterm_then_reports_and_exits_zero() {
    let (config_port, data_port) = free_port_pair();
    let args: Vec<String> = vec![
        "--card-ip".into(),
        CARD_IP.to_string(),
        "--config-port".into(),
        config_port.to_string(),
        "--data-dest".into(),
        SocketAddr::from((HOST_IP, data_port)).to_string(),
        "--pattern".into(),
    ];
    let emulator = EmulateDca::spawn(&args);
    // A SYSTEM_CONNECT from the host's side is answered before the signal.
    let host = UdpSocket::bind((HOST_IP, config_port)).unwrap();
    host.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    host.send_to(&[0x5A, 0xA5, 0x09, 0x00, 0x00, 0x00, 0xAA, 0xEE], (CARD_IP, config_port))
        .unwrap();
    let mut reply = [0u8; 16];
    let (n, from) = host.recv_from(&mut reply).unwrap();
    assert_eq!(&reply[..n], [0x5A, 0xA5, 0x09, 0x00, 0x00, 0x00, 0xAA, 0xEE]);
    assert_eq!(from, SocketAddr::from((CARD_IP, config_port)), "replies come from the config port");
    let pid = nix::unistd::Pid::from_raw(i32::try_from(emulator.child.id()).unwrap());
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGTERM).unwrap();
    let report = emulator.finish();
    assert_eq!(report["commands"], serde_json::json!(["SYSTEM_CONNECT"]));
    assert_eq!(report["recordings"], 0);
}

#[test]
fn interop_emulate_dca_rejects_a_loss_probability_above_one() {
    let out = crate::util::run(&["emulate-dca", "--pattern", "--loss", "1.5"]);
    crate::util::assert_one_line_error(&out, 2, "--loss must be a probability between 0 and 1");
}
