//! Issue 17, the capture bugs: a capture that failed says so, its summary counts what its files hold, a
//! `--cfg` that does not match the stream is reported loudly, and `--frames 0` is refused.

use std::{fs, path::Path};

use crate::{
    capture::{SMALL_CFG, capture_args, rig},
    util::{run, stderr},
};

fn frames_csv_counts(dir: &Path) -> (u64, u64, u64) {
    let text = fs::read_to_string(dir.join("frames.csv")).unwrap();
    let rows: Vec<Vec<&str>> = text.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let complete = rows.iter().filter(|r| r[2] == "1").count() as u64;
    (rows.len() as u64, complete, rows.len() as u64 - complete)
}

/// The numbers of the closing line `N frames written (C complete, I incomplete, ...`.
fn summary_counts(stderr: &str) -> (u64, u64, u64) {
    let line = stderr.lines().find(|l| l.contains("frames written")).unwrap_or_else(|| {
        panic!("no summary line: {stderr}");
    });
    let numbers: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter(|s| !s.is_empty())
        .take(3)
        .map(|s| s.parse().unwrap())
        .collect();
    (numbers[0], numbers[1], numbers[2])
}

/// A cfg for frames an eighth of the stream's (2 loops instead of 16), same frame period.
fn mismatched_cfg(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("wrong.cfg");
    fs::write(&path, SMALL_CFG.replace("frameCfg 0 1 16 0", "frameCfg 0 1 2 0")).unwrap();
    path
}

#[test]
fn a_capture_whose_card_goes_away_mid_run_says_failed_with_the_reason() {
    // 20 frames, then nothing, while 100 were asked for: exit 1 after the silent reads.
    let rig = rig(20, |_| {});
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    args.extend(["--frames", "100"]);
    let res = run(&args);
    assert_eq!(res.status.code(), Some(1), "{}", stderr(&res));
    let toml: toml::Table = fs::read_to_string(out.join("capture.toml")).unwrap().parse().unwrap();
    assert_eq!(toml["status"].as_str(), Some("failed"), "{toml}");
    let reason = toml["reason"].as_str().unwrap();
    assert!(reason.contains("no data from the capture card at 127.0.0.2"), "{reason}");
    assert_eq!(toml["statistics"]["interrupted"].as_bool(), Some(false), "{toml}");
    assert_eq!(toml["frames"].as_integer(), Some(20));
    assert_eq!(frames_csv_counts(&out), (20, 20, 0));
    assert_eq!(
        fs::metadata(out.join("adc_data.bin")).unwrap().len(),
        20 * crate::capture::small_config().frame_bytes() as u64
    );
}

#[test]
fn the_summary_counts_what_the_files_hold_when_the_cfg_does_not_match_the_stream() {
    let rig = rig(30, |_| {});
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let cfg = mismatched_cfg(out_dir.path());
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), cfg.to_str().unwrap(), &ports);
    args.extend(["--frames", "10"]);
    let res = run(&args);
    assert!(res.status.success(), "{}", stderr(&res));
    let (written, complete, incomplete) = summary_counts(&stderr(&res));
    assert_eq!((written, complete, incomplete), frames_csv_counts(&out), "{}", stderr(&res));
    assert_eq!(written, 10);
    let toml: toml::Table = fs::read_to_string(out.join("capture.toml")).unwrap().parse().unwrap();
    assert_eq!(toml["frames"].as_integer(), Some(10));
    assert_eq!(toml["statistics"]["written"]["frames"].as_integer(), Some(10));
    assert_eq!(toml["statistics"]["written"]["complete"].as_integer(), Some(complete as i64));
}

#[test]
fn a_cfg_whose_frame_period_disagrees_with_the_arrivals_is_reported_loudly() {
    // Frames an eighth of the stream's arrive eight at a time every 20 ms: not one per 20 ms.
    let rig = rig(30, |_| {});
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let cfg = mismatched_cfg(out_dir.path());
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), cfg.to_str().unwrap(), &ports);
    args.extend(["--frames", "80"]);
    let res = run(&args);
    let err = stderr(&res);
    assert!(res.status.success(), "{err}");
    let warning = err.lines().find(|l| l.contains("WARN") && l.contains("does not match"));
    let warning = warning.unwrap_or_else(|| panic!("no warning about the cfg: {err}"));
    assert!(warning.contains("frame period is 20.0 ms"), "{warning}");
    let toml: toml::Table = fs::read_to_string(out.join("capture.toml")).unwrap().parse().unwrap();
    assert_eq!(toml["status"].as_str(), Some("incomplete"), "{toml}");
    assert!(toml["reason"].as_str().unwrap().contains("does not match"), "{toml}");
    let median = toml["statistics"]["frame_interval_median_s"].as_float().unwrap();
    assert!(median < 0.010, "median interval {median} s");
}

#[test]
fn the_matching_cfg_raises_no_pace_warning() {
    let rig = rig(40, |_| {});
    let out_dir = tempfile::tempdir().unwrap();
    let out = out_dir.path().join("cap");
    let ports = [rig.config_port.to_string(), rig.data_port.to_string()];
    let mut args = capture_args(out.to_str().unwrap(), rig.cfg_path.to_str().unwrap(), &ports);
    args.extend(["--frames", "30"]);
    let res = run(&args);
    assert!(res.status.success(), "{}", stderr(&res));
    assert!(!stderr(&res).contains("does not match"), "{}", stderr(&res));
    let toml: toml::Table = fs::read_to_string(out.join("capture.toml")).unwrap().parse().unwrap();
    assert_eq!(toml["status"].as_str(), Some("complete"), "{toml}");
}

#[test]
fn capture_refuses_zero_frames() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cap");
    let res = run(&["capture", "--out", out.to_str().unwrap(), "--frames", "0"]);
    assert_eq!(res.status.code(), Some(2), "{}", stderr(&res));
    assert!(stderr(&res).contains("must be ≥ 1"), "{}", stderr(&res));
    assert!(!out.exists(), "nothing created");
    let res = run(&["capture", "--out", out.to_str().unwrap(), "--frames", "-5"]);
    assert_eq!(res.status.code(), Some(2), "{}", stderr(&res));
    assert!(stderr(&res).contains("must be ≥ 1"), "{}", stderr(&res));
}
