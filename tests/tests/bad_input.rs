//! Empty, truncated, wrong-size and random files handed to `estimate` and `convert` in every input format:
//! a one-line error naming the file (exit 2) or a warning with the numbers, never a panic or a hang, and
//! never an output that looks complete when the input held no frame.

use std::{fs, path::Path, process::Output};

use crate::{
    capture::{SMALL_CFG, small_config},
    util::{run, stderr},
};

/// The formats a raw file can be read as.
const FORMATS: [&str; 4] = ["adc-data", "studio-raw", "ti-cli", "pcap"];

/// Deterministic noise.
fn noise(len: usize, seed: u64) -> Vec<u8> {
    let mut x = seed;
    (0..len)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect()
}

/// Runs `command` (estimate or convert) on `input` read as `format`, with the output in `dir`.
fn process(
    command: &str,
    input: &Path,
    format: &str,
    dir: &Path,
    extra: &[&str],
) -> (Output, std::path::PathBuf) {
    let cfg = dir.join("small.cfg");
    fs::write(&cfg, SMALL_CFG).unwrap();
    let out = dir.join(match command {
        "estimate" => format!("{format}.csv"),
        _ => format!("{format}.out"),
    });
    let mut args = vec![
        command,
        input.to_str().unwrap(),
        "--cfg",
        cfg.to_str().unwrap(),
        "--input-format",
        format,
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let res = run(&args);
    (res, out)
}

/// A usage error: exit 2, one error line naming the input, no panic; and no output, not even a partial one.
fn assert_refused(res: &Output, input: &Path, out: &Path, what: &str) {
    let err = stderr(res);
    assert_eq!(res.status.code(), Some(2), "{what}: exit code; stderr: {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("radartrack: error:")).collect();
    assert_eq!(errors.len(), 1, "{what}: one error line: {err}");
    let name = input.display().to_string();
    assert!(errors[0].contains(&name), "{what}: the error names {name}: {err}");
    assert_eq!(errors[0].matches(&name).count(), 1, "{what}: the file is named once: {err}");
    let partial =
        out.with_file_name(format!("{}.partial", out.file_name().unwrap().to_str().unwrap()));
    assert!(!out.exists() && !partial.exists(), "{what}: no output is written for a refused input");
}

#[test]
fn an_empty_file_is_refused_in_every_format_by_both_commands() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("empty.bin");
    fs::write(&input, b"").unwrap();
    for command in ["estimate", "convert"] {
        for format in FORMATS {
            let (res, out) = process(command, &input, format, dir.path(), &[]);
            assert_refused(&res, &input, &out, &format!("{command} of an empty {format}"));
        }
    }
}

#[test]
fn a_file_shorter_than_one_frame_is_refused_in_every_format_by_both_commands() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("short.bin");
    fs::write(&input, vec![0u8; 1000]).unwrap();
    for command in ["estimate", "convert"] {
        for format in FORMATS {
            let (res, out) = process(command, &input, format, dir.path(), &[]);
            assert_refused(&res, &input, &out, &format!("{command} of a 1000-byte {format}"));
        }
    }
}

#[test]
fn random_bytes_are_refused_as_packet_formats_in_both_commands() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("noise.bin");
    fs::write(&input, noise(50_000, 0x1234_5678)).unwrap();
    for command in ["estimate", "convert"] {
        for format in ["studio-raw", "pcap"] {
            let (res, out) = process(command, &input, format, dir.path(), &[]);
            assert_refused(&res, &input, &out, &format!("{command} of noise as {format}"));
        }
    }
}

