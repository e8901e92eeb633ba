//! Transport tests against a scripted stream (expect a write, reply bytes).

use std::collections::VecDeque;

use super::*;
use crate::testutil::radartrack_cfg;

/// One expected exchange: the line the transport must write, and what the "radar" answers.
enum Step {
    Reply(&'static str, String),
    /// Expect the line, then say nothing.
    Silence(&'static str),
    /// Expect the line, then close the port.
    Hangup(&'static str),
}

/// A scripted serial stream in the style of embedded-hal-mock: writes must match the script in order,
/// and [`Script::done`] fails the test if a step was never used.
struct Script {
    steps: VecDeque<Step>,
    written: Vec<u8>,
    to_read: VecDeque<u8>,
    closed: bool,
}

impl Script {
    fn new(steps: Vec<Step>) -> Self {
        Self { steps: steps.into(), written: Vec::new(), to_read: VecDeque::new(), closed: false }
    }

    fn with_noise(mut self, noise: &[u8]) -> Self {
        self.to_read.extend(noise);
        self
    }

    fn done(&self) {
        assert!(self.steps.is_empty(), "{} scripted steps unused", self.steps.len());
    }
}

impl Read for Script {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.to_read.is_empty() {
            return if self.closed { Ok(0) } else { Err(io::ErrorKind::TimedOut.into()) };
        }
        let n = buf.len().min(self.to_read.len());
        for (slot, byte) in buf.iter_mut().zip(self.to_read.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }
}

impl Write for Script {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.written.extend_from_slice(buf);
        while let Some(end) = self.written.iter().position(|&b| b == b'\n') {
            let line: Vec<u8> = self.written.drain(..=end).collect();
            let line = String::from_utf8(line).expect("utf-8 line");
            let line = line.trim_end_matches('\n');
            let step =
                self.steps.pop_front().unwrap_or_else(|| panic!("unexpected write {line:?}"));
            let (expected, reply) = match step {
                Step::Reply(e, r) => (e, Some(r)),
                Step::Silence(e) => (e, None),
                Step::Hangup(e) => {
                    self.closed = true;
                    (e, None)
                }
            };
            assert_eq!(line, expected, "wrote {line:?}, script expected {expected:?}");
            if let Some(reply) = reply {
                self.to_read.extend(reply.as_bytes());
            }
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// What the demo prints for `line` answered by `verdict`.
fn demo(line: &'static str, verdict: &str) -> Step {
    Step::Reply(line, format!("{line}\n{verdict}\n\r{PROMPT}"))
}

fn fast(script: Script, firmware: Firmware) -> CliTransport<Script> {
    CliTransport::new(script, firmware)
        .with_timeout(Duration::from_millis(50))
        .with_start_timeout(Duration::from_millis(50))
}

#[test]
fn sends_one_line_and_maps_done() {
    let mut cli = fast(Script::new(vec![demo("flushCfg", "Done")]), Firmware::Demo);
    assert_eq!(cli.send_line("flushCfg").unwrap().verdict, Verdict::Done);
    cli.get_mut().done();
}

#[test]
fn silence_times_out_naming_the_command() {
    let mut cli = fast(Script::new(vec![Step::Silence("sensorStart")]), Firmware::Demo);
    let err = cli.send_line("sensorStart").unwrap_err();
    assert!(
        matches!(&err, TransportError::Timeout { command, .. } if command == "sensorStart"),
        "{err}"
    );
    assert!(err.to_string().contains("no answer to `sensorStart`"));
}

#[test]
fn closed_port_mid_way_is_a_disconnect_naming_the_command() {
    let steps = vec![demo("sensorStop", "Done"), Step::Hangup("flushCfg")];
    let mut cli = fast(Script::new(steps), Firmware::Demo);
    cli.send_line("sensorStop").unwrap();
    let err = cli.send_line("flushCfg").unwrap_err();
    assert!(
        matches!(&err, TransportError::Disconnected { command } if command == "flushCfg"),
        "{err}"
    );
}

#[test]
fn sync_flushes_start_up_garbage_and_a_stale_prompt() {
    let noise = b"\xff\xfe?'\xff?' is not recognized as a CLI command\r\nxWR18xx MMW Demo 03.05\r\nmmwDemo:/>";
    let script =
        Script::new(vec![Step::Reply("", format!("\n\r{PROMPT}")), demo("sensorStop", "Done")])
            .with_noise(noise);
    let mut cli = fast(script, Firmware::Demo);
    cli.sync().unwrap();
    assert_eq!(cli.send_line("sensorStop").unwrap().verdict, Verdict::Done);
    cli.get_mut().done();
}

#[test]
fn stale_prompt_before_the_echo_is_skipped() {
    let script = Script::new(vec![demo("flushCfg", "Done")]).with_noise(b"mmwDemo:/>");
    let mut cli = fast(script, Firmware::Demo);
    assert_eq!(cli.send_line("flushCfg").unwrap().verdict, Verdict::Done);
}

#[test]
fn sync_without_any_prompt_times_out() {
    let script = Script::new(vec![Step::Silence(""), Step::Silence(""), Step::Silence("")]);
    let err = fast(script, Firmware::Demo).sync().unwrap_err();
    assert!(
        matches!(&err, TransportError::Timeout { command, .. } if command == "<sync>"),
        "{err}"
    );
}

#[test]
fn send_cfg_reports_each_answer_and_stops_at_the_first_refusal() {
    let cfg = radartrack_cfg();
    let steps = vec![
        demo("sensorStop", "Ignored: Sensor is already stopped\n\rDone"),
        demo("flushCfg", "Done"),
        demo("dfeDataOutputMode 1", "Done"),
        demo("channelCfg 15 7 0", "Error -1"),
    ];
    let mut cli = fast(Script::new(steps), Firmware::Demo);
    let mut seen = Vec::new();
    let err =
        cli.send_cfg(&cfg, |cmd, answer| seen.push((cmd.line_no, answer.to_string()))).unwrap_err();
    assert!(
        matches!(&err, TransportError::Refused { line_no: 4, command, .. } if command == "channelCfg 15 7 0"),
        "{err}"
    );
    assert_eq!(seen.len(), 4);
    assert_eq!(seen[0].1, "Ignored: Sensor is already stopped");
    cli.get_mut().done();
}

#[test]
fn studio_cli_error_54_on_a_leading_sensor_stop_is_not_a_failure() {
    let cfg = CfgFile::parse("% fresh boot\nsensorStop\nflushCfg\n").unwrap();
    let steps = vec![demo("sensorStop", "Error -54"), demo("flushCfg", "Done")];
    let mut cli = fast(Script::new(steps), Firmware::StudioCli);
    cli.send_cfg(&cfg, |_, _| {}).unwrap();
    cli.get_mut().done();
}

#[test]
fn not_recognized_refuses_and_names_the_command() {
    let cfg = CfgFile::parse("ldoBypass 0 0 0\n").unwrap();
    let steps = vec![demo("ldoBypass 0 0 0", "'ldoBypass' is not recognized as a CLI command")];
    let err = fast(Script::new(steps), Firmware::Demo).send_cfg(&cfg, |_, _| {}).unwrap_err();
    assert!(
        err.to_string().contains("refused `ldoBypass 0 0 0`: 'ldoBypass' is not recognized"),
        "{err}"
    );
}

#[test]
fn refuses_to_send_a_line_longer_than_the_firmware_reads() {
    let mut cli = fast(Script::new(vec![]), Firmware::Demo);
    let err = cli.send_line(&"x".repeat(300)).unwrap_err();
    assert!(matches!(err, TransportError::LineTooLong { len: 300, .. }));
    cli.get_mut().done();
}
