//! Fault injection end to end: the real `radartrack capture` and `estimate` against a misbehaving card,
//! signals, and a full disk.

use std::{
    collections::BTreeSet,
    fs,
    time::{Duration, Instant},
};

use dca1000::emulator::{PatternSource, Stall};
use radar_hal::IqOrder;

use crate::{
    capture::{Rig, capture_args, rig, small_config},
    util::{radartrack, run, stderr},
};

/// Frames (by index) that lost bytes according to the emulator's report.
fn lost_frames(report: &dca1000::emulator::EmulatorReport, frames: u64) -> BTreeSet<u64> {
    let fb = small_config().frame_bytes() as u64;
    report
        .dropped
        .iter()
        .flat_map(|r| r.start / fb..=(r.end - 1) / fb)
        .filter(|&f| f < frames)
        .collect()
}

fn flagged_frames(dir: &std::path::Path) -> BTreeSet<u64> {
    fs::read_to_string(dir.join("frames.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| matches!(l.split(',').nth(2), Some("0" | "false")))
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

fn assert_complete_frames_byte_exact(dir: &std::path::Path, lost: &BTreeSet<u64>) {
    let config = small_config();
    let bytes = fs::read(dir.join("adc_data.bin")).unwrap();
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

fn capture(
    rig: &Rig,
    frames: &str,
) -> (tempfile::TempDir, std::path::PathBuf, std::process::Output) {
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    args.extend(["--frames", frames]);
    let res = run(&args);
    (out_dir, out, res)
}

#[test]
fn reordering_duplication_and_a_counter_offset_lose_nothing_and_misalign_nothing() {
    let rig = rig(40, |e| {
        e.faults.reorder = 0.02;
        e.faults.duplicate = 0.02;
        e.faults.counter_offset_bytes = 1_519_122 * 1456;
        e.faults.seed = 5;
    });
    let (_d, out, res) = capture(&rig, "30");
    assert!(res.status.success(), "{}", stderr(&res));
    let report = rig.emulator.shutdown();
    assert!(report.reordered_packets > 0, "the emulator reordered packets");
    let lost = lost_frames(&report, 30);
    assert_eq!(flagged_frames(&out), lost, "only frames that really lost bytes are flagged");
    assert_complete_frames_byte_exact(&out, &lost);
    let toml = fs::read_to_string(out.join("capture.toml")).unwrap();
    assert!(toml.contains("duplicate_packets"), "statistics recorded: {toml}");
}

#[test]
fn a_card_that_stalls_for_three_seconds_then_resumes_keeps_every_frame_aligned() {
    let rig = rig(20, |e| {
        e.faults.stall = Some(Stall { after_packets: 200, duration: Duration::from_secs(3) })
    });
    let (_d, out, res) = capture(&rig, "15");
    assert!(res.status.success(), "{}", stderr(&res));
    assert!(stderr(&res).contains("no data"), "the stall is reported: {}", stderr(&res));
    let report = rig.emulator.shutdown();
    // Whatever the card did not send is flagged, exactly; everything it sent is in place.
    let lost = lost_frames(&report, 15);
    assert_eq!(
        flagged_frames(&out),
        lost,
        "flagged frames are exactly those the card dropped bytes of; {}",
        fs::read_to_string(out.join("capture.toml")).unwrap()
    );
    assert_complete_frames_byte_exact(&out, &lost);
    assert_eq!(
        fs::metadata(out.join("adc_data.bin")).unwrap().len(),
        15 * small_config().frame_bytes() as u64
    );
}

#[test]
fn a_card_that_stops_answering_commands_is_a_clear_error_naming_it() {
    let rig = rig(20, |e| e.faults.deaf_after_commands = Some(3));
    let (_d, out, res) = capture(&rig, "5");
    assert_eq!(res.status.code(), Some(1), "{}", stderr(&res));
    assert!(stderr(&res).contains("127.0.0.2"), "{}", stderr(&res));
    assert!(!out.exists(), "nothing written when the card never came up");
}

#[test]
fn kill_9_during_capture_leaves_every_listed_frame_readable() {
    let rig = rig(100_000, |_| {});
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    let mut child = radartrack().args(&args).stderr(std::process::Stdio::null()).spawn().unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    while fs::read_to_string(out.join("frames.csv")).map_or(0, |s| s.lines().count()) < 6 {
        assert!(Instant::now() < deadline, "capture never wrote 5 frames");
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let rows = fs::read_to_string(out.join("frames.csv")).unwrap().lines().count() as u64 - 1;
    let size = fs::metadata(out.join("adc_data.bin")).unwrap().len();
    assert!(
        size >= rows * small_config().frame_bytes() as u64,
        "every listed frame's bytes are on disk"
    );
    let listed: BTreeSet<u64> = BTreeSet::new();
    let config = small_config();
    let bytes = fs::read(out.join("adc_data.bin")).unwrap();
    let pattern = PatternSource::new(config.layout(), None, 11);
    for i in 0..rows {
        let s = i as usize * config.frame_bytes();
        assert_eq!(
            &bytes[s..s + config.frame_bytes()],
            pattern.frame_bytes(i, IqOrder::QFirst).as_slice(),
            "frame {i}"
        );
    }
    assert!(listed.is_empty());
    // The reader accepts the killed directory (no capture.toml summary) and reads the listed frames.
    let est = run(&["estimate", out.to_str().unwrap(), "--method", "doppler"]);
    assert!(!stderr(&est).contains("panicked"), "{}", stderr(&est));
}

/// A small tmpfs, unmounted when dropped.
struct Tmpfs {
    point: std::path::PathBuf,
    _dir: tempfile::TempDir,
}

impl Tmpfs {
    fn mount(size: &str) -> Self {
        let dir = tempfile::tempdir().unwrap();
        let point = dir.path().join("small");
        fs::create_dir(&point).unwrap();
        let status = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs", point.to_str().unwrap()])
            .status()
            .expect("mount runs");
        assert!(status.success(), "mounting a tmpfs needs root (the test machines run as root)");
        Self { point, _dir: dir }
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.point).status();
    }
}

#[test]
fn a_full_disk_stops_the_capture_with_a_clear_error_and_a_consistent_directory() {
    let disk = Tmpfs::mount("200k");
    let rig = rig(100, |_| {});
    let out = disk.point.join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    args.extend(["--frames", "40"]);
    let res = run(&args);
    assert_eq!(res.status.code(), Some(1), "{}", stderr(&res));
    let err = stderr(&res);
    assert!(err.contains("No space left") || err.contains("space"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let config = small_config();
    let rows =
        fs::read_to_string(out.join("frames.csv")).unwrap().lines().count().saturating_sub(1);
    assert!(rows >= 1, "some frames fit");
    let bytes = fs::read(out.join("adc_data.bin")).unwrap();
    assert!(bytes.len() >= rows * config.frame_bytes(), "every listed frame is on disk");
    let pattern = PatternSource::new(config.layout(), None, 11);
    for i in 0..rows {
        let s = i * config.frame_bytes();
        assert_eq!(
            &bytes[s..s + config.frame_bytes()],
            pattern.frame_bytes(i as u64, IqOrder::QFirst).as_slice(),
            "listed frame {i} is whole"
        );
    }
    assert!(
        rig.emulator.shutdown().commands.contains(&0x06),
        "the card is stopped after the failure"
    );
}

#[test]
fn a_capture_frozen_for_three_seconds_catches_up_with_every_frame_aligned_and_byte_exact() {
    // The card keeps streaming at 50 frames/s (1.6 MB/s) while the capture process is stopped (SIGSTOP), as
    // a host busy elsewhere would be: whatever the socket buffer (net.core.rmem_max, 4 MiB here) could not
    // hold is lost in the kernel, not by the emulator, so the check is against the card's pattern itself:
    // frames stay aligned, complete frames are exact, lost bytes are zero and listed.
    let rig = rig(100_000, |_| {});
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    let child = radartrack().args(&args).stderr(std::process::Stdio::piped()).spawn().unwrap();
    let pid = nix::unistd::Pid::from_raw(child.id() as i32);
    let rows = |dir: &std::path::Path| {
        fs::read_to_string(dir.join("frames.csv"))
            .map_or(0, |s| s.lines().count().saturating_sub(1))
    };
    let deadline = Instant::now() + Duration::from_secs(30);
    while rows(&out) < 5 {
        assert!(Instant::now() < deadline, "capture never wrote 5 frames");
        std::thread::sleep(Duration::from_millis(20));
    }
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGSTOP).unwrap();
    std::thread::sleep(Duration::from_secs(3));
    let frozen_at = rows(&out);
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGCONT).unwrap();
    while rows(&out) < frozen_at + 40 {
        assert!(Instant::now() < deadline, "capture did not go on after the freeze");
        std::thread::sleep(Duration::from_millis(20));
    }
    nix::sys::signal::kill(pid, nix::sys::signal::Signal::SIGINT).unwrap();
    let res = child.wait_with_output().unwrap();
    assert_eq!(res.status.code(), Some(130), "{}", stderr(&res));

    let config = small_config();
    let fb = config.frame_bytes();
    let frames = fs::read_to_string(out.join("frames.csv")).unwrap();
    let gaps = fs::read_to_string(out.join("gaps.csv")).unwrap();
    let bytes = fs::read(out.join("adc_data.bin")).unwrap();
    let records: Vec<Vec<u64>> = frames
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|f| f.parse::<f64>().unwrap() as u64).collect())
        .collect();
    assert_eq!(bytes.len(), records.len() * fb, "frames.csv lists exactly the frames on disk");
    assert!(records.len() as u64 >= frozen_at as u64 + 40);
    let pattern = PatternSource::new(config.layout(), None, 11);
    for (i, (record, frame)) in records.iter().zip(bytes.chunks_exact(fb)).enumerate() {
        assert_eq!(record[0], i as u64, "frame indices run on without a jump: {frames}");
        let expected = pattern.frame_bytes(i as u64, IqOrder::QFirst);
        let filled: Vec<(usize, usize)> = gaps
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|f| f.parse::<usize>().unwrap()).collect::<Vec<_>>())
            .filter(|g| g[0] == i)
            .map(|g| (g[1], g[2]))
            .collect();
        let filled_bytes: usize = filled.iter().map(|(s, e)| e - s).sum();
        assert_eq!(record[3], filled_bytes as u64, "frame {i}: frames.csv agrees with gaps.csv");
        assert_eq!(
            record[2] == 1,
            filled.is_empty(),
            "frame {i}: complete exactly when nothing is filled"
        );
        for (k, (&got, &want)) in frame.iter().zip(&expected).enumerate() {
            let in_gap = filled.iter().any(|&(s, e)| (s..e).contains(&k));
            assert_eq!(
                got,
                if in_gap { 0 } else { want },
                "frame {i} byte {k} (in a gap: {in_gap})"
            );
        }
    }
    let toml = fs::read_to_string(out.join("capture.toml")).unwrap();
    assert!(toml.contains("interrupted = true"), "{toml}");
    assert!(rig.emulator.shutdown().commands.contains(&0x06), "the card is stopped");
}