#[test]
fn a_file_of_one_and_a_half_frames_is_refused_with_the_frame_size_unless_allowed() {
    let frame_bytes = small_config().frame_bytes();
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("odd.bin");
    // Noise is valid raw data for the plain formats: samples are any 16-bit values.
    fs::write(&input, noise(frame_bytes * 3 / 2, 99)).unwrap();
    let numbers = [frame_bytes * 3 / 2, frame_bytes, frame_bytes / 2].map(|n| n.to_string());
    for format in ["adc-data", "ti-cli"] {
        for command in ["estimate", "convert"] {
            // The failing case of issue 17: a wrong --cfg gave garbage speeds with only a warning.
            let (res, out) = process(command, &input, format, dir.path(), &[]);
            let what = format!("{command} of {format} without --allow-partial");
            assert_refused(&res, &input, &out, &what);
            let err = stderr(&res);
            for number in &numbers {
                assert!(err.contains(number.as_str()), "{what}: {number} in the error: {err}");
            }
            assert!(err.contains("--allow-partial"), "{what}: the error names the flag: {err}");
        }

        let (res, out) = process("estimate", &input, format, dir.path(), &["--allow-partial"]);
        let err = stderr(&res);
        assert_eq!(res.status.code(), Some(0), "estimate of {format}: {err}");
        let warning = err.lines().find(|l| l.contains("WARN")).unwrap_or_else(|| panic!("{err}"));
        for number in &numbers {
            assert!(warning.contains(number.as_str()), "{number} in the warning: {warning}");
        }
        let rows = fs::read_to_string(&out).unwrap().lines().count();
        assert_eq!(rows, 2, "estimate of {format}: a header and the one whole frame");
        fs::remove_file(&out).unwrap();

        let (res, out) = process("convert", &input, format, dir.path(), &["--allow-partial"]);
        assert_eq!(res.status.code(), Some(0), "convert of {format}: {}", stderr(&res));
        let bytes = fs::read(out.join("adc_data.bin")).unwrap();
        assert_eq!(bytes.len(), frame_bytes, "convert of {format}: the one whole frame");
        let toml = fs::read_to_string(out.join("capture.toml")).unwrap();
        assert!(toml.contains(&format!("trailing_bytes = {}", frame_bytes / 2)), "{toml}");
        fs::remove_dir_all(&out).unwrap();
    }
}

/// A converted capture directory of three frames, to damage.
fn three_frame_dir(dir: &Path) -> std::path::PathBuf {
    let frame_bytes = small_config().frame_bytes();
    let raw = dir.join("three.bin");
    fs::write(&raw, noise(frame_bytes * 3, 7)).unwrap();
    let (res, out) = process("convert", &raw, "adc-data", dir, &[]);
    assert_eq!(res.status.code(), Some(0), "{}", stderr(&res));
    out
}

#[test]
fn a_capture_directory_whose_data_was_cut_short_is_refused_with_both_counts() {
    let dir = tempfile::tempdir().unwrap();
    let cap = three_frame_dir(dir.path());
    let adc = cap.join("adc_data.bin");
    let bytes = fs::read(&adc).unwrap();
    fs::write(&adc, &bytes[..bytes.len() / 2]).unwrap();
    let out = dir.path().join("est.csv");
    let res = run(&["estimate", cap.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = stderr(&res);
    assert_eq!(res.status.code(), Some(2), "{err}");
    assert!(err.contains("lists 3 frames") && err.contains("1 frames"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "no estimates for a refused capture");
}

#[test]
fn a_capture_directory_without_its_cfg_names_the_missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let cap = three_frame_dir(dir.path());
    fs::remove_file(cap.join("capture.cfg")).unwrap();
    let res = run(&["estimate", cap.to_str().unwrap()]);
    let err = stderr(&res);
    assert_eq!(res.status.code(), Some(2), "{err}");
    assert!(err.contains("capture.cfg"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn a_capture_directory_with_a_garbled_frames_csv_is_an_error_or_a_warning_never_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let cap = three_frame_dir(dir.path());
    let csv = cap.join("frames.csv");
    let text = fs::read_to_string(&csv).unwrap();
    for (i, damaged) in [
        String::new(),
        text.replace(',', ";"),
        text.lines().take(2).collect::<Vec<_>>().join("\n"),
        String::from_utf8_lossy(&noise(300, 5)).into_owned(),
    ]
    .into_iter()
    .enumerate()
    {
        fs::write(&csv, &damaged).unwrap();
        let res = run(&["estimate", cap.to_str().unwrap()]);
        let err = stderr(&res);
        assert!(!err.contains("panicked"), "case {i}: {err}");
        match res.status.code() {
            Some(0) => {
                let rows = String::from_utf8_lossy(&res.stdout).lines().count();
                assert!(rows <= 4, "case {i}: never more frames than the data holds");
            }
            Some(2) => {
                let errors: Vec<&str> =
                    err.lines().filter(|l| l.starts_with("radartrack: error:")).collect();
                assert_eq!(errors.len(), 1, "case {i}: {err}");
                assert!(errors[0].contains("frames.csv"), "case {i}: {err}");
            }
            other => panic!("case {i}: exit {other:?}: {err}"),
        }
    }
}
